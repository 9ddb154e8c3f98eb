r"""
Damping of the modal coordinates.

Each mode *m* of the free-free station gets the coefficient

.. math:: d_m = 2\zeta_m\omega_m + \phi_m^T C \phi_m

in :math:`\ddot y_m + d_m \dot y_m + \omega_m^2 y_m = \phi_m^T f`: a modal
damping ratio :math:`\zeta_m` for every elastic mode (the caller's, else the
model file's ``damping`` spec, else :data:`DEFAULT_DAMPING_RATIO`), *plus* the
component damping *C* (interface damping matrices and appendage damping
ratios, ``System.component_damping``) projected on each mode. The
off-diagonal terms of :math:`\Phi^T C \Phi` are dropped (classical normal-mode
damping), which keeps the modes uncoupled; for light damping the error is of
second order in the damping. The zero-frequency modes get only the projected
component damping: zero for the 6 rigid-body modes (C annihilates rigid-body
motion), possibly not for a damped mechanism.
"""

import numpy as np

from ..errors import InputError

#: Modal damping ratio of every elastic mode when neither the caller nor the model gives one.
DEFAULT_DAMPING_RATIO = 0.005


def modal_damping_ratios(spec, count, damping_ratio=None):
    """
    Return the modal damping ratio of each of ``count`` elastic modes.

    Parameters
    ----------
    spec : DampingSpec
        The model file's ``damping`` (default ratio and per-range overrides,
        elastic modes numbered from 1).
    count : int
        Number of retained elastic modes.
    damping_ratio : float or array_like, optional
        Replaces the model's spec: one ratio for every mode, or one per mode.

    Returns
    -------
    ndarray (count,)

    """
    if damping_ratio is not None:
        zeta = np.broadcast_to(np.asarray(damping_ratio, dtype=float), (count,)).copy()
        if not np.all(np.isfinite(zeta)) or np.any(zeta < 0):
            raise InputError(f'damping ratio must be finite and >= 0, got {damping_ratio!r}')
        return zeta
    base = DEFAULT_DAMPING_RATIO if spec is None or spec.ratio is None else spec.ratio
    zeta = np.full(count, float(base))
    for first, last, ratio in (spec.overrides if spec is not None else ()):
        zeta[first - 1:min(last, count)] = ratio
    return zeta


def modal_damping(shapes, omega_rad_s, ratios, rigid_body_modes, component_damping=None):
    r"""
    Return :math:`d_m` (1/s) of every mode, the zero-frequency modes first.

    Parameters
    ----------
    shapes : ndarray (n, N)
        :math:`[\Phi_r, \Phi_e]`, mass-normalised.
    omega_rad_s : ndarray (N,)
        Circular frequencies (0 for the first ``rigid_body_modes``).
    ratios : ndarray (N - rigid_body_modes,)
        Modal damping ratios of the elastic modes.
    rigid_body_modes : int
        Number of zero-frequency modes (6 rigid-body modes first, then mechanisms).
    component_damping : sparse matrix (n, n), optional
        *C*; its projection :math:`\phi_m^T C \phi_m` (clipped at 0) is added.

    Returns
    -------
    ndarray (N,)

    """
    n0 = int(rigid_body_modes)
    d = np.concatenate([np.zeros(n0), 2.0 * np.asarray(ratios) * omega_rad_s[n0:]])
    if component_damping is not None and component_damping.nnz:
        cphi = component_damping @ shapes
        d = d + np.maximum(np.einsum('ij,ij->j', shapes, cphi), 0.0)
    d[:min(6, n0)] = 0.0      # C annihilates rigid-body motion
    return d
