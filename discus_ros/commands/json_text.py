"""The JSON writer of ``discus modes --json``: now :mod:`discus_ros.core.modes.json_text`."""

from discus_ros.core.modes.json_text import (  # noqa: F401
    PARALLEL_SHARES, serve, Shares, write_json)
