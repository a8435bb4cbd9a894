"""rosbag2 bags (MCAP storage): writing from serialized messages, reading and exporting,
recovery after a crash. Pure Python on rosbags and mcap; never imports rclpy."""
from bha_ros.bag.errors import BagError
from bha_ros.bag.qos import qos_profile
from bha_ros.bag.reader import BagMessage, BagReader
from bha_ros.bag.writer import BagWriter

__all__ = ["BagError", "BagMessage", "BagReader", "BagWriter", "qos_profile"]
