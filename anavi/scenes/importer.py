"""Import a real mesh (OBJ, PLY, GLB/GLTF, STL) as an anavi scene.

The file is read with trimesh as a scene; every geometry instance (an OBJ ``g``/``usemtl`` group, a
glTF node, the single body of an STL/PLY) is a *group*; a semantic PLY (the mapping names a
``face_property``) has one group per label value instead.  A group's names (glTF node name, mesh name,
OBJ group name, material name; a label's names) are looked up, case-insensitively, in the mapping
(:mod:`anavi.scenes.mapping`); a group whose name spells a category (``wall``, ``Floor.001``) gets it;
the others get the default category and are reported.  The default ``auto`` classifies each face of
an unmapped group by its normal and height (floor, ceiling or wall, see :func:`classify_auto`).

The geometry is scaled to metres, rotated so that the file's up axis becomes +Z, re-oriented so that
every face normal points into the air volume (anavi's convention, see
:func:`anavi.scenes.orientation.orient_faces`) and translated so that the lowest floor lies at z = 0 and
the xy bounding box starts at (0, 0).  The report dataclasses are in :mod:`anavi.scenes.import_report`.

Each face's material, first rule that applies: the mapping entry of its group or label when it names
a material or coefficients (a *surface material* of the scene, stored with its mesh); the mapping's
``categories:`` entry of its category (likewise); a candidate of its category that the group's names
ask for (``Floor_Carpet`` -> carpet, :func:`anavi.semantics.materials.hinted_material`); the
residential import default of its category (:func:`anavi.semantics.materials.import_default`).

Everything here is pure: file bytes are read with trimesh from the path given, nothing is written.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
import trimesh

from anavi.scenes.import_report import GroupReport, ImportReport, MaterialRule
from anavi.scenes.layout import FurnitureItem, SceneLayout
from anavi.scenes.mapping import (
    AUTO,
    DEFAULT_KEY,
    ImportMapping,
    MappingEntry,
    MeshImportError,
    category_from_name,
    load_mapping,
)
from anavi.scenes.orientation import (
    _HORIZONTAL_NZ,
    _face_normals,
    _is_watertight,
    _lowest_level,
    _merge_ids,
    orient_faces,
    up_axis_rotation,
)
from anavi.semantics.categories import MPCAT40, category_id
from anavi.semantics.materials import (
    SURFACE_ID_BASE,
    MaterialError,
    SurfaceMaterial,
    candidates,
    hinted_material,
    import_default,
    material_id,
)
from anavi.semantics.mesh import MeshError, SceneMesh

if TYPE_CHECKING:
    from anavi.config import ImportSpec

__all__ = [
    "AUTO",
    "DEFAULT_KEY",
    "SUPPORTED_EXTENSIONS",
    "UNIT_SCALES",
    "ImportMapping",
    "MeshImportError",
    "classify_auto",
    "import_mesh",
    "load_mapping",
]

#: File extensions the importer reads (lower case, without the dot).
SUPPORTED_EXTENSIONS: tuple[str, ...] = ("obj", "ply", "glb", "gltf", "stl")
#: Metres per file unit.
UNIT_SCALES: dict[str, float] = {"m": 1.0, "cm": 0.01, "mm": 0.001, "in": 0.0254, "ft": 0.3048}

# Geometry thresholds of the auto classification (m); the horizontal-face threshold and the floor search are
# in anavi.scenes.orientation.
_FLOOR_STEP_M = 1.2  # upward faces up to this far above the floor level are floor (steps, platforms)
_CEILING_MIN_M = 1.5  # downward faces must be at least this far above the floor to be ceiling
_STRUCTURAL = frozenset({"void", "unlabeled", "misc", "wall", "floor", "ceiling", "door", "window",
                         "stairs", "column", "beam", "railing"})


#: Bump when the same file and options would give a different mesh.
IMPORTER_VERSION = "2"


# ------------------------------------------------------------------------------- classification
def classify_auto(normals: np.ndarray, centroids: np.ndarray, areas: np.ndarray,
                  floor_z: float | None = None) -> np.ndarray:
    """Classify faces by geometry as floor, wall or ceiling.

    Rules (faces already oriented into the air):

    * floor level ``z0``: ``floor_z`` if given, else the lowest significant level of the upward faces
      (``nz > 0.7``; "significant": 5 % of the upward area within 5 cm, so slivers below the floor are
      ignored);
    * floor: ``nz > 0.7`` and centroid at most 1.2 m above ``z0`` (a step or platform is floor at its
      own level);
    * ceiling: ``nz < -0.7`` and centroid at least ``max(1.5 m, half the height from z0 to the highest
      downward face)`` above ``z0``;
    * wall: everything else (vertical faces, high tops of cupboards, undersides of tables).

    Parameters
    ----------
    normals : (F, 3) unit face normals pointing into the air
    centroids : (F, 3) face centroids, m, Z up
    areas : (F,) face areas, m^2
    floor_z : known floor level, m (e.g. from mapped floor faces), or ``None``

    Returns
    -------
    (F,) array of category names (``"floor"``, ``"wall"``, ``"ceiling"``)
    """
    nz, z = normals[:, 2], centroids[:, 2]
    up, down = nz > _HORIZONTAL_NZ, nz < -_HORIZONTAL_NZ
    out = np.full(len(nz), "wall", dtype=object)
    z0 = floor_z if floor_z is not None else _lowest_level(z[up], areas[up])
    if z0 is None:
        return out
    out[up & (z <= z0 + _FLOOR_STEP_M)] = "floor"
    if down.any():
        z_top = float(z[down].max())
        out[down & (z >= z0 + max(_CEILING_MIN_M, 0.5 * (z_top - z0)))] = "ceiling"
    return out


# ------------------------------------------------------------------------------------------ import
def _one_line(err: BaseException) -> str:
    text = " ".join(str(err).split())
    return f"{type(err).__name__}: {text[:200]}" if text else type(err).__name__


def _spec_options(path: Path, spec: Any) -> tuple[float, str, str | None, bool]:
    """(scale, up_axis, default_category, default_given) from an ImportSpec, checked."""
    units, unit_scale = getattr(spec, "units", None), getattr(spec, "unit_scale", None)
    if units is not None and unit_scale is not None:
        raise MeshImportError(f"{path}: give either units or unit_scale, not both")
    if units is not None:
        if units not in UNIT_SCALES:
            raise MeshImportError(f"{path}: unknown units {units!r}; expected one of {', '.join(UNIT_SCALES)}")
        scale = UNIT_SCALES[units]
    elif unit_scale is not None:
        try:
            scale = float(unit_scale)
        except (TypeError, ValueError):
            scale = float("nan")
        if not (math.isfinite(scale) and scale > 0):
            raise MeshImportError(f"{path}: unit_scale must be a positive number, got {unit_scale!r}")
    else:
        scale = 1.0
    up_axis = getattr(spec, "up_axis", "z")
    try:
        up_axis_rotation(up_axis)
    except ValueError as err:
        raise MeshImportError(f"{path}: {err}") from None
    default = getattr(spec, "default_category", AUTO)
    fields_set = getattr(spec, "model_fields_set", None)
    given = fields_set is None or "default_category" in fields_set
    if default != AUTO and default not in MPCAT40:
        raise MeshImportError(f"{path}: default_category {default!r} is neither 'auto' nor an mpcat40 name")
    return scale, up_axis, default, given


@dataclass
class _Group:
    """One group of the source file, in the file's frame: vertices (V, 3), faces (F, 3)."""

    display: str
    names: tuple[str, ...]
    vertices: np.ndarray
    faces: np.ndarray
    label_category: str | None = None  # a semantic label's category
    label_entry: MappingEntry | None = None  # the mapping's ids entry of the label
    label_key: str | None = None  # "ids.<value>"


