"""
``discus_ros.ros.main.spin``: an executor that outlives rclpy's destroy-while-waiting race.

rclpy (issue 1284; Jazzy's 7.1) raises InvalidHandle in a multi-threaded executor's thread
when a publisher or subscription is destroyed while the executor adds its event handlers to
a wait set; ``executor.spin()`` then ends. That ended a node test once, under load (the
executor thread of test/nodes/test_ros_load_peaks.py died at an undocking, whose interface
topics are destroyed after the swap), and would end ``discus launch --single-process``. The
fake executor checks the retry itself. The real one is the situation: publishers with event
handlers made and destroyed from another thread while the executor builds wait sets, then a
message must still come through; the race itself did not occur in 3,000 such cycles on this
machine (idle or loaded), so that test guards the behaviour around it, not the race.
"""

import threading

from conftest import wait_for
from discus_ros.ros.main import spin
import pytest

#: Publishers made and destroyed while the executor spins.
CYCLES = 1000


class FakeExecutor:
    """An executor whose spin raises InvalidHandle ``failures`` times, then returns."""

    def __init__(self, failures, ok=True):
        from rclpy.exceptions import InvalidHandle
        self._error, self.failures, self.calls = InvalidHandle, failures, 0
        self.context = type('Context', (), {'ok': lambda self_: ok})()

    def spin(self):
        self.calls += 1
        if self.calls <= self.failures:
            raise self._error('cannot use Destroyable because destruction was requested')


def test_spin_builds_the_wait_set_again_after_an_invalid_handle():
    executor = FakeExecutor(3)
    assert spin(executor) == 3
    assert executor.calls == 4


def test_spin_ends_on_an_invalid_handle_after_shutdown():
    executor = FakeExecutor(5, ok=False)
    assert spin(executor) == 0
    assert executor.calls == 1


@pytest.fixture
def context():
    import rclpy
    ctx = rclpy.Context()
    rclpy.init(context=ctx)
    yield ctx
    rclpy.try_shutdown(context=ctx)


def test_publishers_destroyed_while_the_executor_waits_leave_it_spinning(context):
    from rclpy.event_handler import PublisherEventCallbacks
    from rclpy.executors import MultiThreadedExecutor
    from rclpy.node import Node
    from std_msgs.msg import String
    node = Node('spin_race', context=context)
    executor = MultiThreadedExecutor(num_threads=4, context=context)
    executor.add_node(node)
    # Timers keep the executor building wait sets while publishers (with event handlers)
    # are made and destroyed from this thread, as a test or a user's thread does.
    timers = [node.create_timer(0.0005, lambda: None) for _ in range(3)]
    thread = threading.Thread(target=spin, args=(executor,), daemon=True)
    thread.start()
    try:
        for i in range(CYCLES):
            pub = node.create_publisher(String, f'churn_{i % 7}', 1,
                                        event_callbacks=PublisherEventCallbacks(
                                            matched=lambda event: None))
            node.destroy_publisher(pub)
            if not thread.is_alive():
                break
        assert thread.is_alive(), f'the executor stopped after {i + 1} cycles'
        for timer in timers:
            node.destroy_timer(timer)
        got = []
        node.create_subscription(String, 'after', lambda m: got.append(m.data), 10)
        pub = node.create_publisher(String, 'after', 10)
        assert wait_for(lambda: pub.publish(String(data='still spinning')) or got, 120.0)
        assert thread.is_alive()
    finally:
        executor.shutdown()
        thread.join(timeout=120.0)
        node.destroy_node()
