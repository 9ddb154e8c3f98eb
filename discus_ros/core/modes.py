r"""
Free-free modes of an assembled station and their energy-based identification.

The generalised eigenproblem :math:`K u = \omega^2 M u` (the paper's Eq. 4) is
solved for the lowest modes:

* dense path (``dof <= DENSE_LIMIT``): LAPACK ``eigh`` on M and K in the
  paper's coordinates, as the paper's Householder solution did;
* sparse path: shift-invert Lanczos (ARPACK) with a negative shift on the
  absolute-coordinate matrices, whose factorisation has almost no fill (the
  appendage modes couple only to their parent's 6 DOF and the modules form a
  tree). A shift of exactly zero would be singular for a free station.

The number of zero-frequency (rigid-body) modes is known exactly from the
structure: 6 for the free primary plus the null space of each interface
stiffness (a mechanism, e.g. a pin). They are reported apart; elastic modes
are numbered from 1 as in the paper's Table 2. Shapes are mass-normalised:
:math:`U^T M U = I`, :math:`U^T K U = \mathrm{diag}(\omega^2)`.

Each elastic mode is named as the paper does: the fractions of kinetic and of
strain energy in each component are computed; the dominant *group* is the one
holding the largest share of the total vibration energy (kinetic plus strain);
its dominant motion is the label of the cantilever mode holding most of the
group's strain energy (appendages) or the relative DOF holding most of the
interface strain energy (rigid modules: ``X-Translation``, ``Y-Translation``,
``Z-Translation``, ``Twisting`` about the module's longitudinal axis,
``Rotation`` about the others).
"""

from dataclasses import dataclass

import numpy as np
import scipy.linalg as sla
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from .assembly import assemble, interface_null_space, System
from .errors import InputError, SolverError
from .frames import inertia_about_com

#: Models with at most this many DOF use the dense solver.
DENSE_LIMIT = 800

_TRANSLATION_LABELS = ('X-Translation', 'Y-Translation', 'Z-Translation')


