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

import contextlib
import functools
import gc
import os
import re
import stat

from .schema import kind
from ..errors import ModelError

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


def check_file(path, limit=None):
    """
    Check, without opening it, that ``path`` is a regular file within the size limit.

    The cheap part of :func:`read_bytes`, for a caller that must answer at once (a node's
    parameter callback) and read later, off its thread.

    Raises
    ------
    ModelError
        One line naming the file (missing, not a regular file, too large).

    """
    source = os.fspath(path)
    try:
        info = os.stat(source)
    except OSError as exc:
        raise ModelError(f'cannot read file: {exc.strerror or exc}', source) from None
    _check_regular(info, source, max_file_bytes() if limit is None else int(limit))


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


#: Plain decimal numbers, the bulk of a model file: a float (a point or an exponent) or an
#: int without leading zeros. Everything they match resolves as before (YAML 1.1 float or
#: int, or :data:`FLOAT_WITH_EXPONENT`), so these skip the general resolver.
_PLAIN_FLOAT = re.compile(r'[-+]?(?:[0-9]+\.[0-9]*|\.[0-9]+)(?:[eE][-+]?[0-9]+)?'
                          r'|[-+]?[0-9]+[eE][-+]?[0-9]+')
_PLAIN_INT = re.compile(r'[-+]?(?:0|[1-9][0-9]*)')
_FLOAT_TAG = 'tag:yaml.org,2002:float'
_INT_TAG = 'tag:yaml.org,2002:int'
_STR_TAG = 'tag:yaml.org,2002:str'


def yaml_loader():
    """
    Return the safe YAML loader class with the YAML 1.2 float rule.

    It is libyaml's ``CSafeLoader`` where available (else ``SafeLoader``)
    with one more implicit resolver, :data:`FLOAT_WITH_EXPONENT`, for
    ``tag:yaml.org,2002:float``. Fast paths give the same document sooner:
    plain decimal numbers are resolved by one pattern each before the general
    resolver; a sequence's float and decimal int items, and the keys and the
    string, float and decimal int values of a mapping whose keys are all plain
    strings, are built directly (``str``, ``float``, ``int``) instead of
    through the constructor's dispatch; anything else (merge keys included)
    takes the general path.
    """
    global _LOADER
    if _LOADER is None:
        import yaml
        # The documents hold Numbers lists (below): PyYAML's own dumpers write them as lists,
        # so a user's yaml.safe_dump(station.raw) keeps working.
        for dumper in (yaml.SafeDumper, yaml.Dumper):
            dumper.add_representer(Numbers, dumper.represent_list)
            dumper.add_representer(NumberRows, dumper.represent_list)
        base = getattr(yaml, 'CSafeLoader', yaml.SafeLoader)
        scalar_node = yaml.ScalarNode
        float_match, int_match = _PLAIN_FLOAT.fullmatch, _PLAIN_INT.fullmatch

        known = {}

        def resolve(self, kind, value, implicit):
            if kind is scalar_node and implicit[0]:
                # A plain scalar's tag depends on its text alone: names and keys repeat.
                tag = known.get(value)
                if tag is None:
                    if float_match(value):
                        tag = _FLOAT_TAG
                    elif int_match(value):
                        tag = _INT_TAG
                    else:
                        tag = base.resolve(self, kind, value, implicit)
                    if len(known) > 100000:
                        known.clear()
                    known[value] = tag
                return tag
            return base.resolve(self, kind, value, implicit)

        def construct_sequence(self, node, deep=False):
            if not isinstance(node, yaml.SequenceNode):
                return base.construct_sequence(self, node, deep)
            out = []
            append = out.append
            for child in node.value:
                tag = child.tag
                if tag == _FLOAT_TAG and type(child) is scalar_node:
                    try:
                        # float() accepts what YAML's float constructor reads as the same
                        # number; the rest (.inf, 1:30.5, 1__0) raises and goes the long way.
                        append(float(child.value))
                        continue
                    except ValueError:
                        pass
                elif tag == _INT_TAG and type(child) is scalar_node and int_match(child.value):
                    append(int(child.value))
                    continue
                append(self.construct_object(child, deep=deep))
            return out

        def construct_mapping(self, node, deep=False):
            # Keys that are plain strings (all of a model's): each str key and each str, float
            # or decimal int value built here, not through the constructor's dispatch; merge
            # keys ('<<'), other keys and other values the usual way.
            if not isinstance(node, yaml.MappingNode) or not all(
                    k.tag == _STR_TAG and type(k) is scalar_node for k, _ in node.value):
                return base.construct_mapping(self, node, deep)
            out = {}
            for key_node, child in node.value:
                tag = child.tag
                if type(child) is scalar_node:
                    if tag == _STR_TAG:
                        out[key_node.value] = child.value
                        continue
                    if tag == _FLOAT_TAG:
                        try:
                            out[key_node.value] = float(child.value)
                            continue
                        except ValueError:
                            pass
                    elif tag == _INT_TAG and int_match(child.value):
                        out[key_node.value] = int(child.value)
                        continue
                out[key_node.value] = self.construct_object(child, deep=deep)
            return out

        loader = type('DiscusLoader', (base,), {'resolve': resolve,
                                                'construct_sequence': construct_sequence,
                                                'construct_mapping': construct_mapping})
        loader.add_implicit_resolver('tag:yaml.org,2002:float', FLOAT_WITH_EXPONENT,
                                     list('-+0123456789.'))
        _LOADER = loader
    return _LOADER


