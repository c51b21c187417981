"""Cheap structural checks of frame files: what an image holds, read from its header alone.

``read_frame_header(path, fmt)`` returns the width, height and pixel format of a frame file
without decoding it, and raises ``FrameHeaderError`` (saying what is wrong) when the file is
not a complete file of its format:

- PNG (``png``, ``png16_mm``): the signature, the IHDR chunk (its CRC included: size, bit
  depth, colour type) and an IEND chunk as the file's last 12 bytes. Catches truncation
  anywhere, bytes appended, a damaged signature or IHDR, and shuffled bytes unless the first
  33 and the last 12 survive. Not caught: damage between them that keeps the file's length
  and ends (inside the compressed IDAT data, say); the full decode (``validate
  --decode-frames``) catches it. Following the chunk chain would catch damaged chunk headers
  too, but costs 8 times as much (one read per 8 KiB chunk) for little more.
- JPEG (``jpg``): the SOI marker, the marker segments up to the frame header (SOFn: size,
  precision, components) and the EOI marker as the file's last two bytes. Damage inside the
  entropy-coded data is left to the full decode.
- NPY (``npy_f16``): the magic, the header (dtype, shape) and a file length equal to header
  plus ``height * width * itemsize`` bytes.

Each check reads two or three small pieces of the file (a PNG: the first 33 bytes and the last
12), never the pixel data.
"""

from __future__ import annotations

import os
import struct
import zlib
from dataclasses import dataclass
from pathlib import Path

import numpy as np

PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"
JPEG_SOI = b"\xff\xd8"
JPEG_EOI = b"\xff\xd9"
NPY_MAGIC = b"\x93NUMPY"
_PNG_IEND = b"\x00\x00\x00\x00IEND\xaeB`\x82"
_PNG_MIN_SIZE = 33 + 12 + 12 + 8  # signature and IHDR, an IDAT with a minimal zlib stream, IEND
_PNG_COLOUR = {0: "grey", 2: "RGB", 3: "palette", 4: "grey+alpha", 6: "RGBA"}
# SOFn markers (C4 DHT, C8 JPG and CC DAC are not frame headers)
_JPEG_SOF = {0xC0, 0xC1, 0xC2, 0xC3, 0xC5, 0xC6, 0xC7, 0xC9, 0xCA, 0xCB, 0xCD, 0xCE, 0xCF}
_JPEG_NO_LENGTH = {0x01, *range(0xD0, 0xD8)}  # TEM, RST0-7: markers without a length field

# The pixel formats a frame of each declared format may have (what ``read_rgb`` and
# ``read_depth`` accept). An 8-bit palette PNG decodes to RGB.
EXPECTED_PIXELS: dict[tuple[str, str], tuple[str, ...]] = {
    ("rgb", "png"): ("8-bit RGB", "8-bit palette"),
    ("rgb", "jpg"): ("8-bit 3-component",),
    ("depth", "png16_mm"): ("16-bit grey",),
    ("depth", "npy_f16"): ("float16",),
}


class FrameHeaderError(ValueError):
    """A frame file is not a complete file of its format; the message says why."""


@dataclass(frozen=True)
class FrameHeader:
    """What a frame file's header says it holds."""

    width: int
    height: int
    pixel: str  # "8-bit RGB", "16-bit grey", "8-bit 3-component" (JPEG), "float16" (NPY), ...


def read_frame_header(path: str | Path, fmt: str) -> FrameHeader:
    """The header of a frame file of format ``fmt`` ("png", "jpg", "png16_mm", "npy_f16").

    Raises:
        FrameHeaderError: the file is not a complete file of that format (message: why).
        OSError: the file cannot be opened.
    """
    fd = os.open(path, os.O_RDONLY)
    try:
        size = os.fstat(fd).st_size
        if fmt in ("png", "png16_mm"):
            return _png_header(fd, size)
        if fmt == "jpg":
            return _jpeg_header(fd, size)
        if fmt == "npy_f16":
            return _npy_header(fd, size)
        raise FrameHeaderError(f"unknown frame format {fmt!r}")
    finally:
        os.close(fd)