@dataclass(frozen=True)
class ModeDescription:
    """Energy split and name of one elastic mode."""

    mode: int                 # elastic mode number, from 1
    frequency_hz: float
    description: str
    dominant: str             # dominant group
    kinetic_energy: dict      # component -> fraction (sums to 1)
    strain_energy: dict       # component -> fraction (sums to 1)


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

    def to_dict(self):
        """Return the ``discus modes --json`` document."""
        return {
            'model': self.system.station.name,
            'dof': self.system.dof,
            'rigid_body_modes': self.rigid_body_modes,
            'modes': [{
                'mode': d.mode,
                'frequency_hz': d.frequency_hz,
                'description': d.description,
                'dominant': d.dominant,
                'kinetic_energy': d.kinetic_energy,
                'strain_energy': d.strain_energy,
            } for d in self.descriptions()],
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
        with Sturm counts (shift-invert Lanczos per slice, see :class:`_Arrowhead`);
        ``'lanczos'`` is the single-shift Lanczos on the whole model (the sparse path
        before issue 16, and its fallback).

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
        lam, shapes = _solve_dense(system, n0, n_elastic, max_frequency_hz)
    elif method in ('sparse', 'lanczos'):
        if count is None and max_frequency_hz is None:
            n_elastic = min(n_elastic, 100)
        solve = _solve_sparse if method == 'sparse' else _solve_lanczos
        lam, shapes, details = solve(system, n0, n_elastic, max_frequency_hz)
    else:
        raise InputError(f'unknown method {method!r}')
    freqs = np.sqrt(np.maximum(lam, 0.0)) / (2.0 * np.pi)
    if max_frequency_hz is not None:
        keep = freqs <= max_frequency_hz
        freqs, shapes = freqs[keep], shapes[:, keep]
    # Deterministic sign: the largest-magnitude coordinate of each shape is positive.
    if shapes.size:
        big = np.argmax(np.abs(shapes), axis=0)
        shapes *= np.sign(shapes[big, np.arange(shapes.shape[1])])
    rigid = system.from_absolute(_mass_orthonormalise(system.to_absolute(null),
                                                      system.mass_absolute))
    warn = tuple(stiffness_warnings(system)) if method != 'dense' else ()
    return ModalResult(system, freqs, shapes, rigid, method, warnings=warn, details=details)


#: Stiffness-to-mass ratio of an interface direction, relative to the softest of the model,
#: beyond which the sparse path's factorisation costs more than about 1e-6 of the low
#: frequencies (the dense path recomputes them in flexibility form instead).
CONDITIONING_LIMIT = 1.0e10
_DOF_NAMES = ('x', 'y', 'z', 'rx', 'ry', 'rz')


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
    m = system.mass
    scales = []
    for i, mod in enumerate(station.modules[1:], start=1):
        w, v = np.linalg.eigh(mod.interface.stiffness)
        block = m[6 * i:6 * i + 6, 6 * i:6 * i + 6].toarray()
        for wk, vk in zip(w, v.T):
            if wk > 0.0:
                scales.append((wk / (vk @ block @ vk), mod.name, _DOF_NAMES[np.argmax(abs(vk))]))
    for a in station.appendages:
        scales += [(om ** 2, None, None) for om in a.omega_rad_s]
    if not scales:
        return []
    soft = min(sc for sc, _, _ in scales)
    out = []
    for sc, name, dof in scales:
        if name is not None and sc > limit * soft:
            out.append(f"interface of module '{name}', DOF {dof}: stiffness {sc / soft:.1e} "
                       'times the softest of the model; the sparse solver loses accuracy '
                       '(the dense path does not: --method dense up to a few thousand DOF)')
    return out


def _solve_dense(system, n0, k, max_frequency_hz):
    m = system.mass.toarray()
    kk = system.stiffness.toarray()
    if k == 0:
        return np.zeros(0), np.zeros((system.dof, 0))
    hi = n0 + k - 1
    n = system.dof
    try:
        if n <= 400 or 2 * (hi + 1) > n:
            # The full solution, sliced: LAPACK's subset driver (gvx) is an order of magnitude
            # slower on small dense models here (about 30 ms against 2 ms at 96 DOF).
            lam_all = sla.eigh(kk, m)
            lam, vec = lam_all[0][:hi + 1], lam_all[1][:, :hi + 1]
            lam_max = lam_all[0][-1]
        else:
            lam, vec = sla.eigh(kk, m, subset_by_index=[0, hi])
            lam_max = sla.eigh(kk, m, eigvals_only=True, subset_by_index=[n - 1, n - 1])[0]
    except (np.linalg.LinAlgError, ValueError) as exc:
        raise SolverError(f'dense eigen-solution failed: {exc}') from None
    lam, vec = lam[n0:], vec[:, n0:]
    lam_min = lam[0] if len(lam) else 0.0
    if lam_min > 0.0 and lam_max / lam_min > SPREAD_LIMIT:
        lam, vec = _refine_low_modes(system, m, lam, vec, np.sqrt(lam_max * lam_min))
    return lam, vec


#: Eigenvalue spread (largest / lowest elastic) beyond which the dense path recomputes the low
#: modes in flexibility form: LAPACK's absolute error eps * lambda_max would exceed 1e-7 of the
#: lowest eigenvalue (a "rigid" interface of 1e18 N/m on modules of 1e8 N/m).
SPREAD_LIMIT = 1.0e8


def _refine_low_modes(system, m, lam, vec, crossover):
    r"""
    Recompute the elastic modes below ``crossover`` in flexibility form; keep the others.

    K is block diagonal in the paper's coordinates, so its square-root flexibility is exact
    block by block: :math:`S = \mathrm{blockdiag}(V_b \Lambda_b^{-1/2})` over the range of
    every block (:math:`S^T K S = I`). With the zero-frequency basis *N* and the projection
    :math:`P = I - N (N^T M N)^{-1} N^T M` (elastic modes are M-orthogonal to *N*),
    :math:`\phi = P S z` turns :math:`K\phi = \lambda M\phi` into the standard problem

    .. math:: C z = \mu z, \qquad C = S^T P^T M P S, \quad \mu = 1/\lambda .

    The lowest modes are the largest :math:`\mu`, accurate to :math:`\epsilon\,\|C\| =
    \epsilon/\lambda_{min}`: a very stiff interface only adds tiny entries to *C* (its
    flexibility), where in the stiffness form it sets the error of every eigenvalue to
    :math:`\epsilon\,\lambda_{max}`. Above ``crossover`` (the geometric mean of the two
    ends, where both forms are equally accurate) the stiffness form's modes are kept.
    """
    station = system.station
    n = system.dof
    cols = []
    for i, mod in enumerate(station.modules[1:], start=1):
        w, v = np.linalg.eigh(mod.interface.stiffness)
        keep = w > 0.0
        keep[:interface_null_space(mod.interface.stiffness).shape[1]] = False
        block = np.zeros((n, int(keep.sum())))
        block[6 * i:6 * i + 6] = v[:, keep] / np.sqrt(w[keep])
        cols.append(block)
    for j, app in enumerate(station.appendages):
        rows = np.arange(n)[system.components[system.n_modules + j].dofs]
        block = np.zeros((n, app.mode_count))
        block[rows, np.arange(app.mode_count)] = 1.0 / np.sqrt(app.modal_masses
                                                               * app.omega_rad_s ** 2)
        cols.append(block)
    s = np.hstack(cols) if cols else np.zeros((n, 0))
    null = system.zero_mode_basis()
    mn = m @ null
    ms = m @ s
    gram = null.T @ mn
    coupling = np.linalg.solve(gram, mn.T @ s)                    # (N^T M N)^-1 N^T M S
    c = s.T @ ms - (mn.T @ s).T @ coupling
    try:
        mu, z = np.linalg.eigh(0.5 * (c + c.T))
    except np.linalg.LinAlgError as exc:
        raise SolverError(f'dense eigen-solution (flexibility form) failed: {exc}') from None
    order = np.argsort(mu)[::-1]
    mu, z = mu[order], z[:, order]
    low = int(np.count_nonzero(mu > 1.0 / crossover))
    low = min(low, len(lam))
    mu, z = mu[:low], z[:, :low]
    shapes = (s @ z - null @ (coupling @ z)) / np.sqrt(mu)
    out_lam = np.concatenate([1.0 / mu, lam[low:]])
    out_vec = np.hstack([shapes, vec[:, low:]])
    return out_lam, out_vec


def _shift(system):
    """Negative shift of the order of the lowest elastic eigenvalue (never exactly 0)."""
    kd = system.stiffness_absolute.diagonal()
    md = system.mass_absolute.diagonal()
    ratios = kd[kd > 0] / md[kd > 0]
    scale = np.min(ratios) if ratios.size else 1.0
    return -0.01 * scale


def _factorise(matrix):
    """Sparse LU of a symmetric matrix with symmetric (diagonal) pivoting."""
    try:
        return spla.splu(matrix.tocsc(), permc_spec='MMD_AT_PLUS_A', diag_pivot_thresh=0.0,
                         options={'SymmetricMode': True})
    except RuntimeError as exc:
        raise SolverError(f'sparse factorisation failed: {exc}') from None


def count_below(system, lam):
    r"""
    Count the eigenvalues of (K, M) below ``lam`` (Sylvester's law of inertia).

    The number of negative pivots of a symmetric factorisation of
    :math:`K - \lambda M` equals the number of eigenvalues below
    :math:`\lambda`. Returns None if the factorisation pivoted off the
    diagonal (then the pivots do not give the inertia).
    """
    lu = _factorise(system.stiffness_absolute - lam * system.mass_absolute)
    if not np.array_equal(lu.perm_r, lu.perm_c):
        return None
    return int(np.count_nonzero(lu.U.diagonal() < 0.0))


def _solve_sparse(system, n0, k, max_frequency_hz):
    """Solve by the structured path, or by single-shift Lanczos where it cannot certify."""
    n = system.dof
    if k == 0:
        return np.zeros(0), np.zeros((n, 0)), {}
    if n0 + k >= n - 1 and max_frequency_hz is None:
        # ARPACK finds at most n - 1 eigenpairs: all of them is a dense problem anyway.
        return _solve_dense(system, n0, k, max_frequency_hz) + ({'path': 'dense'},)
    try:
        # Under a cut-off only the modes below it are wanted: the Sturm counts say how many.
        return _solve_structured(system, n0, k, max_frequency_hz)
    except _StructuredFailure as exc:
        lam, shapes, details = _solve_lanczos(system, n0, k, max_frequency_hz)
        details['fallback'] = str(exc)
        return lam, shapes, details


def _solve_lanczos(system, n0, k, max_frequency_hz):
    n = system.dof
    if k == 0:
        return np.zeros(0), np.zeros((n, 0)), {}
    if n0 + k >= n - 1:
        # ARPACK finds at most n - 1 eigenpairs: all of them is a dense problem anyway.
        return _solve_dense(system, n0, k, max_frequency_hz) + ({'path': 'dense'},)
    kabs = system.stiffness_absolute.tocsc()
    mabs = system.mass_absolute.tocsc()
    sigma = _shift(system)
    lu = _factorise(kabs - sigma * mabs)
    opinv = spla.LinearOperator((n, n), matvec=lu.solve, dtype=float)
    want, extra = n0 + k, 0
    for _attempt in range(6):
        nev = min(want + extra, n - 1)
        ncv = min(n, max(2 * nev + 1, nev + 32))
        rng = np.random.default_rng(12345 + _attempt)
        try:
            lam, vec = spla.eigsh(kabs, k=nev, M=mabs, sigma=sigma, which='LM', OPinv=opinv,
                                  ncv=ncv, v0=rng.standard_normal(n), tol=0.0)
        except spla.ArpackError as exc:
            raise SolverError(f'Lanczos eigen-solution failed: {exc}') from None
        order = np.argsort(lam)
        lam, vec = lam[order], vec[:, order]
        # A single-vector Lanczos can miss copies of a repeated eigenvalue: count the
        # eigenvalues below the highest one found (Sturm sequence) and ask for more if needed.
        top = lam[min(want, nev) - 1]
        below = count_below(system, top * (1.0 - 1e-8)) if top > 0 else None
        found = int(np.count_nonzero(lam < top * (1.0 - 1e-8)))
        if below is not None and below > found:
            extra += below - found + 8
            continue
        lam, vec = lam[n0:want], vec[:, n0:want]
        # With a frequency cut-off, ask for more until the cut-off is passed.
        if (max_frequency_hz is None or want >= n - 1 or
                np.sqrt(max(lam[-1], 0.0)) / (2 * np.pi) > max_frequency_hz):
            return lam, system.from_absolute(vec), {'path': 'lanczos'}
        want = min(n - 1, 2 * want)
    raise SolverError('Lanczos eigen-solution did not find every eigenvalue below '
                      f'{np.sqrt(max(top, 0.0)) / (2 * np.pi):.6g} Hz')


# ---------------------------------------------------------------------------- structured path

class _Arrowhead:
    r"""
    The absolute-coordinate eigenproblem with identical appendage modes deflated exactly.

    In absolute coordinates an appendage mode couples only to its parent's 6 DOF, through
    the mass matrix. Mass-normalised (:math:`\tilde a = \sqrt{\mu}\,a`), its mass is 1, its
    stiffness :math:`\omega^2` and its coupling row :math:`c = L X / \sqrt{\mu}`. The modes
    of one module sharing one frequency exactly (identical appendages, identical modes)
    form a group whose mass and stiffness are :math:`I` and :math:`\omega^2 I`; an
    orthogonal change of its coordinates :math:`\tilde a = U b` (:math:`B = U S V^T`, the
    SVD of the group's coupling rows) keeps them so and leaves at most six coordinates
    coupled to the module (:math:`S V^T`). The others are exact eigenvectors at
    :math:`\omega^2` with no rigid motion (*deflated*); the rest is the *reduced* problem:
    the rigid DOF plus the coupled coordinates, again an arrowhead.

    Its :math:`K - \sigma M` eliminates every modal coordinate exactly (pivots
    :math:`\omega^2 - \sigma`) onto the Schur complement on the rigid DOF,

    .. math:: S(\sigma) = K_{rr} - \sigma M_{rr}
              - \sigma^2 \sum_b c_b c_b^T / (\omega_b^2 - \sigma),

    tree-sparse (the sum adds 6x6 blocks on the diagonal). So a solve costs two sparse
    products and one small sparse solve, and by Sylvester's law the number of reduced
    eigenvalues below :math:`\sigma` is the number of negative pivots of :math:`S` plus the
    number of coupled coordinates with :math:`\omega_b^2 < \sigma`.
    """

    #: Singular values of a group below this fraction of its largest are taken as zero.
    RANK_RTOL = 1.0e-12

    def __init__(self, system):
        st = system.station
        self.system = system
        nr = self.n_rigid = system.n_rigid
        apps = st.appendages
        if apps:
            dof = np.concatenate([np.arange(system.components[system.n_modules + j].dofs.start,
                                            system.components[system.n_modules + j].dofs.stop)
                                  for j in range(len(apps))])
            parent = np.concatenate([np.full(a.mode_count, system.appendage_parent[j])
                                     for j, a in enumerate(apps)])
            omega = np.concatenate([a.omega_rad_s for a in apps])
            mu = np.concatenate([a.modal_masses for a in apps])
            rows = np.concatenate([(a.participation @ system.mount_transform[j])
                                   / np.sqrt(a.modal_masses)[:, None]
                                   for j, a in enumerate(apps)])
        else:
            dof = parent = np.zeros(0, dtype=int)
            omega = mu = np.zeros(0)
            rows = np.zeros((0, 6))
        # Groups: the modes of one module with exactly the same frequency.
        order = np.lexsort((omega, parent))
        key_change = np.flatnonzero((np.diff(parent[order]) != 0) | (np.diff(omega[order]) != 0))
        starts = np.concatenate([[0], key_change + 1]) if len(order) else np.zeros(0, int)
        stops = np.concatenate([starts[1:], [len(order)]]) if len(order) else starts
        # Reduced coordinates: (full modal DOF rows, weights) per column of Q, coupling rows.
        q_rows, q_cols, q_vals = [], [], []
        d_rows, d_cols, d_vals, d_lam = [], [], [], []
        red_c, red_w2, red_mod = [], [], []
        single = order[starts[stops - starts == 1]]
        nred = len(single)
        q_rows.append(dof[single])
        q_cols.append(np.arange(nred))
        q_vals.append(1.0 / np.sqrt(mu[single]))
        red_c.append(rows[single])
        red_w2.append(omega[single] ** 2)
        red_mod.append(parent[single])
        nd = 0
        for s0, s1 in zip(starts, stops):
            if s1 - s0 == 1:
                continue
            idx = order[s0:s1]
            u, sv, vt = np.linalg.svd(rows[idx], full_matrices=True)
            r = int(np.count_nonzero(sv > self.RANK_RTOL * sv[0])) if sv[0] > 0 else 0
            scale = 1.0 / np.sqrt(mu[idx])[:, None]
            m = len(idx)
            q_rows.append(np.repeat(dof[idx], r))
            q_cols.append(np.tile(nred + np.arange(r), m))
            q_vals.append((u[:, :r] * scale).ravel())
            red_c.append(sv[:r, None] * vt[:r])
            red_w2.append(np.full(r, omega[idx[0]] ** 2))
            red_mod.append(np.full(r, parent[idx[0]]))
            nred += r
            if m > r:
                d_rows.append(np.repeat(dof[idx], m - r))
                d_cols.append(np.tile(nd + np.arange(m - r), m))
                d_vals.append((u[:, r:] * scale).ravel())
                d_lam.append(np.full(m - r, omega[idx[0]] ** 2))
                nd += m - r
        n = system.dof
        cat = (lambda parts, dt=float: np.concatenate(parts).astype(dt) if parts else
               np.zeros(0, dt))
        #: Full absolute coordinates of the reduced modal coordinates (n x n_modal_reduced).
        self.q = sp.csr_matrix((cat(q_vals), (cat(q_rows, int), cat(q_cols, int))),
                               shape=(n, nred))
        self.deflated_lam = cat(d_lam)
        self.deflated = sp.csc_matrix((cat(d_vals), (cat(d_rows, int), cat(d_cols, int))),
                                      shape=(n, nd))
        order_d = np.argsort(self.deflated_lam, kind='stable')
        self.deflated_lam = self.deflated_lam[order_d]
        self.deflated = self.deflated[:, order_d]
        self.w2 = cat(red_w2)
        self.module = cat(red_mod, int)
        coupling = np.vstack(red_c) if red_c else np.zeros((0, 6))
        self.n_modal = nred
        self.dof = nr + nred
        # Coupling C (modal x rigid), 6 entries a row on the module's DOF.
        cols = 6 * self.module[:, None] + np.arange(6)
        self.c = sp.csr_matrix((coupling.ravel(), cols.ravel(),
                                np.arange(0, 6 * nred + 1, 6)), shape=(nred, nr))
        self.outer = (coupling[:, :, None] * coupling[:, None, :]).reshape(nred, 36)
        self.aggregate = sp.csr_matrix((np.ones(nred), (self.module, np.arange(nred))),
                                       shape=(system.n_modules, nred))
        self.poles = np.unique(self.w2)
        k_rr = system.stiffness_absolute[:nr, :nr].tocoo()
        m_rr = system.mass_absolute[:nr, :nr].tocoo()
        self.k = sp.bmat([[k_rr, None], [None, sp.diags(self.w2)]], format='csr')
        self.m = sp.bmat([[m_rr, self.c.T], [self.c, sp.identity(nred)]], format='csr')
        # The pattern of S: K_rr, M_rr and a full 6x6 block per module, sorted CSC.
        nb = system.n_modules
        br = (6 * np.arange(nb)[:, None, None] + np.arange(6)[:, None] + 0 * np.arange(6))
        bc = (6 * np.arange(nb)[:, None, None] + 0 * np.arange(6)[:, None] + np.arange(6))
        keys = np.unique(np.concatenate([k_rr.col * nr + k_rr.row, m_rr.col * nr + m_rr.row,
                                         (bc * nr + br).ravel()]))
        self._indices = (keys % nr).astype(np.int32)
        self._indptr = np.searchsorted(keys // nr, np.arange(nr + 1)).astype(np.int32)
        self._kval = np.zeros(len(keys))
        np.add.at(self._kval, np.searchsorted(keys, k_rr.col * nr + k_rr.row), k_rr.data)
        self._mval = np.zeros(len(keys))
        np.add.at(self._mval, np.searchsorted(keys, m_rr.col * nr + m_rr.row), m_rr.data)
        self._bpos = np.searchsorted(keys, (bc * nr + br).ravel())
        # The zero-frequency modes (reduced coordinates: rigid part only), M-orthonormal.
        null = system.to_absolute(system.zero_mode_basis())[:nr]
        null = np.vstack([null, np.zeros((nred, null.shape[1]))])
        self.null = _mass_orthonormalise(null, self.m)
        self.n0 = self.null.shape[1]
        # M = R R^T with R = [[L, C^T], [0, I]], L L^T = M_rr - C^T C (the residual mass of
        # each module, 6x6 blocks): Lanczos runs on the standard form y = R^T x.
        residual = m_rr.tocsr() - (self.c.T @ self.c)
        chol = np.zeros((nb, 6, 6))
        for i in range(nb):
            blk = residual[6 * i:6 * i + 6, 6 * i:6 * i + 6].toarray()
            try:
                chol[i] = np.linalg.cholesky(0.5 * (blk + blk.T))
            except np.linalg.LinAlgError:
                raise _StructuredFailure('residual mass') from None
        self._chol = chol
        self._chol_t = np.ascontiguousarray(chol.transpose(0, 2, 1))
        self._ct = self.c.T.tocsr()
        self.null_y = self.to_standard(self.null)

    def schur(self, sigma):
        """Return the Schur complement S(sigma) on the rigid DOF (sparse CSC)."""
        w = sigma * sigma / (self.w2 - sigma)
        blocks = self.aggregate @ (self.outer * w[:, None])
        data = self._kval - sigma * self._mval
        data[self._bpos] -= blocks.ravel()
        nr = self.n_rigid
        return sp.csc_matrix((data, self._indices, self._indptr), shape=(nr, nr))

    def count(self, lam):
        """Return the number of reduced eigenvalues below ``lam`` (not at a pole)."""
        below = int(np.count_nonzero(self.w2 < lam))
        s = self.schur(lam)
        try:
            lu = spla.splu(s, permc_spec='MMD_AT_PLUS_A', diag_pivot_thresh=0.0,
                           options={'SymmetricMode': True})
            if np.array_equal(lu.perm_r, lu.perm_c):
                return below + int(np.count_nonzero(lu.U.diagonal() < 0.0))
        except RuntimeError:
            pass
        # Pivoted off the diagonal (or singular): the inertia of the dense matrix.
        return below + int(np.count_nonzero(np.linalg.eigvalsh(s.toarray()) < 0.0))

    def to_standard(self, x):
        """Return y = R^T x (x: reduced coordinates, (dof,) or (dof, k))."""
        nr, nb = self.n_rigid, self.system.n_modules
        xr = x[:nr].reshape((nb, 6) + x.shape[1:])
        yr = np.einsum('mji,mj...->mi...', self._chol, xr).reshape((nr,) + x.shape[1:])
        return np.concatenate([yr, self.c @ x[:nr] + x[nr:]])

    def from_standard(self, y):
        """Return x = R^-T y (the inverse of :meth:`to_standard`)."""
        nr, nb = self.n_rigid, self.system.n_modules
        yr = y[:nr].reshape((nb, 6) + y.shape[1:])
        xr = np.stack([sla.solve_triangular(self._chol[i], yr[i], trans='T', lower=True)
                       for i in range(nb)]).reshape((nr,) + y.shape[1:])
        return np.concatenate([xr, y[nr:] - self.c @ xr])

    def operator(self, sigma):
        r"""
        Return the standard-form shift-invert operator :math:`P R^T (K - \sigma M)^{-1} R P`.

        *P* projects out the zero-frequency modes; its eigenvalues are
        :math:`1 / (\lambda - \sigma)` over the elastic modes.
        """
        nr, nb = self.n_rigid, self.system.n_modules
        d = self.w2 - sigma
        try:
            lu = spla.splu(self.schur(sigma), permc_spec='MMD_AT_PLUS_A')
        except RuntimeError as exc:
            raise SolverError(f'sparse factorisation failed: {exc}') from None
        c, ct, chol, chol_t = self.c, self._ct, self._chol, self._chol_t
        null, null_t = self.null_y, np.ascontiguousarray(self.null_y.T)
        gain = 1.0 + sigma / d

        def apply(y):
            # P commutes with the operator (the zero modes are its eigenvectors): once.
            y = np.asarray(y, dtype=float)
            shape = y.shape
            y = y.reshape(self.dof, -1)
            k = y.shape[1]
            yr, ya = y[:nr], y[nr:]
            # b = R y, then (K - sigma M) x = b by the Schur complement: with b_a = y_a,
            # x_a = (y_a + sigma C x_r) / d and S x_r = b_r + sigma C^T y_a / d.
            za = ya / d[:, None]
            rhs = (np.einsum('mij,mjk->mik', chol, yr.reshape(nb, 6, k)).reshape(nr, k)
                   + ct @ (ya + sigma * za))
            xr = lu.solve(rhs)
            cx = c @ xr
            # R^T x = [L^T x_r, C x_r + x_a]
            out = np.empty_like(y)
            out[:nr] = np.einsum('mij,mjk->mik', chol_t, xr.reshape(nb, 6, k)).reshape(nr, k)
            out[nr:] = cx * gain[:, None] + za
            out -= null @ (null_t @ out)
            return out.reshape(shape)

        return spla.LinearOperator((self.dof, self.dof), matvec=apply, dtype=float)

    def to_absolute(self, y):
        """Map reduced coordinates (dof, k) to the system's absolute coordinates (n, k)."""
        nr = self.n_rigid
        y = np.ascontiguousarray(y)        # ARPACK's vectors are Fortran-ordered
        out = np.asarray(self.q @ y[nr:])
        out[:nr] += y[:nr]
        return out


class _StructuredFailure(Exception):
    """The structured path could not certify its result (the single-shift path takes over)."""


#: Elastic eigenvalues per slice of the structured path (each slice is one shift-invert
#: Lanczos run at its centre; ARPACK's cost grows as the square of its basis).
SLICE_SIZE = 24
#: Relative width below which a slice is not split further (a tight cluster stays whole).
_MIN_SLICE_WIDTH = 1.0e-7
#: Relative distance kept between a shift or a Sturm point and a pole omega_b^2.
_POLE_CLEARANCE = 1.0e-7
#: Largest relative residual ||K phi - lambda M phi|| / ||K phi|| the structured path returns.
RESIDUAL_LIMIT = 1.0e-8


def _clear_of(lam, poles):
    """Return ``lam`` moved up, if needed, to lie clear of every pole (sorted array)."""
    for _ in range(1000):
        i = np.searchsorted(poles, lam)
        near = poles[max(i - 1, 0):i + 1]
        bad = near[np.abs(near - lam) <= _POLE_CLEARANCE * lam]
        if not bad.size:
            return lam
        lam = bad[-1] + 2.0 * _POLE_CLEARANCE * lam
    return lam


def _solve_structured(system, n0, k, max_frequency_hz):
    """Lowest ``k`` elastic modes by deflation, Schur complements and spectrum slicing."""
    n = system.dof
    arrow = _Arrowhead(system)
    if arrow.n0 != n0:
        raise _StructuredFailure('zero-mode count')
    counts = {0.0: n0}

    def count_reduced(lam):
        if lam not in counts:
            counts[lam] = arrow.count(lam)
        return counts[lam]

    def count_all(lam):
        return count_reduced(lam) + int(np.searchsorted(arrow.deflated_lam, lam))

    # The top of the wanted range: at least k elastic eigenvalues below it (fewer only
    # under a frequency cut-off), not many more.
    cut = np.inf if max_frequency_hz is None else (2 * np.pi * max_frequency_hz) ** 2
    kd = system.stiffness_absolute.diagonal()
    md = system.mass_absolute.diagonal()
    ratios = kd[kd > 0] / md[kd > 0]
    lo, hi = 0.0, _clear_of(float(np.min(ratios)) if ratios.size else 1.0, arrow.poles)
    while count_all(hi) - n0 < k and hi < cut:
        lo, hi = hi, _clear_of(4.0 * hi, arrow.poles)
    if hi >= cut:
        hi = _clear_of(cut * (1.0 + 1e-9), arrow.poles)
        if count_all(hi) - n0 < k:
            lo = hi
    if min(count_all(hi), n0 + k) >= n - 1:
        raise _StructuredFailure('every mode wanted')
    while count_all(hi) - n0 > k + SLICE_SIZE // 2 and hi - lo > _MIN_SLICE_WIDTH * hi:
        mid = _clear_of(0.5 * (lo + hi), arrow.poles)
        if mid >= hi:
            break
        if count_all(mid) - n0 >= k:
            hi = mid
        else:
            lo = mid
    # Slices of the reduced spectrum (a0, hi], split at Sturm points until small; a0 just
    # below the lowest elastic eigenvalue (a shift far below a slice converges slowly).
    a0 = max(lam for lam, cnt in counts.items() if cnt == n0)
    b0 = min([lam for lam, cnt in counts.items() if cnt > n0] + [hi])
    while b0 - a0 > 0.05 * b0:
        mid = _clear_of(0.5 * (a0 + b0), arrow.poles)
        if not a0 < mid < b0:
            break
        if count_reduced(mid) == n0:
            a0 = mid
        else:
            b0 = mid
    points = [a0, hi]
    i = 0
    while i < len(points) - 1:
        a, b = points[i], points[i + 1]
        if count_reduced(b) - count_reduced(a) > SLICE_SIZE and b - a > _MIN_SLICE_WIDTH * b:
            mid = _clear_of(a + 0.5 * (b - a), arrow.poles)
            if a < mid < b:
                points.insert(i + 1, mid)
                continue
        i += 1
    rng = np.random.default_rng(12345)
    lams, vecs = [], []
    slices = 0
    # One BLAS thread: ARPACK's products are level-2 on a few dozen vectors, where a second
    # thread gains little idle and costs several times over when the other core is busy.
    from threadpoolctl import threadpool_limits
    with threadpool_limits(limits=1, user_api='blas'):
        start = points[0]
        for i in range(len(points) - 1):
            # A slice starts where the last one ended (its end may have moved off an
            # eigenvalue, see _slice_pairs).
            a, b = max(points[i], start), points[i + 1]
            if b <= a:
                continue
            c = count_reduced(b) - count_reduced(a)
            if c == 0:
                start = b
                continue
            lam, vec, start = _solve_slice(arrow, a, b, c, rng, count_reduced,
                                           last=i == len(points) - 2)
            slices += 1
            lams.append(lam)
            vecs.append(vec)
    hi = max(points[-1], start)
    lam_red = np.concatenate(lams) if lams else np.zeros(0)
    vec_red = np.hstack(vecs) if vecs else np.zeros((arrow.dof, 0))
    n_def = int(np.searchsorted(arrow.deflated_lam, hi))
    lam_all = np.concatenate([lam_red, arrow.deflated_lam[:n_def]])
    order = np.argsort(lam_all, kind='stable')
    if max_frequency_hz is None or count_all(hi) - n0 >= k:
        order = order[:k]
    lam = lam_all[order]
    from_red = order[order < len(lam_red)]
    from_def = order[order >= len(lam_red)] - len(lam_red)
    z = np.empty((n, len(order)))
    z[:, order < len(lam_red)] = arrow.to_absolute(vec_red[:, from_red])
    z[:, order >= len(lam_red)] = arrow.deflated[:, from_def].toarray()
    del vec_red, vecs
    # The guarantees, on the assembled matrices: nothing missed below the highest mode
    # returned (Sturm count), and small residuals.
    if len(lam):
        top = lam[-1] * (1.0 - 1e-8)
        below = count_below(system, top)
        if below is None:
            below = count_all(top)
        if below != n0 + int(np.count_nonzero(lam < top)):
            raise _StructuredFailure('Sturm count')
    worst = 0.0
    for s0 in range(0, len(lam), 32):
        # In blocks of columns: two products of the whole basis would double the memory.
        zz = z[:, s0:s0 + 32]
        kz = system.stiffness_absolute @ zz
        res = np.linalg.norm(kz - (system.mass_absolute @ zz) * lam[s0:s0 + 32], axis=0)
        res /= np.maximum(np.linalg.norm(kz, axis=0), np.finfo(float).tiny)
        worst = max(worst, float(np.max(res)))
    if worst > RESIDUAL_LIMIT:
        raise _StructuredFailure('residual')
    details = {'path': 'sliced', 'slices': slices, 'reduced_dof': arrow.dof,
               'deflated': int(arrow.deflated_lam.size), 'max_residual': worst}
    return lam, system.from_absolute(z), details


def _solve_slice(arrow, a, b, c, rng, count_reduced, last):
    """Return (lam, vectors, b) of the ``c`` reduced eigenvalues in [a, b) (b may move)."""
    n0 = arrow.n0
    size = arrow.dof - n0
    sigma = _clear_of(0.5 * (a + b), arrow.poles)
    extra = max(4, c // 4)
    op = None
    for _attempt in range(5):
        nev = c + extra
        if nev >= size - 1 or arrow.dof <= 2 * DENSE_LIMIT // 4:
            lam, vec = _dense_reduced(arrow)
        else:
            if op is None:
                op = arrow.operator(sigma)
            ncv = min(arrow.dof, max(2 * nev + 1, nev + 20))
            try:
                nu, vec = spla.eigsh(op, k=nev, which='LM', ncv=ncv,
                                     v0=rng.standard_normal(arrow.dof), tol=0.0)
            except spla.ArpackError:
                raise _StructuredFailure('ARPACK') from None
            with np.errstate(divide='ignore'):
                lam = sigma + 1.0 / nu
            vec = arrow.from_standard(np.ascontiguousarray(vec))
        lam, vec, b, ok = _slice_pairs(lam, vec, a, b, c, arrow, count_reduced, last)
        if ok:
            return lam, vec, b
        found = len(lam)
        c = count_reduced(b) - count_reduced(a)
        if found > c:
            raise _StructuredFailure('slice count')
        # Lanczos missed copies of a repeated eigenvalue: more vectors, another start.
        extra += c - found + 8
    raise _StructuredFailure('slice incomplete')


def _slice_pairs(lam, vec, a, b, c, arrow, count_reduced, last):
    """Return (lam, vec, b, complete) of the pairs in [a, b); b moves off an eigenvalue."""
    order = np.argsort(lam)
    lam, vec = lam[order], vec[:, order]
    near = np.abs(lam - b) <= 1e-9 * b
    if near.any():
        # An eigenvalue at the slice's end: move the end into the gap above it (or, at the
        # top of what this run found, below it) and count again.
        top = np.flatnonzero(near)[-1]
        low = np.flatnonzero(near)[0]
        if top + 1 < len(lam) and lam[top + 1] - lam[top] > 1e-8 * b:
            b = _clear_of(0.5 * (lam[top] + lam[top + 1]), arrow.poles)
        elif low > 0 and lam[low] - lam[low - 1] > 1e-8 * b and not last:
            b = _clear_of(0.5 * (lam[low - 1] + lam[low]), arrow.poles)
        c = count_reduced(b) - count_reduced(a)
    keep = (lam >= a) & (lam < b)
    return lam[keep], vec[:, keep], b, int(np.count_nonzero(keep)) == c


def _dense_reduced(arrow):
    """Return every elastic eigenpair of the reduced problem (dense LAPACK, small ones)."""
    try:
        lam, vec = sla.eigh(arrow.k.toarray(), arrow.m.toarray())
    except (np.linalg.LinAlgError, ValueError) as exc:
        raise SolverError(f'dense eigen-solution failed: {exc}') from None
    return lam[arrow.n0:], vec[:, arrow.n0:]


def _mass_orthonormalise(basis, mass):
    """Return basis @ L^-T so that the result is M-orthonormal."""
    gram = basis.T @ (mass @ basis)
    chol = np.linalg.cholesky(0.5 * (gram + gram.T))
    return sla.solve_triangular(chol, basis.T, lower=True).T


# ---------------------------------------------------------------------------- identification

def _rigid_labels(module, weights):
    """Sum per-DOF energies ``weights`` (6,) of a rigid module into motion labels."""
    axis = module.longitudinal_axis
    out = dict(zip(_TRANSLATION_LABELS, weights[:3]))
    for d in range(3):
        label = 'Twisting' if axis == d else 'Rotation'
        out[label] = out.get(label, 0.0) + weights[3 + d]
    return out


def _label_weights(system):
    """
    Return the strain-energy label map of :func:`describe_modes`.

    ``(weights, groups, names)``: ``weights`` (pairs x n, sparse) gives, applied to the
    squared shapes, the strain energy of each (group, label) pair; the pairs are ordered by
    group, and within a group by first appearance over the components in coordinate order
    (the order in which the paper-style naming meets them, which settles ties); ``groups``
    (n_groups + 1) are the pair offsets of each group, ``names`` the labels.
    """
    st = system.station
    rows, cols, vals, names, bounds = [], [], [], [], [0]
    for group in system.groups:
        index = {}
        for info in system.components:
            if info.group != group:
                continue
            if info.kind == 'appendage':
                a = st.appendages[info.index]
                dofs = np.arange(info.dofs.start, info.dofs.stop)
                labels = a.labels
                weight = a.modal_masses * a.omega_rad_s ** 2
            elif info.index > 0:
                m = st.modules[info.index]
                dofs = np.arange(6 * info.index, 6 * info.index + 6)
                labels = list(_TRANSLATION_LABELS) + [
                    'Twisting' if m.longitudinal_axis == d else 'Rotation' for d in range(3)]
                weight = np.diag(m.interface.stiffness)
            else:
                continue
            for lab in labels:
                if lab not in index:
                    index[lab] = len(names) + len(index)
            rows.append([index[lab] for lab in labels])
            cols.append(dofs)
            vals.append(weight)
        names += sorted(index, key=index.get)
        bounds.append(len(names))
    if rows:
        weights = sp.csr_matrix((np.concatenate(vals), (np.concatenate(rows),
                                                        np.concatenate(cols))),
                                shape=(len(names), system.dof))
    else:
        weights = sp.csr_matrix((0, system.dof))
    return weights, np.array(bounds), names


def describe_modes(system, frequencies_hz, shapes):
    """
    Name each mode by where its energy lies (the paper's method).

    Returns a list of :class:`ModeDescription`, one per column of ``shapes``.
    """
    st = system.station
    kin, strain = system.component_energies(shapes)
    kin = np.maximum(kin, 0.0)
    strain = np.maximum(strain, 0.0)
    ksum = kin.sum(axis=0)
    ssum = strain.sum(axis=0)
    ksum[ksum == 0] = 1.0
    ssum[ssum == 0] = 1.0
    kfrac = kin / ksum
    sfrac = strain / ssum
    names = system.component_names
    group_of = np.array([system.groups.index(c.group) for c in system.components])
    n_groups = len(system.groups)
    motion = system.module_motion(shapes)
    # Strain energy of every (group, label) pair in every mode, in one product.
    weights, bounds, label_names = _label_weights(system)
    energy = np.asarray(weights @ (shapes * shapes)) / ssum
    score = np.zeros((n_groups, shapes.shape[1]))
    np.add.at(score, group_of, kfrac + sfrac)
    dominant = np.argmax(score, axis=0)
    kin_lists, strain_lists = kfrac.T.tolist(), sfrac.T.tolist()

    out = []
    for k in range(shapes.shape[1]):
        g = int(dominant[k])
        part = energy[bounds[g]:bounds[g + 1], k]
        if part.sum() < 1e-9 and group_of[0] == g:
            # Only the primary (no interface) moves: name its motion by kinetic energy at its
            # centre of mass.
            m = st.modules[0]
            v = motion[0, :, k]
            vc = v[:3] + np.cross(v[3:], m.center_of_mass)
            ic = inertia_about_com(m.mass, m.center_of_mass, m.inertia)
            w = np.concatenate([m.mass * vc ** 2, np.diag(ic) * v[3:] ** 2])
            labels = _rigid_labels(m, w)
            label = max(labels, key=labels.get)
        elif part.size:
            label = label_names[bounds[g] + int(np.argmax(part))]
        else:
            label = ''
        group = system.groups[g]
        description = f'{group} {label}'.strip()
        out.append(ModeDescription(
            mode=k + 1, frequency_hz=float(frequencies_hz[k]), description=description,
            dominant=group, kinetic_energy=dict(zip(names, kin_lists[k])),
            strain_energy=dict(zip(names, strain_lists[k]))))
    return out
