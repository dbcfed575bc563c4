"""Procedural surface textures evaluated at ray hit points (vectorised numpy, no per-pixel loops).

Every material of :mod:`anavi.semantics.materials` has an appearance: an albedo, an accent colour (grout,
mortar, joints, stripes), a pattern, a period ``scale_m`` and a contrast.  The pattern is evaluated from
two tangent coordinates of the 3D hit point chosen from the face's dominant normal axis:

* horizontal faces (floors, ceilings, table tops): ``a = x``, ``b = y`` (planks run along x);
* vertical faces facing x: ``a = y``, ``b = z``; facing y: ``a = x``, ``b = z`` (``b`` is always up on
  walls, so bricks and tiles have horizontal courses).

Thin features (grout, mortar and plank joints) are box-filtered over the pixel footprint, and patterns
finer than a pixel fade to their mean colour, so distant surfaces do not shimmer (and compress well).
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from anavi.semantics.materials import MATERIAL_NAMES, appearance

PATTERNS: tuple[str, ...] = ("smooth", "noise", "speckle", "weave", "planks", "grain", "tiles", "bricks",
                             "dots", "stripes", "brushed")
_JOINT_M = 0.005  # half width of grout / mortar / plank joints, m


@dataclass(frozen=True)
class MaterialTable:
    """Appearance of every material as arrays indexed by material id (M = number of materials).

    Attributes
    ----------
    albedo : (M, 3) float32 linear RGB in [0, 1]
    accent : (M, 3) float32 linear RGB in [0, 1]
    pattern : (M,) int16 index into :data:`PATTERNS`
    scale_m : (M,) float32 texture period, m
    contrast : (M,) float32 in [0, 1]
    """

    albedo: np.ndarray
    accent: np.ndarray
    pattern: np.ndarray
    scale_m: np.ndarray
    contrast: np.ndarray

    @property
    def albedo_t(self) -> np.ndarray:
        """(3, M) albedo, channel-first."""
        return self._albedo_t

    @property
    def accent_t(self) -> np.ndarray:
        """(3, M) accent, channel-first."""
        return self._accent_t

    def __post_init__(self) -> None:
        object.__setattr__(self, "_albedo_t", np.ascontiguousarray(self.albedo.T))
        object.__setattr__(self, "_accent_t", np.ascontiguousarray(self.accent.T))


@lru_cache(maxsize=1)
def material_table() -> MaterialTable:
    """The :class:`MaterialTable` of the material database (cached)."""
    apps = [appearance(n) for n in MATERIAL_NAMES]
    unknown = sorted({a.pattern for a in apps} - set(PATTERNS))
    if unknown:
        raise ValueError(f"materials.json: unknown appearance pattern(s) {unknown}; expected one of {PATTERNS}")
    return MaterialTable(
        albedo=np.array([a.albedo for a in apps], dtype=np.float32),
        accent=np.array([a.accent for a in apps], dtype=np.float32),
        pattern=np.array([PATTERNS.index(a.pattern) for a in apps], dtype=np.int16),
        scale_m=np.array([max(a.scale_m, 1e-3) for a in apps], dtype=np.float32),
        contrast=np.array([a.contrast for a in apps], dtype=np.float32),
    )


def dominant_axis(normals: np.ndarray) -> np.ndarray:
    """Dominant axis of each normal (0 = x, 1 = y, 2 = z), (F,) int8 from normals (F, 3)."""
    return np.argmax(np.abs(normals), axis=1).astype(np.int8)


def tangent_coords(points: np.ndarray, dom_axis: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Texture coordinates ``(a, b)`` (m), each (N,), of points (3, N) on faces with dominant axes (N,).

    Horizontal faces (dominant z): ``(x, y)``; faces facing x: ``(y, z)``; facing y: ``(x, z)``.
    """
    x, y, z = points
    a = np.where(dom_axis == 0, y, x)
    b = np.where(dom_axis == 2, y, z)
    return a, b


def _hash(i: np.ndarray, j: np.ndarray, seed: np.ndarray | int) -> np.ndarray:
    """Deterministic hash of integer lattice coordinates to floats in [0, 1), float32."""
    h = (np.asarray(i).astype(np.int64).astype(np.uint32) * np.uint32(0x8DA6B343)) ^ \
        (np.asarray(j).astype(np.int64).astype(np.uint32) * np.uint32(0xD8163841)) ^ \
        (np.asarray(seed).astype(np.uint32) * np.uint32(0xCB1AB31F) + np.uint32(0x9E3779B9))
    h ^= h >> np.uint32(15)
    h *= np.uint32(0x2C1B3C6D)
    h ^= h >> np.uint32(12)
    h *= np.uint32(0x297A2D39)
    h ^= h >> np.uint32(15)
    return (h >> np.uint32(8)).astype(np.float32) * np.float32(1.0 / (1 << 24))


