"""Tests of anavi.scenes.importer on the third-party meshes in tests/data/meshes and tiny synthetic files."""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import pytest
import trimesh
from trimesh.ray.ray_pyembree import RayMeshIntersector

from anavi.config import ImportSpec
from anavi.scenes.importer import (
    DEFAULT_KEY,
    ImportMapping,
    MeshImportError,
    classify_auto,
    import_mesh,
    load_mapping,
)
from anavi.scenes.mapping import MappingEntry
from anavi.scenes.orientation import up_axis_rotation
from anavi.semantics.categories import MPCAT40, category_id
from anavi.semantics.materials import MATERIAL_NAMES, candidates, import_default
from anavi.semantics.mesh import SceneMesh

ROOT = Path(__file__).resolve().parents[2]
MESHES = ROOT / "tests" / "data" / "meshes"
LIVING = MESHES / "pffdtd_living_room.obj"
STL = MESHES / "pra_INRIA_MUSIS.stl"
GLB = MESHES / "habitat_simple_room.glb"
LIVING_MAPPING = ROOT / "data" / "imports" / "pffdtd_living_room" / "mapping.yaml"
GLB_MAPPING = MESHES / "habitat_simple_room.mapping.yaml"
LIVING_GROUPS = ("Walls", "Floor", "Ceiling", "Window", "Door", "Couch", "Book_Shelf", "Kallax", "Desk", "Table",
                 "Coffee_Table", "TV_42", "TV_55", "TV_Table", "Monitors", "Speakers", "Speaker_Stands")


def spec(**kw) -> ImportSpec:
    return ImportSpec(path="unused", **kw)


def directions(n: int = 200) -> np.ndarray:
    i = np.arange(n) + 0.5
    phi, theta = np.arccos(1 - 2 * i / n), np.pi * (1 + 5**0.5) * i
    return np.stack([np.cos(theta) * np.sin(phi), np.sin(theta) * np.sin(phi), np.cos(phi)], axis=1)


def ray_facing(mesh: SceneMesh, points: np.ndarray) -> tuple[float, np.ndarray]:
    """Fraction of rays from ``points`` (P, 3) that hit something, and n . d of every first hit."""
    d = directions()
    origins, dirs = np.repeat(points, len(d), axis=0), np.tile(d, (len(points), 1))
    hit = RayMeshIntersector(mesh.to_trimesh()).intersects_first(origins, dirs)
    ok = hit >= 0
    return float(ok.mean()), np.einsum("ij,ij->i", mesh.face_normals()[hit[ok]], dirs[ok])


def cats(mesh: SceneMesh) -> np.ndarray:
    return np.asarray(MPCAT40)[mesh.category_id]


@pytest.fixture(scope="module")
def living():
    return import_mesh(LIVING, spec(), load_mapping(LIVING_MAPPING), "pffdtd_living_room")


@pytest.fixture(scope="module")
def stl():
    return import_mesh(STL, spec(units="mm"), {}, "inria_musis")


@pytest.fixture(scope="module")
def glb():
    return import_mesh(GLB, spec(up_axis="z"), load_mapping(GLB_MAPPING), "habitat_simple_room")


# ------------------------------------------------------------------------------ living room (OBJ)
def test_living_room_size_and_faces(living):
    mesh, layout, report = living
    assert report.n_faces == len(mesh.faces) == 3676
    np.testing.assert_allclose(mesh.bounds[1] - mesh.bounds[0], [3.75, 6.10, 3.22], atol=0.01)
    np.testing.assert_allclose(mesh.bounds[0, :2], 0.0, atol=1e-9)  # xy box starts at the origin
    assert report.translation == pytest.approx((0.05, 0.05, 0.0))
    assert report.scale == 1.0 and not report.watertight
    assert layout.kind == "imported" and layout.rooms == []


def test_living_room_categories_per_group(living):
    mesh, _, report = living
    mapping = load_mapping(LIVING_MAPPING)
    by_name = {g.name: g for g in report.groups}
    assert set(by_name) == set(LIVING_GROUPS)
    for name, group in by_name.items():
        assert group.category == mapping.category_of(name) and group.category_from == "mapping"
        assert group.face_categories == {mapping.category_of(name): group.n_faces}, name
    assert by_name["Couch"].face_categories == {"sofa": 1424}
    assert int((cats(mesh) == "sofa").sum()) == 1424
    expected = {}
    for g in report.groups:
        expected[g.category] = expected.get(g.category, 0) + g.n_faces
    assert report.category_faces == expected
    assert {c: int((cats(mesh) == c).sum()) for c in expected} == expected
    assert report.unmapped_names == () and report.unused_mapping_keys == ()


