"""``LevelMap``: the max-dB label of one (robot, listener) geometry at every coarse cell of a scene.

A map fixes one end of the pair at an *anchor* and moves the other over the scene's coarse cells:

* ``fixed_listener``: the listener stands at the anchor (``anchor_xyz`` at listener height), the robot
  at every cell (``cells_xyz`` at source height); each cell's value is what the listener hears when
  the robot is there.
* ``fixed_robot``: the robot stands at the anchor (``anchor_xyz`` at source height), the listener at
  every cell (``cells_xyz`` at listener height).

Values are dB in the units of the ``labels`` stage (the paper's max-dB label, 0..128).  ``source``
names where they came from: ``"simulator"`` (the acoustic engine), a model name (``"pano"``, ...)
or ``"heuristic"``.  A map is stored as a small NPZ (:meth:`LevelMap.save_npz`) holding its arrays
and the (R, C) raster over the navigability grid (:meth:`LevelMap.raster`).
"""

from __future__ import annotations

import io
import json
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np
from scipy.sparse.csgraph import dijkstra

from anavi.io import atomic_write_bytes
from anavi.io.npz import read_npz
from anavi.scenes.navigability import NavGrid, nav_graph

__all__ = ["KINDS", "LevelMap", "MapError", "difference", "fill_nearest", "polar"]

#: The two kinds of maps.
KINDS: tuple[str, ...] = ("fixed_listener", "fixed_robot")

_NPZ_KEYS = ("anchor_xyz", "cells_ij", "cells_xyz", "max_db", "meta_json")


class MapError(ValueError):
    """A map, cell set or anchor that cannot be used; the message names the scene, map or field."""


