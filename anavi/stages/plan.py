"""The ``plan`` stage and the ``anavi plan`` query: noise-aware paths judged by the simulator's maps.

* :func:`path_planning_units` -- one unit per test scene that has fixed-listener simulator maps in ``data/maps``
  (their anchors are the listeners), with its share of ``plan.n_triples`` and of the example pictures;
* :func:`plan_scene` -- one unit: the scene's planning graph, a noise field per listener and cost source
  (``simulator``: the map itself; ``anp``: the trained model's prediction on the same cells,
  ``anavi.maps.model_map``; ``distance``: ``120 - 20 log10 r``), random triples, every path judged by
  the simulator's independent realisation of the map (``LevelMap.judge_db``: other engine calls than the
  map the ``simulator`` source plans on; :func:`anavi.planning.evaluate.evaluate_triple`) and, in sample,
  by the map itself; example pictures;
* :func:`finish_plan` -- ``results.csv`` (one row per triple, source and lambda), ``pareto.csv`` and
  ``pareto.png`` (mean time overhead vs exposure change over ``plan.lambda_grid``), ``summary.json``
  (the averages the report shows, the actions and where their levels came from, the presets);
* :func:`plan_query` -- one query of ``anavi plan --scene ...``: shortest and quiet path, picture.

Action levels come from ``<recordings>/action_profiles.csv`` when that file exists (:func:`load_actions`),
else from ``plan.actions``.
"""

from __future__ import annotations

import dataclasses
import json
import logging
import math
import time
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from anavi.acoustics.transfer import GAIN_BANDS_HZ
from anavi.config import PlanParams, block_dict
from anavi.io import atomic_write_bytes
from anavi.maps.index import load_maps
from anavi.planning.actions import actions_from_params, actions_from_profiles, with_spectra
from anavi.planning.cost import Listener, check_listeners, distance_field, field_from_rasters
from anavi.planning.evaluate import (
    RESULT_COLUMNS,
    CostCache,
    evaluate_triple,
    pareto_points,
    sample_triples,
    summarise,
)
from anavi.planning.graph import PlanningError, build_graph
from anavi.planning.picture import pareto_png, plan_png
from anavi.planning.presets import PRESETS, check_lambda, get_preset
from anavi.planning.search import plan_path
from anavi.scenes.navigability import NavGrid
from anavi.stages.common import stable_seed

log = logging.getLogger("anavi")

#: Where the ``recordings`` stage writes its action profiles (relative to its folder).
PROFILES_FILE = "action_profiles.csv"
#: ... and the same with their octave spectra, read for ``plan.action``.
SPECTRA_FILE = "action_profiles.parquet"
#: A query's listener uses a simulator map whose anchor lies within this distance, m.
MATCH_LISTENER_M = 0.5


# ---------------------------------------------------------------------------------------- inputs
def load_actions(cfg: PlanParams, recordings_dir: str | Path | None) -> tuple[tuple, dict[str, str]]:
    """The planner's actions: ``plan.actions``, with levels from the recordings' action profiles when present.

    Returns
    -------
    (actions, origin): ``origin[name]`` is ``recordings`` or ``params``.
    """
    defaults = actions_from_params(cfg.actions)
    if cfg.action is not None:  # the recorded spectrum: every level in dB(A) at the listeners
        if recordings_dir is None or not (Path(recordings_dir) / SPECTRA_FILE).is_file():
            raise PlanningError(f"plan.action {cfg.action!r}: no action profiles in {recordings_dir} "
                                f"({SPECTRA_FILE}; run the recordings stage, or set plan.action to null)")
        actions, origin = with_spectra(defaults, Path(recordings_dir) / SPECTRA_FILE, cfg.action, GAIN_BANDS_HZ)
        log.info("plan: the spectrum of %s: %s", cfg.action,
                 ", ".join(f"{a.name} {a.source_db:.1f} dB(A) at 1 m ({origin[a.name]})" for a in actions))
        return actions, origin
    path = Path(recordings_dir) / PROFILES_FILE if recordings_dir is not None else None
    if path is None or not path.is_file():
        return defaults, {a.name: "params" for a in defaults}
    actions, origin = actions_from_profiles(path, cfg.robot, defaults)
    log.info("plan: action levels of %s from %s: %s", cfg.robot, path,
             ", ".join(f"{a.name} {a.source_db:.1f} dB ({origin[a.name]})" for a in actions))
    return actions, origin


