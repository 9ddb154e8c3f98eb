"""
Failures of a node as one line: at start (exit 2), in a callback (logged, never raised into spin).

:func:`error_line` is the one-line message of any exception; :func:`at_start` turns a
start-up failure into a :class:`~discus_ros.core.errors.DiscusError`; :func:`guarded`
decorates callbacks so that nothing escapes into the executor, with :func:`refused` and
:func:`failed_response` as the answers of a failed parameter or service callback.
"""

import functools

from discus_ros.core.errors import DiscusError
from rcl_interfaces.msg import SetParametersResult


def error_line(exc):
    """Return the one-line message of an exception (core errors carry their own)."""
    if isinstance(exc, DiscusError):
        text = str(exc)
    else:
        text = f'{type(exc).__name__}: {exc}'
    return ' '.join(text.split())


def at_start(build, *args):
    """
    Return ``build(*args)``, any failure as a :class:`DiscusError` line (start-up: exit 2).

    A node's model is loaded once in its constructor, before it spins: a bad file
    is then one error line and exit status 2 (:func:`run_node`), not a traceback.
    """
    try:
        return build(*args)
    except DiscusError:
        raise
    except Exception as exc:  # noqa: B902 - one line at start, not a traceback
        raise DiscusError(error_line(exc)) from None


def guarded(fallback):
    """
    Return a decorator of node callbacks: an exception is logged, never raised into spin.

    ``fallback(self, exc, *args)`` gives the callback's result instead (a refused
    ``SetParametersResult``, a failed service response, None for a timer).
    """
    def decorate(method):
        @functools.wraps(method)
        def wrapper(self, *args):
            try:
                return method(self, *args)
            except Exception as exc:  # noqa: B902 - nothing may escape into spin
                if self.context.ok():       # (not a shutdown racing the callback)
                    self.get_logger().error(f'{method.__name__} failed: {error_line(exc)}',
                                            throttle_duration_sec=1.0)
                return fallback(self, exc, *args)
        return wrapper
    return decorate


def refused(self, exc, *args):
    """Return the refusal of a set-parameters request whose callback failed."""
    return SetParametersResult(successful=False, reason=f'internal error: {error_line(exc)}')


def failed_response(self, exc, request, response):
    """Return a std_srvs/Trigger response saying the callback failed."""
    response.success, response.message = False, f'internal error: {error_line(exc)}'
    return response
