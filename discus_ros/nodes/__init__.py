"""
The executables: ``modal_server`` and ``response_node``, thin over the core and the ROS edge.

``modal_server`` serves the modes (the ``get_modes`` service, latched topics, markers);
``response_node`` integrates the response to wrench topics, with its parameter table in
``response_params``, its publications in ``response_outputs`` and its docking, undocking
and joint requests in ``response_configuration``. Nodes import :mod:`discus_ros.ros` and
:mod:`discus_ros.core`; nothing imports a node but its entry point.
"""
