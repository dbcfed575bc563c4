"""The ``maps`` stage: acoustic maps of test scenes (simulator ground truth) and a panorama per coarse cell.

Plan (:func:`plan_maps`): per chosen test scene the coarse cells (``anavi.maps.coarse_cells``, cells
whose source, listener or camera point lies inside a solid dropped) and the anchors (drawn
farthest-point with a per-scene seed, or given in ``maps.anchors``).  Units (:func:`maps_units`):

* ``simulate``: one map = one engine context (the anchor is the source, every cell a receiver, by
  reciprocity; :func:`anavi.maps.simulate_map`); a fixed-listener map is simulated with ``2 x maps.calls``
  calls: the first ``maps.calls`` give the map, the others an independent realisation (``judge_db``) on
  which the ``plan`` stage judges the paths it planned on the map;
* ``render``: the panoramas of ``maps.chunk_cells`` cells (:class:`anavi.vision.Renderer` with the
  ``views`` settings, camera ``poses.camera_height_m`` above the floor);
* ``check``: ``maps.reciprocity_checks`` cells of the scene's first fixed-listener map simulated in
  the forward direction (source at the robot), compared with the map in ``summary.json``.

Finish (:func:`finish_maps`): ``levels/<map_id>.npz``, ``maps.json``, ``pictures/<scene_id>.png``,
``maps.png`` and ``summary.json`` (see :mod:`anavi.maps`).  The simulator is the ``rir`` block's
(backend, materials exactly as the ``rir`` stage assigns them, ``trim_floor_db``) with
``maps.indirect_ray_count`` rays for ``rlr``; labels use the ``labels`` block.
"""

from __future__ import annotations

import hashlib
import json
import time
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path
from typing import Any

import numpy as np
import pyarrow as pa

from anavi import __version__
from anavi.acoustics.backends import make_backend
from anavi.acoustics.material_assignment import scene_acoustics
from anavi.config import LabelsParams, MapsParams, Params, PosesParams, RirParams, ViewsParams, block_dict
from anavi.io import atomic_write_bytes, write_partition
from anavi.maps.cells import cell_points, coarse_cells, farthest_anchors, load_grid, locate_anchor, solid_free
from anavi.maps.index import INDEX_FILE
from anavi.maps.levelmap import MapError
from anavi.maps.simulate import map_rir_params, simulate_map
from anavi.scenes.layout import SceneLayout
from anavi.scenes.navigability import NavGrid
from anavi.schemas import MAP_CELLS
from anavi.semantics.materials import database_hash
from anavi.semantics.mesh import sha256_file
from anavi.stages.common import load_scene_mesh, log, read_scenes, stable_seed
from anavi.stages.rir import free_field_energy
from anavi.vision import Renderer, ceiling_lights

#: Rough cost per receiver / panorama / forward pair (s on a 2-core Xeon at 1,000 rays), to order units.
_COST_S = {"simulate": 0.10, "render": 0.13, "check": 0.12}


@dataclass(frozen=True)
class MapsSettings:
    """The params a ``maps`` unit depends on: ``maps``, ``rir`` (with the maps' ray count), ``labels``,
    ``views`` and ``poses`` (heights)."""

    maps: MapsParams
    rir: RirParams
    labels: LabelsParams
    views: ViewsParams
    poses: PosesParams

    @classmethod
    def from_params(cls, params: Params) -> MapsSettings:
        return cls(params.maps, map_rir_params(params.rir, params.maps.indirect_ray_count), params.labels,
                   params.views, params.poses)

    def key_data(self) -> dict:
        """JSON-able settings that change results (not how the work is spread)."""
        maps = block_dict(self.maps)  # block_dict leaves out the task runners
        views = block_dict(self.views)
        for k in ("preview_scenes", "chunk_poses"):
            views.pop(k, None)
        rir = block_dict(self.rir)
        for k in ("chunk_poses", "fidelities", "split_fidelity", "checks"):  # not read by the maps
            rir.pop(k)
        poses = {k: getattr(self.poses, k) for k in ("source_height_m", "listener_height_m", "camera_height_m")}
        return {"maps": maps, "rir": rir, "labels": block_dict(self.labels), "views": views, "poses": poses}


