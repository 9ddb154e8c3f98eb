"""
Attitude control in the loop: the paper's linearized control laws in the system matrices.

A model's ``control:`` loops (attitude laws and linear controllers, :mod:`.spec`) close
around the modal equations of a response model (:mod:`.loop`: :class:`ClosedLoop`, the
closed-loop state space, and :func:`closed_loop_plant` from disturbances to outputs); the
closed-loop eigenproblem, its frequencies, damping ratios, names and stability
(:mod:`.modes`); the response with the loops closed, stepped exactly (:mod:`.simulator`);
the control-structure interaction study: a gain sweep and the loop margins at the actuator
(:mod:`.sweep`); and the outputs a GNC stack's sensors read (:mod:`.sensors`). No ROS here;
python-control is imported only for the margins.
"""

from ..lazy import lazy_face

#: Public name -> the module defining it.
_API = {
    'AttitudeLaw': 'spec',
    'ChannelMargin': 'sweep',
    'close_loop': 'loop',
    'closed_loop_modes': 'modes',
    'closed_loop_plant': 'loop',
    'ClosedLoop': 'loop',
    'ClosedLoopMode': 'modes',
    'ClosedLoopModes': 'modes',
    'ClosedLoopPlant': 'loop',
    'ClosedLoopSimulator': 'simulator',
    'Controller': 'loop',
    'controller_of': 'loop',
    'frame_rotation': 'loop',
    'free_rigid_directions': 'modes',
    'GAIN_SCALES': 'loop',
    'gain_sweep': 'sweep',
    'GainSweep': 'sweep',
    'LinearController': 'spec',
    'loop_active': 'loop',
    'loop_margins': 'sweep',
    'MAX_CONTROLLER_STATES': 'spec',
    'parse_control': 'spec',
    'parse_factors': 'sweep',
    'parse_sensors': 'spec',
    'PrimaryMotion': 'sensors',
    'Sensor': 'spec',
    'SensorMap': 'sensors',
    'SensorReading': 'sensors',
    'simulator_for': 'simulator',
    'STABILITY_ATOL': 'modes',
    'STABILITY_RTOL': 'modes',
    'StationFrameNames': 'spec',
}
__all__ = sorted(_API)
__getattr__, __dir__ = lazy_face(__name__, _API)
