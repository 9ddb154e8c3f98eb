"""
A cache of reduced FE components, so that a model file with ``fe:`` sources loads fast again.

Reducing a large FE component (reading its matrices, the clamped eigenproblem,
the checks) takes seconds (about 3 s for 50,000 DOF), and a model file is read
again by every ``discus`` command, node start, reload and campaign worker. What
:func:`~discus_ros.core.fe.appendage.expand_fe` computes from an ``fe:`` mapping (the
appendage's mass properties, modes and nodes) is therefore kept on disk, keyed by
a SHA-256 over:

- the ``fe:`` mapping itself (every option, the paths as written) and the
  appendage's ``damping_ratio``;
- the **contents** of every file it names (not their dates: a file replaced by
  another of the same size and time is still seen);
- the source code of :mod:`discus_ros.core.fe` and the package version, so that a
  change of the reduction is never served from an old result.

Only components that passed their checks are stored. A cache entry is one
JSON document, ``{"format", "key", "digest", "fields"}``: the fields (floats
written exactly, ``repr`` round trip) and the SHA-256 of their canonical JSON
and the key (:func:`payload_digest`), written to a temporary file and renamed,
so concurrent processes (campaign workers) never read half of one.

An entry is used only if every check holds (:func:`lookup`): it is a regular
file (a FIFO, a device, a symbolic link to one is never opened) of at most
:func:`max_entry_bytes`, nested at most :data:`MAX_DEPTH` deep (checked before
it is parsed), valid JSON whose keys are exactly those four, of this
:data:`CACHE_FORMAT` and this key, whose fields hash to its digest, and whose
fields the caller accepts (:func:`discus_ros.core.fe.appendage.cached_fields_problem`:
exactly the expected fields, shapes and finite values). Anything else (an
edited digit, a truncated or extended entry, a foreign one) is a miss: the
component is reduced again and the entry rewritten; an entry never becomes a
model error and never adds a field. The digest guards against damage, not
against someone who can write the cache directory (as anything kept in a
user's cache).

Where: ``$DISCUS_CACHE_DIR/fe``, else ``$XDG_CACHE_HOME/discus_ros/fe``, else
``~/.cache/discus_ros/fe``. ``DISCUS_FE_CACHE=off`` (or ``0``, ``false``,
``no``) turns it off; a directory that cannot be written is simply not used.
Deleting the directory is always safe.
"""

import functools
import hashlib
import json
import os
import re
import tempfile

import numpy as np

from ..errors import DiscusError
from ..inputs import max_file_bytes, read_bytes

#: Version of the entry layout (bumped when it changes).
CACHE_FORMAT = 2
#: Keys of the ``fe:`` mapping that name files.
FILE_KEYS = ('file', 'mass', 'stiffness', 'grids', 'boundary_grids', 'dtm_grids')
#: Values of DISCUS_FE_CACHE that turn the cache off.
OFF = ('0', 'off', 'false', 'no')
#: Largest entry read or written (bytes; a 200-mode component with 100 recovery nodes is
#: about 3 MB); also at most the limit of every file read (DISCUS_MAX_FILE_MB).
MAX_ENTRY_BYTES = 64 * 2 ** 20
#: Deepest nesting of an entry's JSON (the fields' is 6: entry, fields, nodes, node, shapes,
#: a row); a deeper one is refused before the parser recurses into it.
MAX_DEPTH = 16
#: The keys of an entry.
ENTRY_KEYS = frozenset(('format', 'key', 'digest', 'fields'))
#: Longest text and list accepted in an ``fe:`` mapping keyed here.
MAX_SPEC_TEXT = 4096
MAX_SPEC_ITEMS = 100000
_STRING = re.compile(rb'"[^"\\]*(?:\\.[^"\\]*)*"')
_NOT_BRACKETS = bytes(b for b in range(256) if b not in b'[]{}')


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


def max_entry_bytes():
    """Return the size limit of an entry: :data:`MAX_ENTRY_BYTES`, at most the file limit."""
    return min(MAX_ENTRY_BYTES, max_file_bytes())


@functools.lru_cache(maxsize=1)
def _code_digest():
    """Return a digest of the package version and the source of discus_ros.core.fe."""
    from discus_ros import __version__
    digest = hashlib.sha256(f'{CACHE_FORMAT}:{__version__}'.encode())
    here = os.path.dirname(os.path.abspath(__file__))
    for name in sorted(os.listdir(here)):
        if name.endswith('.py'):
            digest.update(name.encode() + b'\0' + read_bytes(os.path.join(here, name)))
    return digest.hexdigest()


