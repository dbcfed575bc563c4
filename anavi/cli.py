"""The ``anavi`` command: one subcommand per pipeline stage (argument parsing only).

Each stage subcommand runs its stage's Prefect flow (``flows/<stage>.py``), which reads ``params.yaml``
(``--params``) and writes the ``data/<stage>/`` folder; ``anavi pipeline`` runs the DVC pipeline as one
flow.  The runs report to the Prefect API of ``PREFECT_API_URL`` when one is set (``prefect server start``),
else to one temporary server per command (:mod:`flows.api`).  Errors in the input are printed as one line
naming the file, row or field, and the command exits with status 2 leaving no partial output.
"""

from __future__ import annotations

import argparse
import logging
import os
import re
import sys
import time
from pathlib import Path

EXIT_BAD_INPUT = 2


def _environment(verbose: bool = False) -> None:
    """Quiet, local defaults for Prefect and DVC (a user's own settings win; Prefect's:
    :func:`flows.api.prefect_defaults`)."""
    from flows.api import prefect_defaults

    os.environ.setdefault("DVC_NO_ANALYTICS", "1")
    prefect_defaults(verbose)


def _logging(verbose: bool) -> None:
    logging.basicConfig(
        level=logging.DEBUG if verbose else logging.INFO,
        format="%(asctime)s %(levelname)-7s %(name)s: %(message)s",
        datefmt="%H:%M:%S",
    )
    if not verbose:
        from flows.api import quiet_prefect

        for handler in logging.getLogger().handlers:
            handler.addFilter(quiet_prefect)
    for noisy in ("distributed", "trimesh", "matplotlib", "PIL", "asyncio", "httpx", "EventsWorker"):
        logging.getLogger(noisy).setLevel(logging.WARNING)


#: The Prefect API of this command (:func:`flows.api.start_api`), started in ``main`` before any import of
#: Prefect so that a temporary server boots while the command imports the library and its flow.
_API = None


def _run(flow, **parameters):
    """Run a stage's flow against this command's Prefect API; its result (bad input raises)."""
    from flows.api import run

    if _API is not None:
        _API.wait()
    return run(flow, **parameters)


def _prestart(args) -> None:
    """Start the stage's local Dask cluster now, while the API boots, when its params ask for one
    (:mod:`flows.cluster`; bad params are left to the flow, which reports them)."""
    from anavi.config import ConfigError, Params

    if args.command not in Params.model_fields:
        return
    try:
        cfg = getattr(getattr(_params(args), args.command), "task_runner", None)
    except (ConfigError, OSError):
        return
    if cfg is not None and cfg.kind == "dask" and not cfg.address:
        from flows.cluster import prestart

        prestart(cfg.workers, [f"flows.{args.command}", f"anavi.stages.{args.command}"])


def _uses_prefect(args) -> bool:
    """Whether the command runs a Prefect flow (``train`` only with a configured API; see flows/train.py)."""
    if args.command in ("predict",) or getattr(args, "scenes_command", None) == "import":
        return False
    if args.command == "plan" and args.scene is not None:
        return False
    if args.command == "train":
        from flows.api import configured_api_url

        return configured_api_url() is not None
    return True


def _params(args):
    from anavi.config import load_params

    return load_params(args.params)


# ------------------------------------------------------------------------------------------ commands
def cmd_scenes(args) -> None:
    from flows.scenes import scenes

    _run(scenes, params_path=args.params, out_dir=args.out, root=str(Path.cwd()))
    print(f"anavi scenes: wrote {args.out}/scenes.parquet")


def cmd_scenes_import(args) -> None:
    from anavi.config import ImportSpec
    from anavi.stages import import_meshes

    if args.scene_id and len(args.paths) > 1:
        raise ValueError("--scene-id names one scene: give a single PATH with it")
    specs = [
        ImportSpec(path=p, scene_id=args.scene_id, split=args.split, units=args.units,
                   unit_scale=args.unit_scale, up_axis=args.up_axis, mapping=args.mapping,
                   default_category=args.default_category)
        for p in args.paths
    ]
    import_meshes(specs, params_path=args.params, copy_to=args.copy_to, register=not args.dry_run)