@dataclass(frozen=True)
class MapsScene:
    """One scene of the ``maps`` stage: its files, coarse cells and anchors."""

    scene_id: str
    split: str
    mesh_path: str
    mesh_sha256: str
    layout_path: str
    grid_path: str
    grid_sha256: str
    stride: int  # grid cells between lattice points
    spacing_m: float
    cells_ij: tuple[tuple[int, int], ...]
    anchors: tuple[tuple[str, int], ...]  # (kind, cell index), listeners first
    checks: tuple[int, ...]  # cell indices of the reciprocity check (first fixed-listener map)
    n_dropped: int  # lattice cells dropped: a point inside a solid

    @property
    def cells(self) -> np.ndarray:
        """(K, 2) int64 (row, col) of the coarse cells."""
        return np.array(self.cells_ij, dtype=np.int64).reshape(-1, 2)

    def map_ids(self) -> list[str]:
        """``{scene_id}-{kind}-{k}`` of every anchor, in anchor order."""
        seen: dict[str, int] = {}
        out = []
        for kind, _ in self.anchors:
            out.append(f"{self.scene_id}-{kind}-{seen.get(kind, 0)}")
            seen[kind] = seen.get(kind, 0) + 1
        return out


@dataclass(frozen=True)
class MapsUnit:
    """A unit of work: ``simulate`` anchor ``index``, ``render`` chunk ``index`` (cells ``cells``) or the
    reciprocity ``check`` of a scene."""

    task: str
    scene: MapsScene
    index: int
    cells: tuple[int, ...] = ()

    @property
    def name(self) -> str:
        return f"{self.scene.scene_id}/{self.task}-{self.index}"

    @property
    def size(self) -> int:
        """Receivers, panoramas or pairs of the unit."""
        return len(self.scene.cells_ij) if self.task == "simulate" else len(self.cells)

    @property
    def cost_s(self) -> float:
        judged = self.task == "simulate" and self.scene.anchors[self.index][0] == "fixed_listener"
        return _COST_S[self.task] * self.size * (2 if judged else 1)  # a fixed-listener map has its judge too


def _select_scenes(cfg: MapsParams, scenes: list[dict]) -> list[dict]:
    by_id = {s["scene_id"]: s for s in scenes}
    if cfg.scenes:
        out = []
        for sid in cfg.scenes:
            if sid not in by_id:
                raise ValueError(f"maps.scenes: unknown scene {sid!r} (scenes: {', '.join(sorted(by_id))})")
            if by_id[sid]["split"] != "test":
                raise ValueError(f"maps.scenes: scene {sid!r} is in split {by_id[sid]['split']!r}; "
                                 "acoustic maps are made on test scenes only")
            out.append(by_id[sid])
        return out
    test = sorted((s for s in scenes if s["split"] == "test"), key=lambda s: s["scene_id"])
    if not test:
        raise ValueError("maps: the scenes table has no test scene (acoustic maps are made on test scenes only)")
    return test[: cfg.n_scenes]


