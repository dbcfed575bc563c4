"""Navigability grids on tiny box scenes with closed-form answers."""

from __future__ import annotations

import numpy as np
import pytest
import trimesh

from anavi.config import PosesParams
from anavi.scenes.layout import Room, SceneLayout
from anavi.scenes.navigability import NavGrid, NavigabilityError, compute_navigability, nav_graph
from anavi.semantics.categories import category_id
from anavi.semantics.materials import material_id
from anavi.semantics.mesh import SceneMesh

P = PosesParams()  # cell 0.1 m, robot radius 0.25 m, height 1 m, clearance 0.05 m, max step 0.2 m
CS, RAD = P.cell_size_m, P.robot_radius_m
MATERIAL = {"floor": "carpet", "wall": "gypsum_board", "ceiling": "acoustic_tile", "table": "thick_wood"}


# ------------------------------------------------------------------------- synthetic scenes
def box(lo, hi, cat):
    """A solid box (outward normals face the air), all faces of category ``cat``."""
    b = trimesh.creation.box(bounds=np.array([lo, hi], dtype=float))
    n = len(b.faces)
    return b.vertices, b.faces, np.full(n, category_id(cat)), np.full(n, material_id(MATERIAL.get(cat, "thick_wood")))


def merge(parts) -> SceneMesh:
    vs, fs, cs, ms, off = [], [], [], [], 0
    for v, f, c, m in parts:
        vs.append(v)
        fs.append(f + off)
        cs.append(c)
        ms.append(m)
        off += len(v)
    return SceneMesh(np.concatenate(vs), np.concatenate(fs), np.concatenate(cs), np.concatenate(ms)).validate()


def room_shell(w, d, h=2.6, t=0.15):
    """Floor slab, four walls and a ceiling around the free interior [0, w] x [0, d]."""
    return [
        box((-t, -t, -0.2), (w + t, d + t, 0.0), "floor"),
        box((-t, -t, h), (w + t, d + t, h + 0.2), "ceiling"),
        box((-t, -t, 0), (0, d + t, h), "wall"),
        box((w, -t, 0), (w + t, d + t, h), "wall"),
        box((0, -t, 0), (w, 0, h), "wall"),
        box((0, d, 0), (w, d + t, h), "wall"),
    ]


def wall_along_y(x0, x1, d, door=None, h=2.6):
    """An interior wall x0..x1 across the room (y from 0 to d), with an open door (y0, y1) up to 2.1 m."""
    if door is None:
        return [box((x0, 0, 0), (x1, d, h), "wall")]
    y0, y1 = door
    return [box((x0, 0, 0), (x1, y0, h), "wall"), box((x0, y1, 0), (x1, d, h), "wall"),
            box((x0, y0, 2.1), (x1, y1, h), "wall")]


def centres(grid):
    return grid.cell_centres()


# ------------------------------------------------------------------------------------ tests
def test_box_room_navigable_is_floor_shrunk_by_robot_radius():
    w, d = 4.0, 3.0
    grid = compute_navigability(merge(room_shell(w, d)), None, P, "box")
    x, y = centres(grid)
    ideal_m2 = (w - 2 * RAD) * (d - 2 * RAD)
    ring_m2 = 2 * ((w - 2 * RAD) + (d - 2 * RAD)) * CS + 4 * CS * CS
    assert abs(grid.navigable_area_m2 - ideal_m2) <= ring_m2
    # nothing navigable within the robot radius of a wall (one cell of tolerance), everything beyond it
    inner = (x > RAD + CS) & (x < w - RAD - CS) & (y > RAD + CS) & (y < d - RAD - CS)
    outer = (x > RAD - CS) & (x < w - RAD + CS) & (y > RAD - CS) & (y < d - RAD + CS)
    assert grid.navigable[inner].all()
    assert not grid.navigable[~outer].any()
    assert grid.n_components == 1 and (grid.component[grid.navigable] == 0).all()
    assert (grid.component[~grid.navigable] == -1).all()
    np.testing.assert_allclose(grid.floor_z[grid.navigable], 0.0, atol=1e-6)
    # the floor covers the interior (and the slab under the walls, where cells are obstacles)
    assert grid.has_floor[(x > 0) & (x < w) & (y > 0) & (y < d)].all()
    assert not grid.has_floor[0, :].any() and not grid.has_floor[:, -1].any()  # the margin
    # without a layout the room is found geometrically: one room over the whole free floor
    assert set(np.unique(grid.room_id[grid.navigable])) == {0}


