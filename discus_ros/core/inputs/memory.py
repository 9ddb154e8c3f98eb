"""
Memory guard: refuse an input that would not fit in memory, in one line.

What a station needs to be assembled and solved is estimated where the solver is
(:mod:`discus_ros.core.modes.memory`); this module holds the machine's side
(:func:`available_memory_bytes`, :data:`MEMORY_SHARE`) and the byte checks.

Inputs whose size is read from a header or a count (a matrix file's declared
dimensions, an ``.npz`` member's unpacked size, the rows of a table, the events
of a scenario, the points of a campaign grid, the messages of a replay) are
checked the same way before anything of that size is allocated:
:func:`check_bytes` compares an estimate with :func:`memory_limit_bytes` and
refuses in one line saying what needs the memory and, where there is one, which
option or field reduces it.
"""

from ..errors import ModelError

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
