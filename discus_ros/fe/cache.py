"""
A cache of reduced FE components, so that a model file with ``fe:`` sources loads fast again.

Reducing a large FE component (reading its matrices, the clamped eigenproblem,
the checks) takes seconds (about 3 s for 50,000 DOF), and a model file is read
again by every ``discus`` command, node start, reload and campaign worker. What
:func:`~discus_ros.fe.appendage.expand_fe` computes from an ``fe:`` mapping (the
appendage's mass properties, modes and nodes) is therefore kept on disk, keyed by
a SHA-256 over:

- the ``fe:`` mapping itself (every option, the paths as written) and the
  appendage's ``damping_ratio``;
- the **contents** of every file it names (not their dates: a file replaced by
  another of the same size and time is still seen);
- the source code of :mod:`discus_ros.fe` and the package version, so that a
  change of the reduction is never served from an old result.

Only components that passed their checks are stored. A cache entry is the JSON
of those fields (floats written exactly, ``repr`` round trip), written to a
temporary file and renamed, so concurrent processes (campaign workers) never
read half of one; an unreadable or corrupt entry is recomputed and rewritten.

Where: ``$DISCUS_CACHE_DIR/fe``, else ``$XDG_CACHE_HOME/discus_ros/fe``, else
``~/.cache/discus_ros/fe``. ``DISCUS_FE_CACHE=off`` (or ``0``, ``false``,
``no``) turns it off; a directory that cannot be written is simply not used.
Deleting the directory is always safe.
"""

import functools
import hashlib
import json
import os
import tempfile

#: Version of the entry layout (bumped when it changes).
CACHE_FORMAT = 1
#: Keys of the ``fe:`` mapping that name files.
FILE_KEYS = ('file', 'mass', 'stiffness', 'grids', 'boundary_grids', 'dtm_grids')
#: Values of DISCUS_FE_CACHE that turn the cache off.
OFF = ('0', 'off', 'false', 'no')


def cache_dir():
    """Return the cache directory of FE components (None: the cache is off)."""
    if os.environ.get('DISCUS_FE_CACHE', '').strip().lower() in OFF:
        return None
    base = os.environ.get('DISCUS_CACHE_DIR')
    if not base:
        xdg = os.environ.get('XDG_CACHE_HOME') or os.path.join(os.path.expanduser('~'),
                                                               '.cache')
        base = os.path.join(xdg, 'discus_ros')
    return os.path.join(base, 'fe')


@functools.lru_cache(maxsize=1)
def _code_digest():
    """Return a digest of the package version and the source of discus_ros.fe."""
    from discus_ros import __version__
    digest = hashlib.sha256(f'{CACHE_FORMAT}:{__version__}'.encode())
    here = os.path.dirname(os.path.abspath(__file__))
    for name in sorted(os.listdir(here)):
        if name.endswith('.py'):
            with open(os.path.join(here, name), 'rb') as f:
                digest.update(name.encode() + b'\0' + f.read())
    return digest.hexdigest()


def _file_digest(path):
    digest = hashlib.sha256()
    with open(path, 'rb') as f:
        for block in iter(lambda: f.read(1 << 20), b''):
            digest.update(block)
    return digest.hexdigest()


def component_key(spec, base_dir, damping_ratio):
    """
    Return the cache key of an ``fe:`` mapping, or None when it cannot be keyed.

    None (the component is then reduced as without a cache, which reports any
    problem) when a file is missing or a path is not a string.
    """
    files = {}
    for key in FILE_KEYS:
        value = spec.get(key)
        if value is None:
            continue
        if not isinstance(value, str):
            return None
        path = value if os.path.isabs(value) or not base_dir else os.path.join(base_dir, value)
        try:
            files[key] = _file_digest(path)
        except OSError:
            return None
    try:
        text = json.dumps({'code': _code_digest(), 'spec': spec, 'files': files,
                           'damping_ratio': damping_ratio}, sort_keys=True)
    except (TypeError, ValueError):
        return None
    return hashlib.sha256(text.encode()).hexdigest()


def lookup(key):
    """Return the cached fields of ``key`` (dict), or None (not cached, off or unreadable)."""
    folder = cache_dir()
    if key is None or folder is None:
        return None
    try:
        with open(os.path.join(folder, key + '.json'), encoding='utf-8') as f:
            entry = json.load(f)
    except (OSError, ValueError):
        return None
    if not isinstance(entry, dict) or entry.get('key') != key:
        return None
    fields = entry.get('fields')
    return fields if isinstance(fields, dict) else None


def store(key, fields):
    """Keep ``fields`` under ``key`` (atomically); return whether it was written."""
    folder = cache_dir()
    if key is None or folder is None:
        return False
    try:
        os.makedirs(folder, exist_ok=True)
        fd, tmp = tempfile.mkstemp(dir=folder, prefix='.tmp-', suffix='.json')
        try:
            with os.fdopen(fd, 'w', encoding='utf-8') as f:
                json.dump({'key': key, 'fields': fields}, f)
            os.replace(tmp, os.path.join(folder, key + '.json'))
        except BaseException:
            os.unlink(tmp)
            raise
    except (OSError, TypeError, ValueError):
        return False
    return True
