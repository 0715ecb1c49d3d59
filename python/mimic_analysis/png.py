"""A PNG file's header, read without decoding the image: checking hundreds of
frames (size, bit depth, colour type, a complete file) takes milliseconds."""

import os
import struct
from typing import NamedTuple, Tuple

SIGNATURE = b"\x89PNG\r\n\x1a\n"
IEND = b"\x00\x00\x00\x00IEND\xaeB`\x82"  # the last chunk of every complete file
# cv::imwrite: 3-channel BGR -> PNG colour type 2 (RGB), 1 channel -> 0 (grey).
COLOR_TYPE_RGB, COLOR_TYPE_GREY = 2, 0


class PngError(ValueError):
    """Not a complete PNG file. str(error) is one line: FILE: what."""


class PngInfo(NamedTuple):
    width: int
    height: int
    bit_depth: int
    color_type: int


def png_info(path: str) -> PngInfo:
    """The IHDR chunk's figures. Raises PngError unless the file starts with the
    PNG signature and IHDR and ends with IEND (so a truncated write shows), or
    OSError."""
    with open(path, "rb") as stream:
        head = stream.read(26)
        stream.seek(0, os.SEEK_END)
        if stream.tell() >= len(IEND):
            stream.seek(-len(IEND), os.SEEK_END)
        tail = stream.read()
    if len(head) < 26 or head[:8] != SIGNATURE or head[12:16] != b"IHDR":
        raise PngError(f"{path}: not a PNG file (no signature and IHDR chunk)")
    if tail != IEND:
        raise PngError(f"{path}: truncated PNG (does not end with an IEND chunk)")
    return PngInfo(*struct.unpack(">IIBB", head[16:26]))


def png_size(path: str) -> Tuple[int, int]:
    """(width, height) of a complete PNG file; raises as png_info does."""
    info = png_info(path)
    return info.width, info.height