def _value_noise(a: np.ndarray, b: np.ndarray, seed: np.ndarray | int) -> np.ndarray:
    """Smooth value noise in [0, 1) with unit lattice period (bilinear + smoothstep), float32."""
    ia, ib = np.floor(a), np.floor(b)
    fa, fb = (a - ia).astype(np.float32), (b - ib).astype(np.float32)
    fa, fb = fa * fa * (3 - 2 * fa), fb * fb * (3 - 2 * fb)
    ia, ib = ia.astype(np.int64), ib.astype(np.int64)
    h00, h10 = _hash(ia, ib, seed), _hash(ia + 1, ib, seed)
    h01, h11 = _hash(ia, ib + 1, seed), _hash(ia + 1, ib + 1, seed)
    return (h00 + (h10 - h00) * fa) * (1 - fb) + (h01 + (h11 - h01) * fa) * fb


def _joint(coord_over_period: np.ndarray, period_m: np.ndarray, footprint_m: np.ndarray) -> np.ndarray:
    """Coverage in [0, 1] of the pixel by a joint line at every integer of ``coord / period``.

    The joint is ``2 * _JOINT_M`` wide; the pixel is a box of ``footprint_m`` across (1D box filter).
    """
    frac = coord_over_period - np.floor(coord_over_period)
    dist = np.minimum(frac, 1 - frac) * period_m  # m to the nearest joint centre
    half_px = 0.5 * footprint_m
    overlap = np.minimum(dist + half_px, _JOINT_M) - np.maximum(dist - half_px, -_JOINT_M)
    return np.clip(overlap / footprint_m, 0.0, 1.0).astype(np.float32)


def _detail(feature_m: np.ndarray, footprint_m: np.ndarray) -> np.ndarray:
    """Weight in [0, 1] of a pattern feature of size ``feature_m`` seen with pixels ``footprint_m`` wide."""
    return np.clip(feature_m / (2.0 * footprint_m) - 0.5, 0.0, 1.0).astype(np.float32)


def surface_albedo(points: np.ndarray, dom_axis: np.ndarray, material_id: np.ndarray,
                   footprint_m: np.ndarray, textured: bool = True) -> np.ndarray:
    """Textured albedo at surface points (channel-first arrays, for long vectorised loops).

    Parameters
    ----------
    points : (3, N) float32 hit points (x, y, z rows), m
    dom_axis : (N,) int dominant normal axis of the hit faces (see :func:`dominant_axis`)
    material_id : (N,) int index into ``MATERIAL_NAMES``
    footprint_m : (N,) float size of a pixel on the surface, m (distance / focal length / cos incidence)
    textured : bool
        False returns the plain albedo.

    Returns
    -------
    (3, N) float32 albedo in [0, 1] (display RGB rows r, g, b).
    """
    tab = material_table()
    mat = np.asarray(material_id).astype(np.intp, copy=False)
    base = np.take(tab.albedo_t, mat, axis=1)
    if not textured or len(mat) == 0:
        return base
    a_all, b_all = tangent_coords(points, dom_axis)
    pat = np.take(tab.pattern, mat)
    present = np.bincount(pat, minlength=len(PATTERNS))
    for p_idx in np.flatnonzero(present):
        name = PATTERNS[p_idx]
        if name == "smooth":
            continue
        whole = present[p_idx] == len(mat)
        sel = slice(None) if whole else np.flatnonzero(pat == p_idx)
        m = mat[sel]
        a, b, fp = a_all[sel], b_all[sel], np.maximum(footprint_m[sel], np.float32(1e-4))
        s, c = np.take(tab.scale_m, m), np.take(tab.contrast, m)
        tone, mix = _PATTERN_FUNCS[name](a, b, s, c, fp, m, dom_axis[sel] == 2)
        alb = base[:, sel]
        base[:, sel] = (alb + (np.take(tab.accent_t, m, axis=1) - alb) * mix) * tone
    return np.clip(base, 0.0, 1.0, out=base)