def test_living_room_floor_faces_up_and_at_zero(living):
    mesh, _, report = living
    n, c = mesh.face_normals(), mesh.vertices[mesh.faces].mean(axis=1)
    floor = cats(mesh) == "floor"
    top = floor & (np.abs(n[:, 2]) > 0.7) & (c[:, 2] > -0.025)
    assert top.sum() >= 2 and (n[top, 2] > 0.99).all()
    np.testing.assert_allclose(c[top, 2], 0.0, atol=1e-9)  # the walkable floor is at z = 0
    # the 5 cm floor slab is a closed solid: its underside faces down, away from the slab
    bottom = floor & (np.abs(n[:, 2]) > 0.7) & (c[:, 2] < -0.025)
    assert bottom.any() and (n[bottom, 2] < -0.99).all()
    ceiling = (cats(mesh) == "ceiling") & (np.abs(n[:, 2]) > 0.7) & (c[:, 2] < 3.15)
    assert ceiling.any() and (n[ceiling, 2] < -0.99).all()  # the ceiling's room side faces down
    assert report.floor_z_m == pytest.approx(0.0)


def test_living_room_normals_face_the_air(living):
    mesh, _, report = living
    # points above all furniture (tallest: the book shelf, 1.8 m) inside the walls
    points = np.array([[1.0, 1.0, 2.6], [2.8, 3.0, 2.6], [1.5, 5.0, 2.6], [2.0, 2.0, 1.9]])
    hit_fraction, dots = ray_facing(mesh, points)
    assert hit_fraction == 1.0  # the room is closed as seen from inside
    assert (dots < 0).all()
    assert report.inverted  # pffdtd winds its solids with normals into the solid: most faces flipped
    assert report.n_faces_flipped > 3000 and report.orientation == "components_and_rays"


def test_living_room_materials_and_furniture(living):
    mesh, layout, report = living
    names = np.asarray(MATERIAL_NAMES)[mesh.material_id]
    # the residential import defaults, not the first candidates (acoustic tile, carpet)
    expected = {"floor": "wood_floor", "wall": "plaster", "ceiling": "plaster", "sofa": "upholstery",
                "window": "glass"}
    for cat, mat in expected.items():
        assert set(names[cats(mesh) == cat]) == {mat} and import_default(cat) == mat
    assert mesh.surfaces == () and (mesh.surface_id == -1).all()  # the mapping names no material
    by_name = {g.name: g for g in report.groups}
    assert by_name["Walls"].materials == {"wall": "plaster (default)"}
    assert {r.key for r in report.materials if r.how == "default"} >= {"categories.wall", "categories.floor"}
    sofas = [f for f in layout.furniture if f.category == "sofa"]
    assert len(sofas) == 1 and sofas[0].material == candidates("sofa")[0]
    np.testing.assert_allclose(sofas[0].min_xyz, [0.05, 3.43, 0.0], atol=1e-3)  # file bbox + (0.05, 0.05, 0)
    np.testing.assert_allclose(sofas[0].max_xyz, [1.74, 5.95, 0.83], atol=1e-3)
    assert not any(f.category in ("wall", "floor", "ceiling", "door", "window") for f in layout.furniture)


