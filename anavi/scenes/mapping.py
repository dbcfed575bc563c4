"""The mapping file of a mesh import: which group or label is which category, made of which material.

A mapping file is YAML::

    names:                                   # a group name (OBJ group/material, glTF node/mesh) ->
      Walls: wall                            #   a category (its material: the import default)
      Concrete: {category: wall, material: concrete}            # a category and a database material
      Panel: {category: wall, absorption: [0.3, 0.6, 0.9, 0.9, 0.8, 0.7], scattering: 0.3}  # inline
    categories:                              # the material of every other face of a category
      ceiling: plaster                       #   a database material, or
      floor: {material: wood_floor, absorption: [0.15, 0.11, 0.10, 0.07, 0.06, 0.07]}
    default: auto                            # category of unmatched groups (auto: by face normals)
    category_names: true                     # a group called like a category ("wall.001") is one
    face_property: category_id               # PLY: the per-face property holding a label (optional)
    labels: mpcat40                          #   mpcat40 indices, or a Matterport3D category_mapping.tsv
                                             #   or .house file (path relative to this file), or raw
    ids: {7: wall, 12: {category: floor, material: carpet}}   # raw label -> entry (wins over labels)

Inline coefficients are per octave 125-4000 Hz: ``absorption`` six values in [0, 1]; ``scattering``
and ``transmission`` six values or one for every band (both optional; what is not given comes from
``material`` or, without one, the category's import default).  Everything is checked when the file is
read; a bad entry raises :class:`MeshImportError` with one line naming the file and the entry.

Matterport3D's files (``category_mapping.tsv``, ``<house>.house``) are read for their label columns
only: ``index`` -> ``raw_category`` / ``mpcat40``; ``C`` lines (category -> ``mpcat40_name``) and
``O`` lines (object -> category) of a ``.house`` file (habitat's ``*_semantic.ply`` ``object_id``).
"""

from __future__ import annotations

import csv
import re
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml

from anavi.semantics.categories import MPCAT40
from anavi.semantics.materials import (
    MaterialError,
    SurfaceMaterial,
    import_default,
    material,
    parse_coefficients,
)

__all__ = [
    "AUTO",
    "DEFAULT_KEY",
    "ImportMapping",
    "MappingEntry",
    "MeshImportError",
    "SemanticLabels",
    "category_from_name",
    "load_mapping",
]

#: The default category that classifies faces by geometry.
AUTO = "auto"
#: Key of the mapping's ``default`` in the plain ``{name: category}`` form :meth:`ImportMapping.coerce` takes.
DEFAULT_KEY = "*"
_TOP_KEYS = ("names", "categories", "default", "category_names", "face_property", "labels", "ids")
_ENTRY_KEYS = ("category", "material", "absorption", "scattering", "transmission")
_SUFFIX = re.compile(r"[\s._-]*\d+$")


class MeshImportError(ValueError):
    """A mesh file, option or mapping that cannot be imported; the one-line message names the file."""


@dataclass(frozen=True)
class MappingEntry:
    """One entry of a mapping file: a category, optionally with a database material or coefficients.

    Attributes
    ----------
    category : an mpcat40 name (``None`` only in ``categories:``, whose key is the category)
    material : a database material name, or ``None``
    absorption, scattering, transmission : 6 values per octave 125-4000 Hz in [0, 1], or ``None``
    """

    category: str | None
    material: str | None = None
    absorption: tuple[float, ...] | None = None
    scattering: tuple[float, ...] | None = None
    transmission: tuple[float, ...] | None = None

    @property
    def pinned(self) -> bool:
        """Whether the entry states a material (named or inline), not only a category."""
        return self.material is not None or any(
            getattr(self, k) is not None for k in ("absorption", "scattering", "transmission"))

    def surface(self, name: str, category: str) -> SurfaceMaterial:
        """The scene's surface material of this entry (base: ``material`` or the category's import default)."""
        return SurfaceMaterial(name, self.material or import_default(category), self.absorption,
                               self.scattering, self.transmission)


@dataclass(frozen=True)
class SemanticLabels:
    """Per-face labels of a semantic PLY: ``face_property`` holds a value per face; ``table`` maps a
    value to ``(label names, mpcat40 category or None)``; ``ids`` (the mapping's) win over it."""

    face_property: str
    kind: str  # "mpcat40", "raw", "tsv", "house"
    table: dict[int, tuple[tuple[str, ...], str | None]] = field(default_factory=dict)
    ids: dict[int, MappingEntry] = field(default_factory=dict)

    def resolve(self, value: int) -> tuple[tuple[str, ...], str | None, MappingEntry | None]:
        """(label names, category or ``None``, the ``ids`` entry or ``None``) of one face value."""
        entry = self.ids.get(int(value))
        if self.kind == "mpcat40":
            names, cat = ((MPCAT40[value],), MPCAT40[value]) if 0 <= value < len(MPCAT40) else ((), None)
        else:
            names, cat = self.table.get(int(value), ((), None))
        return names, (entry.category if entry is not None else cat), entry


