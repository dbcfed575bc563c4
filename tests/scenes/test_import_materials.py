"""Materials in imports: named and inline materials in mapping files, residential defaults and name
hints, semantic PLY labels, glTF node names as categories, and the scene's materials reaching the
rir stage (its mesh hash, its MaterialTable and the engine's material JSON)."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
import trimesh

from anavi.acoustics.backends.rlr import material_database, material_label
from anavi.acoustics.material_assignment import MaterialTable, assign_materials, scene_acoustics
from anavi.config import ImportSpec, MaterialRandomisation, RirParams, ScenesParams
from anavi.scenes.analytic_boxes import shoebox
from anavi.scenes.importer import MeshImportError, import_mesh, load_mapping
from anavi.semantics.categories import MPCAT40, category_id
from anavi.semantics.materials import MATERIAL_NAMES, SURFACE_ID_BASE, material
from anavi.semantics.mesh import SceneMesh
from anavi.stages.rir import RirChunk, rir_unit_key
from anavi.stages.scenes import SceneSpec, build_scene
from tests.support.acoustics import write_room_obj

PANEL = [0.3, 0.6, 0.9, 0.9, 0.8, 0.7]


MAPPING = f"""names:
  Walls: {{category: wall, material: concrete}}
  Panel: {{category: wall, absorption: {PANEL}, scattering: 0.3}}
  Floor_Carpet: floor
  Ceiling: ceiling