def test_living_room_partial_mapping_reports_unmapped(tmp_path):
    path = tmp_path / "partial.yaml"
    path.write_text("names:\n  walls: wall\n  FLOOR: floor\n  Ceiling: ceiling\n  Sofa: sofa\ndefault: misc\n")
    _, _, report = import_mesh(LIVING, spec(), load_mapping(path), "lr")
    by_name = {g.name: g for g in report.groups}
    spelled = {"Window", "Door", "Table"}  # group names that spell a category get it
    assert all(by_name[n].category_from == "name" and by_name[n].category == n.lower() for n in spelled)
    assert report.unmapped_names == tuple(sorted(set(LIVING_GROUPS) - {"Walls", "Floor", "Ceiling"} - spelled))
    assert report.unused_mapping_keys == ("Sofa",)
    assert report.default_category == "misc"  # the mapping file's default
    couch = next(g for g in report.groups if g.name == "Couch")
    assert couch.matched_key is None and couch.face_categories == {"misc": 1424}
    # an explicit default_category on the spec wins over the mapping file's
    _, _, report2 = import_mesh(LIVING, spec(default_category="furniture"), load_mapping(path), "lr")
    assert report2.default_category == "furniture" and report2.category_faces["furniture"] > 2500
    path.write_text("names:\n  walls: wall\n  FLOOR: floor\n  Ceiling: ceiling\ndefault: misc\ncategory_names: false\n")
    _, _, report3 = import_mesh(LIVING, spec(), load_mapping(path), "lr")  # names as categories turned off
    assert report3.unmapped_names == tuple(sorted(set(LIVING_GROUPS) - {"Walls", "Floor", "Ceiling"}))


def test_pipeline_copy_is_the_test_copy():
    for suffix in (".obj", ".mtl"):
        a = (ROOT / "data" / "imports" / "pffdtd_living_room" / f"pffdtd_living_room{suffix}").read_bytes()
        assert a == (MESHES / f"pffdtd_living_room{suffix}").read_bytes()


# ------------------------------------------------------------------------------- INRIA room (STL)
def test_stl_millimetres_and_floor_at_zero(stl):
    mesh, _, report = stl
    np.testing.assert_allclose(mesh.bounds[1] - mesh.bounds[0], [5.20, 6.05, 2.50], atol=0.01)
    np.testing.assert_allclose(mesh.bounds[0], 0.0, atol=1e-9)
    assert report.scale == 0.001 and report.n_faces == 24 and report.watertight
    mesh_scale, _, _ = import_mesh(STL, spec(unit_scale=0.001), {}, "s")
    np.testing.assert_allclose(mesh_scale.vertices, mesh.vertices)


def test_stl_auto_categories_and_step(stl):
    mesh, _, report = stl
    assert set(report.category_faces) == {"floor", "wall", "ceiling"}
    assert report.unmapped_names == ("pra_INRIA_MUSIS.stl",)
    n, c = mesh.face_normals(), mesh.vertices[mesh.faces].mean(axis=1)
    floor = cats(mesh) == "floor"
    assert (n[floor, 2] > 0.99).all()
    np.testing.assert_allclose(np.unique(np.round(c[floor, 2], 3)), [0.0, 1.0])  # the floor and the step top
    assert (np.abs(c[cats(mesh) == "ceiling", 2] - 2.5) < 1e-6).all()
    assert (np.abs(n[cats(mesh) == "wall", 2]) < 0.01).all()  # walls and the step's riser are vertical


def test_stl_normals_face_interior(stl):
    mesh, _, report = stl
    assert report.inverted and report.orientation == "signed_volume" and report.n_faces_flipped == 24
    assert mesh.to_trimesh().volume < 0  # air enclosed, normals inward: negative signed volume
    interior = np.array([[3.6, 1.7, 1.5], [2.0, 2.6, 2.0], [2.5, 4.0, 1.8]])  # above the floor / step
    outward = trimesh.Trimesh(mesh.vertices, mesh.faces[:, ::-1], process=False)
    assert RayMeshIntersector(outward).contains_points(interior).all()
    hit_fraction, dots = ray_facing(mesh, interior)
    assert hit_fraction == 1.0 and (dots < 0).all()


# --------------------------------------------------------------------------- habitat room (GLB)
def test_glb_categories_from_mapping_and_floor(glb):
    mesh, layout, report = glb
    assert report.n_faces == 84 and report.unmapped_names == ()
    assert {g.name: g.category for g in report.groups} == {
        "Cube": "floor", "Cube.001": "objects", "Cube.002": "table", "Cube.003": "table", "Cube.004": "table",
        "Cube.005": "table", "Cube.006": "table"}
    assert report.category_faces == {"floor": 12, "objects": 12, "table": 60}
    n, c = mesh.face_normals(), mesh.vertices[mesh.faces].mean(axis=1)
    top = (cats(mesh) == "floor") & (n[:, 2] > 0.7)
    assert top.sum() == 2 and np.allclose(c[top, 2], 0.0, atol=1e-5)  # slab top (float32) moved to z = 0
    assert report.floor_z_m == pytest.approx(0.1455, abs=1e-3)
    hit_fraction, dots = ray_facing(mesh, np.array([[5.0, 7.0, 0.5], [6.0, 6.0, 1.5]]))
    assert 0 < hit_fraction < 1 and (dots < 0).all()  # an open scene: rays escape, hits face the air
    assert sorted(f.category for f in layout.furniture) == ["objects"] + ["table"] * 5