def _png_header(fd: int, size: int) -> FrameHeader:
    head = os.pread(fd, 33, 0)
    if head[:8] != PNG_SIGNATURE:
        raise FrameHeaderError("no PNG signature")
    if len(head) < 33 or head[8:16] != b"\x00\x00\x00\x0dIHDR":
        raise FrameHeaderError("no IHDR chunk after the signature")
    if zlib.crc32(head[12:29]) != struct.unpack(">I", head[29:33])[0]:
        raise FrameHeaderError("IHDR chunk damaged (CRC mismatch)")
    width, height, bit_depth, colour = struct.unpack(">IIBB", head[16:26])
    if width == 0 or height == 0:
        raise FrameHeaderError(f"IHDR size {width}x{height}")
    if size < _PNG_MIN_SIZE:
        raise FrameHeaderError(f"truncated: {size} bytes, no room for image data")
    if os.pread(fd, 12, size - 12) != _PNG_IEND:
        raise FrameHeaderError(
            f"truncated or damaged: the last 12 of its {size} bytes are not an IEND chunk"
        )
    name = _PNG_COLOUR.get(colour, f"colour type {colour}")
    return FrameHeader(width, height, f"{bit_depth}-bit {name}")


def _jpeg_header(fd: int, size: int) -> FrameHeader:
    if os.pread(fd, 2, 0) != JPEG_SOI:
        raise FrameHeaderError("no JPEG SOI marker")
    if size < 4 or os.pread(fd, 2, size - 2) != JPEG_EOI:
        raise FrameHeaderError("truncated: no EOI marker at the end")
    off = _jpeg_find_sof(fd, 2)
    sof = os.pread(fd, 6, off + 4)
    if len(sof) < 6:
        raise FrameHeaderError("truncated frame header (SOF)")
    precision, height, width, components = struct.unpack(">BHHB", sof)
    return FrameHeader(width, height, f"{precision}-bit {components}-component")


def _jpeg_find_sof(fd: int, off: int) -> int:
    """Byte offset of the first SOFn marker, following the marker segments from ``off``."""
    while True:
        head = os.pread(fd, 4, off)
        if len(head) < 2 or head[0] != 0xFF:
            raise FrameHeaderError(f"damaged: no JPEG marker at byte {off}")
        marker = head[1]
        if marker == 0xFF:  # fill byte
            off += 1
        elif marker in _JPEG_NO_LENGTH:
            off += 2
        elif marker in (0xD9, 0xDA) or len(head) < 4:
            raise FrameHeaderError("no frame header (SOF marker) before the image data")
        elif marker in _JPEG_SOF:
            return off
        else:
            (length,) = struct.unpack(">H", head[2:4])
            if length < 2:
                raise FrameHeaderError(f"damaged: marker segment at byte {off} has length {length}")
            off += 2 + length


def _npy_header(fd: int, size: int) -> FrameHeader:
    with os.fdopen(os.dup(fd), "rb") as f:
        if f.read(6) != NPY_MAGIC:
            raise FrameHeaderError("no NPY magic")
        f.seek(0)
        try:
            version = np.lib.format.read_magic(f)
            read = (
                np.lib.format.read_array_header_1_0
                if version == (1, 0)
                else np.lib.format.read_array_header_2_0
            )
            shape, _fortran, dtype = read(f)
        except (ValueError, OSError, EOFError) as e:
            raise FrameHeaderError(f"damaged NPY header: {e}") from e
        data_start = f.tell()
    if len(shape) != 2:
        raise FrameHeaderError(f"holds a {len(shape)}-D array {shape}, expected (H, W)")
    expected = data_start + shape[0] * shape[1] * dtype.itemsize
    if size != expected:
        raise FrameHeaderError(
            f"{'truncated' if size < expected else 'too long'}: {size} bytes, the header "
            f"({shape} {dtype}) needs {expected}"
        )
    return FrameHeader(int(shape[1]), int(shape[0]), str(dtype))
