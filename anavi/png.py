"""PNG files whose bytes are a function of their pixels only, on every CPU.

Pillow's wheels compress with their bundled zlib-ng, whose deflate output depends on the CPU's vector
instructions (its AVX-512 match finder picks other matches than its AVX2 one), so a picture written on an
AVX-512 Xeon has other bytes than the same pixels written on an AVX2 EPYC, and every ``dvc.lock`` hash of a
folder holding pictures moves between the two.  :func:`encode_png` writes the PNG itself: the ``Up`` filter
on every row (numpy) and Python's ``zlib`` (the system's zlib, the same library ``numpy.savez_compressed``
uses), whose output has no CPU-dependent path.  Pillow and Matplotlib still draw and decode.

Every picture a stage writes goes through :func:`encode_png` or :func:`figure_png`;
``tests/test_png.py`` checks that the stages' pictures are exactly these bytes.
"""

from __future__ import annotations

import io
import struct
import zlib

import numpy as np

#: PNG colour type per number of channels: grey, RGB, RGBA.
_COLOUR_TYPE = {1: 0, 3: 2, 4: 6}
_SIGNATURE = b"\x89PNG\r\n\x1a\n"
_FILTER_UP = 2


def _chunk(kind: bytes, payload: bytes) -> bytes:
    return struct.pack(">I", len(payload)) + kind + payload + struct.pack(">I", zlib.crc32(kind + payload))


def encode_png(img: np.ndarray, level: int = 6) -> bytes:
    """The PNG file of an 8-bit picture.

    Parameters
    ----------
    img : (H, W) grey, (H, W, 3) RGB or (H, W, 4) RGBA array of uint8
    level : zlib compression level, 0 (stored) to 9 (smallest)

    Returns
    -------
    bytes
        A PNG (8 bits per channel, no interlace, the ``Up`` filter on every row, no text chunks); the same
        pixels and level give the same bytes.

    Raises
    ------
    ValueError
        When ``img`` is not uint8 of one of those shapes, or ``level`` is outside 0..9.
    """
    a = np.asarray(img)
    if a.dtype != np.uint8 or a.ndim not in (2, 3) or (a.ndim == 3 and a.shape[2] not in _COLOUR_TYPE) \
            or a.shape[0] == 0 or a.shape[1] == 0:
        raise ValueError(f"encode_png: need a non-empty (H, W), (H, W, 3) or (H, W, 4) uint8 array, "
                         f"got {a.dtype} {a.shape}")
    if not 0 <= int(level) <= 9:
        raise ValueError(f"encode_png: level must be 0..9, got {level}")
    h, w = a.shape[:2]
    channels = 1 if a.ndim == 2 else a.shape[2]
    rows = np.ascontiguousarray(a).reshape(h, w * channels)
    raw = np.empty((h, 1 + w * channels), dtype=np.uint8)
    raw[:, 0] = _FILTER_UP
    raw[0, 1:] = rows[0]  # Up on the first row: the row above is zeros
    np.subtract(rows[1:], rows[:-1], out=raw[1:, 1:])  # modulo 256 (uint8 wraps)
    header = struct.pack(">IIBBBBB", w, h, 8, _COLOUR_TYPE[channels], 0, 0, 0)
    return (_SIGNATURE + _chunk(b"IHDR", header) + _chunk(b"IDAT", zlib.compress(raw.tobytes(), int(level)))
            + _chunk(b"IEND", b""))


def image_png(image, level: int = 6) -> bytes:
    """:func:`encode_png` of a Pillow image (modes L, RGB, RGBA; others are converted to RGB)."""
    if image.mode not in ("L", "RGB", "RGBA"):
        image = image.convert("RGB")
    return encode_png(np.asarray(image), level)


def figure_png(fig, level: int = 6, **savefig) -> bytes:
    """:func:`encode_png` of a Matplotlib figure drawn with ``fig.savefig(**savefig)`` (dpi, bbox_inches...).

    Matplotlib hands the pixels to Pillow uncompressed (deflate level 0 stores them: no CPU-dependent
    path) and they are decoded and encoded here.  Does not close the figure.
    """
    from PIL import Image

    buf = io.BytesIO()
    fig.savefig(buf, format="png", pil_kwargs={"compress_level": 0}, **savefig)
    buf.seek(0)
    with Image.open(buf) as im:
        return image_png(im, level)
