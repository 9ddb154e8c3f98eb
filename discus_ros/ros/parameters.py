"""
The parameter table of a node and the checks of its values.

Parameters. Each node lists its parameters once, in a tuple of :class:`Param`
(name, default, description, check). :meth:`ParameterTable.declare` declares
them all (a ``ParameterDescriptor`` with the description) and checks the
start-up values: a bad one is a :class:`DiscusError`, which :func:`run_node`
prints as one line (``<node>: error: parameter <name>: <reason>``) with exit
status 2. :meth:`ParameterTable.update` applies the same checks to a
set-parameters request and returns the reason of a refusal, for
``SetParametersResult(successful=False, reason=...)``. A check is a callable
``check(name, value)`` returning why the value is refused, or None; the
factories below build them from ranges, so tightening a range is a change of
its numbers in the table.

Times and rates. A parameter that becomes an integer count of nanoseconds on
the node clock (a duration, or the period of a rate) is checked by
:func:`duration_s` or :func:`rate_hz`: besides its range, the nanosecond count
must be between 1 and ``MAX_NS`` (2**63 - 1, the range of ROS time), so that
1e-300 Hz or 1e300 s is refused with the reason instead of overflowing.
"""

from dataclasses import dataclass
import math
from typing import Any, Callable

from discus_ros.core.errors import DiscusError
from rcl_interfaces.msg import ParameterDescriptor, SetParametersResult

#: Largest count of nanoseconds a time or duration may have (ROS time is a signed 64-bit count).
MAX_NS = 2 ** 63 - 1


# ---------------------------------------------------------------------------- checks

def _real(value):
    return isinstance(value, float) and math.isfinite(value)


def _interval(low, high, low_open, high_open):
    """Return the interval as text: '> 0', '>= 0', 'in (0, 100]', ..."""
    if high is None:
        return f'{">" if low_open else ">="} {low:g}'
    return f'in {"(" if low_open else "["}{low:g}, {high:g}{")" if high_open else "]"}'


def real(low=None, high=None, low_open=False, high_open=False, note=''):
    """
    Return a check of a finite float, optionally in a range.

    Parameters
    ----------
    low, high : float, optional
        Bounds (None: unbounded).
    low_open, high_open : bool
        Whether the bound itself is excluded.
    note : str
        Meaning of special values, shown in the reason, e.g. ``'0: no limit'``.

    """
    suffix = f' ({note})' if note else ''
    if low is None and high is None:
        text = 'a finite number'
    elif low is None:
        text = f'a finite number {"<" if high_open else "<="} {high:g}'
    elif high is None:
        text = f'a finite number {_interval(low, high, low_open, high_open)}'
    else:
        text = f'a number {_interval(low, high, low_open, high_open)}'

    def check(name, value):
        ok = _real(value)
        if ok and low is not None:
            ok = value > low if low_open else value >= low
        if ok and high is not None:
            ok = value < high if high_open else value <= high
        return None if ok else f'{name} must be {text}{suffix}'
    return check


def _nanoseconds(seconds):
    """Return ``seconds`` as rounded integer nanoseconds, or None beyond ``MAX_NS``."""
    ns = seconds * 1e9
    if not math.isfinite(ns) or abs(ns) > MAX_NS:
        return None
    return int(round(ns))


def duration_s(note=''):
    """Return a check of a duration (s) > 0 whose nanosecond count is 1 to ``MAX_NS``."""
    base = real(0.0, low_open=True, note=note)

    def check(name, value):
        reason = base(name, value)
        if reason:
            return reason
        ns = _nanoseconds(value)
        if ns is None or ns < 1:
            return (f'{name} = {value!r} s is not representable: it must be a whole number of '
                    f'nanoseconds from 1 ns to {MAX_NS} ns (about 292 years)')
        return None
    return check