def _load_groups(path: Path, mapping: ImportMapping) -> tuple[list[_Group], tuple[str, ...]]:
    """The groups of a file (per geometry instance, or per label of a semantic PLY) and a PLY's face
    properties."""
    ext = path.suffix.lower().lstrip(".")
    if mapping.semantic is not None and ext != "ply":
        raise MeshImportError(f"{path}: the mapping names face_property {mapping.semantic.face_property!r}, "
                              "which only a PLY file has")
    kwargs = {"split_groups": True} if ext == "obj" else {}
    try:
        scene = trimesh.load(str(path), force="scene", process=False, **kwargs)
    except Exception as err:  # noqa: BLE001 - trimesh raises many types on corrupt files
        raise MeshImportError(f"{path}: cannot read {ext.upper()} file ({_one_line(err)})") from None
    out: list[_Group] = []
    props: tuple[str, ...] = ()
    try:
        node_names = list(scene.graph.nodes_geometry)
    except Exception as err:  # noqa: BLE001 - same, for a broken scene graph
        raise MeshImportError(f"{path}: cannot read {ext.upper()} scene graph ({_one_line(err)})") from None
    for node in node_names:
        transform, geom_name = scene.graph[node]
        geom = scene.geometry.get(geom_name)
        if not isinstance(geom, trimesh.Trimesh) or len(geom.faces) == 0:
            continue
        v = np.asarray(geom.vertices, dtype=np.float64)
        f = np.asarray(geom.faces, dtype=np.int64)
        transform = np.asarray(transform, dtype=np.float64)
        if not np.allclose(transform, np.eye(4)):
            v = v @ transform[:3, :3].T + transform[:3, 3]
            if np.linalg.det(transform[:3, :3]) < 0:
                f = f[:, ::-1]
        material = getattr(getattr(geom.visual, "material", None), "name", None)
        names = [str(node), str(geom_name)]
        display = str(node)
        if ext == "obj" and material and display.endswith("_" + material) and len(display) > len(material) + 1:
            display = display[: -len(material) - 1]  # trimesh names split OBJ groups "<group>_<material>"
            names.append(display)
        if material:
            names.append(str(material))
        raw = (geom.metadata.get("_ply_raw") or {}).get("face", {}).get("data") if ext == "ply" else None
        if raw is not None and getattr(raw, "dtype", None) is not None and raw.dtype.names:
            props = tuple(n for n in raw.dtype.names if n not in ("vertex_indices", "vertex_index"))
        if mapping.semantic is None:
            out.append(_Group(display, tuple(dict.fromkeys(names)), v, f))
            continue
        out.extend(_label_groups(path, mapping, raw, props, v, f))
    return out, props


