"""Encoded images read from their headers alone: which format (jpeg, png) and whether one may be decoded.

What the decoders and the bag import check before OpenCV allocates any pixels: an image
whose header declares more than MAX_IMAGE_PIXELS or MAX_IMAGE_BYTES is refused.
"""

from __future__ import annotations

import struct

from paperviz.log.limits import MAX_IMAGE_BYTES, MAX_IMAGE_PIXELS, size_text


def image_format(data: bytes) -> str | None:
    """"jpeg" or "png" by the data's signature, None for anything else."""
    if data.startswith(b"\xff\xd8\xff"):
        return "jpeg"
    if data.startswith(b"\x89PNG\r\n\x1a\n"):
        return "png"
    return None


_PNG_CHANNELS = {0: 1, 2: 3, 3: 4, 4: 2, 6: 4}  # by colour type (a palette decodes to up to 4)


def _declared_size(data: bytes, fmt: str) -> tuple[int, int, int] | None:
    """(width, height, bytes per pixel decoded) the image's header declares, None when no
    header says."""
    if fmt == "png":
        if len(data) >= 26 and data[12:16] == b"IHDR":
            width, height, depth, colour = struct.unpack(">IIBB", data[16:26])
            return width, height, _PNG_CHANNELS.get(colour, 4) * (2 if depth == 16 else 1)
        return None
    pos = 2
    while pos + 4 <= len(data):  # JPEG segments: FF marker, then a big-endian length (itself included)
        if data[pos] != 0xFF:
            return None
        marker = data[pos + 1]
        if marker == 0xFF:  # fill byte
            pos += 1
            continue
        if marker in (0x01, *range(0xD0, 0xD8)):  # standalone markers
            pos += 2
            continue
        (length,) = struct.unpack(">H", data[pos + 2:pos + 4])
        if 0xC0 <= marker <= 0xCF and marker not in (0xC4, 0xC8, 0xCC):  # a start of frame
            if pos + 10 > len(data):
                return None
            height, width, components = struct.unpack(">HHB", data[pos + 5:pos + 10])
            return width, height, max(components, 3)  # counted as at least 3 channels (OpenCV gives 1 or 3)
        if marker == 0xDA or length < 2:  # the scan starts (no frame header before it) or garbage
            return None
        pos += 2 + length
    return None


def image_problem(data: bytes, fmt: str | None = None) -> str | None:
    """Why these encoded bytes may not be decoded (not a jpeg or png, not the format given,
    no readable header, or a header declaring an empty image or one beyond MAX_IMAGE_PIXELS
    or MAX_IMAGE_BYTES), read from the header alone; None when they may."""
    sniffed = image_format(data)
    if sniffed is None:
        return f"its {len(data)} bytes of data are not a jpeg or png image"
    if fmt is not None and sniffed != fmt:
        return f"its format says {fmt} but the data is a {sniffed} image"
    size = _declared_size(data, sniffed)
    if size is None:
        return f"its {sniffed} data has no readable image header"
    width, height, per_pixel = size
    if width == 0 or height == 0 or width * height > MAX_IMAGE_PIXELS or width * height * per_pixel > MAX_IMAGE_BYTES:
        return (f"its {sniffed} header declares a {width}×{height} image ({size_text(width * height * per_pixel)} "
                f"decoded), which is refused (empty, or beyond the limit of {MAX_IMAGE_PIXELS} pixels "
                f"(MAX_IMAGE_PIXELS) or {size_text(MAX_IMAGE_BYTES)} (MAX_IMAGE_BYTES))")
    return None
