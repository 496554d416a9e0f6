"""A test-only node for the recorder's graph tests: known messages, a late topic and a service.

    recorder_talker.py [--count N] --ros-args ...

Publishes ``latched`` (String, transient local) at once; once a subscriber (the recorder) is
matched, ``chatter`` (String) and ``camera/image_raw`` (rgb8 Image) ``--count`` times each;
then creates ``late/chatter``, a topic that appears after the recorder started, and publishes
``--count`` Strings on it once matched. Serves ``switch`` (SetBool) with service
introspection of contents. The values are those of ``expected_string`` / ``expected_pixels``.
"""

import argparse
import sys

import numpy as np
import rclpy
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile, qos_profile_system_default
from rclpy.service_introspection import ServiceIntrospectionState
from rclpy.utilities import remove_ros_args
from sensor_msgs.msg import Image
from std_msgs.msg import String
from std_srvs.srv import SetBool

HEIGHT, WIDTH = 6, 8


def expected_string(topic: str, index: int) -> str:
    return f"{topic} {index}"


def expected_pixels(index: int) -> np.ndarray:
    """A deterministic rgb8 image, different for every index."""
    return ((np.arange(HEIGHT * WIDTH * 3) * 7 + index * 13) % 256).astype(np.uint8).reshape(HEIGHT, WIDTH, 3)


def get_args_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--count", type=int, default=5, help="messages per topic")
    return parser


class RecorderTalker(Node):
    """Publish the known messages in stages, each once a subscriber is matched."""

    def __init__(self, count: int) -> None:
        super().__init__("recorder_talker")
        self.count = count
        latched = self.create_publisher(String, "latched", QoSProfile(
            depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL))
        latched.publish(String(data=expected_string("latched", 0)))
        self.chatter = self.create_publisher(String, "chatter", 10)
        self.camera = self.create_publisher(Image, "camera/image_raw", 10)
        self.late = None
        self.service = self.create_service(SetBool, "switch", self.on_switch)
        self.service.configure_introspection(self.get_clock(), qos_profile_system_default,
                                             ServiceIntrospectionState.CONTENTS)
        self.stage = "first"
        self.timer = self.create_timer(0.1, self.step)

    def step(self) -> None:
        matched = self.chatter.get_subscription_count() and self.camera.get_subscription_count()
        if self.stage == "first" and matched:
            for index in range(self.count):
                self.chatter.publish(String(data=expected_string("chatter", index)))
                self.camera.publish(self.image(index))
            self.get_logger().info("first stage published")
            self.late = self.create_publisher(String, "late/chatter", 10)
            self.stage = "late"
        elif self.stage == "late" and self.late.get_subscription_count():
            for index in range(self.count):
                self.late.publish(String(data=expected_string("late/chatter", index)))
            self.get_logger().info("late stage published")
            self.stage = "done"

    def image(self, index: int) -> Image:
        message = Image(height=HEIGHT, width=WIDTH, encoding="rgb8", is_bigendian=0, step=WIDTH * 3)
        message.header.frame_id = "camera_color_optical_frame"
        message.header.stamp.sec = index
        message.data = expected_pixels(index).tobytes()
        return message

    def on_switch(self, request: SetBool.Request, response: SetBool.Response) -> SetBool.Response:
        response.success = True
        response.message = f"switched {'on' if request.data else 'off'}"
        return response


def main() -> None:
    args = get_args_parser().parse_args(remove_ros_args(sys.argv)[1:])
    rclpy.init()
    node = None
    try:
        node = RecorderTalker(args.count)
        rclpy.spin(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        if node:
            node.destroy_node()
        rclpy.try_shutdown()


if __name__ == "__main__":
    main()
