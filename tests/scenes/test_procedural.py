"""Procedural homes and offices: determinism, plan ranges, face semantics, reachability, normals.

Reachability is checked independently of the generator's own grid: a 0.1 m grid is rebuilt from the
mesh by casting rays straight down from 0.99 m (a cell is free when every sample hits an upward floor
face), obstacles are dilated by the 0.25 m robot radius, and every room connected to room 0 through
open doors (per the layout) must have cells in room 0's component.

Floor area tolerance: the sampled area is the footprint measured on the wall centre lines; cuts snap
to a 5 cm grid, so the centre-line area may differ from the sampled one by up to ~3 %.
"""

from __future__ import annotations

import math

import networkx as nx
import numpy as np
import pytest
import trimesh
from scipy import ndimage
from trimesh.ray.ray_pyembree import RayMeshIntersector

from anavi.config import ScenesParams
from anavi.scenes.floor_plan_preview import floor_plan_png, render_floor_plan
from anavi.scenes.geometry import BoxSet, Frame, box_triangles
from anavi.scenes.layout import ROOM_KINDS, SceneLayout
from anavi.scenes.procedural import GENERATOR_VERSION, SceneGenerationError, generate_scene
from anavi.semantics.categories import MPCAT40, category_id
from anavi.semantics.materials import MATERIAL_NAMES, candidates
from anavi.semantics.mesh import SceneMesh

AREA_TOL = 0.03

_cache: dict = {}


def _params(kind: str, area: float | None = None, **kw) -> ScenesParams:
    upd = dict(kw)
    if area is not None:
        upd["home_area_m2" if kind == "home" else "office_area_m2"] = (area, area)
    return ScenesParams().model_copy(update=upd)


def scene(kind: str, seed: int, area: float | None = None, **kw) -> tuple[SceneMesh, SceneLayout, ScenesParams]:
    key = (kind, seed, area, tuple(sorted(kw.items())))
    if key not in _cache:
        p = _params(kind, area, **kw)
        mesh, layout = generate_scene(p, kind, f"{kind}_{seed}", seed)
        _cache[key] = (mesh, layout, p)
    return _cache[key]


# a spread of small scenes plus the extremes of the default ranges (one large office)
CASES = [("home", 1, 30.0), ("home", 2, 60.0), ("home", 3, 120.0), ("home", 4, 200.0),
         ("office", 5, 150.0), ("office", 6, 600.0), ("home", 7, None), ("home", 8, None)]


def centre_line_area(layout: SceneLayout) -> float:
    t = layout.wall_thickness_m
    return sum((r.x1 - r.x0 + t) * (r.y1 - r.y0 + t) for r in layout.rooms)


# ------------------------------------------------------------------------------------ geometry helpers
def test_box_triangles_face_outwards():
    v, f = box_triangles((0, 0, 0), (1, 2, 3))
    tri = v[f]
    n = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    centre = np.array([0.5, 1.0, 1.5])
    assert (np.einsum("ij,ij->i", n, tri.mean(axis=1) - centre) > 0).all()
    mesh = trimesh.Trimesh(v, f, process=False)
    assert mesh.is_watertight and mesh.volume == pytest.approx(6.0)


def test_boxset_side_materials_and_frames():
    boxes = BoxSet()
    boxes.add((0, 0, 0), (1, 1, 1), "wall", ("plaster", "brick", "plaster", "plaster", "plaster", "plaster"))
    mesh = boxes.to_mesh()
    plus_x = mesh.face_normals()[:, 0] > 0.9
    assert set(np.asarray(MATERIAL_NAMES)[mesh.material_id[plus_x]]) == {"brick"}
    assert (mesh.category_id == category_id("wall")).all()
    with pytest.raises(ValueError):
        boxes.add((0, 0, 0), (1, 0, 1), "wall", "plaster")
    # a quarter turn maps local +u to +y and local +v to -x
    f = Frame(2.0, 1.0, 1)
    assert f.point(1.0, 0.0) == (2.0, 2.0) and f.point(0.0, 1.0) == (1.0, 1.0)
    r = f.rect(0, 0, 1, 0.5)
    assert (r.x0, r.y0, r.x1, r.y1) == (1.5, 1.0, 2.0, 2.0)


