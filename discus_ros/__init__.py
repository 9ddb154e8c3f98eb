"""
discus_ros: modal synthesis of space stations (the DISCUS method) for ROS 2.

The numerical core lives in :mod:`discus_ros.core` and imports no ROS package.
The ROS 2 nodes (``modal_server``, ``response_node``) and the ``discus``
command line are thin layers on it.
"""

__version__ = '0.1.0'
