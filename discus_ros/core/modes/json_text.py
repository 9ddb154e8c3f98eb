"""
The JSON text of ``discus modes --json``, streamed and fast for a big station's energy split.

The text is ``json.dumps(document, indent=2, allow_nan=False)``.

A station of 30,000 appendages has 200 modes x 31,000 components x 2 energy shares: 12.4
million floats, 508 MB of text, nearly all of it ``float.__repr__`` (0.7-0.9 us a number on
the machines of docs/performance.md). :func:`write_json` writes the same text as the json
module; each share row is a :class:`Shares` (the names and an array, no dict made), encoded
in one %-format; a document of more than :data:`PARALLEL_SHARES` such numbers has the second
half of its rows encoded by a second process while this one encodes the first.
"""

import contextlib


class Shares:
    """
    A JSON object of floats given as its keys and an array of its values, for :func:`write_json`.

    ``Shares(names, values)`` is written as ``dict(zip(names, values.tolist()))`` would be:
    a mode's energy split over the components (``ModalResult.to_dict(shares=Shares)``)
    without a dict of 31,000 entries made for each mode of a big station.
    """

    __slots__ = ('names', 'values')

    def __init__(self, names, values):
        self.names, self.values = names, values


#: Numbers in a document's :class:`Shares` above which two processes encode them.
PARALLEL_SHARES = 4_000_000


def write_json(document, stream, chunk=1 << 16, workers=None):
    """
    Write ``document`` to ``stream`` as ``json.dumps(document, indent=2, allow_nan=False)``.

    The same text, streamed: the modes are encoded one by one and written in chunks of
    about ``chunk`` characters, and a mapping whose values are all floats (the energy split
    of a mode over hundreds of components), or a :class:`Shares`, is encoded in one
    %-format instead of one call per item. NaN or infinity raises ValueError, as
    ``allow_nan=False`` does.

    ``workers``: processes encoding the :class:`Shares` of a document holding more than
    :data:`PARALLEL_SHARES` numbers (default: 2 if this process may use 2 CPUs, else 1; 1:
    all here). The second process is a fresh interpreter (:func:`serve`), sent the second half
    of the rows; if it cannot start or dies, its rows are encoded here.
    """
    elsewhere = _Elsewhere.start(document, _default_workers() if workers is None else workers)
    try:
        buffer, size = [], 0
        for piece in _encode(document, 0, elsewhere):
            buffer.append(piece)
            size += len(piece)
            if size >= chunk:
                stream.write(''.join(buffer))
                buffer, size = [], 0
        stream.write(''.join(buffer))
    finally:
        elsewhere.close()


def _default_workers():
    """Return 2 if this process may run on 2 or more CPUs, else 1."""
    import os
    try:
        cpus = len(os.sched_getaffinity(0))
    except (AttributeError, OSError):
        cpus = os.cpu_count() or 1
    return 2 if cpus >= 2 else 1


def _shares_in(value, level):
    """Yield ``(shares, level)`` of each :class:`Shares` of ``value``, in the order written."""
    if isinstance(value, Shares):
        yield value, level
    elif isinstance(value, dict):
        for v in value.values():
            yield from _shares_in(v, level + 1)
    elif isinstance(value, (list, tuple)):
        for v in value:
            yield from _shares_in(v, level + 1)


def _texts_of(rows):
    """Return the texts of ``rows`` ``[(names, values, level)]``."""
    return [_shares_text(Shares(names, values), level) for names, values, level in rows]


def serve():
    """
    Encode the rows pickled on stdin; write the pickled answer to stdout (the second process).

    The answer is ``('texts', [...])``, or ``('error', exception)`` for a non-finite number.
    Run as ``python -c 'from discus_ros.core.modes.json_text import serve; serve()'``: a fresh
    interpreter that imports nothing of the caller's (a script of the user's without a
    ``__main__`` guard is not run again, as multiprocessing's spawn would).
    """
    import pickle
    import sys
    rows = pickle.load(sys.stdin.buffer)
    try:
        answer = ('texts', _texts_of(rows))
    except Exception as exc:                # (a non-finite number: ValueError)
        answer = ('error', exc)
    pickle.dump(answer, sys.stdout.buffer, protocol=pickle.HIGHEST_PROTOCOL)
    sys.stdout.buffer.flush()


