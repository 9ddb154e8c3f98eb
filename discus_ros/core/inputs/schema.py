r"""
Validators of the values read from files and command lines: the one set.

Every validator takes the value, a *location* and the field name, returns the
value converted (floats, NumPy arrays, stripped strings) and raises the
location's error on a bad value. A location is any object with a method
``error(field, message)`` returning the exception to raise:

* :class:`Location` -- a file (or ``'<dict>'``) and a component; its errors
  are :class:`~discus_ros.core.errors.ModelError`, one line naming the file,
  the component and the field::

      station.yaml: module 'Lab', field 'mass': must be > 0, got -5

* :class:`CommandLine` -- command-line options; its errors read
  ``--option: message`` (:class:`~discus_ros.core.errors.InputError` by
  default, or e.g. ``argparse.ArgumentTypeError`` for argument types).

Numbers are ``int`` or ``float`` (never ``bool``, never a numeric string) and
finite. Matrices come as lists of rows. A 6x6 stiffness or damping matrix must
be symmetric, :math:`|K_{ij} - K_{ji}| \le 10^{-6} \max|K|` (a matrix exported
with 7 significant digits passes and is symmetrised), and positive
semi-definite, :math:`\lambda_{min} \ge -10^{-9} \lambda_{max}`, and its
largest eigenvalue may be bounded (a stiffness: :data:`MAX_STIFFNESS`); it may
be given as the list of its 6 diagonal terms. Angles (``rpy``) are radians,
within :math:`\pm 2\pi` (:func:`angles`: 90 is a slip for degrees).
"""

import itertools
import math
import re
import reprlib

import numpy as np

from ..errors import InputError, ModelError

#: Names become ROS frame ids and topic-name tokens, so they are restricted.
NAME_PATTERN = re.compile(r'^[A-Za-z][A-Za-z0-9_]*$')
#: Keys accepted in any mapping of a model file (comments), never listed in messages.
FREE_KEYS = frozenset({'notes', 'description'})
#: Axis names and their index.
AXES = {'x': 0, 'y': 1, 'z': 2}
#: The types of a number (``bool`` is not one).
_NUMBER_TYPES = frozenset({int, float})
_REPR = reprlib.Repr()
_REPR.maxlevel, _REPR.maxstring, _REPR.maxother, _REPR.maxlong = 3, 160, 160, 160

# Relative tolerances of the matrix checks.
_SYM_RTOL = 1e-6
_PSD_RTOL = 1e-9
#: Largest interface stiffness eigenvalue accepted (N/m, N m/rad): far above a rigid joint
#: (the frequencies of a station converge once an interface is 1e6 times the others, and stay
#: right up to 1e20); beyond it, a typo such as 3e80 for 3e8.
MAX_STIFFNESS = 1.0e24


class Location:
    """
    Where values are read from: a source file and a component.

    Parameters
    ----------
    source : str
        File name, or ``'<dict>'`` for data given in memory.
    component : str, optional
        Component description, e.g. ``"module 'ATM'"`` or ``'modes[2]'``.

    """

    __slots__ = ('source', 'component')

    def __init__(self, source='<dict>', component=None):
        self.source = source
        self.component = component

    def sub(self, component):
        """Return the location of ``component`` in the same file."""
        return Location(self.source, component)

    def error(self, field, message):
        """Return the ModelError of ``field`` (``None``: the component itself)."""
        return ModelError(message, self.source, self.component, field)


class CommandLine:
    """
    Location of command-line values: errors read ``'<option>: <message>'``.

    Parameters
    ----------
    error_class : type, optional
        Exception raised (default :class:`~discus_ros.core.errors.InputError`).

    """

    __slots__ = ('error_class',)

    def __init__(self, error_class=InputError):
        self.error_class = error_class

    def error(self, field, message):
        """Return the exception of option ``field`` (``None``: the message alone)."""
        return self.error_class(f'{field}: {message}' if field else message)


def kind(value):
    """Return the kind of ``value`` for messages (``'nothing'`` for None)."""
    if value is None:
        return 'nothing'
    return type(value).__name__


def quoted(value, limit=200):
    """
    Return the repr of ``value`` for a message, at most ``limit`` characters.

    Bounded before it is built (:mod:`reprlib`): a value YAML aliases made of shared
    lists (a billion items in a few lines of text) is quoted by its first few items,
    never expanded.
    """
    text = _REPR.repr(value)
    return text if len(text) <= limit else text[:limit] + '...'


def is_number(value):
    """Return whether ``value`` is a finite int or float (not a bool)."""
    return (isinstance(value, (int, float)) and not isinstance(value, bool)
            and math.isfinite(value))


# --------------------------------------------------------------------------- mappings

