"""Acoustic maps of test scenes: the max-dB label at every coarse cell for a fixed listener or robot.

* :mod:`anavi.maps.levelmap` -- :class:`LevelMap` (cells, anchor, values, ``raster``), :func:`difference`.
* :mod:`anavi.maps.cells` -- coarse cells and anchors of a scene, :class:`MapCells` (stored cells with
  panoramas), :func:`load_cells`, :func:`load_grid`.
* :mod:`anavi.maps.simulate` -- the simulator's maps (one engine context per map, by reciprocity).
* :mod:`anavi.maps.model_maps` -- a model's or the heuristic's map on the cells of a simulator map.
* :mod:`anavi.maps.pictures` -- maps and error maps over the bird's-eye view (PNG).
* :mod:`anavi.maps.index` -- ``maps.json``, the index of a ``maps`` folder: :func:`load_index`, :func:`load_maps`.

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

import importlib

# model.py pulls in torch and pictures.py matplotlib (seconds): every name is imported on first use from the
# module that defines it, so that the maps stage's engine workers and the planner pay only for what they use
#: public name -> the module that defines it
_EXPORTS: dict[str, str] = {
    "INDEX_FILE": "anavi.maps.index",
    "KINDS": "anavi.maps.levelmap",
    "LevelMap": "anavi.maps.levelmap",
    "MapCells": "anavi.maps.cells",
    "MapError": "anavi.maps.levelmap",
    "cell_points": "anavi.maps.cells",
    "coarse_cells": "anavi.maps.cells",
    "difference": "anavi.maps.levelmap",
    "error_png": "anavi.maps.pictures",
    "farthest_anchors": "anavi.maps.cells",
    "fill_nearest": "anavi.maps.levelmap",
    "heuristic_map": "anavi.maps.model_maps",
    "ir_label_db": "anavi.maps.simulate",
    "load_cells": "anavi.maps.cells",
    "load_grid": "anavi.maps.cells",
    "load_index": "anavi.maps.index",
    "load_maps": "anavi.maps.index",
    "locate_anchor": "anavi.maps.cells",
    "map_figure": "anavi.maps.pictures",
    "map_png": "anavi.maps.pictures",
    "map_rir_params": "anavi.maps.simulate",
    "model_map": "anavi.maps.model_maps",
    "polar": "anavi.maps.levelmap",
    "simulate_map": "anavi.maps.simulate",
    "simulate_pairs": "anavi.maps.simulate",
    "solid_free": "anavi.maps.cells",
    "stack_pngs": "anavi.maps.pictures",
}

__all__ = sorted(_EXPORTS)


def __getattr__(name: str):
    if name in _EXPORTS:
        return getattr(importlib.import_module(_EXPORTS[name]), name)
    raise AttributeError(f"module 'anavi.maps' has no attribute {name!r}")
