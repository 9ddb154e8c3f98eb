"""
Memory guard: refuse a station that cannot be assembled and solved in memory.

Validation (:mod:`discus_ros.core.model`) does not depend on the host: a
model file is valid or not wherever it is read. The programs that go on to
assemble and solve a station -- the ``discus`` sub-commands and the ROS
nodes -- call :func:`check_memory` after loading it, so a model too large for
this machine is refused with one line instead of being swapped to death or
killed.

Inputs whose size is read from a header or a count (a matrix file's declared
dimensions, an ``.npz`` member's unpacked size, the rows of a table, the events
of a scenario, the points of a campaign grid, the messages of a replay) are
checked the same way before anything of that size is allocated:
:func:`check_bytes` compares an estimate with :func:`memory_limit_bytes` and
refuses in one line saying what needs the memory and, where there is one, which
option or field reduces it.
"""

from .errors import ModelError

#: Share of the available memory a station may use.
MEMORY_SHARE = 0.8


def available_memory_bytes():
    """Return the memory available to this process (bytes), from /proc/meminfo if present."""
    from .yamlio import read_bytes
    try:
        text = read_bytes('/proc/meminfo', 1 << 20).decode('ascii', errors='replace')
        for line in text.splitlines():
            if line.startswith('MemAvailable:'):
                return int(line.split()[1]) * 1024
    except (ModelError, ValueError, IndexError):
        pass
    return 8 * 1024 ** 3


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
    from .modes import DENSE_LIMIT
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
        Memory it may use (default: :data:`MEMORY_SHARE` of
        :func:`available_memory_bytes`).

    Raises
    ------
    ModelError
        ``'<file>: field 'modules': model too large for memory: about X GiB
        needed to assemble and solve N DOF, Y GiB available'``.

    """
    limit = available_memory_bytes() * MEMORY_SHARE if limit_bytes is None else limit_bytes
    need = estimate_memory_bytes(station)
    if need > limit:
        raise ModelError(f'model too large for memory: about {need / 2 ** 30:.2f} GiB needed to '
                         f'assemble and solve {station.dof} DOF, {limit / 2 ** 30:.2f} GiB '
                         'available', station.source, None, 'modules')


def memory_limit_bytes():
    """Return the memory one input may take: :data:`MEMORY_SHARE` of the available memory."""
    return available_memory_bytes() * MEMORY_SHARE


def format_bytes(count):
    """Return a byte count for a message: ``'3.2 GiB'``, ``'120 MiB'``, ``'512 B'``."""
    if not count < 1000 * 2 ** 60:         # also inf, NaN and Python ints beyond a float
        return 'more than 1000 EiB'
    for unit, size in (('EiB', 2 ** 60), ('PiB', 2 ** 50), ('TiB', 2 ** 40), ('GiB', 2 ** 30),
                       ('MiB', 2 ** 20), ('KiB', 2 ** 10)):
        if count >= size:
            return f'{float(count) / size:.3g} {unit}'
    return f'{float(count):.0f} B'


def check_bytes(need, what, error=None, hint=None, limit_bytes=None):
    """
    Refuse, in one line, an allocation of about ``need`` bytes that does not fit in memory.

    Parameters
    ----------
    need : float
        Estimated peak bytes (may be huge or ``inf``: it is only compared).
    what : str
        What needs them, e.g. ``'mass matrix of 1e+09 x 1e+09 with 1 entries'``.
    error : callable, optional
        ``error(message)`` returns the exception to raise (default: a
        :class:`~discus_ros.core.errors.ModelError` without a file).
    hint : str, optional
        What reduces it (an option or a field), appended after ``'; '``.
    limit_bytes : float, optional
        The limit (default :func:`memory_limit_bytes`).

    Raises
    ------
    DiscusError
        ``'<what> needs about X GiB of memory, Y GiB available[; <hint>]'``.

    """
    limit = memory_limit_bytes() if limit_bytes is None else limit_bytes
    if not need <= limit:
        amount = format_bytes(need)
        amount = amount if amount.startswith('more') else f'about {amount}'
        message = (f'{what} needs {amount} of memory, '
                   f'{format_bytes(limit)} available' + (f'; {hint}' if hint else ''))
        raise (error or ModelError)(message)
