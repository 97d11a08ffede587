"""MCAP rosbag2 bags: writing (BagWriter), reading (open_bag), recovery (repair),
episodes for offline training (read_transitions) and the `gargaml bag` CLI.

Nothing here imports rclpy at import time (only `gargaml bag record/play` and
serialising rclpy message objects do)."""
from .errors import BagError
from .reader import Bag, BagMessage, open_bag, read_messages
from fetch_sim_node.interface import EPISODE_TOPIC, STATUS_TOPIC, TRANSITION_TOPIC
from .writer import BagWriter

__all__ = [
    "BagError", "BagWriter", "Bag", "BagMessage", "open_bag", "read_messages",
    "TRANSITION_TOPIC", "EPISODE_TOPIC", "STATUS_TOPIC",
]