def _label_groups(path: Path, mapping: ImportMapping, raw, props: tuple[str, ...], v: np.ndarray,
                  f: np.ndarray) -> list[_Group]:
    """One group per value of a semantic PLY's face property (vertices compacted per group)."""
    sem = mapping.semantic
    prop = sem.face_property
    if prop not in props:
        raise MeshImportError(f"{path}: no face property {prop!r} (the file's face properties: "
                              f"{', '.join(props) or 'none'})")
    values = np.asarray(raw[prop]).ravel()
    if len(values) != len(f):
        raise MeshImportError(f"{path}: {len(values)} faces in the file but {len(f)} triangles: "
                              f"{prop!r} cannot be matched to faces (polygons with more than 3 corners?)")
    if not np.issubdtype(values.dtype, np.integer):
        if not np.all(np.isfinite(values)) or not np.all(values == np.round(values)):
            raise MeshImportError(f"{path}: face property {prop!r} must hold integer labels")
        values = values.astype(np.int64)
    groups = []
    for value in np.unique(values):
        sel = f[values == value]
        used, inv = np.unique(sel, return_inverse=True)
        label_names, cat, entry = sem.resolve(int(value))
        display = f"{prop}={int(value)}"
        names = tuple(dict.fromkeys([display, *label_names]))
        groups.append(_Group(display, names, v[used], inv.reshape(-1, 3).astype(np.int64), cat, entry,
                             f"ids.{int(value)}" if entry is not None else None))
    return groups


def _group_category(g: _Group, mapping: ImportMapping, folded: dict[str, tuple[str, MappingEntry]],
                    default: str) -> tuple[str, str | None, MappingEntry | None, str]:
    """(category, matched key, the entry that matched, category_from) of one group."""
    if g.label_entry is not None:
        return g.label_entry.category, g.label_key, g.label_entry, "ids"
    hit = next((folded[n.casefold()] for n in g.names if n.casefold() in folded), None)
    if hit is not None:
        return hit[1].category, hit[0], hit[1], "mapping"
    if g.label_category is not None:
        return g.label_category, None, None, "labels"
    if mapping.category_names:
        cat = next((c for c in map(category_from_name, g.names) if c is not None), None)
        if cat is not None:
            return cat, None, None, "name"
    return default, None, None, "default"