def cmd_poses(args) -> None:
    from flows.poses import poses

    _run(poses, params_path=args.params, scenes_dir=args.scenes, out_dir=args.out)
    print(f"anavi poses: wrote {args.out}")


def cmd_rir(args) -> None:
    from flows.rir import rir

    summary = _run(rir, params_path=args.params, poses_dir=args.poses, scenes_dir=args.scenes, out_dir=args.out)
    print(f"anavi rir: wrote {summary['n_rows']} IRs of {summary['n_samples']} samples to {args.out} "
          f"({summary['n_chunks_computed']} chunks computed, {summary['n_chunks_cached']} from cache)")


def cmd_labels(args) -> None:
    from flows.labels import labels

    summaries = _run(labels, params_path=args.params, rir_dir=args.rir, out_dir=args.out)
    n = sum(s["n_samples"] for s in summaries)
    bad = sum(len(s["rejected"]) for s in summaries)
    print(f"anavi labels: wrote {n} labelled samples to {args.out}" + (f" ({bad} IRs rejected)" if bad else ""))


def cmd_views(args) -> None:
    from flows.views import views

    summary = _run(views, params_path=args.params, scenes_dir=args.scenes, poses_dir=args.poses, out_dir=args.out)
    print(f"anavi views: wrote {summary['n_views']} panoramas to {args.out} "
          f"({summary['n_chunks_computed']} chunks rendered, {summary['n_chunks_cached']} from cache)")


def cmd_recordings(args) -> None:
    from flows.recordings import recordings

    summary = _run(recordings, params_path=args.params, manifest=args.manifest, out_dir=args.out, root=str(Path.cwd()))
    extra = f", {summary['comparison']['n_rows']} compared" if "comparison" in summary else ""
    print(f"anavi recordings: wrote {summary['n_ok']} of {summary['n_rows']} recordings to {args.out} "
          f"({summary['n_errors']} errors, {len(summary['flagged'])} flagged, "
          f"{summary['n_action_profiles']} action profiles{extra}; see {args.out}/summary.json)")


def cmd_maps(args) -> None:
    from flows.maps import maps

    summary = _run(maps, params_path=args.params, scenes_dir=args.scenes, poses_dir=args.poses, out_dir=args.out)
    print(f"anavi maps: wrote {summary['n_maps']} maps of {summary['n_scenes']} test scenes "
          f"({summary['n_cells']} cells with panoramas) to {args.out} in {summary['seconds']:.0f} s "
          f"({summary['n_units_cached']} of {summary['n_units']} units from cache)")


def cmd_train(args) -> None:
    out = args.out or f"data/train/{args.model}"
    if _API is not None:  # a configured Prefect API: the train flow, seen in the UI
        from flows.train import train

        s = _run(train, model=args.model, params_path=args.params, labels_dir=args.labels, views_dir=args.views,
                 out_dir=out, device=args.device, progress=not args.no_progress)
    else:  # the function the flow runs, without starting a temporary server (see flows/train.py)
        from anavi.stages.train import train_run

        s = train_run(args.model, _params(args).train, Path(args.labels).resolve(), Path(args.views).resolve(),
                      Path(out).resolve(), device=args.device, progress=not args.no_progress)
    print(f"anavi train: {args.model} ({s['model']}) best epoch {s['best_epoch']}, val MAE "
          f"{s['best_val_mae_db']:.2f} dB on {s['n_val']} samples; wrote {out}/best.pt")


def _read_panorama(path: str):
    import numpy as np
    from PIL import Image, UnidentifiedImageError

    try:
        with Image.open(path) as im:
            im = im.convert("RGB")
            if im.width % 4:  # four 90-degree views side by side: the width must split in four
                im = im.resize((max(4, round(im.width / 4) * 4), im.height), Image.Resampling.BILINEAR)
            return np.asarray(im, dtype=np.uint8).copy()
    except FileNotFoundError:
        raise FileNotFoundError(f"{path}: no such panorama file") from None
    except (UnidentifiedImageError, OSError) as err:
        raise ValueError(f"{path}: cannot decode the panorama image ({type(err).__name__})") from None