def test_glb_auto_still_finds_the_floor():
    mesh, _, report = import_mesh(GLB, spec(), {}, "h")
    c = mesh.vertices[mesh.faces].mean(axis=1)
    floor = cats(mesh) == "floor"
    assert floor.any() and np.isclose(c[floor, 2].min(), 0.0)
    assert len(report.unmapped_names) == 7


# ----------------------------------------------------------------------- synthetic rooms
def box_room(lo=(10.0, -5.0, 7.0), size=(4.0, 3.0, 2.5)) -> trimesh.Trimesh:
    return trimesh.creation.box(extents=size, transform=trimesh.transformations.translation_matrix(
        np.asarray(lo) + np.asarray(size) / 2))


def write_obj(path: Path, groups: list[tuple[str, str | None, np.ndarray, np.ndarray]]) -> Path:
    """OBJ with one ``g`` (and optional ``usemtl``) per group; writes an MTL when materials are given."""
    lines, mats, base = [f"mtllib {path.stem}.mtl"], [], 1
    for name, mat, v, f in groups:
        lines += [f"v {float(x)!r} {float(y)!r} {float(z)!r}" for x, y, z in v]
        lines.append(f"g {name}")
        if mat:
            lines.append(f"usemtl {mat}")
            mats.append(mat)
        lines += [f"f {a + base} {b + base} {c + base}" for a, b, c in f]
        base += len(v)
    path.write_text("\n".join(lines) + "\n")
    path.with_suffix(".mtl").write_text("".join(f"newmtl {m}\nKd 0.5 0.5 0.5\n" for m in dict.fromkeys(mats)))
    return path


def open_room_groups(rotate: np.ndarray | None = None, scale: float = 1.0):
    """Six single-sheet sides of a 4 x 3 x 2.5 m room (randomly wound) + a closed crate wound inside out."""
    room = box_room()
    rng = np.random.default_rng(3)
    groups = []
    normals = np.round(room.face_normals).astype(int)
    for k, axis_dir in enumerate([(0, 0, -1), (0, 0, 1), (1, 0, 0), (-1, 0, 0), (0, 1, 0), (0, -1, 0)]):
        sel = np.flatnonzero((normals == axis_dir).all(axis=1))
        f = room.faces[sel].copy()
        flip = rng.random(len(f)) < 0.5
        f[flip] = f[flip][:, ::-1]
        groups.append((f"side_{k}", "Paint", room.vertices, f))
    crate = trimesh.creation.box(extents=(1.0, 0.8, 0.5),
                                 transform=trimesh.transformations.translation_matrix((11.0, -4.0, 7.25)))
    groups.append(("crate", "Crate_Wood", crate.vertices, crate.faces[:, ::-1]))  # inward: wrong way
    out = []
    for name, mat, v, f in groups:
        v = v @ rotate if rotate is not None else v  # v_file = R^T v_scene, row-wise v @ R
        out.append((name, mat, v * scale, f))
    return out


def check_open_room(mesh: SceneMesh, report) -> None:
    np.testing.assert_allclose(mesh.bounds, [[0, 0, 0], [4, 3, 2.5]], atol=1e-9)
    assert report.orientation == "components_and_rays" and report.n_air_seeds > 0
    hit_fraction, dots = ray_facing(mesh, np.array([[2.0, 1.5, 1.2], [3.0, 2.5, 2.0], [0.5, 0.3, 0.2]]))
    assert hit_fraction == 1.0 and (dots < 0).all()
    n, c = mesh.face_normals(), mesh.vertices[mesh.faces].mean(axis=1)
    k = cats(mesh)
    room = k != "objects"
    assert (k[room & (n[:, 2] > 0.99)] == "floor").all() and np.allclose(c[k == "floor", 2], 0)
    assert (k[room & (n[:, 2] < -0.99)] == "ceiling").all() and (k == "ceiling").sum() == 2
    assert (k == "wall").sum() == 8
    crate = mesh.select(k == "objects").to_trimesh()
    assert (k == "objects").sum() == 12 and crate.volume > 0  # the solid crate now faces outward


