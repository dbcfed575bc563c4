"""Acoustic maps of test scenes: the max-dB label at every coarse cell for a fixed listener or robot.

* :mod:`anavi.maps.levelmap` -- :class:`LevelMap` (cells, anchor, values, ``raster``), :func:`difference`.
* :mod:`anavi.maps.cells` -- coarse cells and anchors of a scene, :class:`MapCells` (stored cells with
  panoramas), :func:`load_cells`, :func:`load_grid`.
* :mod:`anavi.maps.simulate` -- the simulator's maps (one engine context per map, by reciprocity).
* :mod:`anavi.maps.model` -- a model's or the heuristic's map on the cells of a simulator map.
* :mod:`anavi.maps.pictures` -- maps and error maps over the bird's-eye view (PNG).

The ``maps`` stage (``anavi maps``, :mod:`anavi.stages.maps`) writes ``data/maps/``:

* ``maps.json`` -- the index: every simulator map (id, scene, kind, anchor, file, value range) and every
  scene (cells table, grid, spacing, picture);
* ``levels/<map_id>.npz`` -- one :class:`LevelMap` with its (R, C) raster (:meth:`LevelMap.load_npz`); a
  fixed-listener map also holds ``judge_db``, an independent realisation that judges the plans;
* ``cells/split=test/scene_id=<id>/part-<k>.parquet`` -- the coarse cells with their panoramas
  (:data:`anavi.schemas.MAP_CELLS`, read by :func:`load_cells`);
* ``pictures/<scene_id>.png``, ``maps.png`` (all scenes), ``summary.json`` (counts, reciprocity check;
  the timings are in the run record ``data/maps.run.json``).
"""

from __future__ import annotations

import json
from pathlib import Path

from anavi.maps.cells import (
    MapCells,
    cell_points,
    coarse_cells,
    farthest_anchors,
    load_cells,
    load_grid,
    locate_anchor,
    solid_free,
)
from anavi.maps.levelmap import KINDS, LevelMap, MapError, difference, fill_nearest, polar
from anavi.maps.model import heuristic_map, model_map
from anavi.maps.pictures import error_png, map_figure, map_png, stack_pngs
from anavi.maps.simulate import ir_label_db, map_rir_params, simulate_map, simulate_pairs

__all__ = [
    "INDEX_FILE", "KINDS", "LevelMap", "MapCells", "MapError", "cell_points", "coarse_cells", "difference",
    "error_png", "farthest_anchors", "fill_nearest", "heuristic_map", "ir_label_db", "load_cells", "load_grid",
    "load_index", "load_maps", "locate_anchor", "map_figure", "map_png", "map_rir_params", "model_map", "polar",
    "simulate_map", "simulate_pairs", "solid_free", "stack_pngs",
]

#: The index of a ``maps`` folder.
INDEX_FILE = "maps.json"


def load_index(maps_dir: str | Path) -> dict:
    """``maps.json`` of a ``maps`` folder: ``{"maps": [...], "scenes": [...], ...}``.

    Raises
    ------
    MapError
        When the file is missing or not JSON (the message names it).
    """
    path = Path(maps_dir) / INDEX_FILE
    if not path.is_file():
        raise MapError(f"{path}: no maps index (run the maps stage)")
    try:
        return json.loads(path.read_text())
    except (OSError, json.JSONDecodeError) as err:
        raise MapError(f"{path}: not a readable maps index ({err})") from None


def load_maps(maps_dir: str | Path, scene_id: str | None = None, kind: str | None = None) -> list[LevelMap]:
    """The simulator's maps of a ``maps`` folder, in index order (scene, then kind, then anchor).

    Parameters
    ----------
    maps_dir : the ``maps`` stage folder (``data/maps``)
    scene_id, kind : keep only the maps of this scene / kind

    Returns
    -------
    list of LevelMap (``source="simulator"``, ``map_id`` set, ``anchor_ij`` set)

    Raises
    ------
    MapError
        Missing or unreadable index or map file, or an unknown ``kind``.
    """
    if kind is not None and kind not in KINDS:
        raise MapError(f"load_maps: kind must be one of {', '.join(KINDS)}, got {kind!r}")
    index = load_index(maps_dir)
    out = []
    for entry in index.get("maps", []):
        if scene_id is not None and entry["scene_id"] != scene_id:
            continue
        if kind is not None and entry["kind"] != kind:
            continue
        out.append(LevelMap.load_npz(Path(maps_dir) / entry["file"]))
    return out
