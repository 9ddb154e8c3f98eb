r"""
The frequency response of a :class:`~discus_ros.core.plant.Plant`.

:math:`H(i\omega)` of a continuous plant or :math:`H(e^{i\omega T})` of a discrete one,
by output and input name (:meth:`Plant.frequency_response` computes it).
"""

from dataclasses import dataclass

import numpy as np

from ..errors import InputError


@dataclass(frozen=True)
class FrequencyResponse:
    r"""
    The frequency response of a :class:`Plant`.

    Attributes
    ----------
    frequencies_hz : ndarray (F,)
        Frequencies (Hz).
    response : ndarray (F, outputs, inputs), complex
        :math:`H(i\omega)` (continuous) or :math:`H(e^{i\omega T})` (discrete).
    output_names, input_names : tuple of str
        Row and column names.

    """

    frequencies_hz: np.ndarray
    response: np.ndarray
    output_names: tuple
    input_names: tuple

    @property
    def magnitude(self):
        """Return :math:`|H|` (F, outputs, inputs), in output units per input unit."""
        return np.abs(self.response)

    @property
    def phase_deg(self):
        """Return the phase (degrees), unwrapped along the frequencies."""
        return np.degrees(np.unwrap(np.angle(self.response), axis=0))

    def pair(self, output, input_name):
        """Return the complex response (F,) of one output to one input, by name."""
        try:
            return self.response[:, self.output_names.index(output),
                                 self.input_names.index(input_name)]
        except ValueError:
            raise InputError(f'no pair {output!r} <- {input_name!r} in this response') from None
