"""A rendered panorama and its bytes: :class:`Panorama`, :class:`RenderError` and the ``views`` row encoding.

:func:`encode_panorama` turns a :class:`Panorama` into the byte columns of a ``views`` row (PNG RGB,
float16 depth, int16 material and category ids, the camera pose); :func:`decode_panorama` is its inverse.
Only numpy and Pillow: code that decodes panoramas does not pull in the renderer (trimesh, Embree).
"""

from __future__ import annotations

import io
from dataclasses import dataclass

import numpy as np
from PIL import Image

from anavi.png import encode_png

__all__ = ["Panorama", "RenderError", "decode_panorama", "encode_panorama"]


class RenderError(ValueError):
    """A render that cannot be made: bad camera position, bad mesh, bad image size or bad bytes."""


@dataclass
class Panorama:
    """One rendered panorama.

    Attributes
    ----------
    rgb : (H, 4W, 3) uint8 sRGB image
    depth_m : (H, 4W) float32 distance along the ray to the first hit, m (``inf``: no hit)
    material_id : (H, 4W) int16 index into ``MATERIAL_NAMES`` of the face hit (-1: no hit)
    category_id : (H, 4W) int16 index into ``MPCAT40`` of the face hit (-1: no hit)
    camera_xyz : (3,) float64 camera position, m (after any randomised height jitter)
    pitch_deg : float camera pitch, degrees (0 unless randomised)
    """

    rgb: np.ndarray
    depth_m: np.ndarray
    material_id: np.ndarray
    category_id: np.ndarray
    camera_xyz: np.ndarray
    pitch_deg: float = 0.0

    _FIELDS = ("rgb", "depth_m", "material_id", "category_id", "camera_xyz", "pitch_deg")

    def __getitem__(self, key: str):
        """Mapping-style access to the fields (``p["rgb"]`` is ``p.rgb``)."""
        if key not in self._FIELDS:
            raise KeyError(key)
        return getattr(self, key)

    @property
    def height_px(self) -> int:
        return int(self.rgb.shape[0])

    @property
    def width_px(self) -> int:
        """Panorama width (4 x view width), px."""
        return int(self.rgb.shape[1])


# ---------------------------------------------------------------------- bytes
def encode_panorama(p: Panorama, png_compress_level: int) -> dict:
    """The byte columns of a ``views`` row (see ``anavi.schemas.VIEWS``).

    Parameters
    ----------
    p : Panorama
    png_compress_level : int, 0..9 (zlib level of the PNG)

    Returns
    -------
    dict with ``rgb_png`` (PNG bytes of the (H, 4W, 3) image), ``depth_f16`` ((H, 4W) float16
    little-endian, m; inf: no hit), ``material_ids_i16`` and ``category_ids_i16`` ((H, 4W) int16
    little-endian; -1: no hit), ``height_px`` (H), ``width_px`` (4W), and the camera pose
    ``camera_x``, ``camera_y``, ``camera_z`` (m) and ``pitch_deg``.
    """
    if not 0 <= int(png_compress_level) <= 9:
        raise RenderError(f"encode_panorama: png_compress_level must be 0..9, got {png_compress_level}")
    rgb = np.ascontiguousarray(p.rgb, dtype=np.uint8)
    if rgb.ndim != 3 or rgb.shape[2] != 3:
        raise RenderError(f"encode_panorama: rgb must be (H, W, 3) uint8, got shape {rgb.shape}")
    H, W = rgb.shape[:2]
    for name in ("depth_m", "material_id", "category_id"):
        if np.shape(getattr(p, name)) != (H, W):
            raise RenderError(f"encode_panorama: {name} shape {np.shape(getattr(p, name))} != {(H, W)}")
    png = encode_png(rgb, int(png_compress_level))
    cam = np.asarray(p.camera_xyz, dtype=np.float64).reshape(3)
    return {
        "camera_x": float(cam[0]),
        "camera_y": float(cam[1]),
        "camera_z": float(cam[2]),
        "pitch_deg": float(p.pitch_deg),
        "height_px": int(H),
        "width_px": int(W),
        "rgb_png": png,
        "depth_f16": np.asarray(p.depth_m).astype("<f2").tobytes(),
        "material_ids_i16": np.asarray(p.material_id).astype("<i2").tobytes(),
        "category_ids_i16": np.asarray(p.category_id).astype("<i2").tobytes(),
    }


def decode_panorama(row: dict) -> Panorama:
    """Inverse of :func:`encode_panorama`: arrays from a ``views`` row.

    Parameters
    ----------
    row : mapping with ``height_px``, ``width_px`` (panorama width, 4W), ``rgb_png``, ``depth_f16``,
        ``material_ids_i16``, ``category_ids_i16`` and optionally ``camera_x/y/z`` and ``pitch_deg``.

    Returns
    -------
    Panorama with rgb (H, 4W, 3) uint8, depth_m float32 (m), material_id and category_id int16
    (camera NaN when the row has no camera columns).

    Raises
    ------
    RenderError
        Naming the field that is missing, undecodable or of the wrong size.
    """
    for key in ("height_px", "width_px", "rgb_png", "depth_f16", "material_ids_i16", "category_ids_i16"):
        if key not in row:
            raise RenderError(f"decode_panorama: field {key!r} missing")
    try:
        H, W = int(row["height_px"]), int(row["width_px"])
    except (TypeError, ValueError):
        raise RenderError("decode_panorama: fields 'height_px'/'width_px' must be integers") from None
    if H <= 0 or W <= 0:
        raise RenderError(f"decode_panorama: fields 'height_px'/'width_px' must be positive, got {H}x{W}")
    try:
        with Image.open(io.BytesIO(bytes(row["rgb_png"]))) as img:
            img.load()
            rgb = np.asarray(img.convert("RGB") if img.mode != "RGB" else img, dtype=np.uint8)
    except Exception as err:  # noqa: BLE001 -- Pillow raises many types on corrupt data
        raise RenderError(f"decode_panorama: field 'rgb_png' is not a readable PNG ({type(err).__name__})") from None
    if rgb.shape != (H, W, 3):
        raise RenderError(f"decode_panorama: field 'rgb_png' is {rgb.shape[1]}x{rgb.shape[0]}, expected {W}x{H}")

    def arr(key: str, dtype: str) -> np.ndarray:
        raw = bytes(row[key])
        if len(raw) != H * W * 2:
            raise RenderError(f"decode_panorama: field {key!r} has {len(raw)} bytes, expected {H * W * 2} "
                              f"for {H}x{W}")
        return np.frombuffer(raw, dtype=dtype).reshape(H, W)

    depth = arr("depth_f16", "<f2").astype(np.float32)
    mat = arr("material_ids_i16", "<i2").astype(np.int16)
    cat = arr("category_ids_i16", "<i2").astype(np.int16)
    cam = np.array([row.get("camera_x", np.nan), row.get("camera_y", np.nan), row.get("camera_z", np.nan)],
                   dtype=np.float64)
    return Panorama(rgb=rgb, depth_m=depth, material_id=mat, category_id=cat, camera_xyz=cam,
                    pitch_deg=float(row.get("pitch_deg", 0.0)))
