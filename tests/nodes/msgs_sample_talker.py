"""Test node: publish one vamat_msgs/Sample per 0.1 s with a known image and audio clip."""

import sys

import rclpy
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node

from vamat_msgs.msg import Sample


def make_sample(index: int) -> Sample:
    sample = Sample(episode_id="episode-7", index=index, modality=Sample.MODALITY_AUDIO, strategy="random")
    sample.header.frame_id = "object"
    sample.point.x, sample.direction.z, sample.force_n = 0.01 * index, -1.0, 2.5
    sample.audio.sample_rate, sample.audio.channels = 44100, 1
    sample.audio.samples = [0.25 * index, -0.5]
    sample.image.height, sample.image.width, sample.image.encoding = 1, 2, "rgb8"
    sample.image.step, sample.image.data = 6, bytes(range(6))
    return sample


class SampleTalker(Node):
    def __init__(self) -> None:
        super().__init__("sample_talker")
        self._publisher = self.create_publisher(Sample, "cell/samples/audio", 10)
        self._index = 0
        self.create_timer(0.1, self._publish)

    def _publish(self) -> None:
        self._publisher.publish(make_sample(self._index))
        self._index += 1


def main(args: list[str] | None = None) -> None:
    rclpy.init(args=args)
    node = None
    try:
        node = SampleTalker()
        rclpy.spin(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()


if __name__ == "__main__":
    main(sys.argv)