@dataclass(frozen=True)
class ImportMapping:
    """A parsed mapping file (see the module docstring).

    Attributes
    ----------
    names : ``{file name: entry}``, matched case-insensitively against each group's names
    categories : ``{category: entry}``, the material of faces of that category that no name or id pins
    default : the mapping's default category (``auto`` or an mpcat40 name), ``None`` when not given
    category_names : whether an unmatched group whose name is a category (``wall``, ``Floor.001``) gets it
    semantic : the per-face labels of a semantic PLY, or ``None``
    source : the file it was read from (for messages), ``None`` for an in-memory mapping
    """

    names: dict[str, MappingEntry] = field(default_factory=dict)
    categories: dict[str, MappingEntry] = field(default_factory=dict)
    default: str | None = None
    category_names: bool = True
    semantic: SemanticLabels | None = None
    source: str | None = None

    @classmethod
    def coerce(cls, mapping: ImportMapping | Mapping[str, str] | None, where: str = "mapping") -> ImportMapping:
        """An :class:`ImportMapping` from itself, ``None`` or a plain ``{name: category}`` dict (whose
        ``"*"`` key is the default); :class:`MeshImportError` naming ``where`` and the key otherwise."""
        if mapping is None:
            return cls()
        if isinstance(mapping, ImportMapping):
            return mapping
        names, default = {}, None
        for key, cat in mapping.items():
            if key == DEFAULT_KEY:
                default = _check_default(cat, where)
                continue
            names[str(key)] = _parse_entry(cat, f"{where}: mapping key {key!r}", require_category=True)
        _check_case_clashes(names, where)
        return cls(names=names, default=default)

    def category_of(self, name: str) -> str | None:
        """The category a ``names`` key maps to (``None`` when the key is not there)."""
        entry = self.names.get(name)
        return entry.category if entry is not None else None


# ------------------------------------------------------------------------------------------ parsing
def _one_line(err: BaseException) -> str:
    text = " ".join(str(err).split())
    return f"{type(err).__name__}: {text[:200]}" if text else type(err).__name__


def _check_default(value: Any, where: str) -> str:
    if not isinstance(value, str) or (value != AUTO and value not in MPCAT40):
        raise MeshImportError(f"{where}: default: unknown category {value!r} (expected an mpcat40 name or 'auto')")
    return value


def _check_keys(value: dict, allowed: tuple[str, ...], where: str, what: str = "") -> None:
    extra = sorted(set(map(str, value)) - set(allowed))
    if extra:
        raise MeshImportError(f"{where}: unknown key {extra[0]!r}{what} (expected {', '.join(allowed)})")


def _check_category(value: Any, where: str) -> str:
    if not isinstance(value, str) or value not in MPCAT40:
        raise MeshImportError(f"{where}: unknown category {value!r} (expected an mpcat40 name)")
    return value


def _parse_entry(value: Any, where: str, require_category: bool, category: str | None = None) -> MappingEntry:
    """One entry: a string (a category; in ``categories:`` a material) or a dict of ``_ENTRY_KEYS``."""
    if isinstance(value, str):
        if require_category:
            return MappingEntry(_check_category(value, where))
        try:
            material(value)
        except MaterialError as err:
            raise MeshImportError(f"{where}: {err}") from None
        return MappingEntry(category, value)
    if not isinstance(value, dict):
        raise MeshImportError(f"{where}: expected a category or a mapping with {', '.join(_ENTRY_KEYS)}, "
                              f"got {type(value).__name__}")
    _check_keys(value, _ENTRY_KEYS, where)
    if require_category:
        if "category" not in value:
            raise MeshImportError(f"{where}: needs a 'category'")
        cat = _check_category(value["category"], f"{where}.category")
    else:
        if "category" in value and value["category"] != category:
            raise MeshImportError(f"{where}.category: {value['category']!r} differs from the key {category!r}")
        cat = category
    mat = value.get("material")
    if mat is not None:
        try:
            material(str(mat))
        except MaterialError as err:
            raise MeshImportError(f"{where}.material: {err}") from None
        mat = str(mat)
    coeffs = {}
    for key in ("absorption", "scattering", "transmission"):
        if value.get(key) is not None:
            try:
                coeffs[key] = parse_coefficients(value[key], key, where, allow_scalar=key != "absorption")
            except MaterialError as err:
                raise MeshImportError(str(err)) from None
    return MappingEntry(cat, mat, **coeffs)


