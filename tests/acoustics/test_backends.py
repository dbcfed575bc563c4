"""The backend interface, the material table and assignment, and the shared input checks."""

from __future__ import annotations

import json

import numpy as np
import pytest

from anavi.acoustics import material_assignment
from anavi.acoustics.backends import AcousticBackend, AcousticInputError, SimulationError, make_backend
from anavi.acoustics.backends.base import check_ir, inside_solid
from anavi.acoustics.backends.pra import PyroomacousticsBackend, air_volume, wall_polygons
from anavi.acoustics.backends.rlr import RlrBackend, material_database, material_label
from anavi.acoustics.material_assignment import MaterialTable, assign_materials
from anavi.config import MaterialRandomisation, PyroomacousticsParams, RirParams, RlrParams
from anavi.scenes.analytic_boxes import boxes_mesh, shell_boxes, shoebox, solid_box
from anavi.semantics.categories import MPCAT40
from anavi.semantics.materials import MATERIAL_NAMES, MaterialError, candidates, material, material_id
from anavi.semantics.mesh import SceneMesh

SRC = [1.5, 2.0, 1.2]
LIS = [[4.3, 3.1, 1.6], [2.0, 4.0, 1.5], [5.0, 1.0, 0.8]]


@pytest.fixture(scope="module")
def room():
    return shoebox(6, 5, 3)


@pytest.fixture(scope="module")
def fast_rlr():
    return RlrBackend(RlrParams(indirect_ray_count=300))


# ----------------------------------------------------------------------------- factory and settings
def test_make_backend_names_and_types():
    rlr = make_backend(RirParams())
    pra = make_backend(RirParams(backend="pyroomacoustics"))
    assert isinstance(rlr, RlrBackend) and isinstance(rlr, AcousticBackend)
    assert isinstance(pra, PyroomacousticsBackend)
    assert (rlr.name, rlr.sample_rate) == ("rlr", 44100)
    assert (pra.name, pra.sample_rate) == ("pyroomacoustics", 44100)


def test_settings_are_json_and_hash_tracks_them():
    a, b = RlrBackend(RlrParams()), RlrBackend(RlrParams())
    s = a.settings()
    assert json.loads(json.dumps(s)) == s
    assert s["engine_config"]["global_volume"] == 0.25  # habitat-sim's default, not the package's 1.0
    assert s["engine_config"]["indirect_ray_count"] == 5000 and s["engine_config"]["thread_count"] == 1
    assert s["engine_config"]["max_ir_length"] == 4.0 and s["channel_layout"] == "mono"
    assert len(a.settings_hash()) == 16 and a.settings_hash() == b.settings_hash()
    assert RlrBackend(RlrParams(indirect_ray_count=1000)).settings_hash() != a.settings_hash()
    p = PyroomacousticsBackend()
    assert json.loads(json.dumps(p.settings()))["params"]["max_order"] == 3
    assert p.settings_hash() != PyroomacousticsBackend(PyroomacousticsParams(max_order=2)).settings_hash()


# ----------------------------------------------------------------------------- rlr
def test_rlr_returns_calls_by_listeners_float32(room, fast_rlr):
    irs = fast_rlr.simulate(room, MaterialTable.for_mesh(room), SRC, LIS, calls=2)
    assert len(irs) == 2 and all(len(call) == 3 for call in irs)
    for call in irs:
        for ir in call:
            assert ir.dtype == np.float32 and ir.ndim == 1 and len(ir) > 1000 and np.isfinite(ir).all()
            assert np.abs(ir).max() > 0


def test_rlr_truncates_to_max_ir_length(room):
    backend = RlrBackend(RlrParams(indirect_ray_count=300, max_ir_length_s=0.25))
    irs = backend.simulate(room, MaterialTable.for_mesh(room), SRC, LIS[:1])
    assert len(irs[0][0]) == int(0.25 * 44100)


def test_material_database_format():
    table = MaterialTable.from_database([material_id("carpet"), material_id("ceramic_tile"), material_id("ceramic")])
    db = material_database(table)
    names = [m["name"] for m in db["materials"]]
    assert names[0] == "Default" and len(names) == 4
    labels = [m["labels"][0] for m in db["materials"]]
    for i, a in enumerate(labels):  # no label is a substring of another (the engine matches substrings)
        assert all(a.lower() not in b.lower() for j, b in enumerate(labels) if j != i)
    carpet = db["materials"][1]
    assert carpet["labels"] == [material_label(material_id("carpet"))]
    assert carpet["absorption"] == pytest.approx([125, .01, 250, .05, 500, .10, 1000, .20, 2000, .45, 4000, .65])
    for key in ("scattering", "transmission", "damping"):
        assert len(carpet[key]) % 2 == 0
    assert isinstance(carpet["density"], float) and isinstance(carpet["speed"], float)


