"""Sub-commands of the ``discus`` command line (see :mod:`discus_ros.cli`)."""