def _read_depth(path: str):
    import numpy as np
    from PIL import Image, UnidentifiedImageError

    try:
        if path.endswith(".npy"):
            d = np.load(path, allow_pickle=False).astype(np.float64)
        else:
            with Image.open(path) as im:
                d = np.asarray(im, dtype=np.float64) / 1000.0  # 16-bit PNG in millimetres
    except FileNotFoundError:
        raise FileNotFoundError(f"{path}: no such depth file") from None
    except (UnidentifiedImageError, OSError, ValueError) as err:
        raise ValueError(f"{path}: cannot read the depth panorama ({type(err).__name__})") from None
    if d.ndim != 2:
        raise ValueError(f"{path}: depth must be one channel (H, W), got shape {d.shape}")
    return d


def cmd_predict(args) -> None:
    import math

    import numpy as np

    from anavi.models.nets import IMAGE_MODELS
    from anavi.models.train import load_checkpoint, predict_grid, predict_one

    if args.checkpoint:
        expect = _params(args).train.spec(args.model).name if args.model else None
        path = args.checkpoint
    elif args.model:
        expect, path = _params(args).train.spec(args.model).name, f"data/train/{args.model}/best.pt"
    else:
        raise ValueError("give a MODEL key of params train.models or --checkpoint PATH")
    model, spec = load_checkpoint(path, expect_name=expect)
    for name, v in (("--direction", args.direction), ("--distance", args.distance)):
        if v is not None and not math.isfinite(v):
            raise ValueError(f"{name} must be a finite number, got {v}")
    if args.distance is not None and args.distance < 0:
        raise ValueError(f"--distance must be >= 0 m, got {args.distance}")
    visual = spec.name in IMAGE_MODELS
    needs_rgb = visual and spec.name != "pano_depth"
    needs_depth = spec.name in ("pano_depth", "pano_rgbd")
    if needs_rgb and not args.panorama:
        raise ValueError(f"model {spec.name} needs --panorama FILE")
    if needs_depth and not args.depth:
        raise ValueError(f"model {spec.name} needs --depth FILE (.npy metres or 16-bit PNG millimetres)")
    rgb = _read_panorama(args.panorama) if args.panorama else None
    depth = _read_depth(args.depth) if needs_depth else None
    if args.direction is not None and args.distance is not None:
        d = args.direction % 360.0
        note = f" (direction {args.direction:g} taken as {d:g})" if d != args.direction else ""
        db = predict_one((model, spec), rgb if needs_rgb else None, d, args.distance, depth_m=depth)
        print(f"{db:.2f} dB  ({spec.name} at direction {d:g} deg, distance {args.distance:g} m){note}")
    elif not args.grid:
        raise ValueError("give --direction DEG and --distance M, or --grid PNG")
    if args.grid:
        from anavi.io import atomic_write_bytes
        from anavi.models.pictures import grid_directions, prediction_grid_png

        width = rgb.shape[1] // 4 if rgb is not None else (depth.shape[1] // 4 if depth is not None else 256)
        dirs = grid_directions(width, args.grid_directions)
        dists = np.linspace(0.0, 10.0, args.grid_distances)
        grid = predict_grid((model, spec), rgb if needs_rgb else None, dirs, dists, depth_m=depth)
        title = f"{spec.name}: predicted max dB at a listener ({path})"
        atomic_write_bytes(Path(args.grid), prediction_grid_png(rgb, dirs, dists, grid, title))
        print(f"grid of {len(dirs)} directions x {len(dists)} distances (0-10 m): "
              f"{grid.min():.1f}-{grid.max():.1f} dB; wrote {args.grid}")
        step = max(1, len(dirs) // 8)
        print("  dist(m) \\ dir(deg) " + " ".join(f"{d:6.0f}" for d in dirs[::step]))
        for r in sorted({int(np.argmin(np.abs(dists - x))) for x in (1, 2, 4, 6, 8, 10)}):
            row = grid[::step, r]
            print(f"  {dists[r]:18.2f} " + " ".join(f"{v:6.1f}" for v in row))


def _xy_arg(text: str, name: str, extra: int = 0) -> list[float]:
    """``x,y`` (plus up to ``extra`` more numbers) of a plan option, as floats; ValueError naming the option."""
    parts = [t.strip() for t in str(text).split(",")]
    try:
        vals = [float(t) for t in parts]
    except ValueError:
        vals = []
    if not 2 <= len(vals) <= 2 + extra:
        form = "x,y" + ",weight" * extra
        raise ValueError(f"{name} must be {form} (numbers, m), got {text!r}")
    return vals


def cmd_plan(args) -> None:
    if args.scene is None:
        if any(v for v in (args.start, args.goal, args.listener)):
            raise ValueError("--start, --goal and --listener plan one query: give --scene too")
        from flows.plan import plan

        out = args.out or "data/plan"
        s = _run(plan, params_path=args.params, poses_dir=args.poses, maps_dir=args.maps, train_dir=args.train,
                 recordings_dir=args.recordings, out_dir=out)
        parts = [f"{k} {v['d_exposure_db_mean']:+.1f} dB exposure, {v['time_overhead_pct_mean']:+.0f}% time"
                 for k, v in s["sources"].items()]
        print(f"anavi plan: {s['n_triples']} triples judged by the simulator at lambda {s['noise_lambda']:g}: "
              + "; ".join(parts) + f"; wrote {out}")
        return
    from anavi.planning import Listener
    from anavi.stages.plan import plan_query

    params = _params(args)
    if args.start is None or args.goal is None or not args.listener:
        raise ValueError("a plan query needs --start x,y, --goal x,y and at least one --listener x,y[,weight]")
    listeners = []
    for k, text in enumerate(args.listener):
        v = _xy_arg(text, f"--listener {k}", extra=1)
        listeners.append(Listener((v[0], v[1]), v[2] if len(v) > 2 else 1.0, None, f"L{k}"))
    lam = None
    if args.noise_lambda is not None:
        try:
            lam = float(args.noise_lambda)
        except ValueError:
            raise ValueError(f"--lambda must be a number, got {args.noise_lambda!r}") from None
    limit = None
    if args.limit is not None:
        try:
            limit = float(args.limit)
        except ValueError:
            raise ValueError(f"--limit must be a number (dB), got {args.limit!r}") from None
    picture = args.out or f"plan-{args.scene}.png"
    q = plan_query(args.scene, _xy_arg(args.start, "--start"), _xy_arg(args.goal, "--goal"), listeners, params.plan,
                   max_step_m=params.poses.max_step_m, listener_height_m=params.poses.listener_height_m,
                   cost=args.cost, noise_lambda=lam, preset=args.preset, limit_db=limit, poses_dir=args.poses,
                   maps_dir=args.maps, train_dir=args.train, recordings_dir=args.recordings, picture=picture)
    what = f"preset {q['preset']}" if q["preset"] else f"lambda {q['noise_lambda']:g}"
    lim = f", limit {q['limit_db']:g} dB" if q["limit_db"] is not None else ""
    print(f"anavi plan: {args.scene}, {q['source']} cost, {what}{lim}")
    for name in ("shortest", "quiet"):
        p, n = q[name], q["noise"][name]
        shares = ", ".join(f"{k} {100 * v:.0f}%" for k, v in p.action_shares().items() if v > 0)
        lv = "; ".join(f"{li.name}: exposure {e:.1f} dB, Leq {lq:.1f} dB, peak {pk:.1f} dB"
                       for li, e, lq, pk in zip(q["listeners"], n.exposure_db, n.leq_db, n.peak_db))
        print(f"  {name:8s} {p.time_s:6.1f} s {p.length_m:5.1f} m ({shares}) | {lv}")
    print(f"  wrote {picture}")


def cmd_evaluate(args) -> None:
    from flows.evaluate import evaluate

    m = _run(evaluate, params_path=args.params, labels_dir=args.labels, views_dir=args.views, poses_dir=args.poses,
             train_dir=args.train, maps_dir=args.maps, scenes_dir=args.scenes, out_dir=args.out)
    split = _params(args).evaluate.split
    best = min(m["models"], key=lambda r: m["models"][r]["mae_db"] if m["models"][r]["mae_db"] is not None
               else float("inf"))
    print(f"anavi evaluate: {len(m['models'])} models on {m['n_samples']} {split} samples "
          f"({m['n_scenes']} scenes); lowest MAE {best} {m['models'][best]['mae_db']:.2f} dB; "
          f"wrote {args.out}/metrics.json")


def cmd_report(args) -> None:
    from flows.report import report

    w = _run(report, params_path=args.params, evaluate_dir=args.evaluate, train_dir=args.train,
             recordings_dir=args.recordings, plan_dir=args.plan, out_dir=args.out, root=str(Path.cwd()))
    print(f"anavi report: {len(w['sections'])} sections, {len(w['figures'])} figures; "
          f"open {Path(args.out) / w['report_html']} (markdown: {Path(args.out) / w['report_md']})")


def cmd_pipeline(args) -> None:
    from flows.pipeline import pipeline

    if Path(args.params).resolve() != Path("params.yaml").resolve():
        raise ValueError(f"--params {args.params}: the pipeline runs dvc.yaml, which reads params.yaml")
    s = _run(pipeline, root=str(Path.cwd()), stages=args.stages or None, force=args.force)
    ran = [name for r in s["stages"].values() for name in r["ran"]]
    print(f"anavi pipeline: {len(s['stages'])} stages in {s['seconds']:.0f} s; DVC ran "
          f"{len(ran)} ({', '.join(ran) or 'all up to date'})")


def cmd_run_deployment(args) -> None:
    from flows.deployments import parse_parameters, run_deployment

    state = run_deployment(args.name, parse_parameters(args.param), timeout_s=args.timeout)
    print(f"anavi run-deployment: {args.name}: flow run {state['flow_run_name']} {state['state']}"
          + (f" ({state['message']})" if state["message"] else "") + f"; {state['url']}")
    if not state["final"]:
        raise RuntimeError(f"flow run {state['flow_run_name']} is still {state['state']} after {args.timeout:g} s "
                           "(is a worker of its work pool running?)")
    if state["state"] != "COMPLETED":
        raise RuntimeError(f"flow run {state['flow_run_name']} ended {state['state']}: {state['message']}")


# ---------------------------------------------------------------------------------------------- main
def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="anavi", description=__doc__.splitlines()[0])
    parser.add_argument("--params", default="params.yaml", help="params file (default: params.yaml)")
    parser.add_argument("-v", "--verbose", action="store_true", help="debug logging")
    parser.add_argument("--traceback", action="store_true", help="show tracebacks of errors")
    sub = parser.add_subparsers(dest="command", required=True)

    p = sub.add_parser("scenes", help="build procedural scenes and imported meshes into data/scenes")
    p.add_argument("--out", default="data/scenes")
    p.set_defaults(func=cmd_scenes)
    ssub = p.add_subparsers(dest="scenes_command")
    imp = ssub.add_parser(
        "import",
        help="check real meshes (OBJ/PLY/GLB/STL), copy them under data/imports and list them in "
        "params.yaml scenes.imports so that `dvc repro` builds them",
    )
    imp.add_argument("paths", nargs="+", metavar="PATH")
    imp.add_argument("--split", default="test", choices=["train", "val", "test"])
    imp.add_argument("--units", choices=["m", "cm", "mm", "in", "ft"], default=None)
    imp.add_argument("--unit-scale", type=float, default=None, help="factor to metres (instead of --units)")
    imp.add_argument("--up-axis", default="z", choices=["x", "y", "z", "-x", "-y", "-z"], help="the file's up axis")
    imp.add_argument("--mapping", default=None, help="YAML mapping of the file's names to mpcat40 categories")
    imp.add_argument("--default-category", default="auto",
                     help="category of unmapped names; 'auto' classifies floor/ceiling/wall by normals")
    imp.add_argument("--scene-id", default=None)
    imp.add_argument("--copy-to", default="data/imports", help="folder the meshes are copied into")
    imp.add_argument("--dry-run", action="store_true", help="check and report only; change nothing")
    imp.set_defaults(func=cmd_scenes_import)

    p = sub.add_parser("poses", help="navigability grids and robot/listener samples into data/poses")
    p.add_argument("--scenes", default="data/scenes")
    p.add_argument("--out", default="data/poses")
    p.set_defaults(func=cmd_poses)

    p = sub.add_parser("rir", help="room impulse responses of every robot/listener pair into data/rir")
    p.add_argument("--poses", default="data/poses")
    p.add_argument("--scenes", default="data/scenes")
    p.add_argument("--out", default="data/rir")
    p.set_defaults(func=cmd_rir)

    p = sub.add_parser("labels", help="max-dB labels and acoustic parameters of every IR into data/labels")
    p.add_argument("--rir", default="data/rir")
    p.add_argument("--out", default="data/labels")
    p.set_defaults(func=cmd_labels)

    p = sub.add_parser("views", help="RGB/depth/id panoramas at every robot position into data/views")
    p.add_argument("--scenes", default="data/scenes")
    p.add_argument("--poses", default="data/poses")
    p.add_argument("--out", default="data/views")
    p.set_defaults(func=cmd_views)

    p = sub.add_parser("recordings", help="trim, calibrate and level the real recordings of a manifest into "
                       "data/recordings (levels, action profiles, comparison with a model)")
    p.add_argument("--manifest", default=None, help="manifest CSV (default: params recordings.manifest)")
    p.add_argument("--out", default="data/recordings")
    p.set_defaults(func=cmd_recordings)

    p = sub.add_parser("maps", help="acoustic maps of test scenes (simulator) with a panorama per cell into data/maps")
    p.add_argument("--scenes", default="data/scenes")
    p.add_argument("--poses", default="data/poses")
    p.add_argument("--out", default="data/maps")
    p.set_defaults(func=cmd_maps)

    p = sub.add_parser("train", help="train one model of params train.models into data/train/MODEL")
    p.add_argument("model", metavar="MODEL", help="key in params.yaml train.models")
    p.add_argument("--labels", default="data/labels")
    p.add_argument("--views", default="data/views")
    p.add_argument("--out", default=None, help="output folder (default: data/train/MODEL)")
    p.add_argument("--device", default=None, choices=["cpu", "cuda"], help="default: CUDA when available")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.set_defaults(func=cmd_train)

    p = sub.add_parser("predict", help="predicted max dB at a listener from a robot panorama (or a --grid heatmap)")
    p.add_argument("model", metavar="MODEL", nargs="?", default=None,
                   help="key in params train.models (checkpoint data/train/MODEL/best.pt)")
    p.add_argument("--checkpoint", default=None, help="checkpoint file (default: data/train/MODEL/best.pt)")
    p.add_argument("--panorama", default=None, help="RGB panorama image (4 views side by side; any size)")
    p.add_argument("--depth", default=None, help="depth panorama for depth models: .npy (m) or 16-bit PNG (mm)")
    p.add_argument("--direction", type=float, default=None,
                   help="listener direction, degrees CCW from +x (taken modulo 360: -90 is 270)")
    p.add_argument("--distance", type=float, default=None, help="robot -> listener distance, m (>= 0)")
    p.add_argument("--grid", default=None, metavar="PNG",
                   help="save the prediction over all directions x 0-10 m as a heatmap picture")
    p.add_argument("--grid-directions", type=int, default=128)
    p.add_argument("--grid-distances", type=int, default=41)
    p.set_defaults(func=cmd_predict)

    p = sub.add_parser("plan", help="noise-aware paths: the plan stage into data/plan, or one query with --scene")
    p.add_argument("--scene", default=None, help="plan one query in this scene (else: run the plan stage)")
    p.add_argument("--start", default=None, metavar="X,Y", help="start point, m")
    p.add_argument("--goal", default=None, metavar="X,Y", help="goal point, m")
    p.add_argument("--listener", action="append", default=[], metavar="X,Y[,WEIGHT]",
                   help="a listener and its weight (default 1; inf: their exposure first); repeatable")
    p.add_argument("--lambda", dest="noise_lambda", default=None, help="noise weight lambda >= 0 (s per s at 30 dB)")
    p.add_argument("--preset", default=None, help="video_call, sleeping, headphones or empty_home (lambda + limit)")
    p.add_argument("--limit", default=None, metavar="DB", help="hard limit at every listener, dB (overrides the preset's)")
    p.add_argument("--cost", default="simulator", help="cost source: simulator (maps stage), anp (trained model) or distance")
    p.add_argument("--out", default=None,
                   help="query: the picture (default plan-SCENE.png); stage: the output folder (default data/plan)")
    p.add_argument("--poses", default="data/poses")
    p.add_argument("--maps", default="data/maps")
    p.add_argument("--train", default="data/train")
    p.add_argument("--recordings", default="data/recordings")
    p.set_defaults(func=cmd_plan)

    p = sub.add_parser("evaluate", help="metrics, tables, figures and acoustic maps of every trained model on the "
                       "held-out split into data/evaluate")
    p.add_argument("--labels", default="data/labels")
    p.add_argument("--views", default="data/views")
    p.add_argument("--poses", default="data/poses")
    p.add_argument("--train", default="data/train")
    p.add_argument("--maps", default="data/maps", help="simulator maps of the maps stage (skipped when absent)")
    p.add_argument("--scenes", default="data/scenes", help="scene meshes (walls of the map pictures)")
    p.add_argument("--out", default="data/evaluate")
    p.set_defaults(func=cmd_evaluate)

    p = sub.add_parser("report", help="data/report/report.md and a self-contained report.html from the outputs")
    p.add_argument("--evaluate", default="data/evaluate")
    p.add_argument("--train", default="data/train")
    p.add_argument("--recordings", default="data/recordings")
    p.add_argument("--plan", default="data/plan")
    p.add_argument("--out", default="data/report")
    p.set_defaults(func=cmd_report)

    p = sub.add_parser("pipeline", help="the DVC pipeline as one Prefect flow: `dvc repro <stage>` per stage, "
                       "the stages' runs inside it (watch it with `prefect server start`)")
    p.add_argument("stages", nargs="*", metavar="STAGE", help="stages to run (default: all of dvc.yaml)")
    p.add_argument("--force", action="store_true", help="rerun the stages even when DVC finds them up to date")
    p.set_defaults(func=cmd_pipeline)

    p = sub.add_parser("run-deployment", help="start a run of a Prefect deployment (`prefect deploy --all`) "
                       "and wait for it; fails at once when its work pool does not exist")
    p.add_argument("name", metavar="FLOW/DEPLOYMENT", help="e.g. pipeline/anavi-pipeline")
    p.add_argument("-p", "--param", action="append", default=[], metavar="KEY=VALUE",
                   help="a flow parameter (VALUE as JSON, else a string); repeatable")
    p.add_argument("--timeout", type=float, default=None, metavar="S", help="stop waiting after S seconds")
    p.set_defaults(func=cmd_run_deployment)
    return parser