# ------------------------------------------------------------------------------------ determinism
def test_same_seed_same_bytes_different_seed_different_scene():
    p = _params("home", 70.0)
    m1, l1 = generate_scene(p, "home", "a", 11)
    m2, l2 = generate_scene(p, "home", "a", 11)
    assert m1.to_ply_bytes() == m2.to_ply_bytes()
    assert l1.to_json() == l2.to_json()
    m3, l3 = generate_scene(p, "home", "a", 12)
    assert m3.to_ply_bytes() != m1.to_ply_bytes()
    assert l3.to_json() != l1.to_json()
    assert SceneLayout.from_json(l1.to_json()) == l1
    assert isinstance(GENERATOR_VERSION, str) and GENERATOR_VERSION


def test_bad_arguments_raise():
    with pytest.raises(SceneGenerationError, match="kind"):
        generate_scene(ScenesParams(), "castle", "x", 0)  # type: ignore[arg-type]
    with pytest.raises(SceneGenerationError, match="seed"):
        generate_scene(ScenesParams(), "home", "x", -1)


# ------------------------------------------------------------------------------------ plan ranges
@pytest.mark.parametrize("kind, seed, area", CASES)
def test_plan_within_params(kind, seed, area):
    mesh, layout, p = scene(kind, seed, area)
    mesh.validate("test")
    lo_n, hi_n = p.n_spaces
    assert lo_n <= len(layout.rooms) <= hi_n
    a_lo, a_hi = p.home_area_m2 if kind == "home" else p.office_area_m2
    assert a_lo * (1 - AREA_TOL) <= centre_line_area(layout) <= a_hi * (1 + AREA_TOL)
    t = layout.wall_thickness_m
    assert p.wall_thickness_m[0] - 1e-9 <= t <= p.wall_thickness_m[1] + 1e-9
    heights = {round(r.ceiling_z - r.floor_z, 6) for r in layout.rooms}
    assert len(heights) == 1
    h = heights.pop()
    assert p.ceiling_height_m[0] - 0.005 <= h <= p.ceiling_height_m[1] + 0.005
    assert [r.room_id for r in layout.rooms] == list(range(len(layout.rooms)))
    for r in layout.rooms:
        assert r.kind in ROOM_KINDS and r.kind != "imported"
        assert r.floor_material in candidates("floor")
        assert r.wall_material in candidates("wall")
        assert r.ceiling_material in candidates("ceiling")
        short = min(r.x1 - r.x0, r.y1 - r.y0) + t  # centre-line width
        if r.kind == "corridor":
            assert 1.2 - 1e-6 <= short - t <= 2.1
        elif r.kind in ("bathroom", "storage", "hall"):
            assert short >= 1.6 - 1e-6
        else:
            assert short >= 2.6 - 1e-6, (r.kind, short)
        if r.kind == "bathroom":
            assert 3.0 <= r.area_m2 <= 9.0
    # scene frame: outer wall faces start at 0, floor top at z = 0, slabs below/above
    lo, hi = mesh.bounds
    assert lo[0] == pytest.approx(0.0) and lo[1] == pytest.approx(0.0)
    up_floor = (mesh.category_id == category_id("floor")) & (mesh.face_normals()[:, 2] > 0.9)
    assert np.allclose(mesh.vertices[mesh.faces[up_floor]][:, :, 2], 0.0)
    assert lo[2] == pytest.approx(-0.2) and hi[2] == pytest.approx(h + 0.2)
    # rooms tile without overlap and lie inside the footprint
    for a in layout.rooms:
        for b in layout.rooms:
            if a.room_id < b.room_id:
                assert min(a.x1, b.x1) - max(a.x0, b.x0) <= 1e-6 or min(a.y1, b.y1) - max(a.y0, b.y0) <= 1e-6


def test_more_area_more_rooms_and_n_spaces_respected():
    small = [len(scene("home", s, 40.0)[1].rooms) for s in range(20, 24)]
    large = [len(scene("home", s, 180.0)[1].rooms) for s in range(20, 24)]
    assert np.mean(large) > np.mean(small) + 3
    p = _params("home", 90.0, n_spaces=(3, 4))
    for s in range(3):
        _, layout = generate_scene(p, "home", "n", s)
        assert 3 <= len(layout.rooms) <= 4