class _Elsewhere:
    """The texts of the :class:`Shares` given to a second process (none: all encoded here)."""

    def __init__(self, ids=None, process=None):
        self.ids, self.process, self.texts = ids or {}, process, None
        self.sender = None

    @classmethod
    def start(cls, document, workers):
        """Give the second half of the document's rows to a second process, if worth it."""
        if workers < 2:
            return cls()
        found = list(_shares_in(document, 0))
        if sum(len(s.values) for s, _ in found) <= PARALLEL_SHARES:
            return cls()
        import os
        import pickle
        import subprocess
        import sys
        import threading
        import numpy as np
        half = found[len(found) // 2:]
        rows = pickle.dumps([(s.names, np.asarray(s.values, dtype=float), level)
                             for s, level in half], protocol=pickle.HIGHEST_PROTOCOL)
        # This package where it was imported from, first (a checkout not installed).
        root = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
        env = dict(os.environ, PYTHONPATH=os.pathsep.join(
            [root] + [p for p in os.environ.get('PYTHONPATH', '').split(os.pathsep) if p]))
        try:
            process = subprocess.Popen(
                [sys.executable, '-c',
                 'from discus_ros.core.modes.json_text import serve; serve()'],
                stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=subprocess.DEVNULL,
                env=env)
        except OSError:
            return cls()
        helper = cls({id(s): i for i, (s, _) in enumerate(half)}, process)
        # Written by a thread: this process goes on encoding the first half meanwhile.
        helper.sender = threading.Thread(target=helper._send, args=(rows,), daemon=True)
        helper.sender.start()
        return helper

    def _send(self, rows):
        """Write the rows to the second process (a thread: the pipe takes them as read)."""
        try:
            self.process.stdin.write(rows)
        except (OSError, ValueError):       # it died, or was stopped: its rows are done here
            pass
        finally:
            with contextlib.suppress(OSError, ValueError):
                self.process.stdin.close()

    def text(self, shares, level):
        """Return the JSON text of ``shares`` at ``level``: from the second process, or here."""
        import pickle
        i = self.ids.get(id(shares))
        if i is None:
            return _shares_text(shares, level)
        if self.texts is None:
            try:
                kind, value = pickle.load(self.process.stdout)
            except Exception:               # it died: its rows are encoded here
                self.ids = {}
                return _shares_text(shares, level)
            finally:
                self.close()
            if kind == 'error':
                raise value
            self.texts = value
        return self.texts[i]

    def close(self):
        """Stop the second process (at once: its rows are not needed any more)."""
        if self.process is not None:
            self.process.kill()
            self.process.wait()
            self.sender.join()
            self.process.stdout.close()
            self.process = None


def _encode(value, level, elsewhere):
    """Yield the ``indent=2`` JSON text of ``value`` (dict, list, str, int, float, bool, None)."""
    import json.encoder
    import math
    key = json.encoder.encode_basestring_ascii
    inner = '\n' + '  ' * (level + 1)
    if isinstance(value, Shares):
        yield elsewhere.text(value, level)
    elif isinstance(value, dict):
        if not value:
            yield '{}'
            return
        values = tuple(value.values())
        if set(map(type, values)) == {float}:
            if not all(map(math.isfinite, values)):
                for v in values:
                    _float(v)
            # One %-format: float.__repr__ of each value (by %r), no call per item here.
            yield _float_template(tuple(value), level) % values
            return
        yield '{'
        first = True
        for k, v in value.items():
            if not isinstance(k, str):
                raise TypeError(f'keys must be str, not {type(k).__name__}')
            yield (inner if first else ',' + inner) + key(k) + ': '
            first = False
            yield from _encode(v, level + 1, elsewhere)
        yield '\n' + '  ' * level + '}'
    elif isinstance(value, (list, tuple)):
        if not value:
            yield '[]'
            return
        yield '['
        for i, v in enumerate(value):
            yield inner if i == 0 else ',' + inner
            yield from _encode(v, level + 1, elsewhere)
        yield '\n' + '  ' * level + ']'
    elif isinstance(value, float):
        yield _float(value)
    else:
        yield json.dumps(value)


_TEMPLATES = {}


def _shares_text(shares, level):
    """Return the JSON text of a :class:`Shares` at ``level``."""
    import numpy as np
    values = np.asarray(shares.values, dtype=float)
    if len(values) != len(shares.names):
        raise ValueError(f'{len(shares.names)} names for {len(values)} values')
    if not len(values):
        return '{}'
    if not np.isfinite(values).all():
        for v in values.tolist():
            _float(v)
    # The template of these names (the same tuple for every mode), by identity: hashing a
    # tuple of 31,000 names for each mode would cost more than the lookup saves.
    found = _TEMPLATES.get((id(shares.names), level))
    if found is None or found[0] is not shares.names:
        found = (shares.names, _float_template(tuple(shares.names), level))
        _TEMPLATES[(id(shares.names), level)] = found
    return found[1] % tuple(values.tolist())


def _float_template(keys, level):
    """
    Return the %-format of a mapping of floats at ``level`` (cached: modes share it).

    ``%r`` for each value (``float.__repr__``, as the json module writes a float), the
    keys' JSON text around them, ``%`` in a key doubled.
    """
    import json.encoder
    found = _TEMPLATES.get((keys, level))
    if found is None:
        if not all(isinstance(k, str) for k in keys):
            raise TypeError('keys must be str')
        key = json.encoder.encode_basestring_ascii
        inner = '\n' + '  ' * (level + 1)
        found = ('{' + ','.join(inner + key(k).replace('%', '%%') + ': %r' for k in keys)
                 + '\n' + '  ' * level + '}')
        if len(_TEMPLATES) > 64:
            _TEMPLATES.clear()
        _TEMPLATES[(keys, level)] = found
    return found


def _float(value):
    """Return the JSON text of a finite float (``float.__repr__``, as the json module)."""
    if value != value or value in (float('inf'), float('-inf')):
        raise ValueError(f'Out of range float values are not JSON compliant: {value!r}')
    return float.__repr__(value)
