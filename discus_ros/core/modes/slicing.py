r"""
The structured sparse path: spectrum slicing with Sturm counts on the arrowhead form.

The top of the wanted range lambda_top is found by Sturm counts (from the Schur complement
of :class:`~discus_ros.core.modes.arrowhead.Arrowhead`); each module's far modal
coordinates are then compressed (:func:`~discus_ros.core.modes.arrowhead.compress`) where
that makes the problem much smaller. (0, lambda_top] is cut at Sturm points into slices of
at most :data:`SLICE_SIZE` eigenvalues, each solved by shift-invert Lanczos at its centre.
The result is certified on the assembled matrices (Sturm count at the highest mode
returned, residuals of all: :func:`certify`); a compressed solution that fails is solved
again without the compression, and a failure of that, or any failed factorisation or
eigen-solution on the way (:class:`~discus_ros.core.modes.arrowhead.StructuredFailure`),
hands the whole solution to the single-shift Lanczos of ``discus_ros.core.modes.lanczos``,
whose result is certified in the same way; if it fails, a model of at most ``DENSE_LIMIT``
DOF is solved by LAPACK, a larger one ends in a :class:`~discus_ros.core.errors.SolverError`.
"""

import numpy as np
import scipy.linalg as sla
import scipy.sparse.linalg as spla

from .arrowhead import Arrowhead, compress, StructuredFailure
from .dense import DENSE_LIMIT, solve_dense
from .lanczos import count_below, solve_lanczos
from ..errors import SolverError


def solve_sparse(system, n0, k, max_frequency_hz):
    """
    Solve by the structured path, or by single-shift Lanczos where it cannot certify.

    Either result passes :func:`certify` (Sturm count, residuals), else a model of at most
    ``DENSE_LIMIT`` DOF is solved by LAPACK and a larger one raises SolverError;
    ``details['fallback']`` says why the structured path gave way.
    """
    n = system.dof
    if k == 0:
        return np.zeros(0), np.zeros((n, 0)), {}
    if n0 + k >= n - 1 and max_frequency_hz is None:
        # ARPACK finds at most n - 1 eigenpairs: all of them is a dense problem anyway.
        return solve_dense(system, n0, k, max_frequency_hz) + ({'path': 'dense'},)
    from threadpoolctl import threadpool_limits
    failures = []
    for far in (True, False):
        try:
            # Under a cut-off only the modes below it are wanted: the Sturm counts say how
            # many. One BLAS thread: ARPACK's products are level-2 on a few dozen vectors,
            # the others small or memory-bound, where a second thread gains little idle and
            # costs several times over when the other core is busy.
            with threadpool_limits(limits=1, user_api='blas'):
                lam, shapes, details = solve_structured(system, n0, k, max_frequency_hz, far)
            if failures:
                details['uncompressed'] = failures[0]
            return lam, shapes, details
        except StructuredFailure as exc:
            failures.append(str(exc.args[0]))
            if exc.args[-1] != 'compressed':
                break
        except np.linalg.LinAlgError as exc:
            # (A factorisation of LAPACK's on the way, e.g. a Cholesky of a mass block.)
            failures.append(f'factorisation failed: {exc}')
            break
    try:
        lam, shapes, details = solve_lanczos(system, n0, k, max_frequency_hz)
        if details.get('path') == 'lanczos':
            details['max_residual'] = certify(system, n0, lam, system.to_absolute(shapes))
    except (SolverError, StructuredFailure) as exc:
        why = f'the structured path ({failures[-1]}), then the single-shift Lanczos ' \
            f'({exc.args[0]})'
        if n > DENSE_LIMIT:
            raise SolverError(f'sparse eigen-solution failed: {why}') from None
        # A model the dense path takes: LAPACK answers (a result certified by construction).
        lam, shapes = solve_dense(system, n0, k, max_frequency_hz)
        return lam, shapes, {'path': 'dense', 'fallback': why}
    details['fallback'] = failures[-1]
    return lam, shapes, details


