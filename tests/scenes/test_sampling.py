"""The paper's robot/listener sampling on tiny box scenes, and its bird's-eye preview."""

from __future__ import annotations

import re
import time

import numpy as np
import pyarrow as pa
import pytest

from anavi.config import PosesParams
from anavi.quantise import ANGLE_RESOLUTION_DEG, LENGTH_RESOLUTION_M
from anavi.scenes.analytic_boxes import boxes_mesh
from anavi.scenes.layout import Room, SceneLayout
from anavi.scenes.navigability import compute_navigability
from anavi.scenes.pose_preview import render_poses, render_poses_png
from anavi.scenes.sampling import SamplingError, circle_centres, geodesic_m, line_of_sight, sample_poses
from anavi.schemas import POSES
from anavi.semantics.mesh import SceneMesh

P = PosesParams()
CS, RAD = P.cell_size_m, P.robot_radius_m
MATERIAL = {"floor": "carpet", "wall": "gypsum_board", "ceiling": "acoustic_tile"}
H = 2.6


# ------------------------------------------------------------------------- synthetic scenes
def box(lo, hi, cat):
    """A solid box spec (outward normals face the air), all faces of category ``cat``."""
    return lo, hi, cat, MATERIAL.get(cat, "thick_wood")


merge = boxes_mesh  # parts -> SceneMesh


def room(i, kind, x0, y0, x1, y1):
    return Room(i, kind, x0, y0, x1, y1, 0.0, H, "carpet", "gypsum_board", "acoustic_tile")


def empty_room(w=6.0, d=5.0, t=0.15):
    parts = [
        box((-t, -t, -0.2), (w + t, d + t, 0.0), "floor"),
        box((-t, -t, H), (w + t, d + t, H + 0.2), "ceiling"),
        box((-t, -t, 0), (0, d + t, H), "wall"),
        box((w, -t, 0), (w + t, d + t, H), "wall"),
        box((0, -t, 0), (w, 0, H), "wall"),
        box((0, d, 0), (w, d + t, H), "wall"),
    ]
    return merge(parts), SceneLayout("empty", "home", rooms=[room(0, "bedroom", 0, 0, w, d)])


# two rooms side by side: interior [0, 8] x [0, 4], a 0.1 m wall at x in [WX0, WX1] with a 1 m door
WX0, WX1, DOOR = 4.03, 4.13, (1.5, 2.5)


def two_rooms():
    mesh, _ = empty_room(8.0, 4.0)
    parts = [
        box((WX0, 0, 0), (WX1, DOOR[0], H), "wall"),
        box((WX0, DOOR[1], 0), (WX1, 4.0, H), "wall"),
        box((WX0, DOOR[0], 2.1), (WX1, DOOR[1], H), "wall"),
    ]
    wall = merge(parts)
    both = SceneMesh(
        np.concatenate([mesh.vertices, wall.vertices]),
        np.concatenate([mesh.faces, wall.faces + len(mesh.vertices)]),
        np.concatenate([mesh.category_id, wall.category_id]),
        np.concatenate([mesh.material_id, wall.material_id]),
    )
    layout = SceneLayout("two", "home", rooms=[room(0, "bedroom", 0, 0, WX0, 4), room(1, "kitchen", WX1, 0, 8, 4)])
    return both, layout


def l_shaped(a=30.0, b=6.0, t=0.15, door=(2.5, 3.5)):
    """Rooms [0, a] x [0, b] and [0, b] x [b, a] (an L), joined by a door in the wall between them."""
    parts = [
        box((-t, -t, -0.2), (a + t, b + t, 0), "floor"),
        box((-t, b, -0.2), (b + t, a + t, 0), "floor"),
        box((-t, -t, H), (a + t, b + t, H + 0.2), "ceiling"),
        box((-t, b, H), (b + t, a + t, H + 0.2), "ceiling"),
        box((-t, -t, 0), (a + t, 0, H), "wall"),  # south
        box((a, 0, 0), (a + t, b + t, H), "wall"),  # east of the long room
        box((b + t, b, 0), (a, b + t, H), "wall"),  # north of the long room, outside the L
        box((-t, 0, 0), (0, a + t, H), "wall"),  # west
        box((b, b + t, 0), (b + t, a + t, H), "wall"),  # east of the tall room
        box((0, a, 0), (b, a + t, H), "wall"),  # north of the tall room
        box((0, b, 0), (door[0], b + t, H), "wall"),  # the interior wall, with its door
        box((door[1], b, 0), (b + t, b + t, H), "wall"),
        box((door[0], b, 2.1), (door[1], b + t, H), "wall"),
    ]
    layout = SceneLayout("ell", "office", rooms=[room(0, "open_office", 0, 0, a, b), room(1, "corridor", 0, b + t, b, a)])
    return merge(parts), layout