def check_keys(data, allowed, required, where, prefix='', free=()):
    """
    Check that ``data`` is a mapping with string keys, known keys and the required ones.

    Parameters
    ----------
    data : object
        The value to check.
    allowed, required : collection of str
        Keys that may be given and keys that must be given.
    where : Location
        Where ``data`` is.
    prefix : str, optional
        Field prefix of the keys, e.g. ``'interface.'``.
    free : collection of str, optional
        Keys accepted anywhere but not listed in messages (``notes``).

    """
    if not isinstance(data, dict):
        raise where.error(prefix.rstrip('.') or None, f'expected a mapping, got {kind(data)}')
    for key in data:
        if not isinstance(key, str):
            raise where.error(prefix.rstrip('.') or None, f'key {key!r} is not a string')
        if key not in allowed and key not in free:
            raise where.error(prefix + key,
                              f'unknown key (allowed: {", ".join(sorted(allowed))})')
    for key in required:
        if key not in data:
            raise where.error(prefix + key, 'missing')


# --------------------------------------------------------------------------- numbers

def number(value, where, field, positive=False, nonnegative=False, expected=None):
    """
    Check a finite number, optionally > 0 or >= 0; return it as a float.

    Parameters
    ----------
    value : object
        The value to check.
    where : Location
        Where the value is.
    field : str
        Its field name.
    positive, nonnegative : bool, optional
        Require ``value > 0`` or ``value >= 0``.
    expected : str, optional
        One phrase for every failure: ``'a finite number > 0'`` reports any
        bad value as ``expected a finite number > 0, got -1.0``.

    """
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise where.error(field, f'expected {expected}, got {quoted(value)}' if expected else
                          f'expected a number, got {kind(value)} {quoted(value)}')
    x = float(value)
    if math.isfinite(x) and not (positive and x <= 0.0) and not (nonnegative and x < 0.0):
        return x
    if expected:
        raise where.error(field, f'expected {expected}, got {value!r}')
    if not math.isfinite(x):
        raise where.error(field, f'must be finite, got {x}')
    raise where.error(field, f'must be {">" if positive else ">="} 0, got {x:g}')


def integer(value, where, field, lo=None, hi=None, what='a whole number'):
    """
    Check a whole number (an int, not a bool) within ``[lo, hi]``; return it.

    The message names what is expected, e.g. ``expected a whole number from 1
    to 400, got 0`` or ``expected an elastic mode number >= 1, got 0``.
    """
    if isinstance(value, bool) or not isinstance(value, int) or \
            (lo is not None and value < lo) or (hi is not None and value > hi):
        if lo is not None and hi is not None:
            what += f' from {lo} to {hi}'
        elif lo is not None:
            what += f' >= {lo}'
        elif hi is not None:
            what += f' <= {hi}'
        raise where.error(field, f'expected {what}, got {quoted(value)}')
    return value


def vector(value, n, where, field, **checks):
    """
    Check a list of ``n`` numbers (any length if ``n`` is None); return an array.

    ``checks`` (``positive``, ``nonnegative``) apply to every element, whose
    field is ``field[i]``.
    """
    if not isinstance(value, (list, tuple)):
        raise where.error(field, f'expected a list of {n} numbers, got {kind(value)}')
    if n is not None and len(value) != n:
        raise where.error(field, f'expected {n} numbers, got {len(value)}')
    if set(map(type, value)) <= _NUMBER_TYPES:
        # Fast path of int and float items (checked by C loops); any bad element is named by
        # the element-wise path (so is an int too large for a float).
        try:
            good = all(map(math.isfinite, value))
        except OverflowError:
            good = False
        if good and value and ((checks.get('positive') and min(value) <= 0.0)
                               or (checks.get('nonnegative') and min(value) < 0.0)):
            good = False
        if good:
            return np.array(value, dtype=float)
    return np.array([number(v, where, f'{field}[{i}]', **checks) for i, v in enumerate(value)])


def matrix(value, rows, cols, where, field):
    """
    Check a ``rows`` x ``cols`` matrix given as a list of rows; return an array.

    ``rows`` None accepts any number of rows. Big lists take a fast path (one
    array conversion); an element's error names it as ``field[i][j]``.
    """
    if not isinstance(value, (list, tuple)):
        raise where.error(field, f'expected {rows} rows of {cols} numbers, got {kind(value)}')
    if rows is not None and len(value) != rows:
        raise where.error(field, f'expected {rows} rows, got {len(value)}')
    try:
        arr = np.array(value, dtype=float)
        # Only int and float items (not bool, not numeric strings), checked at C speed.
        ok = arr.ndim == 2 and arr.shape[1] == cols and set(
            map(type, itertools.chain.from_iterable(value))) <= _NUMBER_TYPES
    except (TypeError, ValueError):
        ok = False
    if not ok:
        # The element-wise path: names a bad element, or accepts numbers of other numeric
        # types (numpy scalars, from data built in Python rather than read from a file).
        arr = np.array([vector(row, cols, where, f'{field}[{i}]')
                        for i, row in enumerate(value)]).reshape(len(value), cols)
    if not np.all(np.isfinite(arr)):
        i, j = np.argwhere(~np.isfinite(arr))[0]
        raise where.error(f'{field}[{i}][{j}]', f'must be finite, got {arr[i, j]}')
    return arr