def test_material_changes_the_ir(room, fast_rlr):
    """A reflective room is louder and rings longer than an absorbing one: the JSON reaches the engine."""
    ids = np.unique(room.material_id)
    out = {}
    for a in (0.02, 0.9):
        ir = fast_rlr.simulate(room, MaterialTable.uniform(ids, a), SRC, LIS[:1])[0][0]
        energy = np.cumsum(ir.astype(np.float64)[::-1] ** 2)[::-1]
        out[a] = (float(energy[0]), int(np.flatnonzero(energy > 1e-3 * energy[0])[-1]))
    assert out[0.9][0] < 0.3 * out[0.02][0]
    assert out[0.9][1] < 0.5 * out[0.02][1]


def test_per_material_groups_reach_the_engine(fast_rlr):
    """Changing only the floor's material changes the IR, the others kept."""
    mesh = shoebox(6, 5, 3, floor="carpet", wall="plaster", ceiling="plaster")
    base = MaterialTable.for_mesh(mesh)
    row = base.row(material_id("carpet"))
    absorbing = base.absorption.copy()
    absorbing[row] = 1.0
    changed = MaterialTable(base.material_ids, absorbing, base.scattering, base.transmission)
    a = fast_rlr.simulate(mesh, base, SRC, LIS[:1])[0][0]
    b = fast_rlr.simulate(mesh, changed, SRC, LIS[:1])[0][0]
    assert np.sum(b.astype(np.float64) ** 2) < 0.9 * np.sum(a.astype(np.float64) ** 2)


def test_rlr_engine_failure_is_a_simulation_error(room, monkeypatch):
    import rlr_audio_propagation

    class EmptyContext(rlr_audio_propagation.Context):
        def get_ir_channel(self, *args):
            return []

    monkeypatch.setattr(rlr_audio_propagation, "Context", EmptyContext)
    with pytest.raises(SimulationError, match="empty impulse response"):
        RlrBackend(RlrParams(indirect_ray_count=100)).simulate(room, MaterialTable.for_mesh(room), SRC, LIS[:1])


def test_check_ir():
    with pytest.raises(SimulationError, match="empty"):
        check_ir(np.zeros(0), "x")
    with pytest.raises(SimulationError, match="non-finite"):
        check_ir(np.array([0.0, np.nan, 1.0]), "x")
    assert check_ir([0.0, 1.0], "x").dtype == np.float32


def test_mesh_material_missing_from_table_is_rejected(room, fast_rlr):
    table = MaterialTable.from_database([material_id("carpet")])
    with pytest.raises(AcousticInputError, match="does not define"):
        fast_rlr.simulate(room, table, SRC, LIS[:1])


def test_bad_calls_and_shapes(room, fast_rlr):
    table = MaterialTable.for_mesh(room)
    with pytest.raises(AcousticInputError, match="calls"):
        fast_rlr.simulate(room, table, SRC, LIS, calls=0)
    with pytest.raises(AcousticInputError, match="source_xyz: expected shape"):
        fast_rlr.simulate(room, table, [1.0, 2.0], LIS)
    with pytest.raises(AcousticInputError, match=r"listeners_xyz\[1\]: non-finite"):
        fast_rlr.simulate(room, table, SRC, [[1.0, 1.0, 1.0], [np.nan, 1.0, 1.0]])


# ----------------------------------------------------------------------------- inside-a-solid test
def test_inside_solid_boxes_and_open_scenes():
    mesh = boxes_mesh(shell_boxes(0, 0, 6, 5, 3) +
                      [((2.0, 2.0, 0.0), (3.0, 3.0, 0.8), "table", "thick_wood")])
    pts = np.array([[1.0, 1.0, 1.0],   # air
                    [2.5, 2.5, 0.4],   # in the table
                    [2.5, 2.5, 0.9],   # just above the table
                    [-0.1, 2.0, 1.5],  # in a wall slab
                    [3.0, 2.0, -0.1]])  # in the floor slab
    np.testing.assert_array_equal(inside_solid(mesh, pts), [False, True, False, True, True])
    floor_only = boxes_mesh([((0, 0, -0.2), (5, 5, 0), "floor", "carpet")])
    np.testing.assert_array_equal(inside_solid(floor_only, [[2.0, 2.0, 0.1], [2.0, 2.0, -0.1]]), [False, True])


# ----------------------------------------------------------------------------- pyroomacoustics
def test_wall_polygons_merge_box_faces_into_quads(room):
    polys = wall_polygons(room)
    assert len(polys) == 6 * 6  # 6 slabs x 6 faces, each two triangles merged
    assert all(len(corners) == 4 for corners, _ in polys)
    tri = solid_box((0, 0, 0), (1, 2, 3))
    split = SceneMesh(tri[0], tri[1], np.zeros(12), np.r_[0, np.ones(11)])  # one face's triangles differ
    polys = wall_polygons(split)
    assert sorted(len(c) for c, _ in polys) == [3, 3, 4, 4, 4, 4, 4]
    assert sorted(mid for c, mid in polys if len(c) == 3) == [0, 1]