def load_scene_grid(poses_dir: str | Path, scene_id: str):
    """The navigability grid of a scene (``<poses>/grids/<scene_id>.npz``).

    Raises
    ------
    FileNotFoundError
        When the scene has no grid (the message lists the scenes that have one).
    """
    path = Path(poses_dir) / "grids" / f"{scene_id}.npz"
    if not path.is_file():
        known = sorted(p.stem for p in (Path(poses_dir) / "grids").glob("*.npz"))
        raise FileNotFoundError(f"{path}: scene {scene_id!r} has no navigability grid "
                                f"(known: {', '.join(known) or 'none; run the poses stage'})")
    return NavGrid.load_npz(path)


def listener_maps(maps_dir: str | Path, scene_id: str | None = None) -> list:
    """The fixed-listener simulator maps of ``data/maps`` (of one scene when given), by map id."""
    maps = [m for m in load_maps(maps_dir, scene_id=scene_id, kind="fixed_listener") if m.source == "simulator"]
    return sorted(maps, key=lambda m: (m.scene_id, m.map_id))


def load_model(cfg: PlanParams, train_dir: str | Path):
    """``(model, spec)`` of ``<train>/<plan.model>/best.pt``.

    Raises
    ------
    FileNotFoundError
        When the checkpoint is missing.
    """
    from anavi.models.predict import load_checkpoint

    path = Path(train_dir) / cfg.model / "best.pt"
    if not path.is_file():
        raise FileNotFoundError(f"{path}: no checkpoint of model {cfg.model!r} for the anp cost (run "
                                f"`anavi train {cfg.model}`, or drop anp from plan.cost_sources)")
    return load_checkpoint(path)


def _preset(cfg: PlanParams) -> tuple[float, float | None]:
    if cfg.preset is None:
        return float(cfg.noise_lambda), None
    p = get_preset(cfg.preset)
    return p.noise_lambda, p.limit_db


# ----------------------------------------------------------------------------------------- stage
def path_planning_units(cfg: PlanParams, maps_dir: str | Path) -> list[dict]:
    """One unit per scene with fixed-listener simulator maps: its triples and example pictures.

    Raises
    ------
    FileNotFoundError
        When ``maps_dir`` holds no fixed-listener simulator map (run the maps stage).
    """
    maps = listener_maps(maps_dir)
    scenes = sorted({m.scene_id for m in maps})
    if not scenes:
        raise FileNotFoundError(f"{maps_dir}: no fixed-listener simulator maps (run the maps stage)")
    n, k, s = cfg.n_triples, cfg.example_pictures, len(scenes)
    units, first = [], 0
    for i, sid in enumerate(scenes):
        n_i = n // s + (i < n % s)
        units.append({"scene_id": sid, "split": maps[[m.scene_id for m in maps].index(sid)].split,
                      "n_triples": n_i, "first_triple": first, "n_pictures": k // s + (i < k % s),
                      "n_listeners": sum(m.scene_id == sid for m in maps)})
        first += n_i
    return units


def _gain_rasters(level_map, grid) -> list | None:
    g = level_map.gain_raster(grid)
    return None if g is None else [g]


def _n_bands(level_map) -> int:
    return 0 if level_map.gains_db is None else int(level_map.gains_db.shape[1])


def scene_fields(cfg: PlanParams, graph, grid, maps: list, maps_dir: str | Path, model=None) -> list[dict]:
    """Per fixed-listener map: source name -> :class:`~anavi.planning.cost.NoiseField` (one listener, weight 1)."""
    if model is not None:
        from anavi.models.memo import memoise_encoder

        memoise_encoder(model[0])
    out = []
    for m in maps:
        li = [Listener((float(m.anchor_xyz[0]), float(m.anchor_xyz[1])), 1.0, None, m.map_id)]
        fields = {}
        for src in cfg.cost_sources:
            if src == "simulator":
                fields[src] = field_from_rasters(graph, li, [m.raster(grid)], "simulator", _gain_rasters(m, grid))
            elif src == "anp":
                from anavi.maps.model_maps import model_map

                pred = model_map(model[0], model[1], maps_dir, m)
                fields[src] = field_from_rasters(graph, li, [pred.raster(grid)], "anp", _gain_rasters(pred, grid))
            else:
                fields[src] = distance_field(graph, li, _n_bands(m))
        out.append(fields)
    return out