def plan_maps(params: Params, scenes_dir: str | Path, poses_dir: str | Path) -> list[MapsScene]:
    """Coarse cells and anchors of every chosen test scene (see the module docstring).

    Raises
    ------
    ValueError
        A ``maps.scenes`` entry that is unknown or not a test scene, no test scene at all, or a
        ``maps.anchors`` entry of another scene, outside the map or not navigable (naming the entry).
    """
    cfg, poses = params.maps, params.poses
    scenes_dir, poses_dir = Path(scenes_dir), Path(poses_dir)
    chosen = _select_scenes(cfg, read_scenes(scenes_dir).to_pylist())
    ids = {s["scene_id"] for s in chosen}
    for i, a in enumerate(cfg.anchors):
        if a.scene_id not in ids:
            raise ValueError(f"maps.anchors[{i}]: scene {a.scene_id!r} is not among the maps' scenes "
                             f"({', '.join(sorted(ids))})")
    heights = (poses.source_height_m, poses.listener_height_m, poses.camera_height_m)
    out = []
    for s in chosen:
        sid = s["scene_id"]
        grid_path = poses_dir / "grids" / f"{sid}.npz"
        grid = load_grid(poses_dir, sid)
        mesh = load_scene_mesh(scenes_dir / s["mesh_path"], s["mesh_sha256"], sid)
        lattice, stride = coarse_cells(grid, cfg.spacing_m, cfg.max_cells_per_scene)
        keep = solid_free(mesh, grid, lattice, heights)
        cells = [tuple(int(v) for v in ij) for ij in lattice[keep]]
        given: dict[str, list[int]] = {"fixed_listener": [], "fixed_robot": []}
        for i, a in enumerate(cfg.anchors):
            if a.scene_id != sid:
                continue
            where = f"maps.anchors[{i}] ({sid}, {a.kind})"
            rc = locate_anchor(grid, (a.x, a.y), where)
            if not solid_free(mesh, grid, np.array([rc]), heights)[0]:
                raise ValueError(f"{where}: a point above cell {rc} lies inside a solid of the mesh")
            if rc not in cells:
                cells.append(rc)
            given[a.kind].append(cells.index(rc))
        if not cells:
            raise ValueError(f"maps: scene {sid} has no coarse cell with free source, listener and camera points")
        xy = cell_points(grid, np.array(cells), 0.0)[:, :2]
        rng = np.random.default_rng(stable_seed(cfg.seed, "maps", sid))
        lis = given["fixed_listener"] or farthest_anchors(xy, cfg.listeners_per_scene, rng).tolist()
        rob = given["fixed_robot"] or farthest_anchors(xy, cfg.robots_per_scene, rng, taken_xy=xy[lis]).tolist()
        anchors = tuple([("fixed_listener", int(k)) for k in lis] + [("fixed_robot", int(k)) for k in rob])
        checks: tuple[int, ...] = ()
        if lis and cfg.reciprocity_checks:
            pool = np.array([k for k in range(len(cells)) if k != lis[0]], dtype=np.int64)
            n = min(cfg.reciprocity_checks, len(pool))
            checks = tuple(int(k) for k in np.sort(rng.choice(pool, size=n, replace=False))) if n else ()
        out.append(MapsScene(sid, s["split"], str(scenes_dir / s["mesh_path"]), s["mesh_sha256"],
                             str(scenes_dir / s["layout_path"]), str(grid_path), sha256_file(grid_path), stride,
                             round(stride * grid.cell_size_m, 6), tuple(cells), anchors, checks, int((~keep).sum())))
        log.info("maps %s: %d coarse cells (spacing %.2f m, %d dropped: inside a solid), %d anchors",
                 sid, len(cells), stride * grid.cell_size_m, int((~keep).sum()), len(anchors))
    return out