@pytest.mark.parametrize("x0,x1", [(2.03, 2.13), (2.06, 2.14)])  # 0.10 m off-grid; 0.08 m between centres
def test_thin_wall_blocks_navigation_except_through_its_doorway(x0, x1):
    w, d, door = 4.0, 3.0, (1.0, 2.0)
    mesh = merge(room_shell(w, d) + wall_along_y(x0, x1, d, door))
    grid = compute_navigability(mesh, None, P, "thin wall")
    x, y = centres(grid)
    in_wall_band = (x > x0 - RAD + CS) & (x < x1 + RAD - CS)
    in_door = (y > door[0] + RAD - CS) & (y < door[1] - RAD + CS)
    assert not grid.navigable[in_wall_band & ~in_door].any()
    assert grid.navigable[in_wall_band & (y > door[0] + RAD + CS) & (y < door[1] - RAD - CS)].all()
    # both sides are one component, joined by the doorway
    left, right = (x < x0 - RAD - CS) & grid.navigable, (x > x1 + RAD + CS) & grid.navigable
    assert left.any() and right.any()
    assert grid.n_components == 1

    closed = compute_navigability(merge(room_shell(w, d) + wall_along_y(x0, x1, d)), None, P, "closed")
    assert closed.n_components == 2
    cl, cr = set(closed.component[left].tolist()), set(closed.component[right].tolist())
    assert len(cl) == 1 and len(cr) == 1 and cl != cr
    assert not closed.navigable[in_wall_band].any()


def test_table_blocks_its_footprint_plus_robot_radius():
    top = ((1.0, 1.0, 0.70), (2.0, 1.6, 0.74))  # a table top on thin legs: the top is the obstacle
    legs = [box((lx, ly, 0.0), (lx + 0.04, ly + 0.04, 0.70), "table") for lx in (1.0, 1.96) for ly in (1.0, 1.56)]
    grid = compute_navigability(merge(room_shell(4.0, 3.0) + [box(*top, "table")] + legs), None, P, "table")
    x, y = centres(grid)
    # distance from each cell centre to the table's footprint rectangle
    dx = np.maximum(np.maximum(1.0 - x, x - 2.0), 0)
    dy = np.maximum(np.maximum(1.0 - y, y - 1.6), 0)
    dist = np.hypot(dx, dy)
    assert not grid.navigable[dist < RAD - CS].any()
    room_free = (x > RAD + CS) & (x < 4 - RAD - CS) & (y > RAD + CS) & (y < 3 - RAD - CS)
    assert grid.navigable[room_free & (dist > RAD + CS)].all()
    assert grid.has_floor[dist == 0].all()  # the floor under the table is still floor


def test_table_top_above_robot_height_is_not_an_obstacle():
    high = box((1.0, 1.0, 1.2), (2.0, 1.6, 1.25), "table")  # a shelf above the robot
    grid = compute_navigability(merge(room_shell(4.0, 3.0) + [high]), None, P, "shelf")
    x, y = centres(grid)
    assert grid.navigable[(x > 1.0) & (x < 2.0) & (y > 1.0) & (y < 1.6)].all()


def test_one_metre_platform_is_its_own_floor_level_and_component():
    plat = box((2.0, 0.5, 0.0), (3.5, 2.5, 1.0), "floor")
    grid = compute_navigability(merge(room_shell(5.0, 3.0) + [plat]), None, P, "platform")
    x, y = centres(grid)
    on_top = (x > 2.0 + RAD + CS) & (x < 3.5 - RAD - CS) & (y > 0.5 + RAD + CS) & (y < 2.5 - RAD - CS)
    assert grid.navigable[on_top].all()
    np.testing.assert_allclose(grid.floor_z[on_top], 1.0, atol=1e-6)
    main = grid.navigable & (x < 2.0 - RAD - CS)
    np.testing.assert_allclose(grid.floor_z[main], 0.0, atol=1e-6)
    assert set(grid.component[main].tolist()) == {0}  # the main floor is the largest component
    top_ids = set(grid.component[on_top].tolist())
    assert len(top_ids) == 1 and 0 not in top_ids
    # the platform's edge (a 1 m cliff) is inflated like a wall, from both levels
    edge = (np.abs(x - 2.0) < RAD - CS) & (y > 0.5) & (y < 2.5)
    assert not grid.navigable[edge].any()