def test_air_volume_of_slab_room_and_inverted_shell(room):
    assert air_volume(room) == pytest.approx(6 * 5 * 3)
    v, f = solid_box((0, 0, 0), (4, 3, 2.5))
    shell = SceneMesh(v, f[:, ::-1], np.zeros(12), np.zeros(12))  # normals into the box: air inside
    assert air_volume(shell) == pytest.approx(30.0)


def test_pyroomacoustics_shapes_and_seeding(room):
    backend = PyroomacousticsBackend(PyroomacousticsParams(max_order=1, n_rays=300))
    table = MaterialTable.for_mesh(room)
    irs = backend.simulate(room, table, SRC, LIS[:2], calls=2)
    assert len(irs) == 2 and all(len(c) == 2 for c in irs)
    assert all(ir.dtype == np.float32 and ir.ndim == 1 and np.isfinite(ir).all() for c in irs for ir in c)
    moved = backend.simulate(room, table, [1.6, 2.0, 1.2], LIS[:2])  # another input, another seed
    assert not np.array_equal(moved[0][0][:1000], irs[0][0][:1000])


# ----------------------------------------------------------------------------- material table
def test_material_table_validation_and_hash():
    t = MaterialTable.from_database()
    assert t.names == MATERIAL_NAMES and t.absorption.shape == (len(MATERIAL_NAMES), 6)
    assert t.hash() == MaterialTable.from_database().hash() and len(t.hash()) == 16
    assert json.loads(json.dumps(t.to_dict()))["materials"][0]["name"] == MATERIAL_NAMES[0]
    noisy = MaterialTable(t.material_ids, np.clip(t.absorption + 0.01, 0, 1), t.scattering, t.transmission)
    assert noisy.hash() != t.hash()
    with pytest.raises(AcousticInputError, match=r"transmission: material 'carpet' band 125 Hz = nan"):
        bad = t.transmission.copy()
        bad[0, 0] = np.nan
        MaterialTable(t.material_ids, t.absorption, t.scattering, bad)
    with pytest.raises(AcousticInputError, match="expected shape"):
        MaterialTable(t.material_ids, t.absorption[:, :5], t.scattering, t.transmission)
    with pytest.raises(AcousticInputError, match="distinct"):
        MaterialTable([1, 1], np.zeros((2, 6)), np.zeros((2, 6)), np.zeros((2, 6)))
    with pytest.raises(AcousticInputError, match="does not define"):
        MaterialTable.uniform([0], 0.5).row(3)


def test_assign_materials_disabled_is_the_database(room):
    mesh, table = assign_materials(room, MaterialRandomisation(), scene_seed=7)
    assert mesh is room
    assert table.hash() == MaterialTable.for_mesh(room).hash()


def test_assign_materials_randomises_per_scene(room):
    params = MaterialRandomisation(enabled=True, coefficient_noise_std=0.05, seed=3)
    m1, t1 = assign_materials(room, params, scene_seed=11)
    m1b, t1b = assign_materials(room, params, scene_seed=11)
    assert t1.hash() == t1b.hash() and np.array_equal(m1.material_id, m1b.material_id)
    draws = [assign_materials(room, params, scene_seed=s) for s in range(12)]
    assert len({t.hash() for _, t in draws}) == 12
    for mesh, table in draws:
        np.testing.assert_array_equal(mesh.faces, room.faces)
        np.testing.assert_array_equal(mesh.category_id, room.category_id)
        for cat in np.unique(mesh.category_id):
            chosen = {MATERIAL_NAMES[i] for i in np.unique(mesh.material_id[mesh.category_id == cat])}
            assert chosen <= set(candidates(MPCAT40[cat]))
        table.check_covers(mesh)
        base = MaterialTable.for_mesh(mesh)
        np.testing.assert_array_equal(table.transmission, base.transmission)
        assert 0 < np.abs(table.absorption - base.absorption).mean() < 0.06
    used = {MATERIAL_NAMES[i] for mesh, _ in draws for i in np.unique(mesh.material_id)}
    assert len(used & set(candidates("floor"))) >= 2  # the floor material does vary across scenes


def test_assign_materials_without_candidates(room, monkeypatch):
    def no_floor(category):
        if category == "floor":
            raise MaterialError("no candidates")
        return candidates(category)

    monkeypatch.setattr(material_assignment, "candidates", no_floor)
    params = MaterialRandomisation(enabled=True, coefficient_noise_std=0.0)
    mesh, _ = assign_materials(room, params, scene_seed=1)
    floor = mesh.category_id == MPCAT40.index("floor")
    assert set(np.unique(mesh.material_id[floor])) == {material_id("carpet")}  # kept
    with pytest.raises(AcousticInputError, match="category 'floor' has no candidate materials"):
        assign_materials(room, params, scene_seed=1, allow_default_material=False)


def test_uniform_table_matches_database_row():
    t = MaterialTable.from_database([material_id("glass")])
    assert t.absorption[0].tolist() == list(material("glass").absorption)
