"""
QoS of the main topics set by parameter (the standard ``qos_overrides.*`` parameters).

The QoS in use is read from the ROS graph (what other nodes see), not from the
node's own objects; a best-effort wrench publisher, which the default reliable
subscription cannot hear, reaches a node whose subscription was overridden.
"""

from conftest import EXAMPLE_MODEL, wait_for
import pytest


def reliability(node, topic, publishers=True):
    """Return the reliability names of the endpoints of ``topic`` seen in the graph."""
    infos = (node.get_publishers_info_by_topic(topic) if publishers
             else node.get_subscriptions_info_by_topic(topic))
    return sorted(i.qos_profile.reliability.name for i in infos)


def response(ros, autostart=True, **overrides):
    from rclpy.parameter import Parameter
    from discus_ros.nodes.response_node import ResponseNode
    params = [Parameter('model_file', value=EXAMPLE_MODEL),
              Parameter('autostart', value=autostart)]
    params += [Parameter(f'qos_overrides.{k}', value=v) for k, v in overrides.items()]
    return ros.add(ResponseNode(context=ros.context, parameter_overrides=params))


def test_defaults_are_reliable(ros):
    node = response(ros)
    probe = ros.node('probe')
    assert wait_for(lambda: reliability(probe, '/wrench', publishers=False) == ['RELIABLE'])
    for topic in ('/module_poses', '/modal_state', '/interface_loads/Lab'):
        assert wait_for(lambda: reliability(probe, topic) == ['RELIABLE']), topic
    assert node.get_parameter('qos_overrides./wrench.subscription.depth').value == 100


def test_overrides_change_the_qos_in_use(ros):
    from geometry_msgs.msg import WrenchStamped
    from rclpy.qos import qos_profile_sensor_data
    from discus_ros.ros.convert import wrench_message
    node = response(ros, **{'/wrench.subscription.reliability': 'best_effort',
                            '/interface_loads/Lab.publisher.reliability': 'best_effort',
                            '/module_poses.publisher.depth': 3})
    probe = ros.node('probe')
    assert wait_for(lambda: reliability(probe, '/wrench', publishers=False) == ['BEST_EFFORT'])
    assert wait_for(lambda: reliability(probe, '/interface_loads/Lab') == ['BEST_EFFORT'])
    assert reliability(probe, '/interface_loads/Arm') == ['RELIABLE']     # not overridden
    assert node.get_parameter('qos_overrides./module_poses.publisher.depth').value == 3
    # A sensor-data (best-effort) publisher now reaches the wrench subscription.
    pub = probe.create_publisher(WrenchStamped, '/wrench', qos_profile_sensor_data)
    assert wait_for(lambda: pub.get_subscription_count() == 1)

    def accepted():
        pub.publish(wrench_message([1000.0, 0, 0, 0, 0, 0], 'Core',
                                   probe.get_clock().now().to_msg()))
        return node.counters['accepted'] > 0
    assert wait_for(accepted, 10.0, interval=0.05)


@pytest.mark.parametrize('name, value, words', [
    ('/wrench.subscription.reliability', 'sometimes', 'sometimes'),
    ('/modal_state.publisher.depth', 'ten', 'depth'),
])
def test_bad_override_fails_configure_with_one_line(ros, name, value, words):
    from rclpy.lifecycle import TransitionCallbackReturn
    from discus_ros.core.errors import DiscusError
    with pytest.raises(DiscusError) as info:
        response(ros, **{name: value})
    text = str(info.value)
    assert f'qos_overrides.{name.split(".")[0]}' in text and words in text
    assert '\n' not in text
    # Under a manager: the transition fails, and nothing configure had made is left.
    node = response(ros, autostart=False, **{name: value})
    assert node.trigger_configure() == TransitionCallbackReturn.FAILURE
    assert node.configure_error == text and node.lifecycle_state == 'unconfigured'
    for topic in ('/module_poses', '/modal_state', '/interface_loads/Lab'):
        assert wait_for(lambda: node.count_publishers(topic) == 0), topic