@pytest.fixture(scope="module")
def two():
    mesh, layout = two_rooms()
    grid = compute_navigability(mesh, layout, P, "two")
    table = sample_poses(grid, mesh, P, 600, np.random.default_rng(1), "two", "train")
    return mesh, layout, grid, table.to_pandas(), table


def _cells_of(grid, x, y):
    return grid.world_to_cell(x, y)


# ------------------------------------------------------------------------------------ tests
def test_table_conforms_to_the_schema_with_exact_row_count_and_ids(two):
    _, _, _, df, table = two
    assert table.schema.equals(POSES)
    assert len(df) == 600
    assert df.sample_id.is_unique
    assert (df.scene_id == "two").all() and (df.split == "train").all()
    for sid, pid in zip(df.sample_id, df.pose_id):
        assert re.fullmatch(r"two-p\d{5}-l\d{2}", sid) and sid.startswith(pid + "-l")
    per_pose = df.groupby("pose_id", sort=False).size()
    assert (per_pose <= P.listeners_per_robot).all()
    # poses are numbered 0, 1, ... in order, listeners 0..k-1 within each
    poses = [int(p.split("-p")[1]) for p in per_pose.index]
    assert poses == list(range(len(poses)))
    # one robot position per pose
    assert (df.groupby("pose_id")[["source_x", "source_y"]].nunique() == 1).all().all()
    assert df.centre_index.between(0, P.n_centres - 1).all()


def test_every_robot_and_listener_is_navigable_in_one_component(two):
    _, _, grid, df, _ = two
    for who in ("source", "listener"):
        r, c = _cells_of(grid, df[f"{who}_x"].to_numpy(), df[f"{who}_y"].to_numpy())
        np.testing.assert_array_equal(r, df[f"{who}_row"])
        np.testing.assert_array_equal(c, df[f"{who}_col"])
        assert grid.navigable[r, c].all()
    src_comp = grid.component[df.source_row, df.source_col]
    lst_comp = grid.component[df.listener_row, df.listener_col]
    np.testing.assert_array_equal(src_comp, lst_comp)
    np.testing.assert_array_equal(src_comp, df.component_id)


def test_distances_directions_and_heights_agree_with_the_positions(two):
    _, _, grid, df, _ = two
    dx, dy = df.listener_x - df.source_x, df.listener_y - df.source_y
    dist = np.hypot(dx, dy)
    np.testing.assert_allclose(df.distance_m, dist, atol=LENGTH_RESOLUTION_M / 2 + 1e-12)  # anavi/quantise.py
    assert (df.distance_m <= P.listener_radius_m + 1e-9).all()
    assert (df.distance_m >= P.min_distance_m - 1e-9).all()
    ang = np.degrees(np.arctan2(dy, dx)) % 360
    diff = (df.direction_deg - ang + 180) % 360 - 180
    np.testing.assert_allclose(diff, 0, atol=ANGLE_RESOLUTION_DEG / 2 + 1e-9)
    assert ((df.direction_deg >= 0) & (df.direction_deg < 360)).all()
    np.testing.assert_allclose(df.source_z, df.source_floor_z + P.source_height_m)
    np.testing.assert_allclose(df.listener_z, df.listener_floor_z + P.listener_height_m)
    np.testing.assert_allclose(df.camera_z, df.source_floor_z + P.camera_height_m)
    np.testing.assert_allclose(df.height_diff_m, df.listener_z - df.source_z)
    assert (df.height_diff_m.abs() < P.max_height_diff_m).all()
    np.testing.assert_allclose(df.source_floor_z, grid.floor_z[df.source_row, df.source_col])
    # the jitter keeps distances off the 0.1 m lattice
    assert len(np.unique(np.round(df.distance_m, 6))) > 0.9 * len(df)


def test_same_room_and_room_ids_follow_the_layout(two):
    _, layout, _, df, _ = two
    np.testing.assert_array_equal(df.source_room_id, layout.room_at(df.source_x, df.source_y))
    np.testing.assert_array_equal(df.listener_room_id, layout.room_at(df.listener_x, df.listener_y))
    np.testing.assert_array_equal(df.same_room, df.source_room_id == df.listener_room_id)
    assert df.same_room.any() and (~df.same_room).any()