default: auto
"""


@pytest.fixture()
def room(tmp_path):
    obj = write_room_obj(tmp_path / "room.obj", {"wall": "Walls", "floor": "Floor_Carpet", "ceiling": "Ceiling"})
    mp = tmp_path / "room.yaml"
    mp.write_text(MAPPING)
    return obj, mp


def names_of(mesh: SceneMesh) -> np.ndarray:
    return np.asarray(MATERIAL_NAMES)[mesh.material_id]


def test_named_and_inline_materials_travel_with_the_mesh(room, tmp_path):
    obj, mp = room
    mesh, _, report = import_mesh(obj, ImportSpec(path=str(obj)), load_mapping(mp), "room")
    by_name = {g.name: g for g in report.groups}
    assert by_name["Walls"].materials == {"wall": "concrete [names.Walls]"}
    assert by_name["Panel"].materials == {"wall": "inline (absorption, scattering; base plaster) [names.Panel]"}
    assert by_name["Floor_Carpet"].materials == {"floor": "carpet (name hint)"}  # the name asks for carpet
    assert by_name["Ceiling"].materials == {"ceiling": "plaster (default)"}
    assert [s.name for s in mesh.surfaces] == ["names.Walls", "names.Panel"]
    panel = mesh.surfaces[1]
    assert panel.absorption == tuple(PANEL) and panel.scattering == (0.3,) * 6 and panel.transmission is None
    # per face: the base material for pictures, the surface for acoustics
    sel = mesh.surface_id == 1
    assert sel.sum() == 24 and set(names_of(mesh)[sel]) == {"plaster"}
    assert set(mesh.acoustic_ids[sel]) == {SURFACE_ID_BASE + 1}
    assert set(names_of(mesh)[mesh.surface_id == 0]) == {"concrete"}
    # the PLY carries them: a saved and reloaded mesh has the same surfaces and ids
    mesh.save(tmp_path / "m.ply")
    again = SceneMesh.load(tmp_path / "m.ply")
    assert again.surfaces == mesh.surfaces and np.array_equal(again.surface_id, mesh.surface_id)
    # a mesh without surface materials is written as before (no extra property, no header lines)
    plain = shoebox(6, 5, 3).to_ply_bytes()
    assert b"surface_id" not in plain and b"anavi_surface" not in plain
    assert b"surface_id" in mesh.to_ply_bytes()


def test_table_uses_the_inline_coefficients_and_randomisation_keeps_them(room):
    obj, mp = room
    mesh, _, _ = import_mesh(obj, ImportSpec(path=str(obj)), load_mapping(mp), "room")
    table = MaterialTable.for_mesh(mesh)
    np.testing.assert_allclose(table.absorption[table.row(SURFACE_ID_BASE + 1)], PANEL)
    np.testing.assert_allclose(table.scattering[table.row(SURFACE_ID_BASE + 1)], 0.3)
    np.testing.assert_allclose(table.absorption[table.row(SURFACE_ID_BASE)], material("concrete").absorption)
    assert table.name_of(SURFACE_ID_BASE + 1) == "names.Panel" and table.base_of(SURFACE_ID_BASE + 1) == "plaster"
    rnd = MaterialRandomisation(enabled=True, coefficient_noise_std=0.05, seed=3)
    changed = False
    for seed in range(6):
        out, t = assign_materials(mesh, rnd, seed)
        pinned = out.surface_id >= 0
        assert np.array_equal(out.material_id[pinned], mesh.material_id[pinned])
        np.testing.assert_allclose(t.absorption[t.row(SURFACE_ID_BASE + 1)], PANEL)  # no noise on stated ones
        np.testing.assert_allclose(t.absorption[t.row(SURFACE_ID_BASE)], material("concrete").absorption)
        changed |= not np.array_equal(out.material_id[~pinned], mesh.material_id[~pinned])
    assert changed  # the faces the mapping left open are drawn among candidates


def test_the_scene_reaches_the_rir_stage_and_its_cache_key(room, tmp_path):
    obj, mp = room
    imp = ImportSpec(path=str(obj), mapping=str(mp), scene_id="room")
    rows, keys = {}, {}
    for variant, text in (("a", MAPPING), ("b", MAPPING.replace("0.3, 0.6", "0.35, 0.6"))):
        mp.write_text(text)
        out = tmp_path / f"scenes_{variant}"
        rows[variant] = build_scene(SceneSpec("room", "test", "imported", -1, imp), ScenesParams(), out)
        assert "names.Panel=inline (absorption, scattering; base plaster)" in rows[variant]["materials"]
        mesh_path = str(out / rows[variant]["mesh_path"])
        chunk = RirChunk("room", "test", 0, mesh_path, rows[variant]["mesh_sha256"], ())
        keys[variant] = rir_unit_key(chunk, RirParams())
        mesh, table = scene_acoustics(mesh_path, rows[variant]["mesh_sha256"],
                                      MaterialRandomisation().model_dump_json(), True, "room")
        # the engine's material JSON, read back as the engine reads it
        db = json.loads(json.dumps(material_database(table)))
        entry = next(m for m in db["materials"] if m["labels"] == [material_label(SURFACE_ID_BASE + 1)])
        assert entry["name"].startswith("names.Panel")
        want = PANEL if variant == "a" else [0.35, *PANEL[1:]]
        np.testing.assert_allclose(entry["absorption"][1::2], want)
        np.testing.assert_allclose(entry["absorption"][0::2], [125, 250, 500, 1000, 2000, 4000])
        np.testing.assert_allclose(entry["scattering"][1::2], 0.3)
        concrete = next(m for m in db["materials"] if m["labels"] == [material_label(SURFACE_ID_BASE)])
        np.testing.assert_allclose(concrete["absorption"][1::2], material("concrete").absorption)
        assert {e["labels"][0] for e in db["materials"][1:]} == {material_label(m) for m in np.unique(mesh.acoustic_ids)}
    assert rows["a"]["mesh_sha256"] != rows["b"]["mesh_sha256"]  # the scenes output changes
    assert keys["a"] != keys["b"]  # and so does the rir stage's cache key


def test_categories_section_sets_every_open_face(room, tmp_path):
    obj, _ = room
    mp = tmp_path / "cats.yaml"
    mp.write_text("names: {Walls: wall, Panel: wall, Floor_Carpet: floor, Ceiling: ceiling}\n"
                  "categories:\n  ceiling: acoustic_tile\n  wall: {material: brick, scattering: 0.2}\n")
    mesh, _, report = import_mesh(obj, ImportSpec(path=str(obj)), load_mapping(mp), "room")
    cats = np.asarray(MPCAT40)[mesh.category_id]
    assert set(names_of(mesh)[cats == "ceiling"]) == {"acoustic_tile"}
    assert set(names_of(mesh)[cats == "wall"]) == {"brick"}
    assert {r.key: r.how for r in report.materials} == {
        "categories.wall": "categories", "categories.ceiling": "categories", "names.Floor_Carpet": "name hint"}
    table = MaterialTable.for_mesh(mesh)
    wall = table.row(int(mesh.acoustic_ids[cats == "wall"][0]))
    np.testing.assert_allclose(table.scattering[wall], 0.2)
    np.testing.assert_allclose(table.absorption[wall], material("brick").absorption)


# ---------------------------------------------------------------------------------- semantic scans
def box_faces():
    """A 4 x 3 x 2.5 m room as one closed box (12 triangles) and each face's mpcat40 category."""
    box = trimesh.creation.box(extents=(4, 3, 2.5), transform=trimesh.transformations.translation_matrix((2, 1.5, 1.25)))
    nz = np.round(box.face_normals[:, 2])
    cats = np.where(nz < 0, "floor", np.where(nz > 0, "ceiling", "wall"))  # outward normals of the box
    return box, cats