def _check_case_clashes(names: dict[str, MappingEntry], where: str) -> None:
    folded: dict[str, tuple[str, MappingEntry]] = {}
    for key, entry in names.items():
        prev = folded.get(key.casefold())
        if prev is not None and prev[1] != entry:
            raise MeshImportError(f"{where}: names.{key}: clashes with {prev[0]!r} (keys are case-insensitive)")
        folded[key.casefold()] = (key, entry)


def load_mapping(path: str | Path | None) -> ImportMapping:
    """Read a mapping file (see the module docstring).

    Parameters
    ----------
    path : the YAML file, or ``None`` for an empty mapping

    Returns
    -------
    ImportMapping
        Label files (``labels:``) are read too, relative to the mapping file's folder.

    Raises
    ------
    MeshImportError
        One line naming the file and the entry: a missing or malformed file, an unknown key, a category
        outside mpcat40, an unknown material, coefficients outside [0, 1] or of the wrong length, two
        keys equal up to case, a missing or malformed label file.
    """
    if path is None:
        return ImportMapping()
    path = Path(path)
    if not path.is_file():
        raise MeshImportError(f"{path}: mapping file not found")
    try:
        data = yaml.safe_load(path.read_text())
    except (yaml.YAMLError, UnicodeDecodeError) as err:
        raise MeshImportError(f"{path}: malformed mapping YAML ({_one_line(err)})") from None
    if data is None:
        data = {}
    if not isinstance(data, dict):
        raise MeshImportError(f"{path}: mapping must be a YAML mapping with 'names' (and 'default'), "
                              f"got {type(data).__name__}")
    _check_keys(data, _TOP_KEYS, f"{path}", " in mapping")
    names_raw = data.get("names") or {}
    if not isinstance(names_raw, dict):
        raise MeshImportError(f"{path}: 'names' must map file names to categories, got {type(names_raw).__name__}")
    names = {str(k): _parse_entry(v, f"{path}: names.{k}", require_category=True) for k, v in names_raw.items()}
    _check_case_clashes(names, str(path))
    cats_raw = data.get("categories") or {}
    if not isinstance(cats_raw, dict):
        raise MeshImportError(f"{path}: 'categories' must map categories to materials, got {type(cats_raw).__name__}")
    categories = {}
    for k, v in cats_raw.items():
        cat = _check_category(str(k), f"{path}: categories.{k}")
        categories[cat] = _parse_entry(v, f"{path}: categories.{k}", require_category=False, category=cat)
        if not categories[cat].pinned:
            raise MeshImportError(f"{path}: categories.{k}: names no material and no coefficients")
    default = _check_default(data["default"], str(path)) if data.get("default") is not None else None
    category_names = data.get("category_names", True)
    if not isinstance(category_names, bool):
        raise MeshImportError(f"{path}: category_names must be true or false, got {category_names!r}")
    semantic = _semantic(path, data)
    return ImportMapping(names, categories, default, category_names, semantic, str(path))


# ---------------------------------------------------------------------------------- semantic labels
def _semantic(path: Path, data: dict) -> SemanticLabels | None:
    prop, labels, ids_raw = data.get("face_property"), data.get("labels"), data.get("ids")
    if prop is None:
        for key in ("labels", "ids"):
            if data.get(key) is not None:
                raise MeshImportError(f"{path}: '{key}' needs 'face_property' (the PLY face property holding labels)")
        return None
    if not isinstance(prop, str) or not re.fullmatch(r"[A-Za-z_][A-Za-z0-9_]*", prop):
        raise MeshImportError(f"{path}: face_property must be a PLY property name, got {prop!r}")
    ids: dict[int, MappingEntry] = {}
    if ids_raw is not None:
        if not isinstance(ids_raw, dict):
            raise MeshImportError(f"{path}: 'ids' must map label values to categories, got {type(ids_raw).__name__}")
        for k, v in ids_raw.items():
            try:
                value = int(k)
            except (TypeError, ValueError):
                raise MeshImportError(f"{path}: ids.{k}: a label value must be an integer") from None
            ids[value] = _parse_entry(v, f"{path}: ids.{k}", require_category=True)
    labels = "raw" if labels is None else labels
    if not isinstance(labels, str):
        raise MeshImportError(f"{path}: labels must be 'mpcat40', 'raw' or a file name, got {labels!r}")
    if labels in ("mpcat40", "raw"):
        return SemanticLabels(prop, labels, {}, ids)
    table_path = path.parent / labels
    if not table_path.is_file():
        raise MeshImportError(f"{path}: labels: file {table_path} not found")
    if table_path.suffix.lower() == ".house":
        return SemanticLabels(prop, "house", read_house_labels(table_path), ids)
    if table_path.suffix.lower() in (".tsv", ".csv"):
        return SemanticLabels(prop, "tsv", read_category_table(table_path), ids)
    raise MeshImportError(f"{path}: labels: {table_path.name} is neither a .tsv/.csv category table nor a .house file")