#: A plain decimal number of a flow sequence: float (point or exponent) or int without
#: leading zeros (``017`` is octal in YAML 1.1: left to the parser). Possessive repeats
#: (``++``, ``*+``): what follows a number or a separator cannot begin with what they took,
#: so giving it back never makes a match; they only spare the matcher its backtracking.
_NUMBER = (r'[-+]?+(?:(?:[0-9]++\.[0-9]*+|\.[0-9]++)(?:[eE][-+]?+[0-9]++)?+'
           r'|[0-9]++[eE][-+]?+[0-9]++|0|[1-9][0-9]*+)')
#: A flow sequence of plain decimal numbers (no comment, no trailing comma), short ones
#: included (even for a 3-vector the placeholder is cheaper to parse than the numbers).
_NUMERIC_FLOW = re.compile(r'\[[ \t\r\n]*+' + _NUMBER + r'(?:[ \t\r\n]*+,[ \t\r\n]*+'
                           + _NUMBER + r')*+[ \t\r\n]*+\]')


class Numbers(list):
    """
    A list of numbers read from a flow sequence (a plain ``list`` in every other way).

    Its items are immutable, so a deep copy is a shallow one: copying a model's raw data
    (``Station.raw``) costs one list copy per sequence, not one call per number.
    """

    __slots__ = ()

    def __deepcopy__(self, memo):
        """Return a copy (the numbers themselves are immutable)."""
        return Numbers(self)


#: A flow sequence of plain words (mode labels: letters, digits, '_', '-', single inner
#: spaces; no indicator, no quote), items separated by commas and white space.
_WORD = r'[A-Za-z][A-Za-z0-9_-]*(?: [A-Za-z0-9_-]+)*'
_WORD_FLOW = re.compile(r'\[[ \t\r\n]*' + _WORD + r'(?:[ \t\r\n]*,[ \t\r\n]*' + _WORD
                        + r')*[ \t\r\n]*\]')
#: Plain words that YAML 1.1 resolves to something else than a string (booleans, null).
_RESERVED_WORDS = frozenset(
    'y Y yes Yes YES n N no No NO true True TRUE false False FALSE on On ON off Off OFF '
    'null Null NULL'.split())


class NumberRows(list):
    """
    A list of :class:`Numbers` rows read from a block sequence of numeric flow rows.

    A deep copy copies each row (one list copy per row, no call per number).
    """

    __slots__ = ()

    def __deepcopy__(self, memo):
        """Return a copy with copied rows."""
        return NumberRows([Numbers(row) for row in self])


def _numbers(body):
    """Return the :class:`Numbers` of a matched flow sequence ``[a, b, ...]``."""
    items = body[1:-1].split(',')
    # Each item has at most one point: as many points as items, every item is a float.
    if body.count('.') == len(items):
        return Numbers(map(float, items))
    return Numbers([float(t) if '.' in t or 'e' in t or 'E' in t else int(t) for t in items])


