"""
The parameters of ``response_node`` (node ``modal_response``): the table, its limits, its QoS.

docs/ros.md lists them; :mod:`discus_ros.ros.parameters` has the checks.
"""

from discus_ros.core.realtime import LiveConfiguration
from discus_ros.core.response import DEFAULT_ARTICULATION_STEP, MAX_FORCE_N, MAX_TORQUE_NM
from discus_ros.nodes.response_outputs import OUTPUT_PARAMETERS, output_settings
from discus_ros.ros.loader import default_model_file, load_station
from discus_ros.ros.managed_node import AUTOSTART
from discus_ros.ros.parameters import (choice, duration_s, flag, integer, nanoseconds, Param,
                                       ParameterTable, rate_hz, real, text)
from rclpy.qos import QoSProfile, ReliabilityPolicy

#: Largest integration rate (Hz): a period of 1 us; 20 kHz is sustained for Skylab
#: (docs/performance.md).
MAX_RATE_HZ = 1e6
#: Largest output rate (Hz): about what one subscriber takes of one topic (docs/performance.md).
MAX_PUBLISH_RATE_HZ = 1e4

#: Largest output_catch_up: a second of outputs at 1 kHz in one burst at most.
MAX_CATCH_UP = 1000
#: The default output_catch_up (0) keeps the outputs of this last stretch of time (s): late
#: rather than skipped after a stall or a configuration change, never further behind.
CATCH_UP_S = 1.0