def write_semantic_ply(path: Path, prop: str, values: np.ndarray) -> Path:
    box, _ = box_faces()
    box.face_attributes[prop] = np.asarray(values, dtype=np.int32)
    path.write_bytes(box.export(file_type="ply", include_attributes=True))
    return path


def test_semantic_ply_with_mpcat40_indices(tmp_path):
    _, cats = box_faces()
    ply = write_semantic_ply(tmp_path / "scan.ply", "category_id", [category_id(c) for c in cats])
    mp = tmp_path / "scan.yaml"
    mp.write_text("face_property: category_id\nlabels: mpcat40\n")
    mesh, _, report = import_mesh(ply, ImportSpec(path=str(ply)), load_mapping(mp), "scan")
    assert report.category_faces == {"wall": 8, "floor": 2, "ceiling": 2}
    assert {g.name: g.category for g in report.groups} == {
        f"category_id={category_id(c)}": c for c in ("wall", "floor", "ceiling")}
    assert all(g.category_from == "labels" for g in report.groups) and report.unmapped_names == ()
    n = mesh.face_normals()
    got = np.asarray(MPCAT40)[mesh.category_id]
    assert (n[got == "floor", 2] > 0.99).all() and (n[got == "ceiling", 2] < -0.99).all()  # normals into the air
    assert "category_id" in report.face_properties


def test_semantic_ply_raw_ids_with_a_category_table_and_ids(tmp_path):
    _, cats = box_faces()
    raw = {"wall": 7, "floor": 12, "ceiling": 20}
    values = np.array([raw[c] for c in cats])
    values[0] = 99  # a label the table does not know: default (auto) classifies it
    ply = write_semantic_ply(tmp_path / "house.ply", "face_category", values)
    (tmp_path / "category_mapping.tsv").write_text(
        "index\traw_category\tcategory\tmpcat40index\tmpcat40\n7\twall\twall\t1\twall\n"
        "12\trug\tfloor\t2\tfloor\n20\tceiling\tceiling\t17\tceiling\n")
    mp = tmp_path / "house.yaml"
    mp.write_text("face_property: face_category\nlabels: category_mapping.tsv\n"
                  "ids:\n  7: {category: wall, material: concrete}\n")
    _, _, report = import_mesh(ply, ImportSpec(path=str(ply)), load_mapping(mp), "house")
    # faces come grouped by label; the unknown label 99 (a wall triangle) is classified by its normal
    assert report.category_faces == {"wall": 8, "floor": 2, "ceiling": 2}
    assert report.unmapped_names == ("face_category=99",)
    by_name = {g.name: g for g in report.groups}
    assert by_name["face_category=7"].materials == {"wall": "concrete [ids.7]"}
    assert by_name["face_category=12"].materials == {"floor": "carpet (name hint)"}  # raw label "rug"
    assert by_name["face_category=12"].names == ("face_category=12", "rug")