def plan_scene(unit: dict, cfg: PlanParams, max_step_m: float, poses_dir: str | Path, maps_dir: str | Path,
               train_dir: str | Path, actions: tuple, out_dir: str | Path, scenes_dir: str | Path | None = None) -> dict:
    """Plan and judge the triples of one scene; write its example pictures into ``out_dir/examples``.

    The pictures draw the walls of the scene's mesh (``scenes_dir``, the ``scenes`` stage's folder) at mid robot
    height; without it, the floor plan's outline and room boundaries (:func:`anavi.planning.picture.grid_walls`).

    Returns
    -------
    dict with ``rows`` (the results rows), ``scene`` (counts, the judge), ``timing`` (seconds: for the run record
    only) and ``pictures`` (relative paths).
    """
    t0 = time.perf_counter()
    sid = unit["scene_id"]
    grid = load_scene_grid(poses_dir, sid)
    graph = build_graph(grid, cfg.lattice_m, max_step_m)
    maps = listener_maps(maps_dir, sid)
    model = load_model(cfg, train_dir) if "anp" in cfg.cost_sources else None
    fields = scene_fields(cfg, graph, grid, maps, maps_dir, model)
    judges = judge_fields(graph, grid, maps, fields)
    t_fields = time.perf_counter() - t0
    rng = np.random.default_rng(stable_seed(cfg.seed, "plan", sid))
    triples = sample_triples(sid, graph, [[*f.values(), j] for f, j in zip(fields, judges)], unit["n_triples"], rng,
                             cfg.min_start_goal_m, first_id=unit["first_triple"])
    lam, limit = _preset(cfg)
    cache = CostCache(graph, actions, cfg.exposure_ref_db)
    rows, pictures = [], []
    walls = _mesh_walls(grid, scenes_dir, sid) if unit["n_pictures"] else None
    for k, tr in enumerate(triples):
        r, paths = evaluate_triple(tr, graph, fields[tr.listener], "simulator", actions, cfg.lambda_grid, lam,
                                   limit, cfg.exposure_ref_db, cache, judge=judges[tr.listener])
        for row in r:
            row["listener"] = maps[tr.listener].map_id
        rows += r
        if k < unit["n_pictures"]:
            rel = f"examples/{sid}-t{tr.triple:03d}.png"
            atomic_write_bytes(Path(out_dir) / rel, _example_png(graph, grid, maps[tr.listener], judges[tr.listener],
                                                                 paths, actions, lam, limit, tr, walls))
            pictures.append(rel)
    secs = time.perf_counter() - t0
    log.info("plan: %s: %d triples x %d sources, %d nodes, %.1f s (noise fields %.1f s)", sid, len(triples),
             len(cfg.cost_sources), graph.n_nodes, secs, t_fields)
    independent = all(m.judge_db is not None for m in maps)
    return {"rows": rows, "pictures": pictures,
            "scene": {"scene_id": sid, "split": unit["split"], "n_triples": len(triples), "n_listeners": len(maps),
                      "spectral": all(f.spectral(actions) for fs in fields for f in fs.values()),
                      "n_nodes": graph.n_nodes, "n_edges": graph.n_edges,
                      "judge": "independent" if independent else "in-sample"},
            "timing": {"scene_id": sid, "seconds": round(secs, 2), "fields_seconds": round(t_fields, 2),
                       "plan_ms_total": round(sum(r["plan_ms"] for r in rows), 1)}}


def judge_fields(graph, grid, maps: list, fields: list[dict]) -> list:
    """Per fixed-listener map: the simulator field of its independent realisation (``LevelMap.judge_db``), the
    planning map's own field where the map has none (a map of another maps stage: judged in sample)."""
    out = []
    for m, f in zip(maps, fields):
        if m.judge_db is None:
            log.warning("plan: map %s has no independent realisation: its paths are judged in sample", m.map_id)
            out.append(f["simulator"])
        else:
            jm = m.judge_map()
            out.append(field_from_rasters(graph, f["simulator"].listeners, [jm.raster(grid)], "simulator",
                                          _gain_rasters(jm, grid)))
    return out


def level_raster(level_map, grid, action) -> tuple:
    """(R, C) level at the map's listener of ``action`` with the robot at each cell, and its unit: the listener's
    dB(A) (the octave shortcut of the action's spectrum with the map's gains) or the paper's linear dB."""
    if action.band_db is not None and level_map.gains_db is not None:
        return level_map.values_raster(grid, level_map.dba(np.array(action.band_db))), "dB(A)"
    return action.source_db + level_map.raster(grid) - 120.0, "dB"