def import_mesh(path: str | Path, spec: ImportSpec, mapping: ImportMapping | dict[str, str] | None,
                scene_id: str, rng_seed: int = 0) -> tuple[SceneMesh, SceneLayout, ImportReport]:
    """Import a mesh file as an anavi scene.

    Parameters
    ----------
    path : the OBJ / PLY / GLB / GLTF / STL file
    spec : :class:`anavi.config.ImportSpec` (``units`` or ``unit_scale``, ``up_axis``,
        ``default_category``; its ``path`` and ``mapping`` are not read here)
    mapping : an :class:`ImportMapping` from :func:`load_mapping`, or a plain ``{file name: mpcat40
        category}`` dict (``"*"``: the default); names match case-insensitively against each group's
        node, mesh, OBJ group and material names (and a semantic label's names).  The mapping's
        default replaces ``spec.default_category`` unless the spec sets ``default_category`` explicitly.
    scene_id : id of the scene
    rng_seed : 0 gives faces that no mapping entry or name pins the import default of their category;
        another seed draws one candidate per category from ``numpy.random.default_rng(rng_seed)``

    Returns
    -------
    mesh : :class:`SceneMesh`, m, Z up, lowest floor at z = 0, xy bounding box from (0, 0), normals
        into the air; ``surfaces`` holds the mapping's named and inline materials
    layout : ``SceneLayout(scene_id, kind="imported", rooms=[])`` with one furniture item per group of
        a non-structural category (its bounding box; ``room_id`` -1)
    report : :class:`ImportReport`

    Raises
    ------
    MeshImportError
        One line naming the file: missing, empty, unsupported or unreadable file, NaN/inf vertices, no
        or only degenerate triangles, a bad unit / up-axis / default option, a mapping naming an
        unknown category or material, a semantic face property the file lacks, or no floor after mapping.
    """
    path = Path(path)
    if not path.is_file():
        raise MeshImportError(f"{path}: mesh file not found")
    ext = path.suffix.lower().lstrip(".")
    if ext not in SUPPORTED_EXTENSIONS:
        raise MeshImportError(f"{path}: unsupported mesh format {path.suffix or '(none)'!r}; "
                              f"expected one of {', '.join('.' + e for e in SUPPORTED_EXTENSIONS)}")
    if path.stat().st_size == 0:
        raise MeshImportError(f"{path}: empty file")
    scale, up_axis, spec_default, default_given = _spec_options(path, spec)
    mapping = ImportMapping.coerce(mapping, str(path))
    folded = {key.casefold(): (key, entry) for key, entry in mapping.names.items()}
    default = spec_default if (default_given or mapping.default is None) else mapping.default

    # ---- load and concatenate
    groups_raw, face_props = _load_groups(path, mapping)
    if not groups_raw:
        raise MeshImportError(f"{path}: no triangles in file")
    verts, faces, gid, offset = [], [], [], 0
    for i, g in enumerate(groups_raw):
        if g.faces.min() < 0 or g.faces.max() >= len(g.vertices):
            raise MeshImportError(f"{path}: group {g.display!r}: face indices outside its vertices")
        verts.append(g.vertices)
        faces.append(g.faces + offset)
        gid.append(np.full(len(g.faces), i))
        offset += len(g.vertices)
    used, f = np.unique(np.concatenate(faces), return_inverse=True)  # drop unreferenced vertices
    v = np.concatenate(verts)[used]
    f = f.reshape(-1, 3)
    gid = np.concatenate(gid)
    bad = ~np.isfinite(v).all(axis=1)
    if bad.any():
        raise MeshImportError(f"{path}: {int(bad.sum())} vertex(es) with NaN/inf coordinates")
    rot = up_axis_rotation(up_axis)
    v = (scale * v) @ rot.T
    normals, areas = _face_normals(v, f)
    if not (areas > 1e-12).any():
        raise MeshImportError(f"{path}: degenerate mesh ({len(f)} faces, all of zero area)")

    # ---- categories of mapped groups
    resolved = [_group_category(g, mapping, folded, default) for g in groups_raw]
    group_cat = [r[0] for r in resolved]
    matched = [r[1] for r in resolved]
    gcat = np.array(group_cat, dtype=object)[gid]
    auto = gcat == AUTO

    # ---- orientation
    horizontal = np.abs(normals[:, 2]) > _HORIZONTAL_NZ
    flip, info = orient_faces(v, f, gid, (gcat == "floor") & horizontal, (gcat == "ceiling") & horizontal)
    f = f.copy()
    f[flip] = f[flip][:, ::-1]
    normals[flip] *= -1
    centroids = v[f].mean(axis=1)

    # ---- auto classification
    cats = gcat.copy()
    if auto.any():
        mapped_floor = (gcat == "floor") & (normals[:, 2] > _HORIZONTAL_NZ)
        z0 = _lowest_level(centroids[mapped_floor, 2], areas[mapped_floor]) if mapped_floor.any() else None
        cats[auto] = classify_auto(normals[auto], centroids[auto], areas[auto], floor_z=z0)

    floor_up = (cats == "floor") & (normals[:, 2] > _HORIZONTAL_NZ) & (areas > 0)
    if not floor_up.any():
        seen = [g.display for g in groups_raw]
        shown = ", ".join(seen[:20]) + (", ..." if len(seen) > 20 else "")
        raise MeshImportError(f"{path}: no upward-facing floor faces after mapping (groups seen: {shown}; "
                              f"default {default!r})")

    # ---- translation: lowest floor at z = 0, xy bounding box from (0, 0)
    floor_z = _lowest_level(centroids[floor_up, 2], areas[floor_up])
    lo = v.min(axis=0)
    translation = np.array([-lo[0], -lo[1], -floor_z]) + 0.0  # + 0.0: no -0.0
    v = v + translation

    # ---- materials
    mat_ids, surface_ids, surfaces, rules, group_materials = _assign_import_materials(
        path, groups_raw, resolved, gid, cats, mapping, rng_seed)
    cat_ids = np.array([category_id(c) for c in cats], dtype=np.int16)
    try:
        mesh = SceneMesh(v, f, cat_ids, mat_ids, surface_ids, surfaces).validate(str(path))
    except MeshError as err:
        raise MeshImportError(str(err)) from None

    # ---- report and layout
    group_reports, furniture = [], []
    for i, g in enumerate(groups_raw):
        sel = gid == i
        vals, counts = np.unique(cats[sel].astype(str), return_counts=True)
        described = {c: rules[k].describe(surfaces) for c, k in group_materials[i].items()}
        group_reports.append(GroupReport(g.display, g.names, int(sel.sum()), group_cat[i], matched[i],
                                         {str(a): int(b) for a, b in zip(vals, counts)}, resolved[i][3], described))
        if group_cat[i] not in _STRUCTURAL and group_cat[i] != AUTO:
            pts = v[f[sel]].reshape(-1, 3)
            furniture.append(FurnitureItem(
                category=group_cat[i], material=rules[group_materials[i][group_cat[i]]].material,
                min_xyz=tuple(float(x) for x in pts.min(0)), max_xyz=tuple(float(x) for x in pts.max(0)),
                room_id=-1))
    used_keys = {m for m in matched if m is not None}
    unmapped = sorted({g.name for g in group_reports if g.category_from == "default"})
    unused = sorted(folded[k][0] for k in folded if folded[k][0] not in used_keys)
    vals, counts = np.unique(cats.astype(str), return_counts=True)
    flipped_area = float(areas[flip].sum())
    _, vid = _merge_ids(v)
    report = ImportReport(
        source=str(path), scene_id=scene_id, n_faces=len(f), n_vertices=len(v),
        groups=tuple(group_reports), unmapped_names=tuple(unmapped), unused_mapping_keys=tuple(unused),
        default_category=default,
        watertight=_is_watertight(vid[f]), inverted=flipped_area > 0.5 * float(areas.sum()),
        n_faces_flipped=int(flip.sum()), orientation=info["orientation"],
        n_enclosures=int(info["n_enclosures"]), n_air_seeds=int(info["n_air_seeds"]),
        scale=float(scale), rotation=tuple(tuple(float(x) for x in row) for row in rot),
        translation=tuple(float(x) for x in translation), floor_z_m=float(floor_z),
        bounds_m=tuple(tuple(float(x) for x in row) for row in mesh.bounds),  # type: ignore[arg-type]
        category_faces={str(a): int(b) for a, b in zip(vals, counts)},
        n_degenerate_faces=int((areas <= 1e-12).sum()),
        materials=tuple(rules), surfaces=surfaces, face_properties=face_props,
    )
    layout = SceneLayout(scene_id=scene_id, kind="imported", rooms=[], openings=[], furniture=furniture)
    return mesh, layout, report


