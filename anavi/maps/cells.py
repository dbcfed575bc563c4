"""Coarse cells of a scene's acoustic maps, their anchors, and the stored cells with panoramas.

Coarse cells
    The navigable cells of the navigability grid's largest component (``component == 0``) on a
    square lattice of stride ``s = round(spacing_m / cell_size_m)`` grid cells; of the ``s x s``
    possible lattice offsets the one that hits most component cells is used (ties: the smallest
    offset), so narrow corridors are not missed by bad luck.  With ``max_cells`` the stride grows one
    grid cell at a time until at most that many cells remain (the effective spacing is recorded).
    Each cell carries three points above its floor: the robot's noise source
    (``poses.source_height_m``), the listener (``poses.listener_height_m``) and the camera
    (``poses.camera_height_m``); cells where one of them lies inside a solid (a shelf at listener
    height) are dropped, so every map of a scene shares the same cells.

Anchors
    Farthest-point sampling over the coarse cells (horizontal distance), from a cell drawn with the
    given ``numpy.random.Generator``: anchors spread over the scene and usually land in different rooms.

Stored cells
    ``cells/split=test/scene_id=<id>/part-<chunk>.parquet`` in the ``maps`` folder (schema
    :data:`anavi.schemas.MAP_CELLS`): one row per coarse cell with its grid position, heights, room
    and the panorama rendered there (encoded like the ``views`` table), read back by :func:`load_cells`.
"""

from __future__ import annotations

from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pyarrow as pa

from anavi.acoustics.backends import inside_solid
from anavi.io import read_dataset
from anavi.maps.levelmap import MapError
from anavi.scenes.navigability import NavGrid, NavigabilityError
from anavi.schemas import MAP_CELLS
from anavi.vision import decode_panorama

__all__ = ["MapCells", "cell_points", "coarse_cells", "farthest_anchors", "load_cells", "load_grid",
           "locate_anchor", "solid_free"]


def load_grid(poses_dir: str | Path, scene_id: str) -> NavGrid:
    """The navigability grid of a scene written by the ``poses`` stage (``grids/<scene_id>.npz``).

    Raises
    ------
    NavigabilityError
        When the file is missing or unreadable (the message names it).
    """
    path = Path(poses_dir) / "grids" / f"{scene_id}.npz"
    if not path.is_file():
        raise NavigabilityError(f"{path}: navigability grid of scene {scene_id!r} not found (run the poses stage)")
    return NavGrid.load_npz(path)


def _lattice(mask: np.ndarray, stride: int) -> tuple[np.ndarray, int]:
    best, best_n = (0, 0), -1
    for r0 in range(stride):
        for c0 in range(stride):
            n = int(mask[r0::stride, c0::stride].sum())
            if n > best_n:
                best, best_n = (r0, c0), n
    sel = np.zeros_like(mask)
    sel[best[0]::stride, best[1]::stride] = True
    return np.argwhere(mask & sel), best_n


def coarse_cells(grid: NavGrid, spacing_m: float, max_cells: int | None = None) -> tuple[np.ndarray, int]:
    """Cells of the largest navigable component on a lattice of about ``spacing_m`` (module docstring).

    Parameters
    ----------
    grid : NavGrid
    spacing_m : float, m; the lattice stride is ``max(1, round(spacing_m / cell_size_m))`` grid cells
    max_cells : int, optional; the stride grows until at most this many cells remain

    Returns
    -------
    cells_ij : (K, 2) int64, (row, col) in row-major order
    stride : int, grid cells between lattice points (spacing = stride * cell_size_m)

    Raises
    ------
    MapError
        When the grid has no navigable cell, or ``spacing_m``/``max_cells`` are not positive.
    """
    if not spacing_m > 0:
        raise MapError(f"coarse_cells: spacing_m must be > 0, got {spacing_m}")
    if max_cells is not None and max_cells < 1:
        raise MapError(f"coarse_cells: max_cells must be >= 1, got {max_cells}")
    mask = grid.navigable & (grid.component == 0)
    if not mask.any():
        raise MapError("coarse_cells: the navigability grid has no navigable cell")
    stride = max(1, round(spacing_m / grid.cell_size_m))
    cells, n = _lattice(mask, stride)
    while max_cells is not None and n > max_cells:
        stride += 1
        cells, n = _lattice(mask, stride)
    return cells.astype(np.int64), stride