def _plain(value, depth=0):
    """Tell whether ``value`` is a scalar or a short flat list of scalars (a checked spec)."""
    if value is None or isinstance(value, (bool, int, float)):
        return True
    if isinstance(value, str):
        return len(value) <= MAX_SPEC_TEXT
    return (depth == 0 and isinstance(value, list) and len(value) <= MAX_SPEC_ITEMS
            and all(_plain(v, 1) for v in value))


def component_key(spec, contents, damping_ratio):
    """
    Return the cache key of an ``fe:`` mapping and its files' bytes, or None.

    Parameters
    ----------
    spec : dict
        The ``fe:`` mapping, already checked
        (:func:`~discus_ros.core.fe.appendage.check_spec`): None (not keyed) unless every
        value is a scalar or a flat list of scalars, so nothing that YAML aliases share
        is expanded here.
    contents : dict
        ``fe:`` key -> the bytes of the file it names (read by
        :func:`~discus_ros.core.inputs.yamlio.read_bytes`; the same bytes are parsed).
    damping_ratio : float or None
        The appendage's damping ratio.

    """
    if not isinstance(spec, dict) or not all(
            isinstance(k, str) and _plain(v) for k, v in spec.items()):
        return None
    files = {k: hashlib.sha256(v).hexdigest() for k, v in (contents or {}).items()}
    try:
        text = json.dumps({'code': _code_digest(), 'spec': spec, 'files': files,
                           'damping_ratio': damping_ratio}, sort_keys=True, allow_nan=False)
    except (TypeError, ValueError):
        return None
    return hashlib.sha256(text.encode()).hexdigest()


def payload_digest(key, fields):
    """Return the SHA-256 of ``key`` and the canonical JSON of ``fields`` (ValueError: NaN)."""
    text = json.dumps(fields, sort_keys=True, separators=(',', ':'), allow_nan=False)
    return hashlib.sha256(f'{key}\n{text}'.encode()).hexdigest()


def nesting_depth(raw):
    """Return how deep the arrays and objects of JSON bytes nest (strings skipped)."""
    brackets = np.frombuffer(_STRING.sub(b'""', raw).translate(None, _NOT_BRACKETS),
                             dtype=np.uint8)
    if brackets.size == 0:
        return 0
    steps = np.where((brackets == ord('[')) | (brackets == ord('{')), 1, -1)
    return int(np.cumsum(steps).max())


def _verified(raw, key):
    """Return the fields of an entry's bytes if it is intact and of ``key``, else None."""
    if nesting_depth(raw) > MAX_DEPTH:
        return None
    try:
        entry = json.loads(raw)
    except (ValueError, RecursionError):
        return None
    if not isinstance(entry, dict) or set(entry) != ENTRY_KEYS:
        return None
    fields = entry['fields']
    if entry['format'] != CACHE_FORMAT or entry['key'] != key or not isinstance(fields, dict):
        return None
    try:
        intact = entry['digest'] == payload_digest(key, fields)
    except (TypeError, ValueError, RecursionError):
        return None
    return fields if intact else None


def lookup(key, accept=None):
    """
    Return the cached fields of ``key`` (dict), or None: not cached, off, or not intact.

    ``accept(fields)``: the caller's check of the fields (their names, shapes and
    values); an entry it refuses is a miss too. Nothing here raises: a bad entry is
    recomputed by the caller and rewritten by :func:`store`.
    """
    folder = cache_dir()
    if key is None or folder is None:
        return None
    try:
        raw = read_bytes(os.path.join(folder, key + '.json'), max_entry_bytes())
    except DiscusError:         # missing, not a regular file, too large
        return None
    fields = _verified(raw, key)
    if fields is None or (accept is not None and not accept(fields)):
        return None
    return fields


def store(key, fields):
    """Keep ``fields`` under ``key`` (atomically); return whether it was written."""
    folder = cache_dir()
    if key is None or folder is None:
        return False
    try:
        text = json.dumps({'format': CACHE_FORMAT, 'key': key,
                           'digest': payload_digest(key, fields), 'fields': fields},
                          allow_nan=False)
        if len(text.encode()) > max_entry_bytes():
            return False
        os.makedirs(folder, exist_ok=True)
        fd, tmp = tempfile.mkstemp(dir=folder, prefix='.tmp-', suffix='.json')
        try:
            with os.fdopen(fd, 'w', encoding='utf-8') as f:
                f.write(text)
            os.replace(tmp, os.path.join(folder, key + '.json'))
        except BaseException:
            os.unlink(tmp)
            raise
    except (OSError, TypeError, ValueError):
        return False
    return True
