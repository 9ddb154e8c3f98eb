r"""
Free-free modes of an assembled station and their energy-based identification.

The generalised eigenproblem :math:`K u = \omega^2 M u` (the paper's Eq. 4) is
solved for the lowest modes:

* dense path (``dof <= DENSE_LIMIT``, ``discus_ros.core.modes.dense``): LAPACK
  ``eigh`` on M and K in the paper's coordinates, as the paper's Householder
  solution did;
* sparse path (``discus_ros.core.modes.slicing``): identical appendage modes
  deflated and the appendage modal coordinates eliminated exactly onto the
  module DOF (``discus_ros.core.modes.arrowhead``), the spectrum sliced with
  Sturm counts, each slice solved by shift-invert Lanczos at its centre;
* ``method='lanczos'`` (``discus_ros.core.modes.lanczos``): single-shift
  ARPACK Lanczos with a negative shift on the absolute-coordinate matrices
  (the fallback of the sparse path).

The number of zero-frequency (rigid-body) modes is known exactly from the
structure: 6 for the free primary plus the null space of each interface
stiffness (a mechanism, e.g. a pin). They are reported apart; elastic modes
are numbered from 1 as in the paper's Table 2. Shapes are mass-normalised:
:math:`U^T M U = I`, :math:`U^T K U = \mathrm{diag}(\omega^2)`.

Each elastic mode is named by where its energy lies
(``discus_ros.core.modes.naming``). This module holds the entry point
(:func:`solve_modes`, :class:`ModalResult`).
"""

from dataclasses import dataclass

import numpy as np

from .assembly import assemble, System
from .dense import DENSE_LIMIT, mass_orthonormalise, solve_dense
from .naming import describe_modes
from ..errors import InputError


@dataclass
class ModalResult:
    """
    Free-free modes of a station.

    Attributes
    ----------
    system : System
        The assembled station.
    frequencies_hz : ndarray (k,)
        Elastic natural frequencies, ascending (Hz).
    shapes : ndarray (n, k)
        Mass-normalised elastic mode shapes in the paper's coordinates.
    rigid_body_shapes : ndarray (n, n0)
        Mass-normalised basis of the zero-frequency modes.
    method : str
        ``'dense'``, ``'sparse'`` or ``'lanczos'`` (see :func:`solve_modes`).
    details : dict
        How the sparse path solved it: ``path`` (``'sliced'`` or ``'lanczos'``),
        ``slices``, ``reduced_dof``, ``deflated``, ``max_residual``; empty for the dense
        path.

    """

    system: System
    frequencies_hz: np.ndarray
    shapes: np.ndarray
    rigid_body_shapes: np.ndarray
    method: str
    _descriptions: list = None
    #: One-line warnings about the accuracy of this solution (see :func:`stiffness_warnings`).
    warnings: tuple = ()
    details: dict = None

    @property
    def omega_rad_s(self):
        """Elastic circular frequencies (rad/s)."""
        return 2.0 * np.pi * self.frequencies_hz

    @property
    def rigid_body_modes(self):
        """Return the number of zero-frequency modes (6, plus one per mechanism DOF)."""
        return self.rigid_body_shapes.shape[1]

    @property
    def mechanism_modes(self):
        """Return the number of zero-frequency modes beyond the 6 rigid-body modes."""
        return self.rigid_body_modes - 6

    @property
    def count(self):
        """Return the number of elastic modes computed."""
        return len(self.frequencies_hz)

    def descriptions(self):
        """Return the :class:`ModeDescription` of every elastic mode."""
        if self._descriptions is None:
            self._descriptions = describe_modes(self.system, self.frequencies_hz, self.shapes)
        return self._descriptions

    def to_dict(self, shares=None):
        """
        Return the ``discus modes --json`` document.

        Each mode's ``kinetic_energy`` and ``strain_energy`` are dicts (component ->
        fraction); given ``shares(names, fractions)``, the objects it returns for the
        component names and the mode's row of the :class:`~.naming.EnergyTable` instead
        (the JSON writer of ``discus modes`` writes the rows as those dicts without making
        them: 12 million entries for a station of 30,000 appendages).
        """
        descriptions = self.descriptions()
        if shares is None:
            energies = [(d.kinetic_energy, d.strain_energy) for d in descriptions]
        else:
            table = descriptions[0].table if descriptions else None
            energies = [(shares(table.names, table.kinetic[k]),
                         shares(table.names, table.strain[k]))
                        for k in range(len(descriptions))]
        return {
            'model': self.system.station.name,
            'dof': self.system.dof,
            'rigid_body_modes': self.rigid_body_modes,
            'modes': [{
                'mode': d.mode,
                'frequency_hz': d.frequency_hz,
                'description': d.description,
                'dominant': d.dominant,
                'kinetic_energy': kinetic,
                'strain_energy': strain,
            } for d, (kinetic, strain) in zip(descriptions, energies)],
        }