def polar(robot_xy: np.ndarray, listener_xy: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Direction and horizontal distance of listeners seen from robots (the poses table's convention).

    Parameters
    ----------
    robot_xy, listener_xy : (K, 2) or (2,) float, m (broadcast against each other)

    Returns
    -------
    direction_deg : (K,) float64, degrees in [0, 360), counter-clockwise from +x (``atan2(dy, dx)``)
    distance_m : (K,) float64, horizontal distance, m
    """
    r = np.atleast_2d(np.asarray(robot_xy, dtype=np.float64))[:, :2]
    lis = np.atleast_2d(np.asarray(listener_xy, dtype=np.float64))[:, :2]
    d = lis - r
    return np.degrees(np.arctan2(d[:, 1], d[:, 0])) % 360.0, np.hypot(d[:, 0], d[:, 1])


def fill_nearest(grid: NavGrid, cells_ij: np.ndarray, values: np.ndarray) -> np.ndarray:
    """Spread values at sampled cells over the navigable cells of their components.

    Every navigable cell of a component that holds a sampled cell takes the value of the sampled
    cell nearest to it *along the navigable grid* (multi-source Dijkstra over the 8-connected cells,
    so a value never leaks through a wall into the next room); everything else is NaN.

    Parameters
    ----------
    grid : NavGrid of shape (R, C)
    cells_ij : (K, 2) int, (row, col) of the sampled cells (navigable)
    values : (K,) float, dB (NaN allowed)

    Returns
    -------
    (R, C) float32
    """
    ij = np.asarray(cells_ij, dtype=np.int64).reshape(-1, 2)
    vals = np.asarray(values, dtype=np.float64).ravel()
    out = np.full(grid.shape, np.nan, dtype=np.float32)
    if len(ij) == 0:
        return out
    comps = np.unique(grid.component[ij[:, 0], ij[:, 1]])
    comps = comps[comps >= 0]
    mask = grid.navigable & np.isin(grid.component, comps)
    sub = NavGrid(grid.origin_xy, grid.cell_size_m, grid.floor_z, mask, grid.component, grid.room_id)
    # floor steps are already resolved by the components; within them every neighbour counts
    graph, node_of = nav_graph(sub, max_step_m=np.inf)
    src = node_of[ij[:, 0], ij[:, 1]]
    _, _, nearest = dijkstra(graph, directed=False, indices=src, min_only=True, return_predecessors=True)
    value_of_node = np.full(graph.shape[0], np.nan)
    value_of_node[src] = vals
    reached = nearest >= 0
    flat = np.full(graph.shape[0], np.nan)
    flat[reached] = value_of_node[nearest[reached]]
    out[mask] = flat[node_of[mask]].astype(np.float32)
    return out


@dataclass(frozen=True, eq=False)
class LevelMap:
    """One acoustic map (see the module docstring).

    Attributes
    ----------
    scene_id : str
    kind : ``"fixed_listener"`` or ``"fixed_robot"``
    anchor_xyz : (3,) float64, m: the listener (fixed_listener) or the robot's noise source (fixed_robot)
    cells_ij : (K, 2) int64, (row, col) of the cells in the scene's navigability grid
    cells_xyz : (K, 3) float64, m: the robot source (fixed_listener) or listener (fixed_robot) at each cell
    max_db : (K,) float64, dB (labels' units; NaN where a value could not be computed)
    source : ``"simulator"``, a model name or ``"heuristic"``
    split : the scene's split (maps are made on test scenes)
    map_id : ``{scene_id}-{kind}-{k}`` for maps of the ``maps`` stage (``""`` otherwise)
    anchor_ij : (row, col) of the anchor's cell, or None
    meta : JSON-able details (engine settings, the model's spec, ...)
    judge_db : (K,) float64 dB or None: an independent realisation of the simulator's values (other engine
        calls on the same context), which judges plans made on ``max_db`` out of sample (:meth:`judge_map`)
    gains_db : (K, B) float64 or None: octave transfer gains re free field at 1 m of each cell's pair
        (bands ``meta["gain_bands_hz"]``, Hz), what :meth:`dba` turns into the listener's dB(A) of an action
    judge_gains_db : (K, B) or None: the gains of the independent realisation
    """

    scene_id: str
    kind: str
    anchor_xyz: np.ndarray
    cells_ij: np.ndarray
    cells_xyz: np.ndarray
    max_db: np.ndarray
    source: str
    split: str = "test"
    map_id: str = ""
    anchor_ij: tuple[int, int] | None = None
    meta: dict[str, Any] = field(default_factory=dict)
    judge_db: np.ndarray | None = None
    gains_db: np.ndarray | None = None
    judge_gains_db: np.ndarray | None = None

    def __post_init__(self) -> None:
        where = f"LevelMap {self.map_id or self.scene_id}"
        if self.kind not in KINDS:
            raise MapError(f"{where}: kind must be one of {', '.join(KINDS)}, got {self.kind!r}")
        anchor = np.asarray(self.anchor_xyz, dtype=np.float64)
        if anchor.shape != (3,) or not np.isfinite(anchor).all():
            raise MapError(f"{where}: anchor_xyz must be 3 finite numbers (m), got {anchor.tolist()}")
        ij = np.asarray(self.cells_ij)
        if ij.ndim != 2 or ij.shape[1] != 2 or not np.issubdtype(ij.dtype, np.integer):
            raise MapError(f"{where}: cells_ij must be a (K, 2) integer array, got {ij.shape} {ij.dtype}")
        k = len(ij)
        xyz = np.asarray(self.cells_xyz, dtype=np.float64)
        if xyz.shape != (k, 3):
            raise MapError(f"{where}: cells_xyz must have shape ({k}, 3), got {xyz.shape}")
        db = np.asarray(self.max_db, dtype=np.float64)
        if db.shape != (k,):
            raise MapError(f"{where}: max_db must have shape ({k},), got {db.shape}")
        object.__setattr__(self, "anchor_xyz", anchor)
        object.__setattr__(self, "cells_ij", ij.astype(np.int64))
        object.__setattr__(self, "cells_xyz", xyz)
        object.__setattr__(self, "max_db", db)
        if self.judge_db is not None:
            judge = np.asarray(self.judge_db, dtype=np.float64)
            if judge.shape != (k,):
                raise MapError(f"{where}: judge_db must have shape ({k},), got {judge.shape}")
            object.__setattr__(self, "judge_db", judge)
        for name in ("gains_db", "judge_gains_db"):
            g = getattr(self, name)
            if g is not None:
                g = np.asarray(g, dtype=np.float64)
                if g.ndim != 2 or g.shape[0] != k:
                    raise MapError(f"{where}: {name} must have shape ({k}, B), got {g.shape}")
                object.__setattr__(self, name, g)
        if self.anchor_ij is not None:
            object.__setattr__(self, "anchor_ij", (int(self.anchor_ij[0]), int(self.anchor_ij[1])))

    # ------------------------------------------------------------------ geometry
    def __len__(self) -> int:
        return len(self.cells_ij)

    @property
    def robot_xyz(self) -> np.ndarray:
        """(K, 3) robot noise source of each cell's pair, m."""
        return self.cells_xyz if self.kind == "fixed_listener" else np.broadcast_to(self.anchor_xyz, self.cells_xyz.shape)

    @property
    def listener_xyz(self) -> np.ndarray:
        """(K, 3) listener of each cell's pair, m."""
        return np.broadcast_to(self.anchor_xyz, self.cells_xyz.shape) if self.kind == "fixed_listener" else self.cells_xyz

    def polar(self) -> tuple[np.ndarray, np.ndarray]:
        """(direction_deg (K,), distance_m (K,)) of the listener seen from the robot for every cell."""
        return polar(self.robot_xyz[:, :2], self.listener_xyz[:, :2])

    @property
    def distance_m(self) -> np.ndarray:
        """(K,) horizontal robot -> listener distance, m."""
        return self.polar()[1]

    def with_values(self, max_db: np.ndarray, source: str, gains_db: np.ndarray | None = None, **meta: Any
                    ) -> LevelMap:
        """The same cells and anchor with other values (e.g. a model's predictions), dB, and (K, B) gains (None:
        none); ``meta`` is replaced by ``meta`` plus ``cells_of`` (the source of this map) and, with gains, the
        bands of this map."""
        extra = {"gain_bands_hz": self.meta["gain_bands_hz"]} if gains_db is not None and \
            "gain_bands_hz" in self.meta else {}
        return replace(self, max_db=np.asarray(max_db, dtype=np.float64), source=str(source),
                       meta={**meta, **extra, "cells_of": self.source}, judge_db=None, gains_db=gains_db,
                       judge_gains_db=None)

    @property
    def gain_bands_hz(self) -> list[float] | None:
        """The bands of ``gains_db``, Hz (None without gains)."""
        return self.meta.get("gain_bands_hz") if self.gains_db is not None else None

    def dba(self, band_la_db: np.ndarray) -> np.ndarray:
        """(K,) the listener's LAeq of an action at every cell, dB(A): the octave shortcut
        (:func:`anavi.acoustics.transfer.shortcut_level_db`) of the action's A-weighted band levels at 1 m
        (B,) with the cells' gains.

        Raises
        ------
        MapError
            A map without gains, or a spectrum of another number of bands.
        """
        from anavi.acoustics.transfer import shortcut_level_db

        if self.gains_db is None:
            raise MapError(f"LevelMap {self.map_id or self.scene_id}: no octave gains (a map of an older maps stage?)")
        band = np.asarray(band_la_db, dtype=np.float64)
        if band.shape != (self.gains_db.shape[1],):
            raise MapError(f"LevelMap {self.map_id or self.scene_id}: the action has {band.size} bands, the map "
                           f"{self.gains_db.shape[1]}")
        return shortcut_level_db(band[None, :], self.gains_db)

    def judge_map(self) -> LevelMap:
        """The independent realisation (``judge_db``) as a map of its own, ``source="simulator"``.

        Raises
        ------
        MapError
            When the map has no independent realisation (a map of another kind or source).
        """
        if self.judge_db is None:
            raise MapError(f"LevelMap {self.map_id or self.scene_id}: no independent realisation (judge_db)")
        return replace(self, max_db=self.judge_db, judge_db=None, meta={**self.meta, "realisation": "judge"},
                       gains_db=self.judge_gains_db, judge_gains_db=None)

    def value_at(self, row: int, col: int) -> float:
        """The value at sampled cell (row, col).

        Raises
        ------
        MapError
            When (row, col) is not one of the map's cells.
        """
        hit = np.flatnonzero((self.cells_ij[:, 0] == row) & (self.cells_ij[:, 1] == col))
        if not len(hit):
            raise MapError(f"LevelMap {self.map_id or self.scene_id}: cell ({row}, {col}) is not sampled")
        return float(self.max_db[hit[0]])

    def raster(self, grid: NavGrid) -> np.ndarray:
        """(R, C) float32 raster: the nearest sampled value (along the grid) at every navigable cell of the
        sampled cells' component, NaN elsewhere (see :func:`fill_nearest`).

        Raises
        ------
        MapError
            When a sampled cell lies outside ``grid`` or is not navigable (a grid of another scene).
        """
        ij = self.cells_ij
        R, C = grid.shape
        bad = (ij[:, 0] < 0) | (ij[:, 0] >= R) | (ij[:, 1] < 0) | (ij[:, 1] >= C)
        if bad.any():
            raise MapError(f"LevelMap {self.map_id or self.scene_id}: cell {ij[bad][0].tolist()} lies outside "
                           f"the {R} x {C} navigability grid (a grid of another scene?)")
        off = ~grid.navigable[ij[:, 0], ij[:, 1]]
        if off.any():
            raise MapError(f"LevelMap {self.map_id or self.scene_id}: cell {ij[off][0].tolist()} is not navigable "
                           "in this grid (a grid of another scene?)")
        return fill_nearest(grid, ij, self.max_db)

    def gain_raster(self, grid: NavGrid) -> np.ndarray | None:
        """(R, C, B) float32 raster of the octave gains (each band filled as :meth:`raster`), or None."""
        if self.gains_db is None:
            return None
        return np.stack([self.values_raster(grid, self.gains_db[:, b]) for b in range(self.gains_db.shape[1])], -1)

    def values_raster(self, grid: NavGrid, values: np.ndarray) -> np.ndarray:
        """(R, C) raster of other per-cell values (K,) (e.g. :meth:`dba`), filled as :meth:`raster`."""
        self.raster(grid)  # the same checks of the cells against the grid
        return fill_nearest(grid, self.cells_ij, np.asarray(values, dtype=np.float64))

    # ------------------------------------------------------------------ I/O
    def to_npz_bytes(self, grid: NavGrid | None = None) -> bytes:
        """The map as a compressed NPZ; with ``grid`` the (R, C) ``raster`` is stored too."""
        meta = {"scene_id": self.scene_id, "kind": self.kind, "source": self.source, "split": self.split,
                "map_id": self.map_id, "anchor_ij": list(self.anchor_ij) if self.anchor_ij else None,
                "meta": self.meta}
        arrays = {"anchor_xyz": self.anchor_xyz, "cells_ij": self.cells_ij.astype(np.int32),
                  "cells_xyz": self.cells_xyz, "max_db": self.max_db,
                  "meta_json": np.array(json.dumps(meta, sort_keys=True, default=_json_default))}
        if self.judge_db is not None:
            arrays["judge_db"] = self.judge_db
        if self.gains_db is not None:
            arrays["gains_db"] = self.gains_db
        if self.judge_gains_db is not None:
            arrays["judge_gains_db"] = self.judge_gains_db
        if grid is not None:
            arrays["raster"] = self.raster(grid)
        buf = io.BytesIO()
        np.savez_compressed(buf, **arrays)
        return buf.getvalue()

    def save_npz(self, path: str | Path, grid: NavGrid | None = None) -> Path:
        """Write :meth:`to_npz_bytes` atomically."""
        return atomic_write_bytes(path, self.to_npz_bytes(grid))

    @classmethod
    def load_npz(cls, path: str | Path) -> LevelMap:
        """Read a map written by :meth:`save_npz`.

        Raises
        ------
        MapError
            When the file is missing, not an NPZ, or lacks one of the map's arrays.
        """
        d = read_npz(path, _NPZ_KEYS, "map file", MapError, optional=("judge_db", "gains_db", "judge_gains_db"))
        meta = json.loads(str(d["meta_json"]))
        return cls(scene_id=meta["scene_id"], kind=meta["kind"], anchor_xyz=d["anchor_xyz"],
                   cells_ij=d["cells_ij"].astype(np.int64), cells_xyz=d["cells_xyz"], max_db=d["max_db"],
                   source=meta["source"], split=meta.get("split", "test"), map_id=meta.get("map_id", ""),
                   anchor_ij=tuple(meta["anchor_ij"]) if meta.get("anchor_ij") else None, meta=meta.get("meta", {}),
                   judge_db=d.get("judge_db"), gains_db=d.get("gains_db"), judge_gains_db=d.get("judge_gains_db"))

    @staticmethod
    def load_raster(path: str | Path) -> np.ndarray:
        """The (R, C) float32 raster stored with a map (:meth:`save_npz` with a grid)."""
        with np.load(Path(path), allow_pickle=False) as z:
            if "raster" not in z.files:
                raise MapError(f"{path}: the map was saved without its raster")
            return z["raster"]


def difference(a: LevelMap, b: LevelMap) -> LevelMap:
    """``a - b`` (dB) on the cells both maps share (e.g. a model's map minus the simulator's).

    Raises
    ------
    MapError
        When the maps belong to other scenes, kinds or anchors, or share no cell.
    """
    where = f"difference({a.map_id or a.source}, {b.map_id or b.source})"
    if a.scene_id != b.scene_id or a.kind != b.kind or not np.allclose(a.anchor_xyz, b.anchor_xyz, atol=1e-6):
        raise MapError(f"{where}: maps of different scenes, kinds or anchors")
    key_b = {(int(r), int(c)): k for k, (r, c) in enumerate(b.cells_ij)}
    ia, ib = [], []
    for k, (r, c) in enumerate(a.cells_ij):
        j = key_b.get((int(r), int(c)))
        if j is not None:
            ia.append(k)
            ib.append(j)
    if not ia:
        raise MapError(f"{where}: the maps share no cell")
    ia_, ib_ = np.array(ia), np.array(ib)
    return LevelMap(a.scene_id, a.kind, a.anchor_xyz, a.cells_ij[ia_], a.cells_xyz[ia_],
                    a.max_db[ia_] - b.max_db[ib_], f"{a.source} - {b.source}", a.split, a.map_id, a.anchor_ij,
                    {"minuend": a.source, "subtrahend": b.source})


def _json_default(o: Any) -> Any:
    if isinstance(o, np.generic):
        return o.item()
    if isinstance(o, np.ndarray):
        return o.tolist()
    raise TypeError(f"not JSON-serialisable: {type(o).__name__}")