def test_open_room_auto_orientation_by_rays(tmp_path):
    path = write_obj(tmp_path / "room.obj", open_room_groups())
    mesh, _, report = import_mesh(path, spec(), {"crate_wood": "objects"}, "room")  # keyed by material name
    check_open_room(mesh, report)
    crate = next(g for g in report.groups if g.name == "crate")
    assert crate.matched_key == "crate_wood" and crate.names[-1] == "Crate_Wood"
    assert report.translation == pytest.approx((-10.0, 5.0, -7.0))


@pytest.mark.parametrize("up_axis", ["y", "-y", "x", "-x", "-z"])
def test_up_axis_and_units(tmp_path, up_axis):
    rot = up_axis_rotation(up_axis)
    assert np.allclose(rot @ rot.T, np.eye(3)) and np.isclose(np.linalg.det(rot), 1.0)
    axis = {"x": 0, "y": 1, "z": 2}[up_axis[-1]]
    up = np.zeros(3)
    up[axis] = -1.0 if up_axis.startswith("-") else 1.0
    assert np.allclose(rot @ up, [0, 0, 1])
    path = write_obj(tmp_path / "room.obj", open_room_groups(rotate=rot, scale=100.0))
    mesh, _, report = import_mesh(path, spec(up_axis=up_axis, units="cm"), {"crate": "objects"}, "room")
    check_open_room(mesh, report)
    assert report.scale == 0.01 and np.allclose(report.rotation, rot)


def test_closed_room_with_furniture_is_an_enclosure(tmp_path):
    room, crate = box_room(lo=(0, 0, 0)), trimesh.creation.box(
        extents=(1, 1, 1), transform=trimesh.transformations.translation_matrix((1, 1, 0.5)))
    both = trimesh.util.concatenate([room, crate])  # one PLY body, both parts wound outward
    path = tmp_path / "room.ply"
    path.write_bytes(both.export(file_type="ply"))
    mesh, _, report = import_mesh(path, spec(), {}, "room")
    assert report.n_enclosures == 1
    hit_fraction, dots = ray_facing(mesh, np.array([[3.0, 2.0, 1.5], [2.0, 0.5, 2.2]]))
    assert hit_fraction == 1.0 and (dots < 0).all()
    c, n = mesh.vertices[mesh.faces].mean(axis=1), mesh.face_normals()
    crate_top = (np.abs(c[:, 2] - 1.0) < 1e-9) & (n[:, 2] > 0.99)
    assert crate_top.sum() == 2 and (cats(mesh)[crate_top] == "floor").all()  # auto: a 1 m platform


def test_classify_auto_rules():
    normals = np.array([[0, 0, 1], [0, 0, 1], [0, 0, 1], [0, 0, -1], [0, 0, -1], [1, 0, 0]], float)
    z = np.array([0.0, 1.1, 1.5, 2.7, 0.7, 1.0])
    centroids = np.c_[np.zeros((6, 2)), z]
    areas = np.array([10.0, 1, 1, 10, 1, 5])
    assert list(classify_auto(normals, centroids, areas)) == ["floor", "floor", "wall", "ceiling", "wall", "wall"]
    # a tiny upward sliver far below the floor does not move the floor level
    normals2, centroids2 = np.r_[normals, [[0, 0, 1]]], np.r_[centroids, [[0, 0, -3.0]]]
    out = classify_auto(normals2, centroids2, np.r_[areas, 0.01])
    assert list(out[:6]) == ["floor", "floor", "wall", "ceiling", "wall", "wall"] and out[6] == "floor"