@pytest.mark.parametrize("kind, seed, area", CASES)
def test_face_categories_and_materials_valid(kind, seed, area):
    mesh, layout, _ = scene(kind, seed, area)
    assert mesh.category_id.min() >= 0 and mesh.category_id.max() < len(MPCAT40)
    assert mesh.material_id.min() >= 0 and mesh.material_id.max() < len(MATERIAL_NAMES)
    pairs = set(zip(mesh.category_id.tolist(), mesh.material_id.tolist()))
    for c, m in pairs:
        assert MATERIAL_NAMES[m] in candidates(MPCAT40[c]), (MPCAT40[c], MATERIAL_NAMES[m])
    present = {MPCAT40[c] for c, _ in pairs}
    assert {"wall", "floor", "ceiling"} <= present
    for f in layout.furniture:
        assert f.material in candidates(f.category)


def test_scenes_differ_in_materials():
    walls = {scene("home", s, 50.0)[1].rooms[0].wall_material for s in range(30, 40)}
    floors = {r.floor_material for s in range(30, 40) for r in scene("home", s, 50.0)[1].rooms}
    assert len(walls) >= 2 and len(floors) >= 3
    office_ceilings = {r.ceiling_material for s in (5, 6) for r in scene("office", s, 150.0 if s == 5 else 600.0)[1].rooms
                       if r.kind in ("open_office", "office", "meeting_room")}
    assert office_ceilings <= {"acoustic_tile", "fissured_ceiling_tile", "plasterboard_ceiling"}


PUBLIC = {"living_room", "dining_room", "kitchen", "hall", "corridor", "open_office", "meeting_room"}


@pytest.mark.parametrize("kind", ["home", "office"])
def test_many_seeds_give_plausible_plans(kind):
    """Over many default-range seeds: sizes hold, and private rooms open onto public rooms."""
    p = ScenesParams()
    a_lo, a_hi = p.home_area_m2 if kind == "home" else p.office_area_m2
    for seed in range(200, 215):
        mesh, layout = generate_scene(p, kind, "s", seed)
        assert a_lo * (1 - AREA_TOL) <= centre_line_area(layout) <= a_hi * (1 + AREA_TOL)
        t = layout.wall_thickness_m
        n_bath = sum(r.kind == "bathroom" for r in layout.rooms)
        for r in layout.rooms:
            short = min(r.x1 - r.x0, r.y1 - r.y0) + t
            assert short >= (1.2 if r.kind == "corridor" else 1.6 if r.kind in ("bathroom", "storage", "hall")
                             else 2.6) - 1e-6, (seed, r)
        for d in (o for o in layout.openings if o.kind == "door"):
            kinds = {layout.rooms[i].kind for i in d.rooms}
            # a door joins two private rooms only for an en-suite bathroom in a home with two of them
            assert kinds & PUBLIC or (kinds == {"bathroom", "bedroom"} and n_bath >= 2), (seed, kinds)
        assert len(mesh.faces) < (6_000 if kind == "home" else 30_000)


# ------------------------------------------------------------------------------------ doors, windows
def _door_graphs(layout: SceneLayout) -> tuple[nx.MultiGraph, nx.MultiGraph]:
    every, open_ = nx.MultiGraph(), nx.MultiGraph()
    every.add_nodes_from(range(len(layout.rooms)))
    open_.add_nodes_from(range(len(layout.rooms)))
    for o in layout.openings:
        if o.kind == "door":
            every.add_edge(*o.rooms)
            if not o.closed:
                open_.add_edge(*o.rooms)
    return every, open_


