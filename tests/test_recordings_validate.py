"""Frame files checked from their headers by default (truncated, damaged, wrong pixel format
or size), by ``validate_recording``, ``validate`` and ``inspect``; full decode with the flag."""

from __future__ import annotations

import struct
from pathlib import Path

import cv2
import numpy as np
import pytest
from PIL import Image

from _recording_factory import HEIGHT, WIDTH, make_recording
from trav_nets.__main__ import main
from trav_nets.recordings import validate_recording
from trav_nets.recordings.headers import FrameHeaderError, read_frame_header


def _shuffled(data: bytes, start: int, stop: int) -> bytes:
    part = np.frombuffer(data[start:stop], np.uint8).copy()
    np.random.default_rng(0).shuffle(part)
    return data[:start] + part.tobytes() + data[stop:]


@pytest.mark.parametrize(
    ("array", "pixel"),
    [
        (np.zeros((7, 11, 3), np.uint8), "8-bit RGB"),
        (np.zeros((7, 11, 4), np.uint8), "8-bit RGBA"),
        (np.zeros((7, 11), np.uint8), "8-bit grey"),
        (np.arange(77, dtype=np.uint16).reshape(7, 11) * 800, "16-bit grey"),
    ],
)
def test_png_header_matches_pillow(tmp_path: Path, array: np.ndarray, pixel: str):
    f = tmp_path / "a.png"
    cv2.imwrite(str(f), array)
    mode = {"8-bit RGB": "RGB", "8-bit RGBA": "RGBA", "8-bit grey": "L", "16-bit grey": "I;16"}
    with Image.open(f) as im:  # an independent reader of the same header
        assert im.size == (11, 7) and im.mode == mode[pixel]
    header = read_frame_header(f, "png")
    assert (header.width, header.height, header.pixel) == (11, 7, pixel)


