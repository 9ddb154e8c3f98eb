"""
Memory a station needs to be assembled and solved, and the refusal when it does not fit.

Validation (:mod:`discus_ros.core.model`) does not depend on the host: a model file is
valid or not wherever it is read. The programs that go on to assemble and solve a station
-- the ``discus`` sub-commands and the ROS nodes -- call :func:`check_memory` after loading
it, so a model too large for this machine is refused with one line instead of being
swapped to death or killed. The machine's side (what is available, the share a station may
take) is :mod:`discus_ros.core.inputs.memory`.
"""

from .dense import DENSE_LIMIT
from ..errors import ModelError
from ..inputs import memory


def estimate_memory_bytes(station, modes=100):
    r"""
    Estimate the peak memory of assembling and solving ``station`` (bytes).

    Counts the sparse matrices in paper coordinates (an appendage mode couples
    with the rigid DOF of every ancestor of its module), the tree-sparse
    matrices of the solver, a Lanczos basis and the returned mode shapes, or
    the dense matrices where the dense solver would be used. With *n* DOF,
    *k* = min(n, modes + 6) vectors and *nnz* non-zeros, it is
    :math:`8 (3\,nnz + d + n (2k + 30) + n k) + 16\,nnz` bytes, where
    :math:`d = 4 n^2` on the dense path, else 0.
    """
    depth = {}
    parents = {m.name: m.parent for m in station.modules}
    for m in station.modules:
        d, node = 0, m.name
        while parents[node] is not None:
            node = parents[node]
            d += 1
        depth[m.name] = d
    n = station.dof
    n_modal = n - 6 * len(station.modules)
    nnz = sum(36 * (depth[m.name] + 1) ** 2 for m in station.modules)
    nnz += sum(a.mode_count * (2 * 6 * (depth[a.parent] + 1) + 1) for a in station.appendages)
    nnz += 36 * 3 * len(station.modules) + 13 * n_modal
    k = min(n, modes + 6)
    dense = 4 * n * n if n <= DENSE_LIMIT else 0
    basis = n * (2 * k + 30)
    return 8 * (3 * nnz + dense + basis + n * k) + 16 * nnz


def check_memory(station, limit_bytes=None):
    """
    Raise ModelError if ``station`` cannot be assembled and solved in memory.

    Parameters
    ----------
    station : Station
        A validated station.
    limit_bytes : float, optional
        Memory it may use (default: :data:`~discus_ros.core.inputs.memory.MEMORY_SHARE` of
        :func:`~discus_ros.core.inputs.memory.available_memory_bytes`).

    Raises
    ------
    ModelError
        ``'<file>: field 'modules': model too large for memory: about X GiB
        needed to assemble and solve N DOF, Y GiB available'``.

    """
    limit = (memory.available_memory_bytes() * memory.MEMORY_SHARE if limit_bytes is None
             else limit_bytes)
    need = estimate_memory_bytes(station)
    if need > limit:
        raise ModelError(f'model too large for memory: about {need / 2 ** 30:.2f} GiB needed to '
                         f'assemble and solve {station.dof} DOF, {limit / 2 ** 30:.2f} GiB '
                         'available', station.source, None, 'modules')