@pytest.mark.parametrize("kind, seed, area", CASES)
def test_doors_and_windows_recorded(kind, seed, area):
    mesh, layout, p = scene(kind, seed, area)
    n = len(layout.rooms)
    doors = [o for o in layout.openings if o.kind == "door"]
    windows = [o for o in layout.openings if o.kind == "window"]
    assert len(doors) >= n - 1
    for d in doors:
        a, b = d.rooms
        assert 0 <= a < n and 0 <= b < n and a != b
        width = math.hypot(d.x1 - d.x0, d.y1 - d.y0)
        assert p.door_width_m[0] - 0.01 <= width <= p.door_width_m[1] + 0.01
        assert d.z0 == 0.0 and d.z1 == pytest.approx(p.door_height_m)
    for w in windows:
        assert w.rooms[1] == -1 and 0 <= w.rooms[0] < n and not w.closed
        assert 0.8 <= w.z0 <= 1.4 and w.z1 <= 2.1 + 1e-9
    every, open_ = _door_graphs(layout)
    assert nx.is_connected(every)  # every room has a way in, closed doors included
    reach = nx.node_connected_component(open_, 0)
    for r in range(n):  # rooms behind closed doors are single private rooms with no open door
        if r not in reach:
            assert layout.rooms[r].kind in ("bathroom", "bedroom", "storage", "office")
            assert open_.degree(r) == 0
    n_panels = (mesh.category_id == category_id("door")).sum() // 12
    assert n_panels == sum(d.closed for d in doors)
    n_panes = (mesh.category_id == category_id("window")).sum() // 12
    assert n_panes == len(windows)


def test_window_probability_and_closed_doors_extremes():
    mesh, layout, _ = scene("home", 3, 120.0, window_probability=0.0, closed_door_fraction=0.0)
    assert not [o for o in layout.openings if o.kind == "window"]
    assert not [o for o in layout.openings if o.kind == "door" and o.closed]
    assert not (mesh.category_id == category_id("window")).any()
    _, layout, _ = scene("home", 3, 120.0, window_probability=1.0, closed_door_fraction=1.0)
    windows = [o for o in layout.openings if o.kind == "window"]
    assert len(windows) >= 4
    assert any(o.closed for o in layout.openings if o.kind == "door")
    every, _ = _door_graphs(layout)
    assert nx.is_connected(every)


def test_no_furniture_in_front_of_doors():
    for kind, seed, area in CASES:
        _, layout, _ = scene(kind, seed, area)
        t = layout.wall_thickness_m
        for d in (o for o in layout.openings if o.kind == "door"):
            horizontal = abs(d.y1 - d.y0) < 1e-9
            a0, a1 = sorted((d.x0, d.x1) if horizontal else (d.y0, d.y1))
            c = d.y0 if horizontal else d.x0
            lo, hi = c - t / 2 - 0.95, c + t / 2 + 0.95
            for f in layout.furniture:
                if f.room_id not in d.rooms:
                    continue
                u0, u1 = (f.min_xyz[0], f.max_xyz[0]) if horizontal else (f.min_xyz[1], f.max_xyz[1])
                v0, v1 = (f.min_xyz[1], f.max_xyz[1]) if horizontal else (f.min_xyz[0], f.max_xyz[0])
                overlap = min(u1, a1 + 0.1) - max(u0, a0 - 0.1) > 1e-6 and min(v1, hi) - max(v0, lo) > 1e-6
                assert not overlap, (kind, seed, f.category, d)


# ------------------------------------------------------------------------------------ navigation
def _free_grid(mesh: SceneMesh, cell: float = 0.1) -> np.ndarray:
    """(nx, ny) cells whose every sample sees an upward floor face first when looking down from 0.99 m."""
    hi = mesh.bounds[1]
    nx_, ny_ = math.ceil(hi[0] / cell) + 2, math.ceil(hi[1] / cell) + 2
    offs = np.array([0.0213, 0.0713])
    gi, gj, oi, oj = np.meshgrid(np.arange(nx_), np.arange(ny_), offs, offs, indexing="ij")
    origins = np.stack([gi * cell + oi, gj * cell + oj, np.full(gi.shape, 0.99)], axis=-1).reshape(-1, 3)
    dirs = np.tile([0.0, 0.0, -1.0], (len(origins), 1))
    tm = mesh.to_trimesh()
    tri, ray = RayMeshIntersector(tm).intersects_id(origins, dirs, multiple_hits=False)
    ok = np.zeros(len(origins), dtype=bool)
    normals = mesh.face_normals()
    ok[ray] = (mesh.category_id[tri] == category_id("floor")) & (normals[tri, 2] > 0.9)
    return ok.reshape(nx_, ny_, 4).all(axis=-1)