def _mesh_walls(grid, scenes_dir: str | Path | None, scene_id: str):
    """(S, 2, 2) wall segments (m) of the scene's mesh at mid robot height, or None without the scenes folder."""
    from anavi.scenes.pose_preview import wall_segments
    from anavi.stages.common import load_scene_mesh, read_scenes

    if scenes_dir is None:
        return None
    rows = [s for s in read_scenes(scenes_dir).to_pylist() if s["scene_id"] == scene_id]
    if not rows:
        return None
    mesh = load_scene_mesh(Path(scenes_dir) / rows[0]["mesh_path"], rows[0]["mesh_sha256"], scene_id)
    fz = grid.floor_z[grid.navigable] if grid.navigable.any() else grid.floor_z[grid.has_floor]
    return wall_segments(mesh, float(np.median(fz)) + 0.5 if len(fz) else 0.5)


def _example_png(graph, grid, level_map, judge, paths: dict, actions, lam: float, limit, triple,
                 walls=None) -> bytes:
    fast = max(actions, key=lambda a: a.speed_m_s)
    raster, unit = level_raster(level_map, grid, fast)
    labels = {}
    for name, p in paths.items():
        j = p.judge(judge)
        labels[name] = (f"{name if name != 'shortest' else 'shortest (fast, noise-unaware)'}: {p.time_s:.1f} s, "
                        f"exposure {j.exposure_db[0]:.1f} {unit}, peak {j.peak_db[0]:.1f} {unit}")
    lim = f", limit {limit:g} {unit}" if limit is not None else ""
    title = (f"{triple.scene_id} triple {triple.triple}: quiet paths at lambda {lam:g}{lim} per cost source, "
             "judged by the simulator")
    what = f"{fast.spectrum_of or fast.name} ({fast.source_db:.1f} {unit} at 1 m)" if unit == "dB(A)" else \
        f"{fast.name} ({fast.source_db:.1f} dB)"
    return plan_png(graph, raster, paths, judge.listeners, title=title,
                    level_label=f"simulated level at the listener ({unit})\nrobot {what}", labels=labels,
                    walls=walls)


def _clean(o: Any) -> Any:
    """JSON-safe: NaN and inf become None, numpy scalars Python numbers."""
    if isinstance(o, dict):
        return {k: _clean(v) for k, v in o.items()}
    if isinstance(o, (list, tuple)):
        return [_clean(v) for v in o]
    if isinstance(o, np.generic):
        o = o.item()
    if isinstance(o, float) and not math.isfinite(o):
        return None
    return o


def finish_plan(results: list[dict], cfg: PlanParams, actions: tuple, origin: dict[str, str],
                out_dir: str | Path) -> dict:
    """Write ``results.csv``, ``pareto.csv``, ``pareto.png`` and ``summary.json``; return the summary.

    The judge is the simulator's independent realisation of the maps (``judge``: ``independent``), or the
    planning maps themselves when some map has none (``in-sample``).
    """
    out_dir = Path(out_dir)
    rows = [r for res in results for r in res["rows"]]
    df = pd.DataFrame(rows)
    cols = list(RESULT_COLUMNS) + [c for c in df.columns if c.startswith("share_")]
    atomic_write_bytes(out_dir / "results.csv", df[cols].to_csv(index=False, float_format="%.4f").encode())
    points = pareto_points(rows)
    atomic_write_bytes(out_dir / "pareto.csv", pd.DataFrame(points).to_csv(index=False, float_format="%.4f").encode())
    lam, limit = _preset(cfg)
    atomic_write_bytes(out_dir / "pareto.png", pareto_png(
        points, main_lambda=lam, title=f"Travel time vs listener exposure over lambda ({len(set(df['triple']))} "
        "triples, judged by the simulator)"))
    independent = all(r["scene"]["judge"] == "independent" for r in results)
    summary = {
        "judge": "simulator, independent realisation" if independent else "simulator, in sample",
        "judge_independent": independent,
        "noise_lambda": lam, "preset": cfg.preset, "limit_db": limit, "lambda_grid": sorted(set(cfg.lambda_grid)),
        "exposure_ref_db": cfg.exposure_ref_db, "lattice_m": cfg.lattice_m, "model": cfg.model,
        "cost_sources": list(cfg.cost_sources),
        "action": cfg.action,
        "level_unit": "dB(A)" if all(a.band_db is not None for a in actions) and
        all(r["scene"].get("spectral", False) for r in results) else "dB",
        "actions": [{"name": a.name, "speed_m_s": a.speed_m_s, "source_db": a.source_db, "level_from": origin[a.name],
                     "band_db": list(a.band_db) if a.band_db is not None else None, "spectrum_of": a.spectrum_of}
                    for a in actions],
        **summarise(rows, seed=cfg.seed),
        "pareto": points,
        "scenes": [r["scene"] for r in results],
        "pictures": [p for r in results for p in r["pictures"]],
        "presets": {p.name: {"noise_lambda": p.noise_lambda, "limit_db": p.limit_db, "description": p.description}
                    for p in PRESETS.values()},
        "params": block_dict(cfg),
    }
    atomic_write_bytes(out_dir / "summary.json", json.dumps(_clean(summary), indent=1).encode())
    return summary