def matrix6(value, where, field, upper=None):
    """
    Check a symmetric positive semi-definite 6x6 matrix; return it symmetrised.

    A list of 6 numbers is the diagonal of a diagonal matrix. ``upper`` bounds
    the largest eigenvalue (with the reason in the message).
    """
    if isinstance(value, (list, tuple)) and len(value) == 6 and all(
            not isinstance(v, (list, tuple)) for v in value):
        mat = np.diag(vector(value, 6, where, field))
    else:
        mat = matrix(value, 6, 6, where, field)
    scale = max(np.max(np.abs(mat)), 1e-300)
    if np.max(np.abs(mat - mat.T)) > _SYM_RTOL * scale:
        i, j = np.unravel_index(np.argmax(np.abs(mat - mat.T)), mat.shape)
        raise where.error(field, f'not symmetric (entry [{i}][{j}] = {mat[i, j]:.10g}, '
                                 f'[{j}][{i}] = {mat[j, i]:.10g}; relative tolerance '
                                 f'{_SYM_RTOL:g})')
    mat = 0.5 * (mat + mat.T)
    eig = np.linalg.eigvalsh(mat)
    if eig[0] < -_PSD_RTOL * max(eig[-1], 0.0) or (eig[-1] <= 0.0 and eig[0] < 0.0):
        raise where.error(field, f'not positive semi-definite (eigenvalue {eig[0]:.6g})')
    if upper is not None and eig[-1] > upper:
        raise where.error(field, f'eigenvalue {eig[-1]:.3g} is beyond {upper:.0e}: not a '
                                 'physical stiffness (a typo? 1e6 times the other interfaces '
                                 'is already rigid)')
    return mat


def angles(value, where, field):
    """Check ``[roll, pitch, yaw]`` in radians within +-2 pi; return an array."""
    out = vector(value, 3, where, field)
    for i, a in enumerate(out):
        if abs(a) > 2.0 * math.pi + 1e-9:
            raise where.error(f'{field}[{i}]', f'{a:g} is beyond 2 pi: angles are in radians '
                                               f'({a:g} deg = {math.radians(a):.6g} rad)')
    return out


# --------------------------------------------------------------------------- words

def name(value, where, field='name'):
    """Check a name usable as a ROS frame id and topic token (:data:`NAME_PATTERN`)."""
    if not isinstance(value, str) or not NAME_PATTERN.match(value):
        raise where.error(field, f'{quoted(value)} is not a valid name (letters, digits, '
                                 'underscore; starting with a letter)')
    return value


def text(value, where, field):
    """Check a non-empty string; return it stripped."""
    if not isinstance(value, str) or not value.strip():
        raise where.error(field, f'expected a non-empty string, got {kind(value)}')
    return value.strip()


def axis(value, where, field):
    """Check an axis name ``x``, ``y`` or ``z``; return its index (None stays None)."""
    if value is None:
        return None
    if value not in AXES:
        raise where.error(field, f'expected one of x, y, z, got {quoted(value)}')
    return AXES[value]


def boolean(value, where, field):
    """Check a boolean: ``true`` or ``false`` in YAML, not a number or a string."""
    if not isinstance(value, bool):
        raise where.error(field,
                          f'expected true or false, got {kind(value)} {quoted(value)}')
    return value


# --------------------------------------------------------------------------- command-line text

def parse_number(text, where, field=None, positive=False, nonnegative=False, must=None):
    """
    Read a finite number given as text (a command-line value); return a float.

    Parameters
    ----------
    text : str
        The text, e.g. ``'2.5e-3'``.
    where : CommandLine
        Where the text is.
    field : str, optional
        The option, e.g. ``'--dt'``.
    positive, nonnegative : bool, optional
        Require a value > 0 or >= 0.
    must : str, optional
        One phrase for a number out of range or not finite: ``'a finite
        number > 0'`` reports ``must be a finite number > 0, got inf``.

    """
    try:
        value = float(text)
    except (TypeError, ValueError):
        raise where.error(field, f'expected a number, got {text!r}') from None
    if math.isfinite(value) and not (positive and value <= 0) and \
            not (nonnegative and value < 0):
        return value
    if must:
        raise where.error(field, f'must be {must}, got {text}')
    if not math.isfinite(value):
        raise where.error(field, f'not a finite number: {text!r}')
    raise where.error(field, f'must be {">" if positive else ">="} 0, got {text}')


def parse_count(text, where, field=None, lo=1):
    """Read a whole number >= ``lo`` given as text (a command-line value); return it."""
    try:
        value = int(text)
    except (TypeError, ValueError):
        raise where.error(field, f'expected a whole number, got {text!r}') from None
    if value < lo:
        raise where.error(field, f'must be >= {lo}, got {value}')
    return value