def test_material_seed_picks_among_candidates():
    first, _, _ = import_mesh(STL, spec(units="mm"), {}, "s", rng_seed=0)
    names = np.asarray(MATERIAL_NAMES)
    picks = set()
    for seed in range(1, 9):
        mesh, _, _ = import_mesh(STL, spec(units="mm"), {}, "s", rng_seed=seed)
        again, _, _ = import_mesh(STL, spec(units="mm"), {}, "s", rng_seed=seed)
        assert np.array_equal(mesh.material_id, again.material_id)
        np.testing.assert_array_equal(mesh.faces, first.faces)  # geometry does not depend on the seed
        for cat in ("floor", "wall", "ceiling"):
            m = set(names[mesh.material_id[cats(mesh) == cat]])
            assert len(m) == 1 and m <= set(candidates(cat))
            picks |= {(cat, *m)}
    assert len(picks) > 3  # several candidates drawn
    assert set(names[first.material_id[first.category_id == category_id("floor")]]) == {import_default("floor")}


def test_saved_scene_round_trips(stl, tmp_path):
    mesh, _, report = stl
    mesh.save(tmp_path / "m.ply")
    again = SceneMesh.load(tmp_path / "m.ply")
    assert np.array_equal(again.category_id, mesh.category_id) and np.allclose(again.vertices, mesh.vertices)
    assert report.to_dict()["groups"][0]["face_categories"] == report.category_faces


# ----------------------------------------------------------------------------------- mapping files
def test_load_mapping_files():
    mapping = load_mapping(LIVING_MAPPING)
    assert set(mapping.names) == set(LIVING_GROUPS) and mapping.category_of("Couch") == "sofa"
    assert not any(e.pinned for e in mapping.names.values()) and mapping.default is None
    assert load_mapping(None) == ImportMapping()
    assert all(e.category in MPCAT40 for e in load_mapping(GLB_MAPPING).names.values())


def test_load_mapping_default(tmp_path):
    path = tmp_path / "m.yaml"
    path.write_text("names:\n  Couch: sofa\ndefault: auto\n")
    mapping = load_mapping(path)
    assert mapping.names == {"Couch": MappingEntry("sofa")} and mapping.default == "auto"
    assert ImportMapping.coerce({"Couch": "sofa", DEFAULT_KEY: "auto"}).names == mapping.names


@pytest.mark.parametrize("text, needle", [
    ("names:\n  Couch: settee\n", "names.Couch"),
    ("names:\n  Couch: 3\n", "names.Couch"),
    ("names: [unclosed\n", "malformed"),
    ("- a\n- b\n", "YAML mapping"),
    ("names: [a, b]\n", "'names'"),
    ("nams: {}\n", "'nams'"),
    ("default: floorz\n", "default"),
    ("names:\n  couch: sofa\n  COUCH: bed\n", "COUCH"),
    # materials (names entries, categories:) and semantic labels
    ("names:\n  Walls: {category: wall, material: concret}\n", "names.Walls.material: unknown material 'concret'"),
    ("names:\n  Walls: {category: wall, absorption: [0.1, 0.2, 0.3]}\n", "names.Walls.absorption: needs 6 values"),
    ("names:\n  Walls: {category: wall, absorption: [0.1, 0.2, 0.3, 0.4, 1.2, 0.1]}\n",
     "names.Walls.absorption[4] (2000 Hz) = 1.2 outside [0, 1]"),
    ("names:\n  Walls: {category: wall, absorption: 0.3}\n", "names.Walls.absorption: needs 6 values"),
    ("names:\n  Walls: {category: wall, scattering: [0.1, 0.2]}\n", "names.Walls.scattering: needs 6 values"),
    ("names:\n  Walls: {category: wall, transmission: -0.1}\n", "names.Walls.transmission[0]"),
    ("names:\n  Walls: {category: wall, absorbtion: [0.1]}\n", "names.Walls: unknown key 'absorbtion'"),
    ("names:\n  Walls: {material: concrete}\n", "names.Walls: needs a 'category'"),
    ("names:\n  Walls: {category: wal}\n", "names.Walls.category: unknown category 'wal'"),
    ("categories:\n  floor: marble\n", "categories.floor: unknown material 'marble'"),
    ("categories:\n  floor: {absorption: [0.1, 0.1, 0.1, 0.1, 0.1, 2]}\n", "categories.floor.absorption[5]"),
    ("categories:\n  flor: carpet\n", "categories.flor: unknown category"),
    ("categories:\n  floor: {scattering: 0.2, category: wall}\n", "differs from the key"),
    ("categories:\n  floor: {}\n", "categories.floor: names no material"),
    ("ids: {3: wall}\n", "'ids' needs 'face_property'"),
    ("face_property: category_id\nlabels: nope.tsv\n", "labels: file"),
    ("face_property: category_id\nids: {x: wall}\n", "ids.x: a label value must be an integer"),
])
def test_bad_mapping_files(tmp_path, text, needle):
    path = tmp_path / "bad_mapping.yaml"
    path.write_text(text)
    with pytest.raises(MeshImportError) as err:
        load_mapping(path)
    msg = str(err.value)
    assert msg.startswith(f"{path}: ") and needle in msg and "\n" not in msg


