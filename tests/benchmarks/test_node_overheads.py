"""Benchmark: what the nodes pay per message outside their core work, against the way rclpy does it.

1. A simulator learns the current object from ``scene/object``. Reading the announcement raw
   (``read_announcement``) is compared with rclpy's conversion of the whole ObjectInfo, whose
   mesh becomes thousands of Python objects, for three objects of the default set.
2. The recorder takes every message raw. Its subscriptions carry no QoS event handlers; the
   baseline is the same subscriptions with rclpy's two default handlers each, in the same run:
   a publisher process sends bursts on 25 topics, and the spinning thread's CPU time per message
   received is compared.
Times are CPU times (of the process, or of the spinning thread), so other jobs on a shared
machine count less.
"""

from __future__ import annotations

import subprocess
import sys
import textwrap
import time

import pytest

TOPICS = 25
BURSTS = 200
EXPECTED = TOPICS // 5 * BURSTS  # the publisher sends 5 topics per burst


def cpu_ms_per_call(function, repeats: int) -> float:
    start = time.process_time()
    for _ in range(repeats):
        function()
    return 1e3 * (time.process_time() - start) / repeats


@pytest.mark.benchmark
def test_reading_an_announcement_against_converting_it() -> None:
    from rclpy.serialization import deserialize_message, serialize_message
    from std_msgs.msg import Header

    from vamat_common.announcements import read_announcement
    from vamat_msgs.msg import ObjectInfo
    from vamat_sensors.core.object_library import load_object_set
    from vamat_sensors.scene_conversions import object_info_msg

    objects = load_object_set("study63")
    ratios = []
    print("\nscene/object announcement, CPU ms per message:")
    for object_id in ("study63_000", "study63_021", "study63_042"):
        data = serialize_message(object_info_msg(objects[object_id], Header(frame_id="object")))
        converted = cpu_ms_per_call(lambda data=data: deserialize_message(data, ObjectInfo), 30)
        read = cpu_ms_per_call(lambda data=data: read_announcement(data), 3000)
        ratios.append(converted / read)
        print(f"  {object_id} ({len(data)} bytes): rclpy conversion {converted:.3f}, "
              f"read_announcement {read:.4f} ({ratios[-1]:.0f}x less)")
    assert min(ratios) > 100


PUBLISHER = textwrap.dedent(f"""
    import time, rclpy
    from rclpy.node import Node
    from std_msgs.msg import String
    rclpy.init()
    node = Node("burst_publisher")
    publishers = [node.create_publisher(String, f"bench/t{{i}}", 1000) for i in range({TOPICS})]
    deadline = time.monotonic() + 20
    while any(p.get_subscription_count() < 1 for p in publishers) and time.monotonic() < deadline:
        time.sleep(0.05)
    message = String(data="x" * 1000)
    for burst in range({BURSTS}):
        for publisher in publishers[burst % 5::5]:  # 5 topics per burst, as a capture's topics come
            publisher.publish(message)
        time.sleep(0.005)
    time.sleep(1.0)
""")


def subscription_cpu_ms(context, node_name: str, callbacks) -> tuple[float, int]:
    """CPU ms of this thread per message for 25 raw subscriptions fed by a burst publisher; messages."""
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from std_msgs.msg import String

    node = rclpy.create_node(node_name, context=context)
    executor = SingleThreadedExecutor(context=context)
    received = [0]

    def count(_: bytes) -> None:
        received[0] += 1

    try:
        for index in range(TOPICS):
            node.create_subscription(String, f"bench/t{index}", count, 1000, raw=True,
                                     event_callbacks=callbacks)
        executor.add_node(node)
        publisher = subprocess.Popen([sys.executable, "-c", PUBLISHER])
        deadline = time.monotonic() + 60
        start = time.thread_time()
        while (publisher.poll() is None or received[0] < EXPECTED) and time.monotonic() < deadline:
            executor.spin_once(timeout_sec=0.1)
        cpu_s = time.thread_time() - start
        publisher.wait(timeout=10)
        return 1e3 * cpu_s / max(received[0], 1), received[0]
    finally:
        executor.shutdown()
        node.destroy_node()


@pytest.mark.benchmark
@pytest.mark.timeout(180)
def test_recorder_subscriptions_without_event_handlers(ros_domain: int) -> None:
    import rclpy
    from rclpy.event_handler import SubscriptionEventCallbacks

    context = rclpy.Context()
    rclpy.init(context=context, domain_id=ros_domain)
    try:
        variants = {
            "without event handlers (the recorder)": SubscriptionEventCallbacks(use_default_callbacks=False),
            "rclpy's default handlers": None,
        }
        results = {name: subscription_cpu_ms(context, f"sink{index}", callbacks)
                   for index, (name, callbacks) in enumerate(variants.items())}
    finally:
        rclpy.shutdown(context=context)
    print("\nrecorder-style raw subscriptions on 25 topics, CPU ms of the spinning thread per message:")
    for name, (cpu_ms, count) in results.items():
        print(f"  {name}: {cpu_ms:.3f} ({count}/{EXPECTED} messages)")
    ratio = results["without event handlers (the recorder)"][0] / results["rclpy's default handlers"][0]
    print(f"  ratio to the default handlers: {ratio:.2f}")
    assert all(count == EXPECTED for _, count in results.values()), results
    assert ratio < 1.0
