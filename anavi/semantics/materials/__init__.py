"""The material database: acoustic coefficients, visual appearance and per-category candidates.

The data lives in ``materials.json`` beside this module (one entry per material, every value with its
published source or marked as assumed).  Bands are octave bands at 125, 250, 500, 1000, 2000 and
4000 Hz.  The order of ``materials`` in the file is part of the dataset contract: meshes store a
face's material as its index in :data:`MATERIAL_NAMES`, so new materials are appended, never inserted.

A scene can also carry its own *surface materials* (:class:`SurfaceMaterial`): a database material
named by a mapping file, or coefficients given inline (measured, looked up, or fitted by
``anavi materials fit``).  They travel inside the scene's mesh file; the acoustic code gives surface
``k`` the material id ``SURFACE_ID_BASE + k``.

``import_defaults.json`` holds what an imported category gets when nothing names its material (a
residential room: plastered walls and ceilings, a hard floor) and the words of group names that pick
another candidate (``carpet``, ``rug``, ``tile``, ...): :func:`import_default`, :func:`hinted_material`.
"""

from __future__ import annotations

import hashlib
import json
import math
import re
from collections.abc import Iterable
from dataclasses import dataclass
from functools import lru_cache
from importlib import resources

from anavi.semantics.categories import MPCAT40

_DB_FILE = "materials.json"
_DEFAULTS_FILE = "import_defaults.json"

#: Material id of a scene's first surface material (:class:`SurfaceMaterial`); surface ``k`` is
#: ``SURFACE_ID_BASE + k``.  Database ids stay below it.
SURFACE_ID_BASE = 1000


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


# ------------------------------------------------------------------------------- surface materials
_COEFF_KEYS = ("absorption", "scattering", "transmission")


def parse_coefficients(value, key: str, where: str, n_bands: int | None = None,
                       allow_scalar: bool = True) -> tuple[float, ...]:
    """Per-band coefficients from a YAML/JSON value: ``n_bands`` numbers in [0, 1] (or one, repeated).

    Parameters
    ----------
    value : a number (when ``allow_scalar``) or a list of ``n_bands`` numbers
    key : the field's name (``absorption``, ``scattering``, ``transmission``), for messages
    where : what holds the value (``"room.yaml: names.Panel"``), for messages
    n_bands : bands expected (default: the database's 6, 125-4000 Hz)

    Returns
    -------
    (n_bands,) tuple of float in [0, 1]

    Raises
    ------
    MaterialError
        One line naming ``where`` and ``key``: a wrong count, a non-number, NaN or a value outside [0, 1].
    """
    n = len(BANDS_HZ) if n_bands is None else n_bands
    bands = "-".join(f"{b:g}" for b in (BANDS_HZ[0], BANDS_HZ[-1])) + " Hz"
    if isinstance(value, bool):
        raise MaterialError(f"{where}.{key}: expected numbers, got {value!r}")
    if isinstance(value, (int, float)):
        if not allow_scalar:
            raise MaterialError(f"{where}.{key}: needs {n} values (one per octave {bands}), got one number")
        vals = [value] * n
    elif isinstance(value, (list, tuple)):
        vals = list(value)
        if len(vals) != n:
            one = " (or one value for every band)" if allow_scalar else ""
            raise MaterialError(f"{where}.{key}: needs {n} values (one per octave {bands}){one}, got {len(vals)}")
    else:
        raise MaterialError(f"{where}.{key}: expected a list of {n} numbers, got {type(value).__name__}")
    out = []
    for i, v in enumerate(vals):
        if isinstance(v, bool) or not isinstance(v, (int, float)):
            raise MaterialError(f"{where}.{key}[{i}]: expected a number, got {v!r}")
        if not (math.isfinite(float(v)) and 0.0 <= float(v) <= 1.0):
            raise MaterialError(f"{where}.{key}[{i}] ({BANDS_HZ[i] if n == len(BANDS_HZ) else i:g} Hz) = {v} "
                                "outside [0, 1]")
        out.append(float(v))
    return tuple(out)