#: Elastic eigenvalues per slice of the structured path (each slice is one shift-invert
#: Lanczos run at its centre; ARPACK's cost grows as the square of its basis).
SLICE_SIZE = 24
#: Relative width below which a slice is not split further (a tight cluster stays whole).
_MIN_SLICE_WIDTH = 1.0e-7
#: Relative distance kept between a shift or a Sturm point and a pole omega_b^2.
_POLE_CLEARANCE = 1.0e-7
#: Largest relative residual ||K phi - lambda M phi|| / ||K phi|| the sparse path returns.
RESIDUAL_LIMIT = 1.0e-8
#: No shift beyond this (a quarter of the largest float): the top search stops there.
_HUGE = np.finfo(float).max / 4.0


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


def solve_structured(system, n0, k, max_frequency_hz, far=True):
    """
    Lowest ``k`` elastic modes by deflation, Schur complements and spectrum slicing.

    The steps: the range wanted (a top with at least ``k`` elastic eigenvalues below it,
    :func:`_wanted_range`), the problem solved there (compressed where that pays), its
    slices (:func:`_slice_points`), each slice solved (:func:`_solve_slices`), the slices
    and the deflated modes merged (:func:`_merge`), and the result certified
    (:func:`certify`: Sturm count and residuals). With ``far``, the far modal coordinates
    are compressed where that pays (:func:`~discus_ros.core.modes.arrowhead.compress`); a
    failure of the checks is then raised as ``StructuredFailure(reason, 'compressed')``
    (the caller tries without).
    """
    arrow = Arrowhead(system)
    if arrow.n0 != n0:
        raise StructuredFailure('zero-mode count')
    whole = _SturmCounts(arrow, n0, deflated=arrow.deflated_lam)
    lo, hi = _wanted_range(system, arrow, whole, n0, k, max_frequency_hz)
    # The problem solved: the far modal coordinates of each module replaced by a few
    # (exact to rounding below hi, see compress) where that makes it much smaller.
    small = compress(arrow, hi) if far else None
    solver, reduced, tag = arrow, whole, ()
    if small is not None:
        solver, reduced, tag = small, _SturmCounts(small, n0), ('compressed',)
    points = _slice_points(solver, reduced, n0, hi)
    try:
        lam_red, vec_red, slices, hi = _solve_slices(solver, reduced, points)
        lam, z = _merge(system, arrow, solver, whole, n0, k, max_frequency_hz, hi, lam_red,
                        vec_red)
        del vec_red
        worst = certify(system, n0, lam, z, whole)
    except StructuredFailure as exc:
        raise StructuredFailure(str(exc.args[0]), *tag) from None
    details = {'path': 'sliced', 'slices': slices, 'reduced_dof': arrow.dof,
               'solved_dof': solver.dof,
               'deflated': int(arrow.deflated_lam.size), 'max_residual': worst}
    return lam, system.from_absolute(z, in_place=True), details


class _SturmCounts:
    """
    Sturm counts of a problem, cached: eigenvalues below each shift (zero modes included).

    Called as a function (``count(lam)``). With ``deflated`` (the eigenvalues deflated out
    of the arrowhead, sorted) the count is that of the whole problem.
    """

    def __init__(self, solver, n0, deflated=None):
        self._solver = solver
        self.cache = {0.0: n0}
        self._deflated = deflated

    def exact(self, lam):
        """Return the count of the solver's own problem below ``lam``."""
        if lam not in self.cache:
            self.cache[lam] = self._solver.count(lam)
        return self.cache[lam]

    def __call__(self, lam):
        extra = 0 if self._deflated is None else int(np.searchsorted(self._deflated, lam))
        return self.exact(lam) + extra