def solve_modes(model, count=None, max_frequency_hz=None, method='auto'):
    """
    Compute the lowest free-free elastic modes of a station.

    Parameters
    ----------
    model : Station or System
        The station (assembled here if needed).
    count : int, optional
        Number of elastic modes wanted (default: all for the dense path, 100
        for the sparse path); fewer are returned if the model has fewer.
    max_frequency_hz : float, optional
        Keep only modes up to this frequency (Hz); with ``count`` both apply.
    method : {'auto', 'dense', 'sparse', 'lanczos'}
        Solver; ``'auto'`` picks dense up to :data:`DENSE_LIMIT` DOF, else sparse. The
        sparse path deflates identical appendage modes exactly and slices the spectrum
        with Sturm counts (shift-invert Lanczos per slice, see :class:`Arrowhead`);
        ``'lanczos'`` is the single-shift Lanczos on the whole model (the fallback
        of the sparse path).

    Returns
    -------
    ModalResult

    Raises
    ------
    InputError
        A negative ``count`` or an unknown ``method``.
    SolverError
        The eigen-solution failed.

    """
    system = model if isinstance(model, System) else assemble(model)
    n = system.dof
    null = system.zero_mode_basis()
    n0 = null.shape[1]
    n_elastic = n - n0
    if count is not None:
        if count < 0:
            raise InputError('count must be >= 0')
        n_elastic = min(n_elastic, int(count))
    if method == 'auto':
        method = 'dense' if n <= DENSE_LIMIT else 'sparse'
    details = {}
    if method == 'dense':
        lam, shapes = solve_dense(system, n0, n_elastic, max_frequency_hz)
    elif method in ('sparse', 'lanczos'):
        if count is None and max_frequency_hz is None:
            n_elastic = min(n_elastic, 100)
        # Imported here: scipy.sparse.linalg (ARPACK, SuperLU) is not needed by a station of
        # the dense path, and costs a command's start 30 ms.
        if method == 'sparse':
            from .slicing import solve_sparse as solve
        else:
            from .lanczos import solve_lanczos as solve
        lam, shapes, details = solve(system, n0, n_elastic, max_frequency_hz)
    else:
        raise InputError(f'unknown method {method!r}')
    freqs = np.sqrt(np.maximum(lam, 0.0)) / (2.0 * np.pi)
    if max_frequency_hz is not None:
        keep = freqs <= max_frequency_hz
        freqs, shapes = freqs[keep], shapes[:, keep]
    # Deterministic sign: the largest-magnitude coordinate of each shape is positive.
    if shapes.size:
        # (The largest and the most negative entry along the columns: reductions that run
        # along the rows of the C-ordered shapes; argmax only where the two tie.)
        top, bottom = shapes.max(axis=0), shapes.min(axis=0)
        sign = np.where(top >= -bottom, 1.0, -1.0)
        tie = np.flatnonzero(top == -bottom)
        if tie.size:
            big = np.argmax(np.abs(shapes[:, tie]), axis=0)
            sign[tie] = np.sign(shapes[big, tie])
        shapes *= sign
    rigid = system.from_absolute(mass_orthonormalise(system.to_absolute(null),
                                                     system.mass_absolute))
    warn = tuple(stiffness_warnings(system)) if method != 'dense' else ()
    return ModalResult(system, freqs, shapes, rigid, method, warnings=warn, details=details)


#: Stiffness-to-mass ratio of an interface direction, relative to the softest of the model,
#: beyond which the sparse path's factorisation costs more than about 1e-6 of the low
#: frequencies (the dense path recomputes them in flexibility form instead).
CONDITIONING_LIMIT = 1.0e10
_DOF_NAMES = ('x', 'y', 'z', 'rx', 'ry', 'rz')


def interface_masses(system):
    r"""
    Return the diagonal 6x6 blocks of M in the paper's coordinates, (n_modules, 6, 6).

    Module *i*'s interface coordinates move its whole subtree: the block is the composite
    mass :math:`A_i = M_i + \sum_c T_c^T A_c T_c` over its children *c* (:math:`M_i` the
    absolute-coordinate block of the module with its appendages, :math:`T_c` the interface
    transform, :math:`v_c = T_c v_i + q_c`), accumulated from the leaves.
    """
    nb = system.n_modules
    idx = 6 * np.arange(nb)[:, None, None]
    rows = (idx + np.arange(6)[:, None] + 0 * np.arange(6)).ravel()
    cols = (idx + 0 * np.arange(6)[:, None] + np.arange(6)).ravel()
    out = np.asarray(system.mass_absolute.tocsr()[rows, cols]).reshape(nb, 6, 6).copy()
    for i in system.topological_order[:0:-1]:
        t = system.interface_transform[i]
        out[system.parent_index[i]] += t.T @ out[i] @ t
    return out


def stiffness_warnings(system, limit=CONDITIONING_LIMIT):
    r"""
    Return a warning per interface direction stiff enough to cost the sparse path accuracy.

    Every interface stiffness direction *v* (an eigenvector of :math:`K_i`, eigenvalue *w*)
    and appendage mode has a frequency scale :math:`w / (v^T M_{ii} v)` (its Rayleigh
    quotient in the paper's coordinates). When the largest exceeds ``limit`` times the
    smallest, a factorisation of :math:`K - \sigma M` loses the soft part of the stiff
    pivots to rounding: the low frequencies drift. Each such direction is named with its
    interface and dominant DOF.
    """
    station = system.station
    mods = station.modules[1:]
    app = [a.omega_rad_s ** 2 for a in station.appendages]
    if not mods:
        return []
    w, v = np.linalg.eigh(np.stack([m.interface.stiffness for m in mods]))
    quad = np.einsum('mik,mij,mjk->mk', v, interface_masses(system)[1:], v)
    pos = w > 0.0
    scale = np.where(pos, w / np.where(pos, quad, 1.0), np.inf)
    if not pos.any():
        return []
    soft = min([float(np.min(scale[pos]))] + [float(np.min(o)) for o in app if o.size])
    if not np.any(scale[pos] > limit * soft):
        return []
    scales = [(scale[i, k], mod.name, _DOF_NAMES[np.argmax(abs(v[i, :, k]))])
              for i, mod in enumerate(mods) for k in range(6) if pos[i, k]]
    out = []
    for sc, name, dof in scales:
        if name is not None and sc > limit * soft:
            out.append(f"interface of module '{name}', DOF {dof}: stiffness {sc / soft:.1e} "
                       'times the softest of the model; the sparse solver loses accuracy '
                       '(the dense path does not: --method dense up to a few thousand DOF)')
    return out