def category_from_name(name: str) -> str | None:
    """The mpcat40 category a name spells (case-insensitive, a trailing number such as ``.001`` or
    ``_2`` ignored, spaces or hyphens as underscores), or ``None``: ``"Wall.003"`` -> ``wall``."""
    base = _SUFFIX.sub("", str(name).strip()).casefold().replace(" ", "_").replace("-", "_")
    return base if base in MPCAT40 else None


def read_category_table(path: Path) -> dict[int, tuple[tuple[str, ...], str | None]]:
    """``{id: ((raw label,), category)}`` from a category table with a header row.

    The id is the ``index`` column (else the first); the category the ``mpcat40`` name (else
    ``mpcat40index``, else the second column, read as a category name); ``raw_category`` (if any)
    is the label name.  Matterport3D's ``category_mapping.tsv`` has all of these.  Tab-separated
    for ``.tsv``, comma-separated for ``.csv``.
    """
    delim = "\t" if path.suffix.lower() == ".tsv" else ","
    try:
        with open(path, newline="", encoding="utf-8") as fh:
            rows = list(csv.reader(fh, delimiter=delim))
    except (OSError, UnicodeDecodeError, csv.Error) as err:
        raise MeshImportError(f"{path}: cannot read the category table ({_one_line(err)})") from None
    if len(rows) < 2:
        raise MeshImportError(f"{path}: category table needs a header row and at least one row")
    header = [h.strip() for h in rows[0]]
    col = {h: i for i, h in enumerate(header)}
    i_id = col.get("index", 0)
    i_raw = col.get("raw_category")
    i_name, i_index = col.get("mpcat40"), col.get("mpcat40index")
    if i_name is None and i_index is None:
        if len(header) < 2:
            raise MeshImportError(f"{path}: category table needs an id and a category column")
        i_name = 1
    out = {}
    for n, row in enumerate(rows[1:], start=2):
        if not row or all(not c.strip() for c in row):
            continue
        try:
            value = int(row[i_id])
        except (ValueError, IndexError):
            raise MeshImportError(f"{path}: row {n}: {header[i_id]!r} must be an integer, got "
                                  f"{row[i_id] if i_id < len(row) else ''!r}") from None
        cat: str | None
        try:
            if i_name is not None:
                text = row[i_name].strip().replace(" ", "_")
                cat = text if text in MPCAT40 else None
                if cat is None and text:
                    raise MeshImportError(f"{path}: row {n}: unknown category {row[i_name]!r} (expected an "
                                          "mpcat40 name)")
            else:
                k = int(row[i_index])
                cat = MPCAT40[k] if 0 <= k < len(MPCAT40) else None
        except (ValueError, IndexError):
            raise MeshImportError(f"{path}: row {n}: no category") from None
        raw = row[i_raw].strip() if i_raw is not None and i_raw < len(row) else ""
        out[value] = ((raw,) if raw else (), cat)
    return out


def read_house_labels(path: Path) -> dict[int, tuple[tuple[str, ...], str | None]]:
    """``{object index: ((label name,), mpcat40 category)}`` from a Matterport3D ``.house`` file.

    ``C category_index label_id label_name mpcat40_id mpcat40_name 0 0 0 0 0`` lines give the
    categories, ``O object_index region_index category_index ...`` lines the objects; a label name
    may hold spaces (it is what lies between ``label_id`` and the last seven fields).
    """
    cats: dict[int, tuple[str, str | None]] = {}
    objects: dict[int, int] = {}
    try:
        lines = path.read_text(encoding="utf-8", errors="replace").splitlines()
    except OSError as err:
        raise MeshImportError(f"{path}: cannot read the house file ({_one_line(err)})") from None
    for n, line in enumerate(lines, start=1):
        t = line.split()
        if not t:
            continue
        try:
            if t[0] == "C":
                name = t[-6].strip()
                cats[int(t[1])] = (" ".join(t[3:-7]), name if name in MPCAT40 else None)
            elif t[0] == "O":
                objects[int(t[1])] = int(t[3])
        except (ValueError, IndexError):
            raise MeshImportError(f"{path}: line {n}: malformed {t[0]!r} line") from None
    if not objects:
        raise MeshImportError(f"{path}: no object ('O') lines: not a Matterport3D .house file")
    out = {}
    for obj, cat_index in objects.items():
        label, cat = cats.get(cat_index, ("", None))
        out[obj] = ((label,) if label else (), cat)
    return out