def test_line_of_sight_is_blocked_by_the_wall_and_free_through_the_door(two):
    _, _, _, df, _ = two
    left_s, left_l = df.source_x < WX0, df.listener_x < WX0
    same_side = left_s == left_l
    assert df.line_of_sight[same_side].all()  # nothing else stands in the rooms
    # opposite sides: the segment (below the door head) must pass the wall within the door
    t0 = (WX0 - df.source_x) / (df.listener_x - df.source_x)
    t1 = (WX1 - df.source_x) / (df.listener_x - df.source_x)
    y0 = df.source_y + t0 * (df.listener_y - df.source_y)
    y1 = df.source_y + t1 * (df.listener_y - df.source_y)
    through = (np.minimum(y0, y1) > DOOR[0] + 1e-3) & (np.maximum(y0, y1) < DOOR[1] - 1e-3)
    blocked = (np.maximum(y0, y1) < DOOR[0] - 1e-3) | (np.minimum(y0, y1) > DOOR[1] + 1e-3)
    cross = ~same_side
    assert (cross & blocked).sum() > 50 and (cross & through).sum() > 0
    assert not df.line_of_sight[cross & blocked].any()
    assert df.line_of_sight[cross & through].all()


def test_line_of_sight_everywhere_in_an_empty_room():
    mesh, layout = empty_room()
    grid = compute_navigability(mesh, layout, P, "empty")
    df = sample_poses(grid, mesh, P, 300, np.random.default_rng(0), "empty", "val").to_pandas()
    assert df.line_of_sight.all()
    assert df.same_room.all()
    # in one convex room the 8-connected path is the straight line up to the octile excess
    assert (df.geodesic_m >= df.distance_m - 1e-9).all()
    assert (df.geodesic_m <= df.distance_m * (np.sqrt(4 - 2 * np.sqrt(2))) + 2 * CS).all()


def test_line_of_sight_ignores_geometry_beyond_the_listener():
    mesh, _ = empty_room()
    a = np.array([[1.0, 1.0, 0.3], [1.0, 1.0, 0.3], [1.0, 1.0, 0.3]])
    b = np.array([[5.0, 4.0, 1.5], [6.0, 2.5, 1.5], [7.0, 2.5, 1.5]])  # inside, on the wall face, beyond it
    np.testing.assert_array_equal(line_of_sight(mesh, a, b), [True, True, False])


def _detour(s, lst, gap, xa, xb):
    """Shortest path s -> (xa, y1) -> (xb, y2) -> lst with y1, y2 in the gap (brute force), m."""
    if s[0] > lst[0]:
        s, lst = lst, s
    ys = np.linspace(gap[0], gap[1], 101)
    y1, y2 = np.meshgrid(ys, ys, indexing="ij")
    length = np.hypot(xa - s[0], y1 - s[1]) + np.hypot(xb - xa, y2 - y1) + np.hypot(lst[0] - xb, lst[1] - y2)
    return float(length.min())


def test_geodesic_equals_the_detour_through_the_doorway(two):
    _, _, grid, df, _ = two
    # the navigable gap of the door and the inflated wall's faces
    gap, xa, xb = (DOOR[0] + RAD, DOOR[1] - RAD), WX0 - RAD, WX1 + RAD
    s, lst = (2.55, 0.55), (5.55, 0.55)  # legs close to 45 degrees: the octile metric is exact there
    (sr,), (sc,) = grid.world_to_cell([s[0]], [s[1]])
    (lr,), (lc,) = grid.world_to_cell([lst[0]], [lst[1]])
    geo = geodesic_m(grid, P.max_step_m, (sr, sc), [(lr, lc)])[0]
    assert abs(geo - _detour(s, lst, gap, xa, xb)) <= 2 * CS
    assert geo > np.hypot(lst[0] - s[0], lst[1] - s[1]) + 1.0
    # every sampled pair across the wall: at least the detour, at most the detour's octile excess
    # (ends inside the doorway's corridor need no detour: leave them out)
    cross = (df.source_x < WX0) != (df.listener_x < WX0)
    cross &= ~df.source_x.between(xa, xb) & ~df.listener_x.between(xa, xb)
    assert cross.sum() > 50
    for row in df[cross].head(80).itertuples():
        want = _detour((row.source_x, row.source_y), (row.listener_x, row.listener_y), gap, xa, xb)
        assert want - 2 * CS <= row.geodesic_m <= want * np.sqrt(4 - 2 * np.sqrt(2)) + 2 * CS
    assert (df.geodesic_m >= df.distance_m - 1e-9).all()


