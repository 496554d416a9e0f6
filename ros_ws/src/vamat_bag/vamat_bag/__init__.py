"""vamat's bags without rclpy: read, write, repair and merge rosbag2 MCAP bags, and read them as datasets.

    >>> from vamat_bag import BagReader
    >>> with BagReader("bags/<run>") as bag:
    ...     for message in bag.messages(["/cell/episode"]):
    ...         print(message.log_time_ns, message.message.event)
"""

from vamat_bag.dataset import LabelledSample, labelled_samples
from vamat_bag.merge import BagMergeError, merge_bags
from vamat_bag.reader import BagMessage, BagReader, BagReadError, find_mcaps
from vamat_bag.repair import BagRepairError, repair_bag, unfinished_bags
from vamat_bag.writer import BagWriter, BagWriterConfig

__all__ = [
    "BagMergeError", "BagMessage", "BagReadError", "BagReader", "BagRepairError", "BagWriter",
    "BagWriterConfig", "LabelledSample", "find_mcaps", "labelled_samples", "merge_bags", "repair_bag",
    "unfinished_bags",
]
