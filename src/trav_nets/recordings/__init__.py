"""Recordings: the on-disk format of one drive, shared by the simulator and real robots.

- ``format``: names, standard stream schemas, exact CSV/JSON/image I/O, legacy names
  (docs/recordings.md).
- ``writer``: ``RecordingWriter``, atomic (temporary folder, validated, renamed on close).
- ``reader``: ``open_recording`` -> ``Recording`` (lazy streams and frames, poses, truth),
  ``list_recordings``, ``diff_recordings``.
- ``validate``: ``validate_recording`` (errors name recording, stream or file, and problem)
  and ``repair_recording`` (explicit removal of bad samples, with counts); ``headers``: the
  cheap checks of frame files from their headers (truncation, pixel format, size);
  ``plausible``: pure checks that units and clocks are those the format declares (g vs
  m/s^2, deg/s vs rad/s, ms vs s, mm vs m), calibration and paths make sense.
- ``targets``: what ``overwrite`` may replace (only recordings and bags of ours), and the
  swap that keeps the old data until the new one is in place.
- ``stats``: pure functions for gravity-removed vertical acceleration per terrain class.
- ``bag``: ROS bag export (MCAP, sqlite3, ROS 1) and import with rosbags (``bag.messages``,
  ``bag.export``, ``bag.importer``).
- ``borealtc``: BorealTC CSV folders -> recordings.
- ``summary``, ``cli``: summaries (``python -m trav_nets inspect``) and the other commands.
"""

from trav_nets.recordings.bag import export_bag, import_bag, load_robot_config
from trav_nets.recordings.borealtc import import_borealtc
from trav_nets.recordings.format import OUTCOMES, STANDARD_STREAMS, RecordingError
from trav_nets.recordings.reader import (
    Frame,
    FrameSequence,
    Recording,
    Stream,
    Truth,
    diff_recordings,
    list_recordings,
    open_recording,
)
from trav_nets.recordings.stats import accel_z_by_class, vertical_acceleration
from trav_nets.recordings.validate import repair_recording, validate_recording
from trav_nets.recordings.writer import RecordingWriter

__all__ = [
    "OUTCOMES",
    "STANDARD_STREAMS",
    "Frame",
    "FrameSequence",
    "Recording",
    "RecordingError",
    "RecordingWriter",
    "Stream",
    "Truth",
    "accel_z_by_class",
    "diff_recordings",
    "export_bag",
    "import_bag",
    "import_borealtc",
    "list_recordings",
    "load_robot_config",
    "open_recording",
    "repair_recording",
    "validate_recording",
    "vertical_acceleration",
]
