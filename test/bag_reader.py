"""Test helper: read a rosbag2 back with the rosbags library (the node's bags are checked)."""

from rosbags.rosbag2 import Reader
from rosbags.typesys import get_typestore, Stores


def read_bag(path):
    """Return {topic: [deserialised message, ...]} of a rosbag2 directory (rosbags types)."""
    store = get_typestore(Stores.ROS2_JAZZY)
    out = {}
    with Reader(path) as reader:
        for conn, _, raw in reader.messages():
            out.setdefault(conn.topic, []).append(
                store.deserialize_cdr(raw, conn.msgtype))
    return out