def cell_points(grid: NavGrid, cells_ij: np.ndarray, height_m: float) -> np.ndarray:
    """(K, 3) points ``height_m`` above the floor at the centres of cells (row, col), m."""
    ij = np.asarray(cells_ij, dtype=np.int64).reshape(-1, 2)
    x, y = grid.cell_to_world(ij[:, 0], ij[:, 1])
    return np.column_stack([x, y, grid.floor_z[ij[:, 0], ij[:, 1]] + float(height_m)])


def solid_free(mesh, grid: NavGrid, cells_ij: np.ndarray, heights_m: Sequence[float]) -> np.ndarray:
    """Which cells have every point ``heights_m`` above their floor in the air (not inside a solid).

    Parameters
    ----------
    mesh : SceneMesh of the scene
    grid : its NavGrid
    cells_ij : (K, 2) int
    heights_m : heights above the floor to test, m (e.g. source, listener and camera heights)

    Returns
    -------
    (K,) bool
    """
    ij = np.asarray(cells_ij, dtype=np.int64).reshape(-1, 2)
    if not len(ij):
        return np.zeros(0, bool)
    pts = np.vstack([cell_points(grid, ij, h) for h in heights_m])
    return ~inside_solid(mesh, pts).reshape(len(heights_m), len(ij)).any(axis=0)


def locate_anchor(grid: NavGrid, xy: Sequence[float], where: str = "anchor") -> tuple[int, int]:
    """The grid cell (row, col) of a user-given anchor position.

    Raises
    ------
    MapError
        When (x, y) lies outside the grid or on a cell that is not navigable in the largest component
        (the message names ``where`` and the position).
    """
    try:
        x, y = float(xy[0]), float(xy[1])
    except (TypeError, ValueError, IndexError):
        raise MapError(f"{where}: expected (x, y) in m, got {xy!r}") from None
    if not (np.isfinite(x) and np.isfinite(y)):
        raise MapError(f"{where}: position ({x}, {y}) is not finite")
    r, c = (int(v) for v in grid.world_to_cell(x, y))
    xmin, xmax, ymin, ymax = grid.extent()
    if not grid.in_bounds(r, c):
        raise MapError(f"{where}: ({x:.2f}, {y:.2f}) m lies outside the map "
                       f"(x {xmin:.2f}..{xmax:.2f}, y {ymin:.2f}..{ymax:.2f} m)")
    if not (grid.navigable[r, c] and grid.component[r, c] == 0):
        raise MapError(f"{where}: ({x:.2f}, {y:.2f}) m is not on a navigable cell of the scene's largest "
                       f"component (cell {r}, {c})")
    return r, c


def farthest_anchors(cells_xy: np.ndarray, n: int, rng: np.random.Generator,
                     taken_xy: np.ndarray | None = None) -> np.ndarray:
    """Indices of ``n`` spread-out cells: farthest-point sampling from a random start.

    Parameters
    ----------
    cells_xy : (K, 2) float, m
    n : number of anchors (at most K; fewer cells give all of them)
    rng : numpy Generator (draws the first anchor when ``taken_xy`` is empty)
    taken_xy : (T, 2) float, m, anchors already placed (the new ones keep away from them too)

    Returns
    -------
    (min(n, K),) int64, distinct indices into ``cells_xy``
    """
    xy = np.asarray(cells_xy, dtype=np.float64).reshape(-1, 2)
    n = min(int(n), len(xy))
    if n <= 0:
        return np.zeros(0, np.int64)
    d = np.full(len(xy), np.inf)
    if taken_xy is not None and len(taken_xy):
        for t in np.asarray(taken_xy, dtype=np.float64).reshape(-1, 2):
            d = np.minimum(d, np.hypot(*(xy - t).T))
    out: list[int] = []
    for _ in range(n):
        if np.isinf(d).all():
            k = int(rng.integers(len(xy)))
        else:
            masked = d.copy()
            masked[out] = -1.0
            k = int(np.argmax(masked))
        out.append(k)
        d = np.minimum(d, np.hypot(*(xy - xy[k]).T))
    return np.array(out, dtype=np.int64)