def _assign_import_materials(path: Path, groups: list[_Group], resolved: list, gid: np.ndarray,
                             cats: np.ndarray, mapping: ImportMapping, rng_seed: int):
    """Per-face materials of an import (see the module docstring for the rules, in order).

    Returns
    -------
    material_id : (F,) int16 database id (a surface material's base)
    surface_id : (F,) int16 index into ``surfaces``, -1 for none
    surfaces : tuple of :class:`SurfaceMaterial`, in order of first use
    rules : list of :class:`MaterialRule`
    group_materials : per group ``{category: index into rules}``
    """
    drawn: dict[str, str] = {}
    if rng_seed != 0:
        rng = np.random.default_rng(rng_seed)
        for c in sorted(set(cats.tolist())):
            try:
                cands = candidates(c)
            except MaterialError as err:
                raise MeshImportError(f"{path}: category {c!r}: {err}") from None
            drawn[c] = cands[int(rng.integers(len(cands)))]
    mat_ids = np.zeros(len(cats), dtype=np.int16)
    surface_ids = np.full(len(cats), -1, dtype=np.int16)
    surfaces: list[SurfaceMaterial] = []
    surface_of: dict[str, int] = {}
    rule_of: dict[tuple[str, str, str, int | None], int] = {}
    rules: list[dict] = []
    group_materials: list[dict[str, int]] = []

    def surface_index(name: str, entry: MappingEntry, c: str) -> int:
        if name not in surface_of:
            try:
                surfaces.append(entry.surface(name, c))
            except MaterialError as err:
                raise MeshImportError(f"{path}: {name}: {err}") from None
            surface_of[name] = len(surfaces) - 1
        return surface_of[name]

    for i, g in enumerate(groups):
        category, matched_key, entry, how_cat = resolved[i]
        sel = gid == i
        mine: dict[str, int] = {}
        entry_key = None if matched_key is None else (matched_key if how_cat == "ids" else f"names.{matched_key}")
        for c in sorted(set(cats[sel].tolist())):
            if entry is not None and entry.pinned:
                key, how = entry_key, "mapping"
                k = surface_index(key, entry, c)
                base = surfaces[k].base
            elif c in mapping.categories:
                key, how = f"categories.{c}", "categories"
                k = surface_index(key, mapping.categories[c], c)
                base = surfaces[k].base
            else:
                k = None
                hint = hinted_material(c, g.names) if category != AUTO else None
                if hint is not None:
                    key, how, base = entry_key or f"names.{g.display}", "name hint", hint
                elif rng_seed != 0:
                    key, how, base = f"categories.{c}", "drawn", drawn[c]
                else:
                    try:
                        key, how, base = f"categories.{c}", "default", import_default(c)
                    except MaterialError as err:
                        raise MeshImportError(f"{path}: category {c!r}: {err}") from None
            faces = sel & (cats == c)
            mat_ids[faces] = material_id(base)
            if k is not None:
                surface_ids[faces] = k
            ident = (key, c, base, k)
            if ident not in rule_of:
                rule_of[ident] = len(rules)
                rules.append({"key": key, "category": c, "material": base, "how": how, "surface": k,
                              "acoustic_id": SURFACE_ID_BASE + k if k is not None else material_id(base),
                              "n_faces": 0})
            rules[rule_of[ident]]["n_faces"] += int(faces.sum())
            mine[c] = rule_of[ident]
        group_materials.append(mine)
    return mat_ids, surface_ids, tuple(surfaces), [MaterialRule(**r) for r in rules], group_materials