def _wanted_range(system, arrow, count_all, n0, k, max_frequency_hz):
    """
    Return (lo, hi): at least ``k`` elastic eigenvalues below ``hi``, not many more.

    Fewer only under a frequency cut-off. Raises StructuredFailure when the count never
    reaches ``k`` (every eigenvalue is finite) or when every mode is wanted.
    """
    n = system.dof
    cut = np.inf if max_frequency_hz is None else (2 * np.pi * max_frequency_hz) ** 2
    kd = system.stiffness_absolute.diagonal()
    md = system.mass_absolute.diagonal()
    ratios = kd[kd > 0] / md[kd > 0]
    lo, hi = 0.0, _clear_of(float(np.min(ratios)) if ratios.size else 1.0, arrow.poles)
    while count_all(hi) - n0 < k and hi < cut:
        if not hi < _HUGE:
            # (Every eigenvalue is finite: a count that never reaches k is wrong.)
            raise StructuredFailure('Sturm count: fewer than the wanted modes below any shift')
        lo, hi = hi, _clear_of(4.0 * hi, arrow.poles)
    if hi >= cut:
        hi = _clear_of(cut * (1.0 + 1e-9), arrow.poles)
        if count_all(hi) - n0 < k:
            lo = hi
    if min(count_all(hi), n0 + k) >= n - 1:
        raise StructuredFailure('every mode wanted')
    while count_all(hi) - n0 > k + SLICE_SIZE // 2 and hi - lo > _MIN_SLICE_WIDTH * hi:
        mid = _clear_of(0.5 * (lo + hi), arrow.poles)
        if mid >= hi:
            break
        if count_all(mid) - n0 >= k:
            hi = mid
        else:
            lo = mid
    return lo, hi


def _slice_points(solver, count_reduced, n0, hi):
    """
    Return the slice ends of the solved spectrum (a0, hi], split at Sturm points until small.

    ``a0`` is just below the lowest elastic eigenvalue (a shift far below a slice converges
    slowly).
    """
    counts = count_reduced.cache
    a0 = max(lam for lam, cnt in counts.items() if cnt == n0)
    b0 = min([lam for lam, cnt in counts.items() if cnt > n0] + [hi])
    while b0 - a0 > 0.05 * b0:
        mid = _clear_of(0.5 * (a0 + b0), solver.poles)
        if not a0 < mid < b0:
            break
        if count_reduced.exact(mid) == n0:
            a0 = mid
        else:
            b0 = mid
    points = [a0, hi]
    i = 0
    while i < len(points) - 1:
        a, b = points[i], points[i + 1]
        if (count_reduced.exact(b) - count_reduced.exact(a) > SLICE_SIZE
                and b - a > _MIN_SLICE_WIDTH * b):
            mid = _clear_of(a + 0.5 * (b - a), solver.poles)
            if a < mid < b:
                points.insert(i + 1, mid)
                continue
        i += 1
    return points


def _solve_slices(solver, count_reduced, points):
    """Return the eigenpairs of every slice, the number solved and the top reached."""
    count = count_reduced.exact
    rng = np.random.default_rng(12345)
    lams, vecs = [], []
    slices = 0
    start = points[0]
    for i in range(len(points) - 1):
        # A slice starts where the last one ended (its end may have moved off an
        # eigenvalue, see _slice_pairs).
        a, b = max(points[i], start), points[i + 1]
        if b <= a:
            continue
        c = count(b) - count(a)
        if c == 0:
            start = b
            continue
        if c < 0:
            raise StructuredFailure('Sturm count: fewer eigenvalues below a higher shift')
        lam, vec, start = _solve_slice(solver, a, b, c, rng, count, last=i == len(points) - 2)
        slices += 1
        lams.append(lam)
        vecs.append(vec)
    lam_red = np.concatenate(lams) if lams else np.zeros(0)
    vec_red = np.hstack(vecs) if vecs else np.zeros((solver.dof, 0))
    return lam_red, vec_red, slices, max(points[-1], start)