def test_same_seed_same_table_other_seed_other_table():
    mesh, layout = two_rooms()
    grid = compute_navigability(mesh, layout, P, "two")
    a = sample_poses(grid, mesh, P, 120, np.random.default_rng(7), "two", "test")
    b = sample_poses(grid, mesh, P, 120, np.random.default_rng(7), "two", "test")
    c = sample_poses(grid, mesh, P, 120, np.random.default_rng(8), "two", "test")
    assert a.equals(b)
    assert not a.equals(c)
    assert not np.allclose(a.column("source_x").to_numpy(), c.column("source_x").to_numpy())


def test_last_pose_is_cut_short_for_an_exact_count():
    mesh, layout = empty_room()
    grid = compute_navigability(mesh, layout, P, "empty")
    df = sample_poses(grid, mesh, P, 95, np.random.default_rng(3), "empty", "val").to_pandas()
    sizes = df.groupby("pose_id").size().sort_index()
    assert len(df) == 95 and sizes.iloc[-1] == 5 and (sizes.iloc[:-1] == 10).all()
    assert sample_poses(grid, mesh, P, 0, np.random.default_rng(3), "empty", "val").num_rows == 0


def test_centres_span_the_whole_navigable_box_of_a_large_l_shaped_scene():
    mesh, layout = l_shaped()
    grid = compute_navigability(mesh, layout, P, "ell")
    cen = circle_centres(grid, P.n_centres)
    assert cen.shape == (P.n_centres, 2)
    rows, cols = np.nonzero(grid.navigable)
    x, y = grid.cell_to_world(rows, cols)
    step_x, step_y = (x.max() - x.min()) / 10, (y.max() - y.min()) / 10
    assert cen[:, 0].min() <= x.min() + step_x and cen[:, 0].max() >= x.max() - step_x
    assert cen[:, 1].min() <= y.max() and cen[:, 1].max() >= y.max() - step_y
    # with small robot circles, robots must turn up near every end of the L (not only in half of it)
    params = P.model_copy(update={"robot_radius_from_centre_m": 2.5})
    t0 = time.perf_counter()
    df = sample_poses(grid, mesh, params, 2000, np.random.default_rng(0), "ell", "train").to_pandas()
    elapsed = time.perf_counter() - t0
    corners = [(0, 0), (30, 0), (30, 6), (0, 30), (6, 30), (0, 15), (15, 0)]
    for cx, cy in corners:
        near = np.hypot(df.source_x - cx, df.source_y - cy) < 5.0  # centre spacing 2.95 m, circles 2.5 m
        assert near.any(), f"no robot near ({cx}, {cy})"
    # every centre with navigable cells within its circle is visited
    rr, cc = np.nonzero(grid.navigable)
    px, py = grid.cell_to_world(rr, cc)
    usable = {i for i, (ux, uy) in enumerate(cen) if (np.hypot(px - ux, py - uy) <= 2.5).any()}
    assert set(df.centre_index.unique()) == usable
    assert 0.3 * P.n_centres < len(usable) < P.n_centres  # centres over the empty corner are skipped
    assert elapsed < 10.0


def test_no_pair_at_all_raises():
    mesh, layout = empty_room(2.0, 2.0)
    grid = compute_navigability(mesh, layout, P, "tiny")
    params = P.model_copy(update={"min_distance_m": 5.0})  # farther than any two cells of the room
    with pytest.raises(SamplingError, match="^tiny: sample_poses: no robot/listener pair"):
        sample_poses(grid, mesh, params, 10, np.random.default_rng(0), "tiny", "train")


def test_a_thousand_samples_on_200_m2():
    # (the paper's 5,000 per scene and how long they take: benchmarks/bench_scenes_poses.py)
    mesh, layout = l_shaped(a=20.0, b=6.0)  # 20 x 6 + 6 x 14 = 204 m2
    grid = compute_navigability(mesh, layout, P, "ell")
    table = sample_poses(grid, mesh, P, 1000, np.random.default_rng(0), "ell", "train")
    assert table.num_rows == 1000 and len(set(table.column("sample_id").to_pylist())) == 1000


def test_preview_draws_a_png(two, tmp_path):
    mesh, layout, grid, df, table = two
    png = render_poses_png(grid, table, mesh, layout, 12, n_centres=P.n_centres)
    assert png[:8] == b"\x89PNG\r\n\x1a\n" and len(png) > 20_000
    fig = render_poses(grid, df, None, None, 5)  # pandas input, no mesh, geometric room boundaries
    ax = fig.axes[0]
    assert "600 samples" in ax.get_title() and "5 pairs shown" in ax.get_title()
    assert len([t for t in ax.texts if t.get_text().startswith("room ")]) == 2
    empty = render_poses_png(grid, pa.Table.from_pylist([], schema=POSES), mesh, layout, 12)
    assert empty[:4] == b"\x89PNG"