@pytest.mark.parametrize("kind, seed, area", CASES[:6] + [("office", 9, 300.0), ("home", 10, 90.0)])
def test_rooms_reachable_through_open_doors(kind, seed, area):
    mesh, layout, _ = scene(kind, seed, area)
    free = _free_grid(mesh)
    r = 2.5
    ii, jj = np.mgrid[-2:3, -2:3]
    disk = ii ** 2 + jj ** 2 <= r ** 2
    free = ~ndimage.binary_dilation(~free, structure=disk)
    labels, _ = ndimage.label(free)
    xs = (np.arange(free.shape[0]) + 0.5) * 0.1
    ys = (np.arange(free.shape[1]) + 0.5) * 0.1

    def cells(room):
        m = ((xs >= room.x0) & (xs <= room.x1))[:, None] & ((ys >= room.y0) & (ys <= room.y1))[None, :]
        return labels[m & free]

    ref = np.bincount(cells(layout.rooms[0])).argmax()
    assert ref > 0
    _, open_ = _door_graphs(layout)
    for rid in sorted(nx.node_connected_component(open_, 0)):
        assert (cells(layout.rooms[rid]) == ref).any(), (kind, seed, rid, layout.rooms[rid].kind)


@pytest.mark.parametrize("kind, seed, area", CASES[:6])
def test_normals_face_the_air(kind, seed, area):
    mesh, layout, _ = scene(kind, seed, area)
    normals = mesh.face_normals()
    # irregular directions and origins: rays along exact diagonals through box edges graze them
    dirs = np.random.default_rng(0).normal(size=(26, 3))
    dirs /= np.linalg.norm(dirs, axis=1, keepdims=True)
    origins = []
    for r in layout.rooms:
        for fx, fy in ((0.5137, 0.4871), (0.2513, 0.3029), (0.7071, 0.6543)):
            p = np.array([r.x0 + fx * (r.x1 - r.x0), r.y0 + fy * (r.y1 - r.y0), 1.6137])
            inside = any(all(f.min_xyz[k] - 0.01 <= p[k] <= f.max_xyz[k] + 0.01 for k in range(3))
                         for f in layout.furniture)
            if not inside:
                origins.append(p)
    origins = np.repeat(np.array(origins), len(dirs), axis=0)
    d = np.tile(dirs, (len(origins) // len(dirs), 1))
    tri, ray, loc = RayMeshIntersector(mesh.to_trimesh()).intersects_id(origins, d, multiple_hits=False,
                                                                         return_locations=True)
    assert len(np.unique(ray)) == len(origins)  # the building is closed: every ray hits something
    dots = np.einsum("ij,ij->i", normals[tri], d[ray])
    assert (dots < 0).all()
    assert (np.linalg.norm(loc - origins[ray], axis=1) > 0.01).all()


# ------------------------------------------------------------------------------------ budget, options
def test_triangle_budget_and_furniture_switch():
    big, _, _ = scene("office", 6, 600.0)
    assert len(big.faces) < 30_000
    flat, layout, _ = scene("home", 2, 60.0)
    assert len(flat.faces) < 5_000 and layout.furniture
    bare, bare_layout, _ = scene("home", 2, 60.0, furniture=False)
    structural = {category_id(c) for c in ("wall", "floor", "ceiling", "door", "window")}
    assert set(np.unique(bare.category_id).tolist()) <= structural
    assert not bare_layout.furniture
    assert [r.kind for r in bare_layout.rooms] == [r.kind for r in layout.rooms]


def test_render_floor_plan_draws_and_handles_imported_layouts():
    mesh, layout, _ = scene("home", 2, 60.0)
    ax = render_floor_plan(mesh, layout)
    assert len(ax.collections) >= 3 and len(ax.texts) >= len(layout.rooms)
    png = floor_plan_png(mesh, layout, title="t", dpi=40)
    assert png[:8] == b"\x89PNG\r\n\x1a\n"
    bare = SceneLayout(scene_id="imp", kind="imported")
    ax2 = render_floor_plan(mesh, bare)
    assert len(ax2.collections) >= 2