def maps_units(scenes: list[MapsScene], cfg: MapsParams) -> list[MapsUnit]:
    """Every unit of the stage, the most expensive first (so that two workers finish together)."""
    units: list[MapsUnit] = []
    for sc in scenes:
        units += [MapsUnit("simulate", sc, k) for k in range(len(sc.anchors))]
        n = len(sc.cells_ij)
        units += [MapsUnit("render", sc, k // cfg.chunk_cells, tuple(range(k, min(k + cfg.chunk_cells, n))))
                  for k in range(0, n, cfg.chunk_cells)]
        if sc.checks:
            units.append(MapsUnit("check", sc, 0, sc.checks))
    return sorted(units, key=lambda u: -u.cost_s)


def maps_unit_key(unit: MapsUnit, settings: MapsSettings) -> str:
    """Cache key of a unit: mesh and grid hashes + the unit + the settings + materials + package version."""
    sc = unit.scene
    payload = {"mesh": sc.mesh_sha256, "grid": sc.grid_sha256, "task": unit.task, "index": unit.index,
               "cells": list(unit.cells), "scene_cells": [list(c) for c in sc.cells_ij],
               "anchors": [list(a) for a in sc.anchors], "settings": settings.key_data(),
               "materials": database_hash(), "anavi": __version__}
    canon = json.dumps(payload, sort_keys=True, default=str, separators=(",", ":"))
    return f"maps-{sc.scene_id}-{unit.task}-{unit.index}-" + hashlib.sha256(canon.encode()).hexdigest()[:24]


@lru_cache(maxsize=4)
def _grid(path: str):
    return NavGrid.load_npz(path)


@lru_cache(maxsize=2)
def _renderer(mesh_path: str, mesh_sha256: str, layout_path: str, views_json: str, scene_id: str):
    mesh = load_scene_mesh(mesh_path, mesh_sha256, scene_id)
    cfg = ViewsParams.model_validate_json(views_json)
    return Renderer(mesh, cfg, lights_xyz=ceiling_lights(mesh, SceneLayout.load(layout_path)))


def _acoustics(sc: MapsScene, rir: RirParams):
    return scene_acoustics(sc.mesh_path, sc.mesh_sha256, rir.materials.model_dump_json(),
                            rir.allow_default_material, sc.scene_id)


def anchor_geometry(sc: MapsScene, k: int, poses: PosesParams, grid=None) -> tuple[str, np.ndarray, np.ndarray]:
    """(kind, anchor (3,) m, cells (K, 3) m) of anchor ``k``: the listener and robot source heights of
    ``poses`` above each cell's floor, as :class:`~anavi.maps.LevelMap` defines them."""
    grid = _grid(sc.grid_path) if grid is None else grid
    kind, cell = sc.anchors[k]
    lis_h, src_h = poses.listener_height_m, poses.source_height_m
    anchor_h, cell_h = (lis_h, src_h) if kind == "fixed_listener" else (src_h, lis_h)
    return kind, cell_points(grid, sc.cells[cell:cell + 1], anchor_h)[0], cell_points(grid, sc.cells, cell_h)


def run_maps_unit(unit: MapsUnit, settings: MapsSettings) -> dict:
    """Do one unit; returns ``{"task", "seconds", ...}`` with ``map`` (a LevelMap, simulate), ``table``
    (``MAP_CELLS`` rows, render) or ``forward_db`` (check)."""
    t0 = time.perf_counter()
    sc = unit.scene
    grid = _grid(sc.grid_path)
    if unit.task == "simulate":
        from anavi.acoustics.backends import make_backend
        from anavi.maps.simulate import simulate_map

        mesh, materials = _acoustics(sc, settings.rir)
        kind, anchor, cells_xyz = anchor_geometry(sc, unit.index, settings.poses, grid)
        cell = sc.anchors[unit.index][1]
        # a fixed-listener map (what the planner plans on) also gets an independent realisation, its judge
        judge_calls = settings.maps.calls if kind == "fixed_listener" else 0
        backend = make_backend(settings.rir)
        lm = simulate_map(backend, mesh, materials, sc.scene_id, kind, anchor, sc.cells, cells_xyz,
                          labels=settings.labels, trim_floor_db=settings.rir.trim_floor_db,
                          calls=settings.maps.calls, split=sc.split, map_id=sc.map_ids()[unit.index],
                          anchor_ij=sc.cells_ij[cell], judge_calls=judge_calls,
                          reference_energy=free_field_energy(backend, settings.labels.gain_bands_hz))
        return {"task": "simulate", "map": lm, "seconds": time.perf_counter() - t0}
    if unit.task == "check":
        from anavi.acoustics.backends import make_backend
        from anavi.maps.simulate import simulate_pairs

        mesh, materials = _acoustics(sc, settings.rir)
        first = next(k for k, (kind, _) in enumerate(sc.anchors) if kind == "fixed_listener")
        _, listener, _ = anchor_geometry(sc, first, settings.poses, grid)
        robots = cell_points(grid, sc.cells[list(unit.cells)], settings.poses.source_height_m)
        fwd = simulate_pairs(make_backend(settings.rir), mesh, materials, robots, np.tile(listener, (len(robots), 1)),
                             labels=settings.labels, trim_floor_db=settings.rir.trim_floor_db,
                             calls=settings.maps.calls)
        return {"task": "check", "cells": list(unit.cells), "forward_db": fwd.tolist(),
                "map_id": sc.map_ids()[first], "seconds": time.perf_counter() - t0}
    if unit.task == "render":
        from anavi.vision import encode_panorama

        views = settings.views
        renderer = _renderer(sc.mesh_path, sc.mesh_sha256, sc.layout_path, views.model_dump_json(), sc.scene_id)
        rows = []
        p = settings.poses
        for k in unit.cells:
            r, c = sc.cells_ij[k]
            cam = cell_points(grid, sc.cells[k:k + 1], p.camera_height_m)[0]
            rng = np.random.default_rng(stable_seed(views.randomisation.seed, "maps", sc.scene_id, k))
            pano = renderer.render(cam, rng=rng, where=f"scene {sc.scene_id} cell {k} ({r}, {c})")
            fz = float(grid.floor_z[r, c])
            rows.append({"scene_id": sc.scene_id, "split": sc.split, "cell_index": k, "row": r, "col": c,
                         "x": float(cam[0]), "y": float(cam[1]), "floor_z": fz, "room_id": int(grid.room_id[r, c]),
                         "source_z": fz + p.source_height_m, "listener_z": fz + p.listener_height_m,
                         **encode_panorama(pano, views.png_compress_level)})
        from anavi.schemas import MAP_CELLS

        return {"task": "render", "table": pa.Table.from_pylist(rows, schema=MAP_CELLS),
                "seconds": time.perf_counter() - t0}
    raise ValueError(f"maps: unknown unit task {unit.task!r}")


def write_maps_unit(result: dict, unit: MapsUnit, settings: MapsSettings, out_dir: str | Path) -> dict:
    """Write a render unit's cells (``cells/split=S/scene_id=ID/part-<index>.parquet``); returns the result
    without its table (the rest is kept for :func:`finish_maps`)."""
    if result["task"] != "render":
        return result

    write_partition(result["table"], Path(out_dir) / "cells", MAP_CELLS, part=unit.index,
                    params={"maps": settings.key_data()})
    return {k: v for k, v in result.items() if k != "table"} | {"n_rows": result["table"].num_rows}


def _picture(sc: MapsScene, maps: list, mark_db: float) -> bytes:
    from anavi.maps.pictures import map_png

    grid = _grid(sc.grid_path)
    mesh = load_scene_mesh(sc.mesh_path, sc.mesh_sha256, sc.scene_id)
    titles = []
    for lm in maps:
        who = "listener" if lm.kind == "fixed_listener" else "robot"
        x, y = lm.anchor_xyz[:2]
        titles.append(f"{lm.map_id}: {who} at ({x:.1f}, {y:.1f}) m")
    return map_png(grid, maps, titles, mesh=mesh, mark_db=mark_db,
                   suptitle=f"{sc.scene_id} ({sc.split}): simulator maps, {len(sc.cells_ij)} cells, "
                            f"spacing {sc.spacing_m:.2f} m")


def finish_maps(scenes: list[MapsScene], results: dict[str, dict], settings: MapsSettings, out_dir: str | Path,
                counts: dict[str, Any], plan_s: float, t0: float) -> dict:
    """Write the maps, ``maps.json``, the pictures and ``summary.json``; returns the summary plus the facts of
    this run that are not written (``counts`` other than ``n_units``, per-scene ``timings``, ``plan_s``,
    ``seconds``).

    ``results`` maps :attr:`MapsUnit.name` to what :func:`write_maps_unit` returned; ``t0`` is the
    stage's start (``time.perf_counter``).
    """
    from anavi.maps.pictures import stack_pngs

    out_dir = Path(out_dir)
    mark = settings.maps.mark_db
    index: dict[str, Any] = {"mark_db": mark, "maps": [], "scenes": []}
    per_scene: dict[str, dict] = {}
    timings: dict[str, dict] = {}
    checks = []
    pictures = []
    for sc in scenes:
        grid = _grid(sc.grid_path)
        maps = [results[f"{sc.scene_id}/simulate-{k}"]["map"] for k in range(len(sc.anchors))]
        for lm in maps:
            rel = f"levels/{lm.map_id}.npz"
            lm.save_npz(out_dir / rel, grid)
            v = lm.max_db[np.isfinite(lm.max_db)]
            index["maps"].append({
                "map_id": lm.map_id, "scene_id": lm.scene_id, "split": lm.split, "kind": lm.kind,
                "source": lm.source, "anchor_xyz": lm.anchor_xyz.tolist(), "anchor_ij": list(lm.anchor_ij),
                "anchor_room_id": int(grid.room_id[lm.anchor_ij]), "n_cells": len(lm), "file": rel,
                "max_db_min": float(v.min()) if len(v) else None, "max_db_mean": float(v.mean()) if len(v) else None,
                "max_db_max": float(v.max()) if len(v) else None, "n_at_or_above_mark": int((v >= mark).sum())})
        if sc.checks:
            chk = results[f"{sc.scene_id}/check-0"]
            lm = next(m for m in maps if m.map_id == chk["map_id"])
            for k, fwd in zip(chk["cells"], chk["forward_db"]):
                checks.append({"scene_id": sc.scene_id, "map_id": lm.map_id, "cell": list(sc.cells_ij[k]),
                               "reciprocal_db": float(lm.max_db[k]), "forward_db": float(fwd),
                               "diff_db": float(lm.max_db[k] - fwd)})
        secs = {t: sum(r["seconds"] for name, r in results.items()
                       if name.startswith(f"{sc.scene_id}/{t}-")) for t in ("simulate", "render", "check")}
        pic = f"pictures/{sc.scene_id}.png" if maps else None
        if maps:
            png = _picture(sc, maps, mark)
            atomic_write_bytes(out_dir / pic, png)
            pictures.append(png)
        index["scenes"].append({
            "scene_id": sc.scene_id, "split": sc.split, "cells": f"cells/split={sc.split}/scene_id={sc.scene_id}",
            "grid": f"grids/{sc.scene_id}.npz", "grid_sha256": sc.grid_sha256, "n_cells": len(sc.cells_ij),
            "spacing_m": sc.spacing_m, "stride": sc.stride, "grid_shape": list(grid.shape), "picture": pic,
            "maps": [m.map_id for m in maps]})
        per_scene[sc.scene_id] = {"n_cells": len(sc.cells_ij), "n_dropped_inside_solid": sc.n_dropped,
                                  "spacing_m": sc.spacing_m, "n_maps": len(maps),
                                  "n_receivers": len(maps) * len(sc.cells_ij)}
        timings[sc.scene_id] = {**{f"{t}_s": round(v, 2) for t, v in secs.items()},
                                "compute_s": round(sum(secs.values()), 2)}
    if pictures:
        atomic_write_bytes(out_dir / "maps.png", stack_pngs(pictures))
    atomic_write_bytes(out_dir / INDEX_FILE, json.dumps(index, indent=1, sort_keys=True).encode())
    diffs = np.array([c["diff_db"] for c in checks]) if checks else np.zeros(0)
    fin = diffs[np.isfinite(diffs)]
    summary = {
        **{k: v for k, v in counts.items() if k in ("n_units",)}, "n_scenes": len(scenes), "n_maps": len(index["maps"]),
        "n_cells": sum(len(s.cells_ij) for s in scenes), "scenes": per_scene,
        "engine": settings.rir.backend, "indirect_ray_count": settings.rir.rlr.indirect_ray_count,
        "calls": settings.maps.calls,
        "reciprocity": {"n_pairs": len(checks), "mean_abs_diff_db": float(np.abs(fin).mean()) if len(fin) else None,
                        "max_abs_diff_db": float(np.abs(fin).max()) if len(fin) else None,
                        "mean_diff_db": float(fin.mean()) if len(fin) else None, "pairs": checks},
    }
    atomic_write_bytes(out_dir / "summary.json", json.dumps(summary, indent=1, sort_keys=True).encode())
    # cache hits and timings are facts of this run, not of the maps: returned for the run record only
    run = {**{k: v for k, v in counts.items() if k != "n_units"}, "timings": timings, "plan_s": round(plan_s, 2),
           "seconds": round(time.perf_counter() - t0, 2)}
    return {**summary, **run}


def simulate_level_map(params: Params, scenes_dir: str | Path, poses_dir: str | Path, scene_id: str, kind: str,
                       anchor_xy: tuple[float, float], cells_ij: np.ndarray | None = None) -> Any:
    """The simulator's map of any anchor of a scene, outside the stage (e.g. the planner's judge).

    Parameters
    ----------
    params : the whole params (``rir``, ``labels``, ``poses`` heights, ``maps`` spacing and rays)
    scenes_dir, poses_dir : the ``scenes`` and ``poses`` folders
    scene_id : any scene (not only test scenes)
    kind : ``"fixed_listener"`` or ``"fixed_robot"``
    anchor_xy : (x, y) m of the listener or robot; snapped to its navigability cell
    cells_ij : (K, 2) cells to simulate (default: the scene's coarse cells by ``maps.spacing_m`` and
        ``maps.max_cells_per_scene``); cells with a point inside a solid are left out

    Returns
    -------
    LevelMap (``source="simulator"``)

    Raises
    ------
    MapError
        An anchor outside the map or not navigable, an unknown kind, or no usable cell.
    """
    settings = MapsSettings.from_params(params)
    scenes = {s["scene_id"]: s for s in read_scenes(scenes_dir).to_pylist()}
    if scene_id not in scenes:
        raise MapError(f"simulate_level_map: unknown scene {scene_id!r}")
    s = scenes[scene_id]
    grid = load_grid(poses_dir, scene_id)
    rc = locate_anchor(grid, anchor_xy, f"simulate_level_map {scene_id} {kind} anchor")
    if cells_ij is None:
        cells_ij, _ = coarse_cells(grid, params.maps.spacing_m, params.maps.max_cells_per_scene)
    cells_ij = np.asarray(cells_ij, dtype=np.int64).reshape(-1, 2)
    sc = MapsScene(scene_id, s["split"], str(Path(scenes_dir) / s["mesh_path"]), s["mesh_sha256"],
                   str(Path(scenes_dir) / s["layout_path"]), "", "", 0, 0.0, (), (), (), 0)
    mesh, materials = _acoustics(sc, settings.rir)
    p = params.poses
    anchor_h, cell_h = (p.listener_height_m, p.source_height_m) if kind == "fixed_listener" else \
        (p.source_height_m, p.listener_height_m)
    cells_ij = cells_ij[solid_free(mesh, grid, cells_ij, (cell_h,))]
    if not len(cells_ij):
        raise MapError(f"simulate_level_map {scene_id}: no cell with a free point at {cell_h} m")
    backend = make_backend(settings.rir)
    return simulate_map(backend, mesh, materials, scene_id, kind,
                        cell_points(grid, np.array([rc]), anchor_h)[0], cells_ij, cell_points(grid, cells_ij, cell_h),
                        labels=settings.labels, trim_floor_db=settings.rir.trim_floor_db, calls=params.maps.calls,
                        split=s["split"], anchor_ij=rc,
                        reference_energy=free_field_energy(backend, settings.labels.gain_bands_hz))