def main(argv: list[str] | None = None) -> int:
    global _API
    parser = build_parser()
    args = parser.parse_args(argv)
    _environment(args.verbose)
    t0 = time.perf_counter()
    try:
        if _uses_prefect(args):
            from flows.api import start_api

            _API = start_api()
            _prestart(args)
        _logging(args.verbose)
        args.func(args)
    except KeyboardInterrupt:
        print(f"anavi {args.command}: interrupted", file=sys.stderr)
        return 130
    except (ValueError, FileNotFoundError, KeyError) as err:
        if args.traceback:
            raise
        msg = str(err).strip().splitlines()[0] if str(err).strip() else type(err).__name__
        if not re.match(r"anavi [\w-]+: error: ", msg):  # a stage's own line (pipeline) is kept as it is
            msg = f"anavi {args.command}: error: {msg}"
        print(msg, file=sys.stderr)
        return EXIT_BAD_INPUT
    except Exception as err:
        if args.traceback:
            raise
        msg = str(err).strip().splitlines()[0] if str(err).strip() else ""
        print(f"anavi {args.command}: failed: {type(err).__name__}: {msg} (re-run with --traceback)",
              file=sys.stderr)
        return 1
    finally:
        api, _API = _API, None
        if api is not None:
            from flows import cluster

            t1 = time.perf_counter()
            cluster.shutdown()
            logging.getLogger("anavi").debug("early Dask clusters stopped in %.1f s", time.perf_counter() - t1)
            api.close()
    logging.getLogger("anavi").info("anavi %s finished in %.1f s", args.command, time.perf_counter() - t0)
    return 0


if __name__ == "__main__":
    sys.exit(main())
