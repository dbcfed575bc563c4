"""Coarse cells, anchors and anchor validation of the acoustic maps."""

from __future__ import annotations

import numpy as np
import pytest

from anavi.config import PosesParams
from anavi.maps import MapError, cell_points, coarse_cells, farthest_anchors, locate_anchor, solid_free
from anavi.scenes.analytic_boxes import boxes_mesh, shell_boxes
from anavi.scenes.navigability import compute_navigability


@pytest.fixture(scope="module")
def room():
    """A 6 x 4 m room with a 1.2 m high cabinet: free at source height under nothing, solid at 0.3 m."""
    mesh = boxes_mesh(shell_boxes(0, 0, 6, 4, 2.8) + [((4.0, 1.0, 1.2), (5.0, 2.0, 2.0), "cabinet", "thick_wood")])
    return mesh, compute_navigability(mesh, None, PosesParams(), "room")


def test_coarse_cells_on_a_lattice_of_the_largest_component(room):
    _, grid = room
    cells, stride = coarse_cells(grid, 0.5)
    assert stride == 5
    assert (grid.navigable[cells[:, 0], cells[:, 1]]).all() and (grid.component[cells[:, 0], cells[:, 1]] == 0).all()
    assert len(np.unique(cells[:, 0] % stride)) == 1 and len(np.unique(cells[:, 1] % stride)) == 1
    xy = cell_points(grid, cells, 0.0)[:, :2]
    d = np.hypot(*(xy[:, None] - xy[None]).transpose(2, 0, 1))
    np.fill_diagonal(d, np.inf)
    np.testing.assert_allclose(d.min(axis=1), 0.5)  # neighbours are exactly one spacing apart


def test_max_cells_grows_the_spacing(room):
    _, grid = room
    full, _ = coarse_cells(grid, 0.5)
    few, stride = coarse_cells(grid, 0.5, max_cells=len(full) // 3)
    assert len(few) <= len(full) // 3 and stride > 5
    with pytest.raises(MapError, match="spacing_m must be > 0"):
        coarse_cells(grid, 0.0)


def test_solid_free_drops_points_inside_furniture(room):
    mesh, grid = room
    r, c = (int(v) for v in grid.world_to_cell(4.5, 1.5))  # under the cabinet, navigable (it floats at 1.2 m)
    assert grid.navigable[r, c]
    ok = solid_free(mesh, grid, np.array([[r, c], [r, c - 15]]), (0.3, 1.5))
    assert ok.tolist() == [False, True]  # 1.5 m above the floor is inside the cabinet


def test_farthest_anchors_spread_and_are_seeded(room):
    _, grid = room
    cells, _ = coarse_cells(grid, 0.5)
    xy = cell_points(grid, cells, 0.0)[:, :2]
    a = farthest_anchors(xy, 3, np.random.default_rng(1))
    b = farthest_anchors(xy, 3, np.random.default_rng(1))
    np.testing.assert_array_equal(a, b)
    assert len(set(a.tolist())) == 3
    pair = xy[a[:2]]
    assert np.hypot(*(pair[0] - pair[1])) > 4.0  # the second anchor is across the room from the first
    more = farthest_anchors(xy, 1, np.random.default_rng(1), taken_xy=xy[a])
    assert more[0] not in a
    assert len(farthest_anchors(xy, 10_000, np.random.default_rng(0))) == len(xy)


def test_locate_anchor_outside_the_map_is_a_clear_error(room):
    _, grid = room
    r, c = locate_anchor(grid, (3.0, 2.0))
    assert grid.navigable[r, c]
    with pytest.raises(MapError, match=r"maps\.anchors\[0\]: \(30\.00, 2\.00\) m lies outside the map"):
        locate_anchor(grid, (30.0, 2.0), "maps.anchors[0]")
    with pytest.raises(MapError, match="not on a navigable cell"):
        locate_anchor(grid, (0.05, 2.0))  # against the wall: within the robot radius
    with pytest.raises(MapError, match="expected"):
        locate_anchor(grid, "here")
