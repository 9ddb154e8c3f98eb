r"""
Unit systems of finite-element models and their conversion to SI.

A consistent FE unit system is fixed by its length unit :math:`\ell` (in m)
and mass unit :math:`m_u` (in kg), the time unit being the second; its force
unit is then :math:`m_u \ell` N (mm-kg-s: the mN; tonne-mm-s: the N;
in-lbf-s: the lbf, with the mass unit lbf s^2/in = 175.127 kg).

Conversion of matrices. A DOF is a translation (length) or a rotation (rad);
a modal coordinate of a Craig-Bampton model is a generalised coordinate.
Energy converts by :math:`m_u \ell^2`, a translation by :math:`\ell`, so with
:math:`S = \mathrm{diag}(s_i)`,

.. math::

    M_{SI} = S M S, \quad K_{SI} = S K S, \qquad
    s_i = \sqrt{m_u} \;(\text{translation}), \quad
    \sqrt{m_u}\,\ell \;(\text{rotation}), \quad 1 \;(\text{modal}),

where the modal coordinate is rescaled by :math:`\sqrt{m_u}\,\ell` so that
unit modal masses stay 1 (and :math:`\omega^2` is unchanged). Consequences
for the appendage data: the translation rows of the participation (units
kg^½) change by :math:`\sqrt{m_u}` only (not at all in mm-kg-s), the rotation
rows by :math:`\sqrt{m_u}\,\ell`, the mass by :math:`m_u`, the inertia by
:math:`m_u \ell^2`, the mass-rotation coupling by :math:`m_u \ell`.
"""

from dataclasses import dataclass

import numpy as np

from ..errors import InputError

#: Pound-force in newtons and inch in metres (exact by definition).
LBF_N = 4.4482216152605
INCH_M = 0.0254


@dataclass(frozen=True)
class UnitSystem:
    """A consistent unit system: length and mass units in SI, second as time unit."""

    name: str
    length_m: float
    mass_kg: float
    length_name: str
    mass_name: str
    force_name: str

    @property
    def force_n(self):
        """Return the force unit in newtons."""
        return self.mass_kg * self.length_m

    def describe(self):
        """Return e.g. ``'mm-kg-s (length mm = 0.001 m, mass kg = 1 kg, force mN = ...)'``."""
        return (f'{self.name} (length {self.length_name} = {self.length_m:g} m, mass '
                f'{self.mass_name} = '
                f'{self.mass_kg:g} kg, force {self.force_name} = {self.force_n:g} N)')

    def dof_scale(self, kinds):
        """
        Return the factors ``s`` of :math:`M_{SI} = S M S` per DOF kind.

        ``kinds`` is an array of 0 (translation), 1 (rotation), 2 (modal).
        """
        kinds = np.asarray(kinds)
        root = np.sqrt(self.mass_kg)
        return np.where(kinds == 0, root, np.where(kinds == 1, root * self.length_m, 1.0))


#: The unit systems ``--units`` accepts (aliases point to the same system).
UNITS = {
    'SI': UnitSystem('SI', 1.0, 1.0, 'm', 'kg', 'N'),
    'mm-kg-s': UnitSystem('mm-kg-s', 1e-3, 1.0, 'mm', 'kg', 'mN'),
    'mm-t-s': UnitSystem('tonne-mm-s', 1e-3, 1e3, 'mm', 'tonne', 'N'),
    'in-lbf-s': UnitSystem('in-lbf-s', INCH_M, LBF_N / INCH_M, 'in', 'lbf s^2/in', 'lbf'),
}
_ALIASES = {'si': 'SI', 'm-kg-s': 'SI', 'mm-kg-s': 'mm-kg-s', 'tonne-mm-s': 'mm-t-s',
            'mm-t-s': 'mm-t-s', 't-mm-s': 'mm-t-s', 'mm-tonne-s': 'mm-t-s',
            'in-lbf-s': 'in-lbf-s', 'in-slinch-s': 'in-lbf-s'}


#: The names ``--units`` and the ``fe.units`` field accept, for messages.
KNOWN = 'SI, mm-kg-s, tonne-mm-s, in-lbf-s'
#: What to say when the unit system is not given (there is no default).
MISSING = ("missing: the FE model's unit system has no default (a NASTRAN file carries none): "
           f'give one of {KNOWN}')


def unit_system(name):
    """
    Return the :class:`UnitSystem` called ``name`` (case-insensitive, aliases allowed).

    Raises
    ------
    InputError
        For an unknown name; the message lists the known ones.

    """
    key = _ALIASES.get(str(name).strip().lower())
    if key is None:
        raise InputError(f'unknown unit system {name!r} (known: {KNOWN})')
    return UNITS[key]