def rate_hz(high=None, zero=None):
    """
    Return a check of a rate (Hz) whose period is 1 ns to ``MAX_NS`` long.

    Parameters
    ----------
    high : float, optional
        Largest rate accepted.
    zero : str, optional
        Meaning of 0 (for example ``'0: off'``); None: 0 is refused.

    """
    if zero is None:
        base = real(0.0, high, low_open=True)
    else:
        base = real(0.0, high, note=zero)

    def check(name, value):
        reason = base(name, value)
        if reason or value == 0.0:
            return reason
        ns = _nanoseconds(1.0 / value)
        if ns is None or ns < 1:
            return (f'{name} = {value!r} Hz is not representable: its period must be a whole '
                    f'number of nanoseconds from 1 ns to {MAX_NS} ns (about 292 years)')
        return None
    return check


def integer(low=0, note='', high=None):
    """Return a check of a whole number (an int, not a bool) >= ``low`` (and <= ``high``)."""
    suffix = f' ({note})' if note else ''
    bound = f'>= {low}' if high is None else f'from {low} to {high}'

    def check(name, value):
        if (isinstance(value, int) and not isinstance(value, bool) and value >= low
                and (high is None or value <= high)):
            return None
        return f'{name} must be an integer {bound}{suffix}'
    return check


def flag():
    """Return a check of a bool."""
    def check(name, value):
        return None if isinstance(value, bool) else f'{name} must be true or false'
    return check


def text(what='a file name'):
    """Return a check of a non-empty string."""
    def check(name, value):
        return None if isinstance(value, str) and value else f'{name} must be {what}'
    return check


def choice(*options):
    """Return a check of a string that is one of ``options``."""
    def check(name, value):
        if value in options:
            return None
        return f'{name} {value!r}: must be one of ' + ', '.join(repr(o) for o in options)
    return check


def nanoseconds(seconds):
    """Return a duration (s) accepted by :func:`duration_s` or :func:`rate_hz` in ns (>= 1)."""
    return max(1, int(round(seconds * 1e9)))


# ---------------------------------------------------------------------------- table

@dataclass(frozen=True)
class Param:
    """
    One node parameter: declared once, checked the same way at start and at run time.

    Attributes
    ----------
    name : str
        Parameter name.
    default : bool, int, float or str
        Default value (its type is the parameter's type).
    description : str
        ``ParameterDescriptor.description`` (``ros2 param describe``).
    check : callable
        ``check(name, value)`` -> reason (str) or None; see the module docstring.

    """

    name: str
    default: Any
    description: str
    check: Callable[[str, Any], Any]


class ParameterTable:
    """
    The parameters of a node, with their checks.

    Parameters
    ----------
    params : sequence of Param
        Every parameter of the node, in declaration order.
    constraints : sequence of callable, optional
        ``constraint(values)`` -> (name, reason) or None, over the dict of all values
        (relations between parameters, such as an output rate at most the integration rate).

    """

    def __init__(self, params, constraints=()):
        self.params = {p.name: p for p in params}
        self.constraints = tuple(constraints)

    def reason(self, values):
        """Return (name, reason) of the first refused value of ``values`` (a dict), or None."""
        for name, value in values.items():
            param = self.params.get(name)
            why = param.check(name, value) if param else None
            if why:
                return name, why
        for constraint in self.constraints:
            refused = constraint(values)
            if refused:
                return refused
        return None

    def declare(self, node):
        """
        Declare every parameter on ``node``; return the dict of their start-up values.

        Raises
        ------
        DiscusError
            ``parameter <name>: <reason>`` for the first value refused.

        """
        for p in self.params.values():
            node.declare_parameter(p.name, p.default,
                                   ParameterDescriptor(description=p.description))
        values = {name: node.get_parameter(name).value for name in self.params}
        refused = self.reason(values)
        if refused:
            raise DiscusError(f'parameter {refused[0]}: {refused[1]}')
        return values

    def update(self, values, params):
        """
        Apply a set-parameters request to ``values``; return (new values, result).

        Parameters of the request not in the table are left to the caller. ``result``
        is None when every value is accepted, else the refusal as a
        ``SetParametersResult(successful=False, reason=...)``.
        """
        new = dict(values)
        new.update({p.name: p.value for p in params if p.name in self.params})
        refused = self.reason(new)
        if refused:
            return values, SetParametersResult(successful=False, reason=refused[1])
        return new, None
