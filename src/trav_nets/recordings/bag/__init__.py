"""ROS bag export and import with ``rosbags``.

- ``messages``: topics, frames and accepted types (robot config ``topics`` / ``frames`` /
  ``wheel_joints``), and the builder of standard messages for ROS 2 (CDR) or ROS 1;
- ``export``: ``export_bag`` (MCAP by default; sqlite3 and ROS 1 ``.bag``);
- ``importer``: ``import_bag`` (any bag rosbags reads) -> a recording, ``ImportResult``.

A ``std_msgs/String`` on the metadata topic carries recording.json and calibration.json, so
recording -> bag -> recording restores segments, meta and calibration exactly. rosbags
itself is imported only when a bag is read or written.
"""

from trav_nets.recordings.bag.export import export_bag
from trav_nets.recordings.bag.importer import ImportResult, import_bag
from trav_nets.recordings.bag.messages import (
    ACCEPTED_TYPES,
    DEFAULT_FRAMES,
    DEFAULT_TOPICS,
    DEFAULT_WHEEL_JOINTS,
    METADATA_FORMAT,
    STORAGES,
    STREAM_TOPIC_PREFIX,
    load_robot_config,
    resolve_frames,
    resolve_topics,
)

__all__ = [
    "ACCEPTED_TYPES",
    "DEFAULT_FRAMES",
    "DEFAULT_TOPICS",
    "DEFAULT_WHEEL_JOINTS",
    "METADATA_FORMAT",
    "STORAGES",
    "STREAM_TOPIC_PREFIX",
    "ImportResult",
    "export_bag",
    "import_bag",
    "load_robot_config",
    "resolve_frames",
    "resolve_topics",
]
