"""
The one family of exceptions raised on purpose by discus_ros.

Every error the package raises on purpose is a :class:`DiscusError`:

* :class:`ModelError` -- an invalid input file (station model, calibration
  targets, any YAML file the package reads) or model data: the file cannot be
  read, is not YAML, or a value is wrong;
* :class:`InputError` -- an invalid run-time argument (a command-line option,
  an unknown frame name, a non-finite wrench, a bad solver argument);
* :class:`SolverError` -- the eigen-solution or another numerical step did not
  succeed;
* :class:`CalibrationError` -- a calibration that cannot be set up, did not
  converge, or whose output cannot be written.

One-line rule: every message is a single line. A :class:`ModelError` names
the file, the component and the field before what is wrong, for example::

    station.yaml: module 'ATM', field 'inertia': not positive definite

The command line prints that line as ``discus: error: ...`` on stderr and
exits with status 2; the ROS nodes log it and keep running on the model they
had. :class:`ModelError` and :class:`InputError` are also :class:`ValueError`
and :class:`SolverError` a :class:`RuntimeError`, so callers catching the
built-in kinds keep working.
"""


class DiscusError(Exception):
    """Base class of every error raised on purpose by discus_ros."""


class ModelError(DiscusError, ValueError):
    """
    Invalid input file or model data (file, component or field).

    Parameters
    ----------
    message : str
        What is wrong, without the location.
    source : str, optional
        File name (or ``'<dict>'`` for a model given as data).
    component : str, optional
        Component description, e.g. ``"module 'ATM'"``.
    field : str, optional
        Field name, dotted for nested fields, e.g. ``'interface.stiffness'``.

    """

    def __init__(self, message, source=None, component=None, field=None):
        self.message = message
        self.source = source
        self.component = component
        self.field = field
        super().__init__(self._format())

    def _format(self):
        parts = []
        if self.source:
            parts.append(str(self.source))
        where = []
        if self.component:
            where.append(self.component)
        if self.field:
            where.append(f"field '{self.field}'")
        if where:
            parts.append(', '.join(where))
        parts.append(self.message)
        return ': '.join(parts)


class SolverError(DiscusError, RuntimeError):
    """The eigen-solution or another numerical step did not succeed."""


class InputError(DiscusError, ValueError):
    """Invalid run-time input (an unknown frame name, a non-finite wrench, ...)."""


class CalibrationError(DiscusError):
    """A calibration that cannot be set up, did not converge or cannot be written."""


#: Characters of a peer's text (a frame id) quoted in a message or used as a key.
QUOTE_CHARS = 80


def clipped(text, limit=QUOTE_CHARS):
    """Return ``text`` cut to ``limit`` characters, saying how long it was when cut."""
    text = str(text)
    if len(text) <= limit:
        return text
    return f'{text[:limit]}... ({len(text)} characters)'