@functools.lru_cache(maxsize=64)
def _row_run(cue):
    """
    Return the pattern of one or more rows, each ``cue`` then a numeric flow sequence.

    The rows follow a numeric flow sequence, each on the next line after ``cue`` (the
    line break and the first row's ``<indent>- ``); compiled once per indentation.
    """
    return re.compile('(?:' + re.escape(cue) + _NUMERIC_FLOW.pattern + ')+')


def _rows(region, cue):
    """
    Return the :class:`NumberRows` of ``region``: numeric flow rows joined by ``cue``.

    One split and one conversion for all the numbers; the rows cut by their lengths.
    """
    rows = region.split(cue)
    flat = region[1:-1].replace(']' + cue + '[', ',').split(',')
    if region.count('.') == len(flat):
        flat = list(map(float, flat))
    else:
        flat = [float(t) if '.' in t or 'e' in t or 'E' in t else int(t) for t in flat]
    sizes = [row.count(',') + 1 for row in rows]
    size = sizes[0]
    if sizes.count(size) == len(sizes):
        return NumberRows([Numbers(flat[i:i + size]) for i in range(0, len(flat), size)])
    out, i = NumberRows(), 0
    for size in sizes:
        out.append(Numbers(flat[i:i + size]))
        i += size
    return out


def _numeric_blocks(text):
    """
    Return ``(text, tag, values)``: flow sequences of numbers swapped for tagged scalars.

    Each flow sequence of plain decimal numbers becomes ``<tag> <index>`` and
    ``values[index]`` is its list, converted here by ``float``/``int`` (the numbers the
    resolver and constructor would give). A whole block sequence whose items are all such
    rows (``- [..]`` lines at one indentation, nothing else in the sequence: a matrix)
    becomes one scalar where its first ``[`` was, more indented than the dashes, and one
    :class:`NumberRows`. The text shrinks (the parser scans a fraction of it); its line and
    column numbers change, which no message shows: a text the fast parse cannot read is
    parsed again as it is. The tag is one the text does not contain. None if there is
    nothing to swap or the text is not decodable.
    """
    if isinstance(text, bytes):
        try:
            text = text.decode('utf-8')
        except UnicodeDecodeError:
            return None
    if text.startswith('\ufeff') or '[' not in text:
        return None
    number = 0
    while f'!n{number}x' in text:
        number += 1
    tag = f'!n{number}x'
    values, parts, last = [], [], 0

    def swap(begin, end, value, lead=''):
        """Replace text[begin:end] by ``lead`` and a label."""
        nonlocal last
        parts.append(text[last:begin])
        parts.append(f'{lead}{tag} {len(values)}')
        values.append(value)
        last = end

    # From one '[' to the next (str.find), each tried by an anchored match: no regex call
    # scans a long stretch of text (the GIL stays free for a node's other threads).
    single_until = -1       # rows of a run that is not a matrix: one by one
    start = text.find('[')
    while start >= 0:
        match = _NUMERIC_FLOW.match(text, start)
        if match is None:
            match = _WORD_FLOW.match(text, start)
            items = None
            if match is not None:
                items = [w.strip() for w in match.group()[1:-1].split(',')]
                if _RESERVED_WORDS.intersection(items):
                    match = None
            if match is None:
                start = text.find('[', start + 1)
                continue
            swap(start, match.end(), items)
            start = text.find('[', match.end())
            continue
        end = match.end()
        if start > single_until and start >= 2 and text.startswith('- ', start - 2):
            # A matrix: the row starts a line as '<indent>- [' and the next rows follow at
            # once, each on the next line with the same prefix; the sequence ends with them.
            line = text.rfind('\n', 0, start) + 1
            prefix = text[line:start]
            if not prefix[:-2].strip(' '):
                cue = '\n' + prefix
                run = _row_run(cue).match(text, end)
                if run is not None:
                    stop = run.end()
                    after = text.find('\n', stop)
                    rest = text[stop:after if after >= 0 else len(text)]
                    if not rest.strip(' ') and _block_ends(text, after, len(prefix) - 2):
                        # The label stands where the first '[' was, more indented than the
                        # dashes.
                        swap(start - 2, stop, _rows(text[start:stop], cue), lead='  ')
                        start = text.find('[', stop)
                        continue
                    single_until = stop
        swap(start, end, _numbers(text[start:end]))
        start = text.find('[', end)
    if not values:
        return None
    parts.append(text[last:])
    return ''.join(parts), tag, values