def test_semantic_ply_object_ids_with_a_house_file(tmp_path):
    box, cats = box_faces()
    _, objects = np.unique(np.round(box.face_normals), axis=0, return_inverse=True)  # one object per side
    objects = objects.ravel()
    ply = write_semantic_ply(tmp_path / "x_semantic.ply", "object_id", objects)
    cat_index = {"wall": 0, "floor": 1, "ceiling": 2}
    lines = ["ASCII 1.1", "H name - 0 0 0 0 0 6 3 1 0 1  0 0 0 0 0  0 0 0 4 3 2.5  0 0 0 0 0",
             "C 0 1 wall 1 wall 0 0 0 0 0", "C 1 2 floor tiles 2 floor 0 0 0 0 0",
             "C 2 4 ceiling 17 ceiling 0 0 0 0 0"]
    for obj in range(6):
        cat = cats[np.flatnonzero(objects == obj)[0]]
        lines.append(f"O {obj} 0 {cat_index[cat]} 0 0 0  1 0 0  0 1 0  1 1 1 0 0 0 0 0 0 0 0")
    (tmp_path / "x.house").write_text("\n".join(lines) + "\n")
    mp = tmp_path / "x.yaml"
    mp.write_text("face_property: object_id\nlabels: x.house\n")
    _, _, report = import_mesh(ply, ImportSpec(path=str(ply)), load_mapping(mp), "x")
    assert report.category_faces == {"wall": 8, "floor": 2, "ceiling": 2}
    floor = next(g for g in report.groups if g.category == "floor")
    assert floor.names[1] == "floor tiles" and floor.materials == {"floor": "ceramic_tile (name hint)"}


def test_semantic_errors_name_the_file(tmp_path):
    _, cats = box_faces()
    ply = write_semantic_ply(tmp_path / "scan.ply", "category_id", [category_id(c) for c in cats])
    mp = tmp_path / "m.yaml"
    mp.write_text("face_property: segment_id\nlabels: mpcat40\n")
    with pytest.raises(MeshImportError, match=r"scan.ply: no face property 'segment_id' .*category_id"):
        import_mesh(ply, ImportSpec(path=str(ply)), load_mapping(mp), "scan")
    obj = write_room_obj(tmp_path / "room.obj", {"wall": "Walls", "floor": "Floor", "ceiling": "Ceiling"})
    with pytest.raises(MeshImportError, match="only a PLY file has"):
        import_mesh(obj, ImportSpec(path=str(obj)), load_mapping(mp), "room")
    (tmp_path / "bad.tsv").write_text("index\tmpcat40\nseven\twall\n")
    mp.write_text("face_property: category_id\nlabels: bad.tsv\n")
    with pytest.raises(MeshImportError, match=r"bad.tsv: row 2: 'index' must be an integer"):
        load_mapping(mp)


def test_gltf_node_names_are_categories(tmp_path):
    box, cats = box_faces()
    scene = trimesh.Scene()
    for name, cat in (("wall.001", "wall"), ("Floor", "floor"), ("ceiling_2", "ceiling")):
        part = trimesh.Trimesh(box.vertices, box.faces[cats == cat], process=False)
        scene.add_geometry(part, node_name=name, geom_name=f"mesh_{name}")
    glb = tmp_path / "room.glb"
    glb.write_bytes(scene.export(file_type="glb"))
    _, _, report = import_mesh(glb, ImportSpec(path=str(glb), up_axis="z"), None, "room")
    assert {g.name: (g.category, g.category_from) for g in report.groups} == {
        "wall.001": ("wall", "name"), "Floor": ("floor", "name"), "ceiling_2": ("ceiling", "name")}
    assert report.category_faces == {"wall": 8, "floor": 2, "ceiling": 2} and report.unmapped_names == ()


def test_the_documented_import_defaults_are_the_codes():
    """docs/materials.md's table of import defaults lists every category with the material it gets."""
    from anavi.semantics.materials import import_default

    doc = (Path(__file__).resolve().parents[2] / "docs" / "materials.md").read_text()
    documented = {}
    for line in doc.splitlines():
        cells = [c.strip() for c in line.strip().strip("|").split("|")]
        if len(cells) == 5 and cells[1].startswith("`"):
            for cat in cells[0].split(", "):
                documented[cat] = (cells[1].strip("`"), cells[2])
    with_candidates = [c for c in MPCAT40 if _has_candidates(c)]
    assert set(documented) == set(with_candidates)
    for cat, (mat, absorption) in documented.items():
        assert import_default(cat) == mat, cat
        assert absorption == ", ".join(f"{a:.2f}" for a in material(mat).absorption), cat
    assert documented["wall"][0] == documented["ceiling"][0] == "plaster" and documented["floor"][0] == "wood_floor"


def _has_candidates(cat) -> bool:
    from anavi.semantics.materials import MaterialError, candidates

    try:
        return bool(candidates(cat))
    except MaterialError:  # a category without candidates
        return False