def catch_up_count(value, publish_period_ns):
    """Return the output catch-up in use: ``value``, or for 0 the outputs of CATCH_UP_S."""
    if value:
        return int(value)
    return max(1, min(MAX_CATCH_UP, int(CATCH_UP_S * 1e9 // publish_period_ns)))


#: Every parameter of the node: (name, default, description, check).
PARAMETERS = ParameterTable([
    Param('model_file', default_model_file(),
          'Station model file (YAML); default: the packaged Skylab model', text()),
    AUTOSTART,
    Param('rate_hz', 100.0, 'Integration rate (Hz, node clock, at most 1 MHz)',
          rate_hz(high=MAX_RATE_HZ)),
    Param('publish_rate_hz', 0.0, 'Output rate (Hz, at most rate_hz and 10 kHz; 0: rate_hz)',
          rate_hz(high=MAX_PUBLISH_RATE_HZ, zero='0: same as rate_hz')),
    Param('damping_ratio', -1.0,
          "Modal damping ratio of every elastic mode (negative: the model file's damping)",
          real(high=10.0, note='negative: from the model file')),
    Param('max_modes', 0, 'Number of retained elastic modes (0: all)', integer(note='0: all')),
    Param('max_frequency_hz', 0.0, 'Retain modes up to this frequency in Hz (0: no limit)',
          real(0.0, note='0: no limit')),
    Param('residual_correction', True,
          'Add the static (residual) contribution of the truncated modes to the loads', flag()),
    Param('pose_reference', 'primary', "Frame of module_poses: 'primary' (the primary "
          "module's body frame) or 'mean_axes' (the station's mean axes)",
          choice('primary', 'mean_axes')),
    Param('wrench_timeout_s', 1.0, 'A wrench older than this (s) stops acting', duration_s()),
    Param('max_stamp_lead_s', 1.0,
          'A wrench stamped further than this (s) ahead of the node clock is dropped',
          duration_s()),
    Param('max_force_n', MAX_FORCE_N, 'A wrench whose force is larger than this (N) is dropped',
          real(0.0, 1e12, low_open=True)),
    Param('max_torque_nm', MAX_TORQUE_NM,
          'A wrench whose torque is larger than this (N m) is dropped',
          real(0.0, 1e13, low_open=True)),
    Param('marker_rate_hz', 0.0, 'Rate of deformation_markers (Hz, steady clock; 0: off)',
          rate_hz(high=100.0, zero='0: off')),
    Param('deformation_scale', 100.0,
          'Magnification of the elastic deformation drawn on deformation_markers',
          real(-1e9, 1e9)),
    Param('marker_surfaces', False,
          'Draw the triangle meshes of panels and flexible bodies on deformation_markers '
          '(costly for meshed models; false: outlines, primitives and frames only)', flag()),
    Param('articulation_step', DEFAULT_ARTICULATION_STEP,
          'Largest angle (rad) between two re-syntheses of a driven appendage (joint_states)',
          real(0.0, 3.2, low_open=True)),
    Param('max_change_lead_s', 60.0,
          'A docking stamped further than this (s) ahead of the node clock is refused',
          duration_s()),
    *OUTPUT_PARAMETERS,
    Param('integration_priority', 0, 'SCHED_FIFO priority (1-99) of the integration thread '
          '(0: the normal scheduler; needs root, CAP_SYS_NICE or an rtprio limit)',
          integer(0, '0: the normal scheduler', high=99)),
    Param('integration_spin_us', 0, 'Wait the last microseconds before each output by spinning '
          'instead of sleeping (0: sleep only): no wake-up latency, at the cost of that much '
          'CPU per output', integer(0, '0: sleep only', high=1000)),
    Param('output_catch_up', 0, 'Most outputs published at one wake-up when several are '
          'due, oldest first, each the state at its own grid time, late rather than skipped '
          '(0, the default: those of the last second, at most 1000; 1: the latest only; '
          'beyond it the older ones are skipped and counted in missed_outputs)',
          integer(0, '0: the outputs of the last second', high=MAX_CATCH_UP)),
    Param('wrench_input', 'integration_thread', 'Who takes the wrench messages: '
          "'integration_thread' (on the wall clock, the integration thread, before each "
          'output and at least every 10 ms, each at its reception time: no executor wake-up '
          "per wrench) or 'executor' (a callback per message; always so on /clock)",
          choice('integration_thread', 'executor')),
    Param('resynthesis_process', True, 'Build the models of configuration changes in a worker '
          'process (false: on a thread of the node, holding the GIL against the integration)',
          flag()),
], constraints=[lambda v: ('publish_rate_hz', 'publish_rate_hz must not exceed rate_hz')
                if v['publish_rate_hz'] > v['rate_hz'] else None])
#: Parameters that define the response model (a change loads it on a worker thread).
MODEL_PARAMETERS = ('model_file', 'damping_ratio', 'max_modes', 'max_frequency_hz',
                    'residual_correction', 'pose_reference')
#: QoS of the wrench subscription: reliable (a lost "off" would keep a thruster firing).
WRENCH_QOS = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE)
#: QoS of the dock, undock and joint_states subscriptions.
CHANGE_QOS = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)


def model_options(damping_ratio, max_modes, max_frequency_hz, residual_correction,
                  pose_reference):
    """Return the ResponseModel options of the model parameters (as ``run_scenario`` takes)."""
    return {'damping_ratio': None if damping_ratio < 0 else damping_ratio,
            'max_modes': max_modes or None, 'max_frequency_hz': max_frequency_hz or None,
            'residual_correction': residual_correction, 'pose_reference': pose_reference}


def build_model(model_file, damping_ratio, max_modes, max_frequency_hz, residual_correction,
                pose_reference, articulation_step=DEFAULT_ARTICULATION_STEP, builder=None):
    """
    Load a station; return (its name, model, a simulator at rest, its Scene, its configurations).

    The model is the one of the file's configuration in a
    :class:`~discus_ros.core.realtime.LiveConfiguration` of the options; the simulator
    closes the model's ``control:`` loops (:func:`discus_ros.core.control.simulator_for`).
    """
    from discus_ros.core.control import simulator_for
    from discus_ros.scene import Scene
    station = load_station(model_file)
    live = LiveConfiguration(station, model_options(
        damping_ratio, max_modes, max_frequency_hz, residual_correction, pose_reference),
        articulation_step, builder)
    model = live.model
    # The model's control loops closed at the integration rate (a plain simulator without),
    # their modal step formed here rather than at the first tick.
    sim = simulator_for(model)
    sim.prepare_model(model)
    return station.name, model, sim, Scene(model.system), live


def control_values(sim):
    """Return the /diagnostics values of the control loops of ``sim`` (docs/ros.md)."""
    loop = getattr(sim, 'loop', None)
    if loop is None:
        return {'control_loops': '', 'control_loops_open': ''}
    closed = [lp.name for lp in loop.loops]
    return {'control_loops': ', '.join(closed),
            'control_loops_open': ', '.join(lp.name for lp in loop.all_loops
                                            if lp.name not in closed)}


def model_key(values):
    """Return the values of the model parameters (what defines a model) as a tuple."""
    return tuple(values[n] for n in MODEL_PARAMETERS)


def periods_ns(values):
    """Return the integration and output periods (ns) of the parameter values."""
    rate = values['rate_hz']
    return nanoseconds(1.0 / rate), nanoseconds(1.0 / (values['publish_rate_hz'] or rate))


def wrench_limits(values):
    """Return the wrench timeout and stamp lead (ns), the force and torque bounds."""
    return (nanoseconds(values['wrench_timeout_s']), nanoseconds(values['max_stamp_lead_s']),
            values['max_force_n'], values['max_torque_nm'])


def outputs_in_effect(values):
    """Return (values in effect, profile, why) of the output parameters (output_profile)."""
    return output_settings(values, periods_ns(values)[1])
