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
        ``'dense'`` or ``'sparse'``.

    """

    system: System
    frequencies_hz: np.ndarray
    shapes: np.ndarray
    rigid_body_shapes: np.ndarray
    method: str
    _descriptions: list = None
    #: One-line warnings about the accuracy of this solution (see :func:`stiffness_warnings`).
    warnings: tuple = ()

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
    method : {'auto', 'dense', 'sparse'}
        Solver; ``'auto'`` picks dense up to :data:`DENSE_LIMIT` DOF.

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
    if method == 'dense':
        lam, shapes = _solve_dense(system, n0, n_elastic, max_frequency_hz)
    elif method == 'sparse':
        if count is None and max_frequency_hz is None:
            n_elastic = min(n_elastic, 100)
        lam, shapes = _solve_sparse(system, n0, n_elastic, max_frequency_hz)
    else:
        raise InputError(f'unknown method {method!r}')
    freqs = np.sqrt(np.maximum(lam, 0.0)) / (2.0 * np.pi)
    if max_frequency_hz is not None:
        keep = freqs <= max_frequency_hz
        freqs, shapes = freqs[keep], shapes[:, keep]
    # Deterministic sign: the largest-magnitude coordinate of each shape is positive.
    if shapes.size:
        big = np.argmax(np.abs(shapes), axis=0)
        shapes = shapes * np.sign(shapes[big, np.arange(shapes.shape[1])])
    rigid = system.from_absolute(_mass_orthonormalise(system.to_absolute(null),
                                                      system.mass_absolute))
    warn = tuple(stiffness_warnings(system)) if method == 'sparse' else ()
    return ModalResult(system, freqs, shapes, rigid, method, warnings=warn)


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
    n = system.dof
    if k == 0:
        return np.zeros(0), np.zeros((n, 0))
    if n0 + k >= n - 1:
        # ARPACK finds at most n - 1 eigenpairs: all of them is a dense problem anyway.
        return _solve_dense(system, n0, k, max_frequency_hz)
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
            return lam, system.from_absolute(vec)
        want = min(n - 1, 2 * want)
    raise SolverError('Lanczos eigen-solution did not find every eigenvalue below '
                      f'{np.sqrt(max(top, 0.0)) / (2 * np.pi):.6g} Hz')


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

    out = []
    for k in range(shapes.shape[1]):
        score = np.zeros(n_groups)
        np.add.at(score, group_of, kfrac[:, k] + sfrac[:, k])
        g = int(np.argmax(score))
        labels = {}
        for c, info in enumerate(system.components):
            if group_of[c] != g:
                continue
            if info.kind == 'appendage':
                a = st.appendages[info.index]
                amp = shapes[info.dofs, k]
                energy = a.modal_masses * a.omega_rad_s ** 2 * amp ** 2
                for lab, e in zip(a.labels, energy):
                    labels[lab] = labels.get(lab, 0.0) + e / ssum[k]
            elif info.index > 0:
                m = st.modules[info.index]
                q = shapes[info.dofs, k]
                w = np.diag(m.interface.stiffness) * q ** 2 / ssum[k]
                for lab, e in _rigid_labels(m, w).items():
                    labels[lab] = labels.get(lab, 0.0) + e
        if sum(labels.values()) < 1e-9 and group_of[0] == g:
            # Only the primary (no interface) moves: name its motion by kinetic energy at its
            # centre of mass.
            m = st.modules[0]
            v = motion[0, :, k]
            vc = v[:3] + np.cross(v[3:], m.center_of_mass)
            ic = inertia_about_com(m.mass, m.center_of_mass, m.inertia)
            w = np.concatenate([m.mass * vc ** 2, np.diag(ic) * v[3:] ** 2])
            labels = _rigid_labels(m, w)
        label = max(labels, key=labels.get) if labels else ''
        group = system.groups[g]
        description = f'{group} {label}'.strip()
        out.append(ModeDescription(
            mode=k + 1, frequency_hz=float(frequencies_hz[k]), description=description,
            dominant=group,
            kinetic_energy={n: float(v) for n, v in zip(names, kfrac[:, k])},
            strain_energy={n: float(v) for n, v in zip(names, sfrac[:, k])}))
    return out
