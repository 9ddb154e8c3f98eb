"""
Reading and writing YAML: the one loader of every file discus_ros reads.

Station models, calibration targets and every other YAML input go through
:func:`load_yaml`, so they follow the same rules:

* safe loading only (no Python tags), with libyaml's C parser where available;
* the YAML 1.2 number rule: PyYAML follows YAML 1.1, where ``1e-10`` and
  ``2.0e8`` (an exponent without a sign, or a mantissa without a point) are
  strings; here any decimal with an exponent is a float, as in YAML 1.2;
* a file that cannot be read or parsed, or whose document is not a mapping,
  raises one :class:`~discus_ros.core.errors.ModelError` line naming the file,
  e.g. ``targets.yaml: malformed YAML at line 3, column 9: ...``;
* every file is read by :func:`read_bytes`: only a regular file (a FIFO, a
  device such as ``/dev/zero`` or a directory is refused before anything is
  read, so nothing blocks or grows without end), and at most
  :func:`max_file_bytes` bytes (256 MiB by default; the environment variable
  ``DISCUS_MAX_FILE_MB`` sets another limit).

:func:`dump` is the writer of the files the package produces (calibrated
models): block style for mappings, flow style for lists of numbers, key order
kept, lines of at most 99 characters.
"""

import os
import re
import stat

from .errors import ModelError
from .schema import kind

#: A decimal number with an exponent (YAML 1.2 float), e.g. 1e-10, 2.0e8, -.5E+3.
FLOAT_WITH_EXPONENT = re.compile(r'^[-+]?(?:[0-9]+(?:\.[0-9]*)?|\.[0-9]+)[eE][-+]?[0-9]+$')

_LOADER = None
#: Default size limit of any file read (bytes); ``DISCUS_MAX_FILE_MB`` overrides it.
DEFAULT_MAX_FILE_BYTES = 256 * 1024 * 1024
_KINDS = ((stat.S_ISDIR, 'a directory'), (stat.S_ISFIFO, 'a FIFO (named pipe)'),
          (stat.S_ISCHR, 'a character device'), (stat.S_ISBLK, 'a block device'),
          (stat.S_ISSOCK, 'a socket'))


def max_file_bytes():
    """Return the size limit of a file read (bytes): ``DISCUS_MAX_FILE_MB`` MiB, else 256 MiB."""
    text = os.environ.get('DISCUS_MAX_FILE_MB')
    if text:
        try:
            mb = float(text)
        except ValueError:
            mb = -1.0
        if mb > 0 and mb < 1e9:
            return int(mb * 1024 * 1024)
    return DEFAULT_MAX_FILE_BYTES


def _check_regular(info, source, limit):
    """Raise the ModelError of a file that is not regular or is larger than ``limit``."""
    for test, what in _KINDS:
        if test(info.st_mode):
            raise ModelError(f'not a regular file ({what})', source)
    if not stat.S_ISREG(info.st_mode):
        raise ModelError('not a regular file', source)
    if info.st_size > limit:
        raise ModelError(f'file of {info.st_size / 2 ** 20:.1f} MiB is larger than the '
                         f'limit of {limit / 2 ** 20:.1f} MiB (DISCUS_MAX_FILE_MB)', source)


def read_bytes(path, limit=None):
    """
    Read a whole regular file of at most ``limit`` bytes.

    Parameters
    ----------
    path : str or os.PathLike
        The file.
    limit : int, optional
        Size limit (bytes); default :func:`max_file_bytes`.

    Returns
    -------
    bytes

    Raises
    ------
    ModelError
        One line naming the file: it cannot be opened, is not a regular file
        (refused before it is read: a FIFO would block, ``/dev/zero`` never
        ends), or is larger than the limit (also when it grows while read).

    """
    source = os.fspath(path)
    limit = max_file_bytes() if limit is None else int(limit)
    try:
        _check_regular(os.stat(source), source, limit)        # before it is opened
        # Non-blocking: a FIFO swapped in after the check cannot block; checked again below.
        fd = os.open(source, os.O_RDONLY | getattr(os, 'O_NONBLOCK', 0))
    except OSError as exc:
        raise ModelError(f'cannot read file: {exc.strerror or exc}', source) from None
    try:
        _check_regular(os.fstat(fd), source, limit)
        chunks, size = [], 0
        while True:
            chunk = os.read(fd, min(1 << 20, limit + 1 - size))
            if not chunk:
                break
            chunks.append(chunk)
            size += len(chunk)
            if size > limit:
                raise ModelError(f'file grew beyond the limit of {limit / 2 ** 20:.1f} MiB '
                                 'while being read (DISCUS_MAX_FILE_MB)', source)
        return b''.join(chunks)
    except OSError as exc:
        raise ModelError(f'cannot read file: {exc.strerror or exc}', source) from None
    finally:
        os.close(fd)


def yaml_loader():
    """
    Return the safe YAML loader class with the YAML 1.2 float rule.

    It is libyaml's ``CSafeLoader`` where available (else ``SafeLoader``)
    with one more implicit resolver, :data:`FLOAT_WITH_EXPONENT`, for
    ``tag:yaml.org,2002:float``.
    """
    global _LOADER
    if _LOADER is None:
        import yaml
        base = getattr(yaml, 'CSafeLoader', yaml.SafeLoader)
        loader = type('DiscusLoader', (base,), {})
        loader.add_implicit_resolver('tag:yaml.org,2002:float', FLOAT_WITH_EXPONENT,
                                     list('-+0123456789.'))
        _LOADER = loader
    return _LOADER


def parse_yaml(text, source='<text>'):
    """
    Parse YAML text (str or bytes) with the package's rules; return the document.

    Raises
    ------
    ModelError
        ``'<source>: malformed YAML at line L, column C: <problem>'``.

    """
    import yaml
    try:
        return yaml.load(text, Loader=yaml_loader())
    except yaml.YAMLError as exc:
        mark = getattr(exc, 'problem_mark', None)
        where = f' at line {mark.line + 1}, column {mark.column + 1}' if mark else ''
        problem = getattr(exc, 'problem', None) or str(exc).splitlines()[0]
        raise ModelError(f'malformed YAML{where}: {problem}', source) from None
    except (ValueError, UnicodeDecodeError) as exc:
        raise ModelError(f'malformed YAML: {exc}', source) from None


def load_yaml(path, what='model'):
    """
    Read a YAML file whose document is a mapping (a model, targets, ... file).

    Parameters
    ----------
    path : str or os.PathLike
        The file.
    what : str, optional
        What the file holds (``'model'``, ``'targets'``, ``'scenario'``,
        ...), named when its document is not a mapping.

    Returns
    -------
    dict
        The document.

    Raises
    ------
    ModelError
        One line naming the file: it cannot be read (``cannot read file:
        ...``), is not YAML (``malformed YAML ...``) or is not a mapping
        (``expected a mapping at the top level, got list (not a model file)``).

    """
    source = os.fspath(path)
    data = parse_yaml(read_bytes(source), source)
    if not isinstance(data, dict):
        raise ModelError(f'expected a mapping at the top level, got {kind(data)} '
                         f'(not a {what} file)', source)
    return data


def dump(data):
    """Return ``data`` as YAML text (block mappings, flow lists, key order kept, 99 columns)."""
    import yaml
    return yaml.safe_dump(data, sort_keys=False, default_flow_style=None, width=99)
