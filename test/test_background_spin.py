"""BackgroundSpin: stop() returns only once the spinning thread has left the executor, so the node
and context can go without a thread still inside spin_once (which can abort the process or spin at
full CPU, starving the thread that shuts it down)."""
import threading
import time

import pytest

pytest.importorskip("rclpy")

from ros_helpers import unique_domain

from ganav_ros.tool_node import BackgroundSpin


def test_callbacks_run_in_the_background_and_stop_leaves_no_spinning_thread():
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from std_msgs.msg import Empty

    context = rclpy.Context()
    rclpy.init(context=context, domain_id=unique_domain())
    node = rclpy.create_node("spin_test", context=context)
    ticks = []
    node.create_timer(0.01, lambda: ticks.append(time.monotonic()))
    got = threading.Event()
    node.create_subscription(Empty, "/spin_test", lambda m: got.set(), 10)
    pub = node.create_publisher(Empty, "/spin_test", 10)
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(node)
    before = threading.active_count()
    spinner = BackgroundSpin(executor)
    assert threading.active_count() == before + 1
    deadline = time.monotonic() + 5.0
    while not got.is_set() and time.monotonic() < deadline:
        pub.publish(Empty())
        time.sleep(0.05)
    assert got.is_set() and len(ticks) >= 3  # timers and subscriptions served off the main thread
    started = time.monotonic()
    spinner.stop()
    assert time.monotonic() - started < 1.0  # the thread leaves within one spin_once timeout
    assert not spinner._thread.is_alive()
    count = len(ticks)
    time.sleep(0.1)
    assert len(ticks) == count  # nothing spins any more
    node.destroy_node()
    rclpy.shutdown(context=context)