@dataclass(frozen=True)
class SurfaceMaterial:
    """A material that one scene states for some of its faces (from its mapping file).

    Attributes
    ----------
    name : where it was stated, e.g. ``names.Panel``, ``categories.wall``, ``ids.7`` (unique in a scene)
    base : a database material: the appearance, the nominal density/speed, and every coefficient not
        given here
    absorption, scattering, transmission : 6 values per octave 125-4000 Hz in [0, 1], or ``None``
        for the base material's
    """

    name: str
    base: str
    absorption: tuple[float, ...] | None = None
    scattering: tuple[float, ...] | None = None
    transmission: tuple[float, ...] | None = None

    def __post_init__(self) -> None:
        if not self.name or any(c in self.name for c in "\r\n"):
            raise MaterialError(f"surface material name {self.name!r} must be one non-empty line")
        material(self.base)
        for key in _COEFF_KEYS:
            vals = getattr(self, key)
            if vals is not None:
                object.__setattr__(self, key, parse_coefficients(list(vals), key, self.name, allow_scalar=False))

    @property
    def inline(self) -> bool:
        """Whether any coefficient is given here (not only a database material)."""
        return any(getattr(self, k) is not None for k in _COEFF_KEYS)

    def coefficients(self) -> dict[str, tuple[float, ...]]:
        """``{absorption, scattering, transmission}``: the given values, else the base material's."""
        base = material(self.base)
        return {k: getattr(self, k) if getattr(self, k) is not None else getattr(base, k) for k in _COEFF_KEYS}

    def describe(self) -> str:
        """``plaster`` or ``inline (absorption; base plaster)``, for reports."""
        given = [k for k in _COEFF_KEYS if getattr(self, k) is not None]
        return f"inline ({', '.join(given)}; base {self.base})" if given else self.base

    def to_dict(self) -> dict:
        """JSON-able dict (``None`` fields left out); :meth:`from_dict` reads it back."""
        out: dict = {"name": self.name, "base": self.base}
        for k in _COEFF_KEYS:
            if getattr(self, k) is not None:
                out[k] = [float(v) for v in getattr(self, k)]
        return out

    @classmethod
    def from_dict(cls, d: dict) -> SurfaceMaterial:
        """The inverse of :meth:`to_dict`; :class:`MaterialError` on a malformed entry."""
        if not isinstance(d, dict) or "name" not in d or "base" not in d:
            raise MaterialError(f"surface material entry {d!r} needs 'name' and 'base'")
        extra = sorted(set(d) - {"name", "base", *_COEFF_KEYS})
        if extra:
            raise MaterialError(f"surface material {d.get('name')!r}: unknown key {extra[0]!r}")
        return cls(str(d["name"]), str(d["base"]), *(d.get(k) for k in _COEFF_KEYS))


# ------------------------------------------------------------------------------- import defaults
@lru_cache(maxsize=1)
def _defaults_raw() -> dict:
    return json.loads(resources.files(__name__).joinpath(_DEFAULTS_FILE).read_text())


def import_defaults() -> dict[str, str]:
    """``{category: material}`` of ``import_defaults.json`` (categories not listed: first candidate)."""
    return dict(_defaults_raw()["defaults"])


def import_default(category: str) -> str:
    """The material an imported face of ``category`` gets when its mapping names none.

    The residential table of ``import_defaults.json`` (walls and ceilings ``plaster``, floors
    ``wood_floor``, ...), else the category's first candidate.  :class:`MaterialError` for a
    category without candidates.
    """
    cands = candidates(category)
    return _defaults_raw()["defaults"].get(category, cands[0])


def name_tokens(name: str) -> list[str]:
    """Lower-case words of a name: split at non-letters and at camelCase (``FloorCarpet_01`` ->
    ``floor``, ``carpet``)."""
    spaced = re.sub(r"([a-z])([A-Z])", r"\1 \2", str(name))
    return [t for t in re.split(r"[^A-Za-z]+", spaced.lower()) if t]


def hinted_material(category: str, names: Iterable[str]) -> str | None:
    """A candidate of ``category`` that a group's names ask for, or ``None``.

    A name asks for a material when its words contain the material's name (``wood_floor`` as the
    words ``wood floor``) or one of the aliases of ``import_defaults.json`` (``rug`` -> carpet,
    ``tile`` -> ceramic_tile on a floor, acoustic_tile on a ceiling).  Only candidates of the category
    count, so a wall called ``carpet_wall`` stays a wall material.  The first name that asks wins.
    """
    try:
        cands = candidates(category)
    except MaterialError:
        return None
    aliases = _defaults_raw()["aliases"]
    for name in names:
        words = name_tokens(name)
        joined = " " + " ".join(words) + " "
        for cand in cands:
            if " " + " ".join(cand.split("_")) + " " in joined:
                return cand
        for w in words:
            for target in aliases.get(w, ()):
                if target in cands:
                    return target
    return None

