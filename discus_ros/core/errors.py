"""
Exceptions raised by the discus_ros numerical core.

Every error the core raises on purpose is a :class:`DiscusError`. Errors in a
station model file are :class:`ModelError`, whose one-line message names the
file, the component and the field, for example::

    station.yaml: module 'ATM', field 'inertia': not positive definite

The command line prints that line and exits with status 2; the ROS nodes log
it and keep running on the model they had.
"""


class DiscusError(Exception):
    """Base class of every error raised on purpose by discus_ros."""


class ModelError(DiscusError, ValueError):
    """
    Invalid station model (file, component or field).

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