# ----------------------------------------------------------------------------------------- query
def _query_fields(cost: str, cfg: PlanParams, graph, grid, listeners: list, scene_id: str, maps_dir, train_dir,
                  listener_height_m: float) -> Any:
    if cost == "distance":
        maps = listener_maps(maps_dir, scene_id) if Path(maps_dir).is_dir() else []
        return distance_field(graph, listeners, _n_bands(maps[0]) if maps else len(GAIN_BANDS_HZ))
    maps = listener_maps(maps_dir, scene_id)
    if not maps:
        raise FileNotFoundError(f"{maps_dir}: no fixed-listener simulator map of scene {scene_id} (the {cost} cost "
                                "needs the maps stage's cells; use --cost distance)")
    if cost == "simulator":
        rasters = []
        for k, li in enumerate(listeners):
            d = [math.dist(li.xy, m.anchor_xyz[:2]) for m in maps]
            j = int(np.argmin(d))
            if d[j] > MATCH_LISTENER_M:
                anchors = ", ".join(f"({m.anchor_xyz[0]:.2f}, {m.anchor_xyz[1]:.2f})" for m in maps)
                raise PlanningError(f"listener {k} at ({li.xy[0]:.2f}, {li.xy[1]:.2f}): no simulator map of scene "
                                    f"{scene_id} has its listener within {MATCH_LISTENER_M:g} m (maps at {anchors}); "
                                    "use --cost anp or distance")
            rasters.append(maps[j])
        gains = [m.gain_raster(grid) for m in rasters]
        return field_from_rasters(graph, listeners, [m.raster(grid) for m in rasters], "simulator",
                                  None if any(g is None for g in gains) else gains)
    from anavi.maps.model_maps import model_map

    model, spec = load_model(cfg, train_dir)
    rasters = []
    for li in listeners:  # the model on the maps' cells (their stored panoramas), listener moved to li
        r, c = (int(v) for v in grid.world_to_cell(*li.xy))
        z = float(grid.floor_z[r, c]) + listener_height_m
        lm = dataclasses.replace(maps[0], anchor_xyz=np.array([li.xy[0], li.xy[1], z]), anchor_ij=(r, c), map_id="")
        rasters.append(model_map(model, spec, maps_dir, lm))
    gains = [m.gain_raster(grid) for m in rasters]
    return field_from_rasters(graph, listeners, [m.raster(grid) for m in rasters], "anp",
                              None if any(g is None for g in gains) else gains)


