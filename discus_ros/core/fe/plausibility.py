r"""
Plausibility of a part's lengths, inertia and frequencies for its mass: unit slips.

A unit slip that keeps the mass (an mm-kg-s file read as SI: lengths 1000 times,
inertias a million times too large) passes every consistency check, since a
consistent set of wrong numbers is still consistent. What gives it away is
physics: a 1.6 kg part cannot have its centre of mass 415 m from its mount.
:func:`part_warnings` states, for one part (a module, an appendage, an FE
component), each of these in one line:

* **centre of mass far off**: more than :data:`MAX_CG_OFFSET_M` from the
  part's frame origin (its mount: the part is attached there);
* **too diffuse**: :math:`m / r_g^3 <` :data:`MIN_MASS_PER_RADIUS_CUBED` with
  :math:`r_g` the largest principal radius of gyration about the centre of
  mass (a 100 m x 100 m solar sail of 50 kg has 7e-4 kg/m^3; the slip above
  1.4e-8);
* **inertia beyond the size**: :math:`r_g >` :data:`MAX_GYRATION_RATIO` times
  the part's own extent (the farthest grid, node, drawn shape, attachment or
  centre of mass from its frame origin), when that is known: inertia given in
  another unit than the lengths (kg mm^2 beside m);
* **frequency beyond the material**: a lowest mode *f* with its centre of mass
  at *d* from the mount needs a wave speed of about :math:`2\pi f d` (a mass
  held at *d* by a member of at most its own mass: :math:`f \le c/(2\pi d)`),
  warned above :data:`MAX_WAVE_SPEED_M_S` (stiffer than any structural
  material: inconsistent mass and stiffness units); and a lowest mode below
  :data:`MIN_FREQUENCY_HZ` (slower than an orbit).

These are warnings, never refusals: a tether or a sail may be unusual and
right.
"""

import numpy as np

#: Largest plausible distance (m) of a part's centre of mass from its frame origin (mount).
MAX_CG_OFFSET_M = 100.0
#: Smallest plausible mass over the cube of the largest radius of gyration (kg/m^3).
MIN_MASS_PER_RADIUS_CUBED = 1e-6
#: Largest plausible radius of gyration in units of the part's own extent.
MAX_GYRATION_RATIO = 10.0
#: Largest plausible 2 pi f d (m/s): above the speed of sound of any structural material.
MAX_WAVE_SPEED_M_S = 2.0e4
#: Lowest plausible frequency (Hz) of a part's first mode (period 2.8 h, above an orbit's).
MIN_FREQUENCY_HZ = 1e-4


def geometry_extent(geometry):
    """Return the farthest point (m) of a parsed drawing geometry from its frame origin."""
    if geometry is None:
        return 0.0
    items = geometry if isinstance(geometry, (list, tuple)) else [geometry]
    far = 0.0
    for geo in items:
        if geo['type'] == 'panel':
            far = max(far, float(np.max(np.linalg.norm(np.asarray(geo['outline']), axis=1))))
        elif geo['type'] == 'box':
            far = max(far, float(np.linalg.norm(geo['position']) +
                                 0.5 * np.linalg.norm(geo['size'])))
        else:
            far = max(far, float(np.linalg.norm(geo['position']) + 0.5 * geo['length'] +
                                 geo['radius']))
    return far


def part_warnings(what, mass, center_of_mass, inertia_cg, extent=0.0, lowest_hz=None):
    """
    Return the plausibility warnings of one part (a list of one-line strings).

    Parameters
    ----------
    what : str
        The part, as named in the warnings (``"appendage 'wing'"``).
    mass : float
        kg.
    center_of_mass : array (3,)
        Relative to the part's frame origin (its mount), m.
    inertia_cg : array (3, 3)
        About the centre of mass, kg m^2.
    extent : float
        The part's own extent (m) from its frame origin; 0 when unknown.
    lowest_hz : float, optional
        Its lowest (cantilever or fixed-base) frequency.

    """
    out = []
    d = float(np.linalg.norm(center_of_mass))
    moments = np.linalg.eigvalsh(0.5 * (np.asarray(inertia_cg) + np.transpose(inertia_cg)))
    r_g = float(np.sqrt(max(moments[-1], 0.0) / mass))
    if d > MAX_CG_OFFSET_M:
        out.append(f'{what}: centre of mass {d:.4g} m from its frame origin for {mass:.4g} kg '
                   f'(more than {MAX_CG_OFFSET_M:g} m: lengths in mm read as m? check the '
                   'units)')
    if r_g > 0.0 and mass / r_g ** 3 < MIN_MASS_PER_RADIUS_CUBED:
        out.append(f'{what}: {mass:.4g} kg with a radius of gyration of {r_g:.4g} m (mass / '
                   f'r^3 = {mass / r_g ** 3:.3g} kg/m^3, below {MIN_MASS_PER_RADIUS_CUBED:g}: '
                   'lengths or inertia in another unit? check the units)')
    reach = max(extent, d)
    if reach > 0.0 and r_g > MAX_GYRATION_RATIO * reach:
        out.append(f'{what}: radius of gyration {r_g:.4g} m is {r_g / reach:.3g} times the '
                   f"part's own extent ({reach:.4g} m; more than {MAX_GYRATION_RATIO:g}): "
                   'inertia in another unit than the lengths?')
    if lowest_hz is not None:
        speed = 2.0 * np.pi * lowest_hz * d
        if speed > MAX_WAVE_SPEED_M_S:
            out.append(f'{what}: lowest mode {lowest_hz:.4g} Hz with the centre of mass '
                       f'{d:.4g} m out needs a wave speed of {speed:.3g} m/s (2 pi f d, above '
                       f'{MAX_WAVE_SPEED_M_S:g} m/s of any structural material): mass and '
                       'stiffness in inconsistent units?')
        if lowest_hz < MIN_FREQUENCY_HZ:
            out.append(f'{what}: lowest mode {lowest_hz:.4g} Hz (period {1 / lowest_hz:.4g} s, '
                       'longer than an orbit): mass and stiffness in inconsistent units?')
    return out