@dataclass(frozen=True, eq=False)
class MapCells:
    """The coarse cells of one scene as stored by the ``maps`` stage, with their panoramas.

    Attributes
    ----------
    scene_id, split : str
    cells_ij : (K, 2) int64, (row, col) in the navigability grid
    cells_xy : (K, 2) float64, cell centres, m
    floor_z : (K,) float64, m
    room_id : (K,) int32, the grid's room of each cell (-1: none)
    table : pyarrow.Table of :data:`anavi.schemas.MAP_CELLS` rows, in cell order (panorama bytes)

    Panoramas are decoded on demand (:meth:`panorama`, :meth:`iter_panoramas`): one decoded 256 x 1024
    panorama with depth and ids takes about 2.6 MB.
    """

    scene_id: str
    split: str
    cells_ij: np.ndarray
    cells_xy: np.ndarray
    floor_z: np.ndarray
    room_id: np.ndarray
    table: pa.Table

    def __len__(self) -> int:
        return len(self.cells_ij)

    def index_of(self, row: int, col: int) -> int:
        """Position of cell (row, col) in this scene's cells.

        Raises
        ------
        MapError
            When the cell is not one of the coarse cells.
        """
        hit = np.flatnonzero((self.cells_ij[:, 0] == int(row)) & (self.cells_ij[:, 1] == int(col)))
        if not len(hit):
            raise MapError(f"maps: cell ({row}, {col}) is not a coarse cell of scene {self.scene_id}")
        return int(hit[0])

    def panorama_row(self, k: int) -> dict:
        """The stored row (panorama bytes and camera) of cell ``k``."""
        return self.table.slice(int(k), 1).to_pylist()[0]

    def panorama(self, k: int):
        """The decoded :class:`anavi.vision.Panorama` rendered at cell ``k`` (camera at camera height)."""
        return decode_panorama(self.panorama_row(k))

    def iter_panoramas(self, indices: Sequence[int] | None = None) -> Iterator:
        """Decoded panoramas of cells ``indices`` (default: all), one at a time."""
        for k in range(len(self)) if indices is None else indices:
            yield self.panorama(int(k))


def load_cells(maps_dir: str | Path, scene_id: str) -> MapCells:
    """The coarse cells (with panoramas) of one scene of a ``maps`` folder.

    Raises
    ------
    MapError
        When the folder holds no cells of ``scene_id`` (the message lists the scenes it has).
    """
    root = Path(maps_dir) / "cells"
    if not root.is_dir():
        raise MapError(f"{root}: no cells table (run the maps stage)")
    table = read_dataset(root, MAP_CELLS, partition={"scene_id": scene_id})
    if table.num_rows == 0:
        have = sorted(p.name.split("=", 1)[1] for p in root.glob("split=*/scene_id=*"))
        raise MapError(f"{root}: no cells of scene {scene_id!r} (scenes: {', '.join(have) or 'none'})")
    table = table.sort_by([("cell_index", "ascending")])
    col = {n: table.column(n).to_numpy() for n in ("row", "col", "x", "y", "floor_z", "room_id")}
    return MapCells(scene_id, table.column("split")[0].as_py(),
                    np.column_stack([col["row"], col["col"]]).astype(np.int64),
                    np.column_stack([col["x"], col["y"]]).astype(np.float64),
                    col["floor_z"].astype(np.float64), col["room_id"].astype(np.int32), table)