def _block_ends(text, pos, indent):
    """
    Tell whether the block sequence at ``indent`` has no item after ``pos``.

    The next line that is not blank or a comment is indented less, or as much without a
    dash (the next key of a mapping the sequence is a compact value of); or there is none.
    """
    while 0 <= pos < len(text):
        end = text.find('\n', pos + 1)
        line = text[pos + 1:end if end >= 0 else len(text)]
        body = line.lstrip(' ')
        if body and not body.startswith('#'):
            depth = len(line) - len(body)
            return depth < indent or (depth == indent and not body.startswith('-'))
        pos = end
    return True


class _Chunks:
    """
    The text as a stream read in chunks by a Python-level ``read``.

    libyaml's parser, given a whole buffer, runs in C without releasing the GIL (0.4 s for
    a 60 MB file): another thread of the process -- a node's executor answering services,
    its integration thread -- would stall. Fed through a Python ``read`` it returns to the
    interpreter every chunk, so other threads run (about 10 ms at most), at the same speed.
    """

    __slots__ = ('text', 'pos')

    def __init__(self, text):
        self.text = text
        self.pos = 0

    def read(self, size=-1):
        """Return the next ``size`` characters (or bytes); all that is left for -1."""
        start = self.pos
        self.pos = len(self.text) if size is None or size < 0 else start + size
        return self.text[start:self.pos]


def _fast_load(text):
    """
    Parse with numeric flow sequences converted outside the parser; None if it cannot.

    Safe by construction: a swapped sequence that was not a YAML node (inside a quoted or
    block scalar, a comment, a plain scalar's continuation) is never constructed, and then
    the whole text is parsed the usual way; so is any text the fast parse finds malformed
    (its message is the usual one).
    """
    import yaml
    swapped = _numeric_blocks(text)
    if swapped is None:
        return None
    swapped_text, tag, values = swapped
    used = []

    def construct(loader, node):
        index = int(loader.construct_scalar(node))
        used.append(index)
        return values[index]

    loader = type('DiscusNumericLoader', (yaml_loader(),), {})
    loader.add_constructor(tag, construct)
    try:
        data = yaml.load(_Chunks(swapped_text), Loader=loader)
    except (yaml.YAMLError, ValueError, IndexError):
        return None
    if sorted(used) != list(range(len(values))):
        return None
    return data


@contextlib.contextmanager
def collection_paused():
    """
    Pause Python's cyclic garbage collector in the block; enable it after if it was on.

    A parsed document or a model built from it is a tree of new containers: the collector,
    triggered again and again as they are made, would walk the whole growing tree each
    time it reaches the oldest generation (a third of the time of parsing a big model) and
    find nothing to free. Whatever the block leaves cyclic is collected later, as usual.
    """
    enabled = gc.isenabled()
    gc.disable()
    try:
        yield
    finally:
        if enabled:
            gc.enable()


def parse_yaml(text, source='<text>'):
    """
    Parse YAML text (str or bytes) with the package's rules; return the document.

    Flow sequences of plain decimal numbers (the bulk of a big model) are converted
    outside the YAML parser (:func:`_fast_load`), giving the same document.

    Raises
    ------
    ModelError
        ``'<source>: malformed YAML at line L, column C: <problem>'``.

    """
    import yaml
    with collection_paused():
        fast = _fast_load(text)
        if fast is not None:
            return fast
    try:
        with collection_paused():
            return yaml.load(_Chunks(text), Loader=yaml_loader())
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


_DUMPER = None


def dump(data):
    """Return ``data`` as YAML text (block mappings, flow lists, key order kept, 99 columns)."""
    global _DUMPER
    import yaml
    if _DUMPER is None:
        dumper = type('DiscusDumper', (yaml.SafeDumper,), {})
        dumper.add_representer(Numbers, yaml.SafeDumper.represent_list)
        dumper.add_representer(NumberRows, yaml.SafeDumper.represent_list)
        _DUMPER = dumper
    return yaml.dump(data, Dumper=_DUMPER, sort_keys=False, default_flow_style=None, width=99)
