"""LevelMap: rasters over the navigability grid, geometry, NPZ round trip, differences, bad input."""

from __future__ import annotations

import numpy as np
import pytest

from anavi.config import PosesParams
from anavi.maps import LevelMap, MapError, cell_points, coarse_cells, difference, polar
from anavi.scenes.analytic_boxes import two_rooms
from anavi.scenes.navigability import compute_navigability


@pytest.fixture(scope="module")
def grid():
    """Two 4 x 4 m rooms joined by a doorway at y 1-2 m (wall at x = 4 m)."""
    return compute_navigability(two_rooms(8.0, 4.0, 2.8, door=(1.0, 2.0)), None, PosesParams(), "two_rooms")


def _map(grid, values=None, kind="fixed_robot"):
    cells, _ = coarse_cells(grid, 1.0)
    xyz = cell_points(grid, cells, 1.5)
    db = np.arange(len(cells), dtype=float) if values is None else values(xyz)
    return LevelMap("two_rooms", kind, cell_points(grid, cells[:1], 0.3)[0], cells, xyz, db, "simulator",
                    map_id="two_rooms-fixed_robot-0", anchor_ij=tuple(cells[0]))


def test_raster_has_the_grid_shape_and_nan_off_the_component(grid):
    lm = _map(grid)
    r = lm.raster(grid)
    assert r.shape == grid.shape and r.dtype == np.float32
    comp = grid.navigable & (grid.component == 0)
    assert np.isfinite(r[comp]).all()
    assert np.isnan(r[~comp]).all()
    rows, cols = lm.cells_ij.T
    np.testing.assert_array_equal(r[rows, cols], lm.max_db.astype(np.float32))  # sampled cells keep their value


def test_raster_fills_along_the_grid_not_through_walls(grid):
    # each room holds a constant value: room x < 4 m -> 10 dB, room x > 4 m -> 20 dB
    lm = _map(grid, lambda xyz: np.where(xyz[:, 0] < 4.0, 10.0, 20.0))
    r = lm.raster(grid)
    X, _ = grid.cell_centres()
    comp = grid.navigable & (grid.component == 0)
    assert set(np.unique(r[comp & (X < 3.9)])) == {10.0}
    assert set(np.unique(r[comp & (X > 4.1)])) == {20.0}


def test_polar_follows_the_poses_convention(grid):
    d, r = polar(np.array([[0.0, 0.0], [1.0, 1.0]]), np.array([[0.0, 2.0], [0.0, 1.0]]))
    np.testing.assert_allclose(d, [90.0, 180.0])
    np.testing.assert_allclose(r, [2.0, 1.0])
    lm = _map(grid)
    dirn, dist = lm.polar()  # fixed_robot: listener at each cell seen from the anchor robot
    dxy = lm.cells_xyz[:, :2] - lm.anchor_xyz[:2]
    np.testing.assert_allclose(dist, np.hypot(*dxy.T))
    assert dist[0] == 0.0
    fl = LevelMap("s", "fixed_listener", lm.anchor_xyz, lm.cells_ij, lm.cells_xyz, lm.max_db, "simulator")
    np.testing.assert_allclose(fl.polar()[0][1:], (dirn[1:] + 180.0) % 360.0)  # robot and listener swapped


def test_npz_round_trip_with_raster(grid, tmp_path):
    lm = _map(grid).with_values(np.linspace(40, 90, len(_map(grid))), "pano", epoch=3)
    lm.save_npz(tmp_path / "m.npz", grid)
    back = LevelMap.load_npz(tmp_path / "m.npz")
    assert (back.scene_id, back.kind, back.source, back.map_id, back.anchor_ij) == \
        (lm.scene_id, lm.kind, "pano", lm.map_id, lm.anchor_ij)
    np.testing.assert_array_equal(back.cells_ij, lm.cells_ij)
    np.testing.assert_array_equal(back.max_db, lm.max_db)
    assert back.meta["epoch"] == 3 and back.meta["cells_of"] == "simulator"
    np.testing.assert_array_equal(LevelMap.load_raster(tmp_path / "m.npz"), lm.raster(grid))


def test_difference_on_shared_cells(grid):
    a = _map(grid)
    b = a.with_values(a.max_db + 2.5, "pano")
    d = difference(b, a)
    np.testing.assert_allclose(d.max_db, 2.5)
    assert d.source == "pano - simulator"
    other = LevelMap("two_rooms", "fixed_listener", a.anchor_xyz, a.cells_ij, a.cells_xyz, a.max_db, "simulator")
    with pytest.raises(MapError, match="different scenes, kinds or anchors"):
        difference(other, a)


def test_bad_maps_are_clear_errors(grid):
    lm = _map(grid)
    with pytest.raises(MapError, match="kind must be one of"):
        LevelMap("s", "fixed_chair", lm.anchor_xyz, lm.cells_ij, lm.cells_xyz, lm.max_db, "simulator")
    with pytest.raises(MapError, match="max_db must have shape"):
        LevelMap("s", "fixed_robot", lm.anchor_xyz, lm.cells_ij, lm.cells_xyz, lm.max_db[:-1], "simulator")
    with pytest.raises(MapError, match="anchor_xyz"):
        LevelMap("s", "fixed_robot", [np.nan, 0, 0], lm.cells_ij, lm.cells_xyz, lm.max_db, "simulator")
    far = LevelMap("s", "fixed_robot", lm.anchor_xyz, lm.cells_ij + 1000, lm.cells_xyz, lm.max_db, "simulator")
    with pytest.raises(MapError, match="outside the .* navigability grid"):
        far.raster(grid)
    with pytest.raises(MapError, match="not sampled"):
        lm.value_at(-1, -1)
