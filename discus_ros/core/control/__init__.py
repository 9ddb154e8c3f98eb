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

from .loop import (close_loop, closed_loop_plant, ClosedLoop, ClosedLoopPlant, Controller,
                   controller_of, frame_rotation, GAIN_SCALES, loop_active)
from .modes import (closed_loop_modes, ClosedLoopMode, ClosedLoopModes, free_rigid_directions,
                    STABILITY_ATOL, STABILITY_RTOL)
from .sensors import PrimaryMotion, SensorMap, SensorReading
from .simulator import ClosedLoopSimulator, simulator_for
from .spec import (AttitudeLaw, LinearController, MAX_CONTROLLER_STATES, parse_control,
                   parse_sensors, Sensor, StationFrameNames)
from .sweep import ChannelMargin, gain_sweep, GainSweep, loop_margins, parse_factors

__all__ = ['AttitudeLaw', 'ChannelMargin', 'ClosedLoop', 'ClosedLoopMode', 'ClosedLoopModes',
           'ClosedLoopPlant', 'ClosedLoopSimulator', 'Controller', 'GAIN_SCALES', 'GainSweep',
           'LinearController', 'MAX_CONTROLLER_STATES', 'PrimaryMotion', 'STABILITY_ATOL',
           'STABILITY_RTOL', 'Sensor', 'SensorMap', 'SensorReading', 'StationFrameNames',
           'close_loop', 'closed_loop_modes', 'closed_loop_plant', 'controller_of',
           'frame_rotation', 'free_rigid_directions', 'gain_sweep', 'loop_active', 'loop_margins',
           'parse_control', 'parse_factors', 'parse_sensors', 'simulator_for']