def test_png_header_finds_truncation_and_damage(tmp_path: Path):
    f = tmp_path / "a.png"
    cv2.imwrite(str(f), np.random.default_rng(1).integers(0, 255, (40, 50, 3), np.uint8))
    good = f.read_bytes()
    not_iend = r"truncated or damaged: the last 12 of its {} bytes are not an IEND chunk"
    cases = {
        "cut in the image data": (good[: len(good) // 2], not_iend.format(len(good) // 2)),
        "IEND cut off": (good[:-12], not_iend.format(len(good) - 12)),
        "bytes appended": (good + b"\0", not_iend.format(len(good) + 1)),
        "IHDR damaged": (good[:20] + b"\xff" + good[21:], r"IHDR chunk damaged \(CRC mismatch\)"),
        "no signature": (b"GIF89a" + good[6:], r"no PNG signature"),
        "shuffled after IHDR": (_shuffled(good, 33, len(good)), not_iend.format(len(good))),
        "only headers": (good[:33] + good[-12:], r"truncated: 45 bytes, no room for image data"),
    }
    for what, (data, message) in cases.items():
        f.write_bytes(data)
        with pytest.raises(FrameHeaderError, match=message):
            read_frame_header(f, "png")
        assert cv2.imread(str(f), cv2.IMREAD_UNCHANGED) is None or what == "bytes appended", what


def test_jpeg_and_npy_headers(tmp_path: Path):
    f = tmp_path / "a.jpg"
    cv2.imwrite(str(f), np.full((9, 13, 3), 100, np.uint8))
    with Image.open(f) as im:
        assert im.size == (13, 9) and im.mode == "RGB"
    assert read_frame_header(f, "jpg").pixel == "8-bit 3-component"
    assert (read_frame_header(f, "jpg").width, read_frame_header(f, "jpg").height) == (13, 9)
    cv2.imwrite(str(f), np.full((9, 13), 100, np.uint8))
    assert read_frame_header(f, "jpg").pixel == "8-bit 1-component"
    f.write_bytes(f.read_bytes()[:-5])
    with pytest.raises(FrameHeaderError, match="truncated: no EOI marker at the end"):
        read_frame_header(f, "jpg")
    n = tmp_path / "d.npy"
    np.save(n, np.ones((9, 13), np.float16))
    full = n.stat().st_size
    header = read_frame_header(n, "npy_f16")
    assert (header.width, header.height, header.pixel) == (13, 9, "float16")
    assert full == 128 + 9 * 13 * 2  # numpy pads the version 1.0 header to 128 bytes
    n.write_bytes(n.read_bytes()[:-1])
    with pytest.raises(FrameHeaderError, match=rf"truncated: {full - 1} bytes.*needs {full}"):
        read_frame_header(n, "npy_f16")
    np.save(n, np.ones((2, 9, 13), np.float16))
    with pytest.raises(FrameHeaderError, match=r"3-D array \(2, 9, 13\), expected \(H, W\)"):
        read_frame_header(n, "npy_f16")


# ------------------------------------------------------ validate and inspect
def _break_frame(rec: Path, fault: str) -> tuple[Path, str]:
    """Damage frame 2 (frame 0 is always decoded, so only the header check can catch these);
    returns the damaged file and the problem the default validation must report."""
    rgb, depth = rec / "frames" / "rgb" / "000002.png", rec / "frames" / "depth" / "000002.png"
    if fault == "truncated":
        rgb.write_bytes(rgb.read_bytes()[:-40])
        return (
            rgb,
            "frame 2: rgb file frames/rgb/000002.png unreadable (not a complete png file: truncated",
        )
    if fault == "scrambled":
        rgb.write_bytes(_shuffled(rgb.read_bytes(), 8, rgb.stat().st_size))
        return (
            rgb,
            "frame 2: rgb file frames/rgb/000002.png unreadable (not a complete png file: no IHDR chunk",
        )
    if fault == "wrong size":
        cv2.imwrite(str(rgb), np.zeros((HEIGHT + 1, WIDTH, 3), np.uint8))
        return (
            rgb,
            f"frame 2: rgb file frames/rgb/000002.png is {WIDTH}x{HEIGHT + 1}, calibration camera is {WIDTH}x{HEIGHT}",
        )
    cv2.imwrite(str(depth), np.full((HEIGHT, WIDTH), 7, np.uint8))
    return depth, (
        "frame 2: depth file frames/depth/000002.png holds 8-bit grey pixels, recording.json "
        "frames.depth.format 'png16_mm' needs 16-bit grey"
    )  # fmt: skip


@pytest.mark.parametrize("fault", ["truncated", "scrambled", "wrong size", "8-bit depth"])
def test_broken_frames_fail_validate_and_inspect_by_default(tmp_path: Path, capsys, fault: str):
    rec = make_recording(tmp_path / "recs")
    f, expected = _break_frame(rec, fault)
    # an independent decoder agrees that the file is not what recording.json declares
    img = cv2.imread(str(f), cv2.IMREAD_UNCHANGED)
    declared = (HEIGHT, WIDTH, 3) if "rgb" in f.parts else (HEIGHT, WIDTH)
    dtype = np.uint8 if "rgb" in f.parts else np.uint16
    assert img is None or img.shape != declared or img.dtype != dtype
    for decode in (False, True):
        problems = validate_recording(rec, decode_frames=decode, raise_on_error=False)
        assert len(problems) == 1 and expected in problems[0], (decode, problems)
    assert main(["validate", str(rec)]) == 1
    out = capsys.readouterr().out
    assert f"INVALID {rec}" in out and expected in out and "0 valid, 1 invalid" in out
    assert main(["inspect", str(rec)]) == 1
    assert f"PROBLEM: recording 'r0000': 1 missing or unreadable frame file(s): {expected}" in (
        capsys.readouterr().out
    )


def test_damage_inside_image_data_needs_decode_frames(tmp_path: Path, capsys):
    """Shuffled compressed data with the chunk structure intact: the documented limit of the
    header check; ``--decode-frames`` finds it."""
    rec = make_recording(tmp_path / "recs")
    f = rec / "frames" / "rgb" / "000003.png"
    data = f.read_bytes()
    (length,) = struct.unpack(">I", data[33:37])
    assert data[37:41] == b"IDAT"
    f.write_bytes(_shuffled(data, 41, 41 + length))
    assert cv2.imread(str(f), cv2.IMREAD_UNCHANGED) is None
    assert main(["validate", str(rec)]) == 0
    assert main(["validate", str(rec), "--decode-frames"]) == 1
    assert "frame 3: recording 'r0000': rgb file" in capsys.readouterr().out


def test_jpeg_and_npy_recordings_truncated(tmp_path: Path):
    rec = make_recording(tmp_path, rgb_format="jpg", depth_format="npy_f16")
    assert validate_recording(rec, decode_frames=False) == []
    jpg, npy = rec / "frames" / "rgb" / "000001.jpg", rec / "frames" / "depth" / "000002.npy"
    jpg.write_bytes(jpg.read_bytes()[:-100])
    full = npy.stat().st_size
    npy.write_bytes(npy.read_bytes()[:-2])
    (problem,) = validate_recording(rec, decode_frames=False, raise_on_error=False)
    assert "2 missing or unreadable frame file(s)" in problem
    assert "frame 1: rgb file frames/rgb/000001.jpg unreadable (not a complete jpg file: truncated: no EOI" in problem  # fmt: skip
    assert f"frame 2: depth file frames/depth/000002.npy unreadable (not a complete npy_f16 file: truncated: {full - 2} bytes" in problem  # fmt: skip
