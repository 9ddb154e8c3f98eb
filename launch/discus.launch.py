"""
Start the modal_server and response_node with the shared parameter file config/discus.yaml.

``ros2 launch discus_ros discus.launch.py [params_file:=FILE] [namespace:=NS]
[autostart:=false]`` on a ROS install with launch_ros; ``discus launch`` does the same
without it. Both nodes are managed (lifecycle) nodes: with ``autostart:=false`` they start
unconfigured for a lifecycle manager (docs/ros.md, "Lifecycle").
"""

import os

#: (executable, node name) of the nodes started, in order.
NODES = (('modal_server', 'modal_server'), ('response_node', 'modal_response'))


def default_params_file():
    """Return the installed config/discus.yaml (source checkout as a fallback)."""
    try:
        from ament_index_python.packages import get_package_share_directory
        path = os.path.join(get_package_share_directory('discus_ros'), 'config', 'discus.yaml')
        if os.path.isfile(path):
            return path
    except (ImportError, LookupError, OSError):
        pass
    from discus_ros.core.inputs import config_file
    return str(config_file('discus.yaml'))


def generate_launch_description():
    """Return the launch description of both nodes."""
    from launch import LaunchDescription
    from launch.actions import DeclareLaunchArgument
    from launch.substitutions import LaunchConfiguration
    from launch_ros.actions import Node
    from launch_ros.parameter_descriptions import ParameterValue

    params_file = LaunchConfiguration('params_file')
    namespace = LaunchConfiguration('namespace')
    autostart = ParameterValue(LaunchConfiguration('autostart'), value_type=bool)
    actions = [
        DeclareLaunchArgument('params_file', default_value=default_params_file(),
                              description='ROS parameter file of both nodes'),
        DeclareLaunchArgument('namespace', default_value='',
                              description='namespace of both nodes'),
        DeclareLaunchArgument('autostart', default_value='true',
                              description='configure and activate both nodes at start '
                                          '(false: wait for a lifecycle manager)'),
    ]
    for executable, name in NODES:
        actions.append(Node(package='discus_ros', executable=executable, name=name,
                            namespace=namespace,
                            parameters=[params_file, {'autostart': autostart}], output='screen',
                            emulate_tty=True))
    return LaunchDescription(actions)