def test_low_step_within_max_step_stays_connected():
    step = box((2.0, 0.0, 0.0), (5.0, 3.0, 0.1), "floor")  # a 0.1 m raised floor, max_step_m = 0.2
    grid = compute_navigability(merge(room_shell(5.0, 3.0) + [step]), None, P, "step")
    x, y = centres(grid)
    assert grid.n_components == 1
    crossing = (np.abs(x - 2.0) < 0.2) & (y > 1.0) & (y < 2.0)
    assert grid.navigable[crossing].all()
    np.testing.assert_allclose(grid.floor_z[grid.navigable & (x > 2.1)], 0.1, atol=1e-6)


def without_top(part):
    """A box part without its upward faces (a wall whose top is hidden under the ceiling)."""
    v, f, c, m = part
    tri = v[f]
    up = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])[:, 2] > 0
    return v, f[~up], c[~up], m[~up]


@pytest.mark.parametrize("open_top", [False, True])
def test_thick_wall_interior_is_not_navigable(open_top):
    # a 0.9 m wall is wider than the inflated wall faces (2 x 0.25 m + margins): its inside must be
    # found as solid; without a top face only the horizontal inside-a-solid rays can tell (the ceiling
    # is then seen from below, as from a room)
    wall = wall_along_y(2.0, 2.9, 3.0)
    if open_top:
        wall = [without_top(p) for p in wall]
    grid = compute_navigability(merge(room_shell(6.0, 3.0) + wall), None, P, "thick")
    x, _ = centres(grid)
    assert not grid.navigable[(x > 1.9) & (x < 3.0)].any()
    assert grid.n_components == 2


def test_geometric_rooms_split_at_a_doorway_and_layout_rooms_are_used():
    w, d = 6.0, 4.0
    mesh = merge(room_shell(w, d) + wall_along_y(3.0, 3.1, d, door=(1.5, 2.4)))
    grid = compute_navigability(mesh, None, P, "rooms")
    x, y = centres(grid)
    inside = grid.has_floor & (y > 0) & (y < d)
    left, right = inside & (x > 0) & (x < 3.0), inside & (x > 3.1) & (x < w)
    lid, rid = np.unique(grid.room_id[left]), np.unique(grid.room_id[right])
    assert len(lid) == 1 and len(rid) == 1 and lid[0] >= 0 and rid[0] >= 0 and lid[0] != rid[0]

    rooms = [Room(7, "bedroom", 0, 0, 3.0, d, 0, 2.6, "carpet", "gypsum_board", "acoustic_tile"),
             Room(9, "kitchen", 3.1, 0, w, d, 0, 2.6, "carpet", "gypsum_board", "acoustic_tile")]
    layout = SceneLayout("s", "home", rooms=rooms)
    grid = compute_navigability(mesh, layout, P, "rooms")
    assert (grid.room_id[left] == 7).all() and (grid.room_id[right] == 9).all()
    np.testing.assert_array_equal(grid.room_id, layout.room_at(x, y))


def test_no_floor_raises_naming_the_scene():
    walls = room_shell(4.0, 3.0)[1:]  # ceiling and walls only
    with pytest.raises(NavigabilityError, match="^no_floor_scene: .*no floor faces"):
        compute_navigability(merge(walls), None, P, "no_floor_scene")
    flipped = merge([box((0, 0, -0.2), (4, 3, 0), "wall")] + walls)  # a slab, but not labelled floor
    with pytest.raises(NavigabilityError, match="no floor faces"):
        compute_navigability(flipped, None, P, "mislabelled")


def test_room_too_small_for_the_robot_raises():
    with pytest.raises(NavigabilityError, match="^closet: no navigable cell"):
        compute_navigability(merge(room_shell(0.4, 0.4)), None, P, "closet")