# Each pattern returns (tone multiplier (n,), accent mix weight in [0, 1] (n,)).
def _p_noise(a, b, s, c, fp, m, horiz):
    n = _value_noise(a / s, b / s, m)
    return 1 + 0.6 * c * (2 * n - 1) * _detail(s, fp), np.zeros_like(n)


def _p_speckle(a, b, s, c, fp, m, horiz):
    h = _hash(np.floor(a / s), np.floor(b / s), m + 7)
    w = _detail(s, fp)
    mix = (h > 0.75).astype(np.float32) * w
    return 1 + 0.5 * c * (h - 0.5) * w, mix * np.minimum(1.0, 2 * c) + 0.25 * c * (1 - w)


def _p_weave(a, b, s, c, fp, m, horiz):
    w = _detail(s, fp)
    t = np.sin(np.float32(2 * np.pi) * a / s) * np.sin(np.float32(2 * np.pi) * b / s)
    low = _value_noise(a / (20 * s), b / (20 * s), m) - 0.5  # large soft variations stay visible
    return 1 + c * (0.5 * t * w + 0.6 * low), np.zeros_like(t)


def _p_planks(a, b, s, c, fp, m, horiz):
    row = np.floor(b / s)
    length = 8.0 * s
    off = _hash(row, 0, m) * length
    u = (a + off) / length
    col = np.floor(u)
    tone = 1 + 1.2 * c * (_hash(col, row, m) - 0.5)
    grain = np.sin(np.float32(2 * np.pi) * (b / s * 4 + _hash(col, row, m + 1) * 6 + 0.4 * np.sin(a * 1.3)))
    tone = tone * (1 + 0.25 * c * grain * _detail(s / 4, fp))
    mix = np.maximum(_joint(b / s, s, fp), _joint(u, length, fp))
    return tone, mix


def _p_grain(a, b, s, c, fp, m, horiz):
    across = np.where(horiz, b, a)
    along = np.where(horiz, a, b)
    t = np.sin(np.float32(2 * np.pi) * (across / s + 0.35 * np.sin(along / (3 * s))))
    w = _detail(s / 2, fp)
    return 1 + c * (0.5 * t * w), (0.5 + 0.5 * t) * w * 0.5


def _p_tiles(a, b, s, c, fp, m, horiz):
    ia, ib = np.floor(a / s), np.floor(b / s)
    tone = 1 + 0.3 * c * (_hash(ia, ib, m) - 0.5)
    mix = np.maximum(_joint(a / s, s, fp), _joint(b / s, s, fp)) * np.minimum(1.0, 2.5 * c)
    return tone, mix


def _p_bricks(a, b, s, c, fp, m, horiz):
    h = s * 0.3
    row = np.floor(b / h)
    u = a / s + 0.5 * (row - 2 * np.floor(row / 2))
    tone = 1 + 1.2 * c * (_hash(np.floor(u), row, m) - 0.5)
    mix = np.maximum(_joint(b / h, h, fp), _joint(u, s, fp))
    return tone, mix


def _p_dots(a, b, s, c, fp, m, horiz):
    grid = np.maximum(_joint(a / s, s, fp), _joint(b / s, s, fp))
    fine = s / 12
    da = a / fine - np.floor(a / fine) - 0.5
    db = b / fine - np.floor(b / fine) - 0.5
    dots = (da * da + db * db < 0.06).astype(np.float32) * _detail(fine, fp)
    return np.ones_like(a, dtype=np.float32), np.maximum(grid, c * dots + 0.15 * c * (1 - _detail(fine, fp)))


def _p_stripes(a, b, s, c, fp, m, horiz):
    idx = np.floor(a / s)
    h1, h2 = _hash(idx, 0, m), _hash(idx, 1, m)
    w = _detail(s, fp)
    return 1 + c * (h2 - 0.5) * w, h1 * w + 0.5 * (1 - w)


def _p_brushed(a, b, s, c, fp, m, horiz):
    h = _value_noise(a / (50 * s), b / s * 0.2, m)
    return 1 + c * (2 * h - 1), np.zeros_like(h)


_PATTERN_FUNCS = {
    "noise": _p_noise, "speckle": _p_speckle, "weave": _p_weave, "planks": _p_planks, "grain": _p_grain,
    "tiles": _p_tiles, "bricks": _p_bricks, "dots": _p_dots, "stripes": _p_stripes, "brushed": _p_brushed,
}
