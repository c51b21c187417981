"""Recordings: the on-disk format of one drive, shared by the simulator and real robots.

``RecordingWriter`` writes a recording atomically, ``open_recording`` reads one lazily,
``validate_recording`` rejects bad data with errors that name the recording, the stream or
file and the problem, and ``repair_recording`` removes bad samples explicitly, with a count.
The format is documented in docs/recordings.md.
"""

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
    "diff_recordings",
    "list_recordings",
    "open_recording",
    "repair_recording",
    "validate_recording",
]