def test_missing_mapping_file(tmp_path):
    with pytest.raises(MeshImportError, match="nope.yaml"):
        load_mapping(tmp_path / "nope.yaml")


# ------------------------------------------------------------------------------------ bad meshes
TRI = "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n"


@pytest.mark.parametrize("name, content, options, needle", [
    ("missing.obj", None, {}, "not found"),
    ("empty.obj", b"", {}, "empty"),
    ("empty.stl", b"", {}, "empty"),
    ("corrupt.glb", os.urandom(300), {}, "cannot read"),
    ("corrupt.ply", b"ply\nformat binary_little_endian 1.0\nelement vertex 3\n" + bytes(range(256)) * 2, {},
     "cannot read"),
    ("corrupt.stl", bytes(range(256)) * 3, {}, "corrupt.stl"),
    ("corrupt.gltf", b'{"asset": {"version": "2.0"}, "meshes": [{"primitives": [{"attributes": {"POSITION": 7}}]}]}',
     {}, "cannot read"),
    ("words.obj", b"hello world\nthis is not a mesh\n", {}, "no triangles"),
    ("scene.fbx", b"abc", {}, "unsupported mesh format"),
    ("noext", b"abc", {}, "unsupported mesh format"),
    ("nan.obj", b"v 0 0 0\nv 1 0 0\nv nan 1 0\nf 1 2 3\n", {}, "NaN/inf"),
    ("inf.obj", b"v 0 0 0\nv 1 0 0\nv 0 inf 0\nf 1 2 3\n", {}, "NaN/inf"),
    ("points.obj", b"v 0 0 0\nv 1 0 0\nv 0 1 0\n", {}, "no triangles"),
    ("degenerate.obj", b"v 0 0 0\nv 1 0 0\nv 2 0 0\nf 1 2 3\n", {}, "degenerate"),
    ("units.obj", TRI.encode(), {"units": "furlong"}, "units"),
    ("scale.obj", TRI.encode(), {"unit_scale": -1.0}, "unit_scale"),
    ("axis.obj", TRI.encode(), {"up_axis": "w"}, "up_axis"),
    ("default.obj", TRI.encode(), {"default_category": "bogus"}, "default_category"),
    ("wallonly.obj", TRI.encode(), {"default_category": "wall"}, "no upward-facing floor"),
])
def test_bad_inputs_name_the_file(tmp_path, name, content, options, needle):
    path = tmp_path / name
    if content is not None:
        path.write_bytes(content)
    the_spec = ImportSpec.model_construct(path="unused", **options)  # bypass pydantic to reach our checks
    with pytest.raises(MeshImportError) as err:
        import_mesh(path, the_spec, {}, "bad")
    msg = str(err.value)
    assert name in msg and needle in msg and "\n" not in msg


def test_mapping_with_unknown_category_names_the_key(tmp_path):
    with pytest.raises(MeshImportError, match=r"pffdtd_living_room.obj.*'Couch'.*settee"):
        import_mesh(LIVING, spec(), {"Couch": "settee"}, "lr")


def test_no_floor_names_the_groups(tmp_path):
    with pytest.raises(MeshImportError) as err:
        # with category_names off, the group called "Floor" is no floor either
        import_mesh(LIVING, spec(default_category="wall"),
                    ImportMapping({"Couch": MappingEntry("sofa")}, category_names=False), "lr")
    msg = str(err.value)
    assert "pffdtd_living_room.obj" in msg and "Couch" in msg and "Walls" in msg and "Floor" in msg
