"""The material database: acoustic coefficients, visual appearance and per-category candidates.

The data lives in ``materials.json`` beside this module (one entry per material, every value with its
published source or marked as assumed).  Bands are octave bands at 125, 250, 500, 1000, 2000 and
4000 Hz.  The order of ``materials`` in the file is part of the dataset contract: meshes store a
face's material as its index in :data:`MATERIAL_NAMES`, so new materials are appended, never inserted.
"""

from __future__ import annotations

import hashlib
import json
from dataclasses import dataclass
from functools import lru_cache
from importlib import resources

from anavi.scenes.categories import MPCAT40

_DB_FILE = "materials.json"


class MaterialError(ValueError):
    """An unknown material or category, or a coefficient outside its valid range."""


@dataclass(frozen=True)
class Appearance:
    """How a material looks: base colour and a procedural texture.

    Attributes
    ----------
    albedo : (3,) linear RGB in [0, 1]
    pattern : one of smooth, noise, speckle, weave, planks, grain, tiles, bricks, dots, stripes, brushed
    scale_m : texture period, m
    contrast : relative amplitude of the texture in [0, 1]
    accent : (3,) secondary colour (grout, joints, stripes)
    """

    albedo: tuple[float, float, float]
    pattern: str
    scale_m: float
    contrast: float
    accent: tuple[float, float, float]

    @property
    def albedo_rgb8(self) -> tuple[int, int, int]:
        """Albedo as 8-bit sRGB-ish integers (for mesh face colours and previews)."""
        return tuple(int(round(255 * c)) for c in self.albedo)  # type: ignore[return-value]


@dataclass(frozen=True)
class Material:
    """One material: per-band acoustic coefficients (6 bands, dimensionless, in [0, 1])."""

    name: str
    absorption: tuple[float, ...]
    scattering: tuple[float, ...]
    transmission: tuple[float, ...]
    density_kg_m3: float
    speed_m_s: float
    absorption_source: str
    scattering_source: str
    transmission_source: str
    appearance: Appearance


@lru_cache(maxsize=1)
def _raw() -> dict:
    return json.loads(resources.files(__name__).joinpath(_DB_FILE).read_text())


def _parse_material(entry: dict, n_bands: int) -> Material:
    name = entry["name"]
    values = {}
    for key in ("absorption", "scattering", "transmission"):
        vals = tuple(float(v) for v in entry[key])
        if len(vals) != n_bands:
            raise MaterialError(f"{_DB_FILE}: material {name!r}: {key} needs {n_bands} bands, has {len(vals)}")
        bad = [v for v in vals if not 0.0 <= v <= 1.0]
        if bad:
            raise MaterialError(f"{_DB_FILE}: material {name!r}: {key} value {bad[0]} outside [0, 1]")
        values[key] = vals
    app = entry["appearance"]
    return Material(
        name=name,
        density_kg_m3=float(entry["density_kg_m3"]),
        speed_m_s=float(entry["speed_m_s"]),
        absorption_source=entry["absorption_source"],
        scattering_source=entry["scattering_source"],
        transmission_source=entry["transmission_source"],
        appearance=Appearance(
            albedo=tuple(app["albedo"]), pattern=app["pattern"], scale_m=float(app["scale_m"]),
            contrast=float(app["contrast"]), accent=tuple(app["accent"]),
        ),
        **values,
    )


@lru_cache(maxsize=1)
def materials() -> dict[str, Material]:
    """All materials by name, in database order."""
    raw = _raw()
    n_bands = len(raw["bands_hz"])
    return {m["name"]: _parse_material(m, n_bands) for m in raw["materials"]}


BANDS_HZ: tuple[float, ...] = tuple(float(f) for f in _raw()["bands_hz"])
MATERIAL_NAMES: tuple[str, ...] = tuple(m["name"] for m in _raw()["materials"])
MATERIAL_ID: dict[str, int] = {n: i for i, n in enumerate(MATERIAL_NAMES)}
DEFAULT_MATERIAL: str = _raw()["default_material"]


def material(name: str) -> Material:
    """The material called ``name``; :class:`MaterialError` listing the known names otherwise."""
    try:
        return materials()[name]
    except KeyError:
        raise MaterialError(f"unknown material {name!r}; known: {', '.join(MATERIAL_NAMES)}") from None


def material_id(name: str) -> int:
    """Index of a material in :data:`MATERIAL_NAMES` (what meshes store per face)."""
    material(name)
    return MATERIAL_ID[name]


def appearance(name: str) -> Appearance:
    """Visual appearance of a material."""
    return material(name).appearance


def candidates(category: str) -> tuple[str, ...]:
    """Candidate materials of a Matterport3D category, first is the most typical."""
    cats = _raw()["categories"]
    if category not in cats:
        if category in MPCAT40:
            raise MaterialError(f"{_DB_FILE}: category {category!r} has no candidate materials")
        raise MaterialError(f"unknown category {category!r}; expected one of mpcat40: {', '.join(MPCAT40)}")
    return tuple(cats[category])


def database_hash() -> str:
    """SHA-256 (hex, 16 chars) of the database file: a cache key for everything acoustic."""
    data = resources.files(__name__).joinpath(_DB_FILE).read_bytes()
    return hashlib.sha256(data).hexdigest()[:16]
