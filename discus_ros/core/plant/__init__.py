"""
The flexible plant for control design: state space with named inputs and outputs.

``state_space`` builds the continuous or discrete :class:`Plant` (:func:`plant`);
``signals`` parses the input and output signal names (docs/plant.md); ``output_rows`` maps
the outputs to the response model's recovery rows;
``frequency_response`` evaluates it at frequencies.
"""

from ..lazy import lazy_face

#: Public name -> the module defining it.
_API = {
    'ACCELERATION_COMPONENTS': 'signals',
    'FrequencyResponse': 'frequency_response',
    'OUTPUT_KINDS': 'signals',
    'POSE_COMPONENTS': 'signals',
    'Plant': 'state_space',
    'VELOCITY_COMPONENTS': 'signals',
    'WRENCH_COMPONENTS': 'signals',
    'input_feedthrough': 'output_rows',
    'parse_input': 'signals',
    'parse_output': 'signals',
    'plant': 'state_space',
}
__all__ = sorted(_API)
__getattr__, __dir__ = lazy_face(__name__, _API)
