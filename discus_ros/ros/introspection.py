"""
Any ROS message by name, for the command line's ROS tools (``discus echo`` and the others).

:func:`message_class` imports a type by name (``geometry_msgs/msg/WrenchStamped``),
:func:`message_to_plain` turns a message into dicts and lists, :func:`message_text` into the
YAML ``ros2 topic echo`` prints.
"""

import numpy as np


def message_class(type_name):
    """
    Return the Python class of a ROS interface type: ``'geometry_msgs/msg/WrenchStamped'``.

    Raises
    ------
    InputError
        A malformed name, or a package or type not installed here.

    """
    import importlib
    from discus_ros.core.errors import InputError
    parts = str(type_name).split('/')
    if len(parts) != 3 or parts[1] not in ('msg', 'srv', 'action') or not all(parts):
        raise InputError(f'{type_name!r}: expected a type name PACKAGE/msg/TYPE')
    try:
        module = importlib.import_module(f'{parts[0]}.{parts[1]}')
        return getattr(module, parts[2])
    except (ImportError, AttributeError):
        raise InputError(f'{type_name}: this interface type is not installed here (its '
                         f'package {parts[0]} is not on the Python path)') from None


def message_to_plain(msg):
    """
    Return a message as plain values: a dict per message (fields in order), lists, numbers.

    Fixed and variable arrays (numpy arrays, ``array.array``) become lists, ``bytes`` a list
    of ints (a single ``byte`` field an int); the result is what ``yaml.safe_dump`` and
    ``json.dumps`` take.
    """
    if hasattr(msg, 'get_fields_and_field_types'):
        out = {}
        for name, kind in msg.get_fields_and_field_types().items():
            value = getattr(msg, name)
            # A single byte (DiagnosticStatus.level) is a number, not a list of one.
            out[name] = (value[0] if kind in ('octet', 'byte') and isinstance(value, bytes)
                         and len(value) == 1 else message_to_plain(value))
        return out
    if isinstance(msg, (bytes, bytearray)):
        return list(msg)
    if isinstance(msg, np.ndarray):
        return msg.tolist()
    if isinstance(msg, (list, tuple)) or type(msg).__name__ == 'array':
        return [message_to_plain(v) for v in msg]
    if isinstance(msg, np.generic):
        return msg.item()
    return msg


def message_text(msg):
    """Return a message as YAML text, fields in order (the form of ``ros2 topic echo``)."""
    import yaml
    return yaml.safe_dump(message_to_plain(msg), sort_keys=False, default_flow_style=False,
                          width=100)
