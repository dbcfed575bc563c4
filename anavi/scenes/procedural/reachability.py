"""The reachability check of a procedural scene (end of step 7 of :mod:`anavi.scenes.procedural`): a
0.1 m occupancy grid with the robot radius; furniture that cuts off a room or door reachable from room 0
through open doors is dropped.
"""

from __future__ import annotations

import math

import networkx as nx
import numpy as np
from scipy import ndimage

from anavi.scenes.geometry import Rect
from anavi.scenes.procedural.furniture import _Placed
from anavi.scenes.procedural.programme import GRID_CELL_M, OBSTACLE_TOP_M, ROBOT_RADIUS_M, _PRoom
from anavi.scenes.procedural.structure import _Door, _door_graph, _Frame3


# =================================================================================== navigation check
class _NavGrid:
    """0.1 m occupancy grid aligned with the scene origin, used to keep rooms reachable."""

    def __init__(self, rects_m: list[Rect], cell: float = GRID_CELL_M) -> None:
        self.cell = cell
        xmax = max(r.x1 for r in rects_m)
        ymax = max(r.y1 for r in rects_m)
        self.shape = (math.ceil(xmax / cell) + 3, math.ceil(ymax / cell) + 3)
        # cells entirely inside the footprint (the union of the rooms' centre-line rectangles): all four
        # corners, pulled in by a hair, lie in some rectangle (rooms are far wider than a cell)
        self.inside = np.ones(self.shape, dtype=bool)
        eps = 1e-6
        for ox in (eps, cell - eps):
            for oy in (eps, cell - eps):
                xs = np.arange(self.shape[0]) * cell + ox
                ys = np.arange(self.shape[1]) * cell + oy
                hit = np.zeros(self.shape, dtype=bool)
                for r in rects_m:
                    hit |= ((xs >= r.x0) & (xs <= r.x1))[:, None] & ((ys >= r.y0) & (ys <= r.y1))[None, :]
                self.inside &= hit
        rad = ROBOT_RADIUS_M / cell
        n = math.floor(rad)
        ii, jj = np.mgrid[-n:n + 1, -n:n + 1]
        self.disk = ii ** 2 + jj ** 2 <= rad ** 2 + 1e-9

    def blocked(self, boxes: list[tuple[tuple, tuple]]) -> np.ndarray:
        """Cells touched by the footprint of any box that stands on the floor below OBSTACLE_TOP_M."""
        out = np.zeros(self.shape, dtype=bool)
        c = self.cell
        for lo, hi in boxes:
            if lo[2] >= OBSTACLE_TOP_M or hi[2] <= 1e-3:
                continue
            i0, i1 = math.floor(lo[0] / c + 1e-9), math.ceil(hi[0] / c - 1e-9)
            j0, j1 = math.floor(lo[1] / c + 1e-9), math.ceil(hi[1] / c - 1e-9)
            out[max(i0, 0):max(i1, i0 + 1), max(j0, 0):max(j1, j0 + 1)] = True
        return out

    def cell_of(self, x: float, y: float) -> tuple[int, int]:
        return math.floor(x / self.cell), math.floor(y / self.cell)

    def room_mask(self, r: Rect) -> np.ndarray:
        c = self.cell
        xs = (np.arange(self.shape[0]) + 0.5) * c
        ys = (np.arange(self.shape[1]) + 0.5) * c
        return ((xs >= r.x0) & (xs <= r.x1))[:, None] & ((ys >= r.y0) & (ys <= r.y1))[None, :]

    def check(self, blocked: np.ndarray, door_cells: list[tuple[int, int]], room_masks: list[np.ndarray]) -> bool:
        """All ``door_cells`` in one component and >= half of each room's free cells in it."""
        free = ~ndimage.binary_dilation(blocked | ~self.inside, structure=self.disk)
        labels, _ = ndimage.label(free)
        ids = {int(labels[i, j]) for i, j in door_cells}
        if len(ids) != 1 or 0 in ids:
            return False
        main = ids.pop()
        for mask in room_masks:
            f = free & mask
            n_free = int(f.sum())
            n_main = int((labels[f] == main).sum())
            if n_main == 0 or 2 * n_main < n_free:
                return False
        return True


def _keep_reachable(floor_plan: list[_PRoom], doors: list[_Door], centre_rects: list[Rect], interiors: list[Rect],
                    static: list[tuple[tuple, tuple]], placed: list[_Placed], m: _Frame3) -> list[_Placed]:
    """Drop furniture that cuts off a room or door reachable from room 0 through open doors."""
    if not placed:
        return placed
    grid = _NavGrid(centre_rects)
    base = grid.blocked(static)
    g = _door_graph(len(floor_plan), doors, open_only=True)
    reach = sorted(nx.node_connected_component(g, 0))
    door_cells = []
    for d in doors:
        if d.closed or d.wall.lo not in reach:
            continue
        w = d.wall
        u = m((d.u0 + d.u1) / 2)
        x, y = (u, m(w.c)) if w.orient == "h" else (m(w.c), u)
        door_cells.append(grid.cell_of(x, y))
    masks = [grid.room_mask(interiors[r]) for r in reach]
    if not door_cells or not grid.check(base, door_cells, masks):
        return placed  # the empty plan itself fails (e.g. doors narrower than the robot): nothing to enforce
    item_masks = [grid.blocked([(lo, hi) for lo, hi, _, _ in p.parts]) for p in placed]
    full = base.copy()
    for im in item_masks:
        full |= im
    if grid.check(full, door_cells, masks):
        return placed
    kept, current = [], base.copy()
    dropped: list[_Placed] = []
    for p, im in zip(placed, item_masks):
        if p.parent is not None and any(p.parent is q for q in dropped):
            dropped.append(p)
            continue
        trial = current | im
        if grid.check(trial, door_cells, masks):
            current = trial
            kept.append(p)
        else:
            dropped.append(p)
    return kept