def test_grid_conversions_and_npz_round_trip(tmp_path):
    grid = compute_navigability(merge(room_shell(3.0, 2.0) + wall_along_y(1.5, 1.6, 2.0, (0.5, 1.5))), None, P)
    rows, cols = np.indices(grid.shape)
    x, y = grid.cell_to_world(rows, cols)
    r2, c2 = grid.world_to_cell(x + 0.049, y - 0.049)  # anywhere inside the cell maps back to it
    np.testing.assert_array_equal(r2, rows)
    np.testing.assert_array_equal(c2, cols)
    np.testing.assert_allclose((x - 0.05) / CS, np.round((x - 0.05) / CS), atol=1e-9)  # centres at (k+1/2) cs
    path = grid.save_npz(tmp_path / "g" / "grid.npz")
    back = NavGrid.load_npz(path)
    assert back.origin_xy == grid.origin_xy and back.cell_size_m == grid.cell_size_m
    for name in ("floor_z", "navigable", "component", "room_id"):
        np.testing.assert_array_equal(getattr(back, name), getattr(grid, name))
    assert back.stats() == grid.stats()
    assert grid.to_npz_bytes() == back.to_npz_bytes()
    with pytest.raises(NavigabilityError, match="not found"):
        NavGrid.load_npz(tmp_path / "missing.npz")
    (tmp_path / "bad.npz").write_bytes(b"not a zip")
    with pytest.raises(NavigabilityError, match="bad.npz: not a readable NPZ"):
        NavGrid.load_npz(tmp_path / "bad.npz")


def test_nav_graph_edges_are_cell_or_diagonal_and_symmetric():
    grid = compute_navigability(merge(room_shell(2.0, 1.5)), None, P)
    graph, node_of = nav_graph(grid, P.max_step_m)
    assert graph.shape[0] == grid.n_navigable_cells
    assert (abs(graph - graph.T) > 1e-12).nnz == 0
    np.testing.assert_allclose(np.unique(np.round(graph.data, 9)), np.round([CS, CS * np.sqrt(2)], 9))
    # an interior cell has all 8 neighbours
    r, c = np.argwhere(grid.navigable)[len(np.argwhere(grid.navigable)) // 2]
    assert graph[node_of[r, c]].nnz == 8


def _office(w=30.0, d=20.0, nx=6, ny=4, t=0.12, h=2.8, door=0.9):
    parts = room_shell(w, d, h, t)
    rw, rd = w / nx, d / ny
    for i in range(1, nx):
        for j in range(ny):
            yc = (j + 0.5) * rd
            parts += [box((i * rw - t / 2, j * rd, 0), (i * rw + t / 2, yc - door / 2, h), "wall"),
                      box((i * rw - t / 2, yc + door / 2, 0), (i * rw + t / 2, (j + 1) * rd, h), "wall")]
    for j in range(1, ny):
        for i in range(nx):
            xc = (i + 0.5) * rw
            parts += [box((i * rw, j * rd - t / 2, 0), (xc - door / 2, j * rd + t / 2, h), "wall"),
                      box((xc + door / 2, j * rd - t / 2, 0), ((i + 1) * rw, j * rd + t / 2, h), "wall")]
    for i in range(nx):
        for j in range(ny):
            cx, cy = (i + 0.3) * rw, (j + 0.3) * rd
            parts.append(box((cx, cy, 0.72), (cx + 1.2, cy + 0.7, 0.75), "table"))
            parts.append(box((cx + 0.3, cy - 0.6, 0), (cx + 0.8, cy - 0.1, 0.45), "chair"))
    return merge(parts)


def test_600_m2_office_of_24_rooms_is_one_component():
    # (how long it takes is measured in benchmarks/bench_scenes_poses.py, not asserted here)
    grid = compute_navigability(_office(), None, P, "office")
    assert grid.floor_area_m2 > 600
    assert grid.n_components == 1
    assert len(np.unique(grid.room_id[grid.room_id >= 0])) == 24


def test_stats_of_a_grid_without_navigable_cells_say_zero_components():
    """The row the poses stage writes for a scene comes from ``NavGrid.stats()``: an empty grid has no component
    (it once said 1), a largest component of 0 m^2, and its floor cells still count."""
    floor = np.full((3, 4), np.nan)
    floor[0, :2] = 0.0
    grid = NavGrid((1.0, 2.0), 0.5, floor, np.zeros((3, 4), bool), np.full((3, 4), -1), np.full((3, 4), -1))
    assert grid.stats() == {"cell_size_m": 0.5, "origin_x": 1.0, "origin_y": 2.0, "n_rows": 3, "n_cols": 4,
                            "n_floor_cells": 2, "n_navigable_cells": 0, "navigable_area_m2": 0.0,
                            "n_components": 0, "largest_component_m2": 0.0}