def _merge(system, arrow, solver, count_all, n0, k, max_frequency_hz, hi, lam_red, vec_red):
    """Return the lowest ``k`` eigenvalues and shapes of the slices and the deflated modes."""
    n = system.dof
    n_def = int(np.searchsorted(arrow.deflated_lam, hi))
    lam_all = np.concatenate([lam_red, arrow.deflated_lam[:n_def]])
    order = np.argsort(lam_all, kind='stable')
    if max_frequency_hz is None or count_all(hi) - n0 >= k:
        order = order[:k]
    lam = lam_all[order]
    from_red = order[order < len(lam_red)]
    from_def = order[order >= len(lam_red)] - len(lam_red)
    red = order < len(lam_red)
    if red.all():
        # (No deflated mode among them: the shapes as they come, no copy.)
        z, lam = solver.shapes(vec_red[:, from_red], lam_red[from_red])
        return lam, z
    z = np.empty((n, len(order)))
    z[:, red], lam[red] = solver.shapes(vec_red[:, from_red], lam_red[from_red])
    z[:, ~red] = arrow.deflated[:, from_def].toarray()
    return lam, z


def certify(system, n0, lam, z, count=None):
    r"""
    Return the largest relative residual of modes (``lam``, absolute shapes ``z``).

    The guarantees, on the assembled matrices: nothing missed below the highest mode
    returned (Sturm count, :func:`~discus_ros.core.modes.lanczos.count_below`; where its
    factorisation pivots off the diagonal, ``count`` or the inertia of the dense matrix),
    and every residual :math:`\|K\phi - \lambda M\phi\| / \|K\phi\|` at most
    :data:`RESIDUAL_LIMIT`. Raises :class:`StructuredFailure` ('Sturm count', 'residual')
    otherwise.
    """
    if len(lam):
        top = lam[-1] * (1.0 - 1e-8)
        try:
            below = count_below(system, top)
        except SolverError:
            below = None
        if below is None and count is not None:
            below = count(top)
        if below is None:
            below = _dense_count(system, top)
        if below != n0 + int(np.count_nonzero(lam < top)):
            raise StructuredFailure('Sturm count')
    worst = 0.0
    for s0 in range(0, len(lam), 32):
        # In blocks of columns: two products of the whole basis would double the memory.
        zz = z[:, s0:s0 + 32]
        kz = system.stiffness_absolute @ zz
        res = np.linalg.norm(kz - (system.mass_absolute @ zz) * lam[s0:s0 + 32], axis=0)
        res /= np.maximum(np.linalg.norm(kz, axis=0), np.finfo(float).tiny)
        worst = max(worst, float(np.max(res)))
    if not worst <= RESIDUAL_LIMIT:
        raise StructuredFailure('residual')
    return worst


#: Largest model whose Sturm count may come from the dense inertia (when the sparse
#: factorisation pivots off the diagonal).
_DENSE_COUNT_LIMIT = 2 * DENSE_LIMIT


def _dense_count(system, lam):
    """Return the eigenvalues below ``lam`` by the inertia of the dense K - lam M."""
    if system.dof > _DENSE_COUNT_LIMIT:
        raise StructuredFailure('Sturm count (the factorisation pivoted off the diagonal)')
    a = (system.stiffness_absolute - lam * system.mass_absolute).toarray()
    try:
        return int(np.count_nonzero(np.linalg.eigvalsh(0.5 * (a + a.T)) < 0.0))
    except np.linalg.LinAlgError:
        raise StructuredFailure('Sturm count (dense inertia)') from None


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
                raise StructuredFailure('ARPACK') from None
            with np.errstate(divide='ignore'):
                lam = sigma + 1.0 / nu
            vec = arrow.from_standard(np.ascontiguousarray(vec))
        lam, vec, b, ok = _slice_pairs(lam, vec, a, b, c, arrow, count_reduced, last)
        if ok:
            return lam, vec, b
        found = len(lam)
        c = count_reduced(b) - count_reduced(a)
        if found > c:
            raise StructuredFailure('slice count')
        # Lanczos missed copies of a repeated eigenvalue: more vectors, another start.
        extra += c - found + 8
    raise StructuredFailure('slice incomplete')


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
        raise StructuredFailure(f'dense eigen-solution failed: {exc}') from None
    return lam[arrow.n0:], vec[:, arrow.n0:]