def plan_query(scene_id: str, start_xy, goal_xy, listeners: list, cfg: PlanParams, *, max_step_m: float,
               listener_height_m: float, cost: str = "distance", noise_lambda: float | None = None,
               preset: str | None = None, limit_db: float | None = None, poses_dir: str | Path = "data/poses",
               maps_dir: str | Path = "data/maps", train_dir: str | Path = "data/train",
               recordings_dir: str | Path | None = "data/recordings", picture: str | Path | None = None) -> dict:
    """One query: the shortest and the quiet path between two points for some listeners.

    Parameters
    ----------
    scene_id : a scene with a navigability grid in ``poses_dir``
    start_xy, goal_xy : (x, y), m
    listeners : :class:`~anavi.planning.cost.Listener` list (their weights; limits are set here)
    cfg : the ``plan`` block (lattice, actions, exposure reference, model)
    max_step_m, listener_height_m : ``poses.max_step_m`` and ``poses.listener_height_m``
    cost : ``simulator`` (maps stage ground truth; each listener must be one of its anchors), ``anp``
        (the trained ``plan.model`` on the maps' cells) or ``distance``
    noise_lambda, preset : lambda, or a named preset (not both; neither: ``plan.preset`` or ``plan.noise_lambda``)
    limit_db : hard limit at every listener, dB (default: the preset's)
    poses_dir, maps_dir, train_dir, recordings_dir : input folders
    picture : PNG to write (None: none)

    Returns
    -------
    dict with ``shortest`` and ``quiet`` (:class:`~anavi.planning.search.PlannedPath`), their ``noise``
    (:class:`~anavi.planning.cost.PathNoise` under the cost source), ``noise_lambda``, ``limit_db``,
    ``actions``, ``source``, ``level_unit`` (``dB(A)`` with ``plan.action``'s spectrum, else ``dB``).

    Raises
    ------
    PlanningError
        Bad input (points, listeners, lambda, preset), or :class:`~anavi.planning.graph.NoFeasiblePath`.
    FileNotFoundError
        A missing grid, maps folder or checkpoint.
    """
    if cost not in ("simulator", "anp", "distance"):
        raise PlanningError(f"unknown cost source {cost!r}: choose simulator, anp or distance")
    if noise_lambda is not None and preset is not None:
        raise PlanningError("give a lambda or a preset, not both")
    if preset is None and noise_lambda is None:
        preset = cfg.preset
        noise_lambda = None if preset else cfg.noise_lambda
    if preset is not None:
        p = get_preset(preset)
        lam, limit = p.noise_lambda, (limit_db if limit_db is not None else p.limit_db)
    else:
        lam, limit = check_lambda(noise_lambda), limit_db
    if limit is not None and not math.isfinite(limit):
        raise PlanningError(f"limit must be a finite dB value, got {limit}")
    actions, origin = load_actions(cfg, recordings_dir)
    grid = load_scene_grid(poses_dir, scene_id)
    graph = build_graph(grid, cfg.lattice_m, max_step_m)
    listeners = list(check_listeners(grid, listeners, where=f"scene {scene_id}"))
    graph.endpoints(start_xy, goal_xy)  # bad points fail before any map or model is read
    field = _query_fields(cost, cfg, graph, grid, listeners, scene_id, maps_dir, train_dir, listener_height_m)
    free = field.with_listeners([Listener(li.xy, 1.0, None, li.name) for li in listeners])  # noise-unaware
    shortest = plan_path(graph, free, actions, start_xy, goal_xy, 0.0, cfg.exposure_ref_db)
    limited = field.with_listeners([Listener(li.xy, li.weight, li.limit_db if li.limit_db is not None else limit,
                                             li.name) for li in listeners])
    quiet = plan_path(graph, limited, actions, start_xy, goal_xy, lam, cfg.exposure_ref_db)
    out = {"scene_id": scene_id, "source": cost, "noise_lambda": lam, "preset": preset, "limit_db": limit,
           "actions": actions, "levels_from": origin, "listeners": limited.listeners, "graph": graph,
           "shortest": shortest, "quiet": quiet, "noise": {"shortest": shortest.judge(field), "quiet": quiet.judge(field)},
           "level_unit": field.level_unit(actions)}
    if picture is not None:
        from anavi.planning.picture import listener_level_raster, plan_png

        fast = max(actions, key=lambda a: a.speed_m_s)
        unit = field.level_unit(actions)
        labels = {}
        for name, p in (("shortest", shortest), ("quiet", quiet)):
            n = out["noise"][name]
            lv = ", ".join(f"L{k} {e:.1f}/{pk:.1f} {unit}" for k, (e, pk) in enumerate(zip(n.exposure_db, n.peak_db)))
            labels[name] = f"{name}: {p.time_s:.1f} s, exposure/peak {lv}"
        lim = f", limit {limit:g} {unit}" if limit is not None else ""
        what = f"preset {preset}" if preset else f"lambda {lam:g}"
        png = plan_png(graph, listener_level_raster(graph, field, fast), {"shortest": shortest,
                       "quiet": quiet}, limited.listeners, title=f"{scene_id}: {cost} cost, {what}{lim}",
                       level_label=f"{cost} level at the listeners, robot {fast.spectrum_of or fast.name} "
                                   f"({fast.source_db:.1f} {unit}{' at 1 m' if unit == 'dB(A)' else ''}), {unit}",
                       labels=labels)
        atomic_write_bytes(Path(picture), png)
        out["picture"] = str(picture)
    return out
