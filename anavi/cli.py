"""The ``anavi`` command: one subcommand per pipeline stage, plus predictions, plan queries and exports.

Each stage subcommand runs its stage's Prefect flow (``flows/<stage>.py``), which reads ``params.yaml``
(``--params``) and writes the ``data/<stage>/`` folder, and writes the run record ``data/<stage>.run.json``
beside it (timings, host, cache hits: what the folder must not hold, so that its bytes depend on the code,
params and inputs alone); ``anavi pipeline`` runs the DVC pipeline as one flow.  The runs report to the
Prefect API of ``PREFECT_API_URL`` when one is set (``prefect server start``), else to one temporary server
per command (:mod:`flows.api`).  Errors in the input are printed as one line naming the file, row or field,
and the command exits with status 2 leaving no partial output.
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
    """Whether the command runs a Prefect flow (``train`` and ``pretrain`` only with a configured API; see
    flows/train.py)."""
    if args.command in ("predict", "materials") or getattr(args, "scenes_command", None) == "import":
        return False
    if (args.command == "plan" and args.scene is not None) or getattr(args, "views_command", None) == "export":
        return False
    if args.command in ("train", "pretrain"):
        from flows.api import configured_api_url

        return configured_api_url() is not None
    return True


def _params(args):
    from anavi.config import load_params

    return load_params(args.params)


def _facts(summary: dict, *keys: str) -> dict:
    """The facts of a stage run (timings, cache hits) in ``summary`` that go to its run record."""
    return {k: summary[k] for k in keys if k in summary}


# ------------------------------------------------------------------------------------------ commands
# A stage command returns (its output folder, the facts of this run): main writes the run record.
def cmd_scenes(args) -> tuple[str, dict]:
    from flows.scenes import scenes

    _run(scenes, params_path=args.params, out_dir=args.out, root=str(Path.cwd()))
    print(f"anavi scenes: wrote {args.out}/scenes.parquet")
    return args.out, {}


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


def cmd_materials_fit(args) -> None:
    import math

    from anavi.stages.materials import fit_scene_materials

    params = _params(args)
    r = fit_scene_materials(args.scene, args.source, args.receiver, args.measured, args.out, params.scenes.imports,
                            params.rir, metric=args.metric, table_out=args.table, calls=args.calls, rays=args.rays,
                            max_iter=args.max_iter, tolerance=args.tolerance, frame=args.frame, root=Path.cwd())

    def fmt(v: float, err: float) -> str:
        return f"{v:8.2f}  ({err:+6.1f})" if math.isfinite(v) else "    > IR  (   n/a)"

    print(f"anavi materials fit: {args.scene} ({r['volume_m3']:.1f} m3, {r['area_m2']:.1f} m2 seen from the "
          f"source), {r['checks']} engine checks, {'converged' if r['converged'] else 'NOT converged'}")
    print("  band_hz  measured_s  before_s  (err %)   after_s  (err %)  factor   (> IR: the decay outlasts the "
          "simulated IR)")
    for row in r["rows"]:
        print(f"  {row['band_hz']:7g}  {row['measured_s']:10.2f}  {fmt(row['before_s'], row['before_error_pct'])}  "
              f"{fmt(row['after_s'], row['after_error_pct'])}  {row['factor']:6.3f}")
    if not r["converged"]:
        print(f"  not within --tolerance in every band; the best of the checks is written. The engine's "
              f"rir.rlr.frequency_bands ({params.rir.rlr.frequency_bands}) mix neighbouring octaves (8 resolves "
              "them better); more --calls or --rays lower the noise")
    if r["unreachable"]:
        print(f"  bands {', '.join(f'{b:g}' for b in r['unreachable'])} Hz: the materials cannot absorb enough "
              "(the factor hit its bound)")
    print(f"  wrote {r['out']} (the mapping with fitted coefficients) and {r['table']}")


def cmd_poses(args) -> tuple[str, dict]:
    from flows.poses import poses

    _run(poses, params_path=args.params, scenes_dir=args.scenes, out_dir=args.out)
    print(f"anavi poses: wrote {args.out}")
    return args.out, {}


def cmd_rir(args) -> tuple[str, dict]:
    from flows.rir import rir

    summary = _run(rir, params_path=args.params, poses_dir=args.poses, scenes_dir=args.scenes, out_dir=args.out)
    print(f"anavi rir: wrote {summary['n_rows']} IRs of {summary['n_samples']} samples to {args.out} "
          f"({summary['n_chunks_computed']} chunks computed, {summary['n_chunks_cached']} from cache)")
    return args.out, _facts(summary, "n_chunks_cached", "n_chunks_computed", "seconds")


def cmd_labels(args) -> tuple[str, dict]:
    from flows.labels import labels

    summaries = _run(labels, params_path=args.params, rir_dir=args.rir, poses_dir=args.poses, out_dir=args.out)
    n = sum(s["n_samples"] for s in summaries)
    bad = sum(len(s["rejected"]) for s in summaries)
    print(f"anavi labels: wrote {n} labelled samples to {args.out}" + (f" ({bad} IRs rejected)" if bad else ""))
    return args.out, {}


def cmd_views(args) -> tuple[str, dict]:
    from flows.views import views

    summary = _run(views, params_path=args.params, scenes_dir=args.scenes, poses_dir=args.poses, out_dir=args.out)
    print(f"anavi views: wrote {summary['n_views']} panoramas to {args.out} "
          f"({summary['n_chunks_computed']} chunks rendered, {summary['n_chunks_cached']} from cache)")
    return args.out, _facts(summary, "n_chunks_cached", "n_chunks_computed", "seconds")


def cmd_recordings(args) -> tuple[str, dict]:
    from flows.recordings import recordings

    summary = _run(recordings, params_path=args.params, manifest=args.manifest, out_dir=args.out, root=str(Path.cwd()))
    extra = f", {summary['comparison']['n_rows']} compared" if "comparison" in summary else ""
    print(f"anavi recordings: wrote {summary['n_ok']} of {summary['n_rows']} recordings to {args.out} "
          f"({summary['n_errors']} errors, {len(summary['flagged'])} flagged, "
          f"{summary['n_action_profiles']} action profiles{extra}; see {args.out}/summary.json)")
    return args.out, _facts(summary, "seconds")


def cmd_maps(args) -> tuple[str, dict]:
    from flows.maps import maps

    summary = _run(maps, params_path=args.params, scenes_dir=args.scenes, poses_dir=args.poses, out_dir=args.out)
    print(f"anavi maps: wrote {summary['n_maps']} maps of {summary['n_scenes']} test scenes "
          f"({summary['n_cells']} cells with panoramas) to {args.out} in {summary['seconds']:.0f} s "
          f"({summary['n_units_cached']} of {summary['n_units']} units from cache)")
    return args.out, _facts(summary, "n_units_cached", "n_units_computed", "timings", "plan_s", "seconds")


def cmd_pretrain(args) -> tuple[str, dict]:
    if _API is not None:  # a configured Prefect API: the pretrain flow, seen in the UI
        from flows.pretrain import pretrain

        s = _run(pretrain, params_path=args.params, views_dir=args.views, out_dir=args.out,
                 progress=not args.no_progress)
    else:  # the function the flow runs, without starting a temporary server (see flows/pretrain.py)
        from flows.pretrain import run_pretrain

        s = run_pretrain(_params(args).pretrain, args.views, args.out, progress=not args.no_progress)
    m = s["metrics"]
    print(f"anavi pretrain: {s['n_train_panoramas']} panoramas; validation from RGB alone: depth MAE "
          f"{m['val_depth_mae_m']:.2f} m (trivial {m['val_depth_mae_m_trivial']:.2f} m), category accuracy "
          f"{m['val_category_acc']:.3f} (trivial {m['val_category_acc_trivial']:.3f}); wrote {args.out}/encoder.pt")
    return args.out, _facts(s, "seconds")


def cmd_train(args) -> tuple[str, dict]:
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
    return out, _facts(s, "resumed", "epochs_run", "train_samples_per_s", "seconds_data", "seconds_train",
                       "epoch_seconds")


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
    """Depth panorama in m: ``.npy`` (m, inf: no hit) or a 16-bit PNG (mm, 0: no hit)."""
    import numpy as np
    from PIL import Image, UnidentifiedImageError

    try:
        if path.endswith(".npy"):
            d = np.load(path, allow_pickle=False)
            if not np.issubdtype(d.dtype, np.number):
                raise ValueError(f"{path}: depth must be numbers (m), got dtype {d.dtype}")
            return d.astype(np.float64)
        with Image.open(path) as im:
            mm = np.asarray(im, dtype=np.float64)
        return np.where(mm > 0, mm / 1000.0, np.inf) if mm.ndim == 2 else mm  # 0 mm: no hit
    except FileNotFoundError:
        raise FileNotFoundError(f"{path}: no such depth file") from None
    except (UnidentifiedImageError, OSError, ValueError) as err:
        if str(err).startswith(path):
            raise
        raise ValueError(f"{path}: cannot read the depth panorama ({type(err).__name__})") from None


def _predict_args(args) -> None:
    """One-line errors for arguments that are wrong whatever the model (checked before it loads)."""
    import math

    for name, v in (("--direction", args.direction), ("--distance", args.distance),
                    ("--grid-min-distance", args.grid_min_distance), ("--grid-max-distance", args.grid_max_distance)):
        if v is not None and not math.isfinite(v):
            raise ValueError(f"{name} must be a finite number, got {v}")
    for name, v in (("--distance", args.distance), ("--grid-min-distance", args.grid_min_distance),
                    ("--grid-max-distance", args.grid_max_distance)):
        if v is not None and v < 0:
            raise ValueError(f"{name} must be >= 0 m, got {v:g}")
    for name, v in (("--grid-directions", args.grid_directions), ("--grid-distances", args.grid_distances)):
        if v < 1:
            raise ValueError(f"{name} must be at least 1, got {v}")
    if args.sample_id is not None:
        given = [o for o, v in (("--panorama", args.panorama), ("--depth", args.depth),
                                ("--direction", args.direction), ("--distance", args.distance)) if v is not None]
        if given:
            raise ValueError(f"--sample-id takes the panorama, direction and distance from the dataset: "
                             f"drop {', '.join(given)}")
    elif args.grid is None and (args.direction is None or args.distance is None):
        raise ValueError("give --direction DEG and --distance M, --grid PNG, or --sample-id ID")
    if args.model is None and args.checkpoint is None:
        raise ValueError("give a MODEL key of params train.models or --checkpoint PATH")


def _grid_distances(args, train_range):
    """The grid's distances, m: ``--grid-distances`` evenly from the minimum to the maximum distance (one: the
    minimum); the span defaults to the model's training distances (inwards to 0.1 m), else 0-10 m."""
    import math

    import numpy as np

    lo, hi = 0.0, 10.0
    if train_range is not None:
        a, b = train_range.distance_m
        lo, hi = math.ceil(a * 10 - 1e-9) / 10, math.floor(b * 10 + 1e-9) / 10
        lo, hi = (lo, hi) if hi > lo else (a, b)
    lo = args.grid_min_distance if args.grid_min_distance is not None else lo
    hi = args.grid_max_distance if args.grid_max_distance is not None else hi
    if args.grid_distances > 1 and hi <= lo:
        raise ValueError(f"--grid-max-distance ({hi:g} m) must exceed --grid-min-distance ({lo:g} m) "
                         f"for {args.grid_distances} distances")
    return np.linspace(lo, hi, args.grid_distances)


def cmd_predict(args) -> None:
    import warnings

    _predict_args(args)
    from anavi.models.inputs import OutOfRangeWarning, check_depth, check_panorama
    from anavi.models.nets import DEPTH_MODELS, IMAGE_MODELS, image_channels
    from anavi.models.predict import load_checkpoint, predict_one

    expect = _params(args).train.spec(args.model).name if args.model else None
    path = args.checkpoint or f"data/train/{args.model}/best.pt"
    model, spec = load_checkpoint(path, expect_name=expect)
    dists = _grid_distances(args, model.train_range) if args.grid else None  # checked before anything is printed
    visual = spec.name in IMAGE_MODELS
    needs_rgb = visual and image_channels(spec.name) != 1
    needs_depth = spec.name in DEPTH_MODELS
    aspect = spec.image_width / spec.image_height
    sample = None
    if args.sample_id is not None:
        from anavi.models.data import load_sample

        sample, view = load_sample(args.labels, args.views if visual or args.grid else None, args.sample_id)
        pano = None
        if view is not None:
            from anavi.vision import decode_panorama

            pano = decode_panorama(view)
        rgb, depth = (pano.rgb, pano.depth_m) if pano is not None else (None, None)
        direction, distance = float(sample["direction_deg"]), float(sample["distance_m"])
    else:
        if needs_rgb and not args.panorama:
            raise ValueError(f"model {spec.name} needs --panorama FILE")
        if needs_depth and not args.depth:
            raise ValueError(f"model {spec.name} needs --depth FILE (.npy metres or 16-bit PNG millimetres)")
        rgb = _read_panorama(args.panorama) if args.panorama else None
        if rgb is not None:
            check_panorama(rgb, aspect, args.panorama)
        depth = _read_depth(args.depth) if args.depth else None
        if depth is not None:
            check_depth(depth, aspect, args.depth)
        direction, distance = args.direction, args.distance
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", OutOfRangeWarning)
        if direction is not None and distance is not None:
            d = direction % 360.0
            db = predict_one((model, spec), rgb if needs_rgb else None, d, distance,
                             depth_m=depth if needs_depth else None)
            if sample is not None:
                print(f"{db:.2f} dB predicted, label {sample['max_db']:.2f} dB (error {db - sample['max_db']:+.2f} dB): "
                      f"{spec.name} on sample {args.sample_id} (split {sample['split']}, scene {sample['scene_id']}, "
                      f"direction {d:.1f} deg, distance {distance:.2f} m)")
            else:
                note = f" (direction {direction:g} taken as {d:g})" if d != direction else ""
                print(f"{db:.2f} dB  ({spec.name} at direction {d:g} deg, distance {distance:g} m){note}")
        if args.grid:
            image = rgb if rgb is not None else depth  # what the picture shows above the heatmap
            _predict_grid_picture(args, (model, spec), path, image, dists, rgb if needs_rgb else None,
                                  depth if needs_depth else None)
    said = set()
    for w in caught:
        if issubclass(w.category, OutOfRangeWarning):
            if str(w.message) not in said:
                print(f"anavi predict: warning: {w.message}", file=sys.stderr)
            said.add(str(w.message))
        else:
            warnings.showwarning(w.message, w.category, w.filename, w.lineno)


def _predict_grid_picture(args, checkpoint, path: str, image, dists, rgb, depth) -> None:
    """``--grid``: the heatmap over ``image`` (RGB or depth panorama, or None) at distances ``dists`` (m) from the
    model inputs ``rgb`` / ``depth``, and a table at round bearings."""
    import warnings

    import numpy as np

    from anavi.io import atomic_write_bytes
    from anavi.models.inputs import OutOfRangeWarning
    from anavi.models.pictures import grid_directions, prediction_grid_png
    from anavi.models.predict import predict_grid

    spec = checkpoint[1]
    width = max(1, round(image.shape[1] / 4)) if image is not None else 256
    dirs = grid_directions(width, args.grid_directions)
    grid = predict_grid(checkpoint, rgb, dirs, dists, depth_m=depth)
    span = f"{dists[0]:g} m" if len(dists) == 1 else f"{dists[0]:g}-{dists[-1]:g} m"
    source = f"sample {args.sample_id}" if args.sample_id else (args.panorama or args.depth or "no image")
    title = f"{spec.name}: predicted max dB at a listener {span} away\n{source} ({path})"
    atomic_write_bytes(Path(args.grid), prediction_grid_png(image, width, dists, grid, title))
    print(f"grid of {len(dirs)} directions x {len(dists)} distances ({span}): "
          f"{grid.min():.1f}-{grid.max():.1f} dB; wrote {args.grid}")
    rows = sorted({int(np.argmin(np.abs(dists - x))) for x in (1, 2, 4, 6, 8, 10)})
    bearings = np.arange(0.0, 360.0, 45.0)  # the table: round bearings, predicted exactly there
    with warnings.catch_warnings():  # the grid above has warned about these distances and directions already
        warnings.simplefilter("ignore", OutOfRangeWarning)
        table = predict_grid(checkpoint, rgb, bearings, dists[rows], depth_m=depth)
    print("  dist(m) \\ dir(deg) " + " ".join(f"{d:6.0f}" for d in bearings))
    for k, r in enumerate(rows):
        print(f"  {dists[r]:18.2f} " + " ".join(f"{v:6.1f}" for v in table[:, k]))


def cmd_views_export(args) -> None:
    from anavi.stages.views import export_view

    written = export_view(args.views, args.scene_id, args.pose_id, args.out)
    print(f"anavi views export: wrote {len(written)} files of {args.pose_id} to {args.out}: "
          + ", ".join(p.name for p in written))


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


def cmd_plan(args) -> tuple[str, dict] | None:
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
        return out, _facts(s, "seconds", "timings")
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


def cmd_evaluate(args) -> tuple[str, dict]:
    from flows.evaluate import evaluate

    m = _run(evaluate, params_path=args.params, labels_dir=args.labels, views_dir=args.views, poses_dir=args.poses,
             train_dir=args.train, maps_dir=args.maps, scenes_dir=args.scenes, out_dir=args.out)
    split = _params(args).evaluate.split
    best = min(m["models"], key=lambda r: m["models"][r]["mae_db"] if m["models"][r]["mae_db"] is not None
               else float("inf"))
    print(f"anavi evaluate: {len(m['models'])} models on {m['n_samples']} {split} samples "
          f"({m['n_scenes']} scenes); lowest MAE {best} {m['models'][best]['mae_db']:.2f} dB; "
          f"wrote {args.out}/metrics.json")
    return args.out, m.get("run", {})


def cmd_report(args) -> tuple[str, dict]:
    from flows.report import report

    w = _run(report, params_path=args.params, evaluate_dir=args.evaluate, train_dir=args.train,
             recordings_dir=args.recordings, plan_dir=args.plan, labels_dir=args.labels, pretrain_dir=args.pretrain,
             out_dir=args.out)
    print(f"anavi report: {len(w['sections'])} sections, {len(w['figures'])} figures; "
          f"open {Path(args.out) / w['report_html']} (markdown: {Path(args.out) / w['report_md']})")
    return args.out, _facts(w, "seconds")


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
SCENES_HELP = "the scenes stage's folder (default: data/scenes)"
POSES_HELP = "the poses stage's folder (default: data/poses)"
LABELS_HELP = "the labels stage's folder (default: data/labels)"
VIEWS_HELP = "the views stage's folder of panoramas (default: data/views)"
MAPS_HELP = "the maps stage's folder (default: data/maps)"
TRAIN_HELP = "folder of the trained models, one subfolder per key (default: data/train)"


DESCRIPTION = """anavi: robot noise awareness from what the robot sees.

One subcommand per pipeline stage (scenes, poses, rir, labels, views, recordings, maps, pretrain,
train, evaluate, plan, report), each writing its folder data/STAGE as a Prefect flow; dvc repro runs them
in order, pipeline runs dvc repro as one Prefect flow, run-deployment starts a Prefect deployment.
Also: predict (a trained model's max dB at a listener), plan --scene (one noise-aware path),
scenes import (real meshes) and views export (one stored panorama as files).
Errors in the input are one line naming the file, row or field (exit status 2)."""


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="anavi", description=DESCRIPTION,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--params", default="params.yaml", help="params file (default: params.yaml)")
    parser.add_argument("-v", "--verbose", action="store_true", help="debug logging")
    parser.add_argument("--traceback", action="store_true", help="show tracebacks of errors")
    sub = parser.add_subparsers(dest="command", required=True)

    p = sub.add_parser("scenes", help="build procedural scenes and imported meshes into data/scenes")
    p.add_argument("--out", default="data/scenes", help="output folder (default: data/scenes)")
    p.set_defaults(func=cmd_scenes)
    ssub = p.add_subparsers(dest="scenes_command")
    imp = ssub.add_parser(
        "import",
        help="check real meshes (OBJ/PLY/GLB/STL), copy them under data/imports and list them in "
        "params.yaml scenes.imports so that dvc repro builds them",
    )
    imp.add_argument("paths", nargs="+", metavar="PATH", help="mesh files (OBJ, PLY, GLB/GLTF, STL)")
    imp.add_argument("--split", default="test", choices=["train", "val", "test"],
                     help="split the scenes join (default: test)")
    imp.add_argument("--units", choices=["m", "cm", "mm", "in", "ft"], default=None,
                     help="the file's length unit (default: metres, or --unit-scale)")
    imp.add_argument("--unit-scale", type=float, default=None, help="factor to metres (instead of --units)")
    imp.add_argument("--up-axis", default="z", choices=["x", "y", "z", "-x", "-y", "-z"], help="the file's up axis")
    imp.add_argument("--mapping", default=None, help="YAML mapping of the file's names (or a semantic PLY's labels) "
                     "to mpcat40 categories and materials (a database name or inline coefficients)")
    imp.add_argument("--default-category", default="auto",
                     help="category of unmapped names; 'auto' classifies floor/ceiling/wall by normals")
    imp.add_argument("--scene-id", default=None, help="scene id of a single PATH (default: from the file name)")
    imp.add_argument("--copy-to", default="data/imports", help="folder the meshes are copied into")
    imp.add_argument("--dry-run", action="store_true", help="check and report only; change nothing")
    imp.set_defaults(func=cmd_scenes_import)

    p = sub.add_parser("materials", help="materials of imported scenes: `anavi materials fit` fits a room to a "
                       "measurement")
    msub = p.add_subparsers(dest="materials_command", required=True)
    fit = msub.add_parser(
        "fit", help="scale an imported scene's absorption per octave so that the simulated T30/T20 matches a "
        "measurement; writes a mapping file with the fitted coefficients inline and a measured-vs-simulated table")
    fit.add_argument("scene", metavar="SCENE_ID", help="a scene of params scenes.imports")
    fit.add_argument("--source", required=True, metavar="X,Y,Z",
                     help="the measurement's source position, m (a negative first number: --source=-1,2,1)")
    fit.add_argument("--receiver", required=True, metavar="X,Y,Z", help="the measurement's microphone position, m")
    fit.add_argument("--measured", required=True, metavar="FILE",
                     help="octave T30/T20 values (YAML `t30: {125: 1.9, ...}` or CSV band_hz,t30_s) or a measured "
                     "RIR (WAV)")
    fit.add_argument("--metric", default=None, choices=["t30", "t20"], help="of a WAV (default t30)")
    fit.add_argument("--out", required=True, metavar="YAML", help="the mapping file to write")
    fit.add_argument("--table", default=None, metavar="CSV", help="the table (default: OUT with .fit.csv)")
    fit.add_argument("--frame", default="scene", choices=["scene", "file"],
                     help="positions in the imported scene's frame (m, floor at z = 0) or the mesh file's")
    fit.add_argument("--calls", type=int, default=4, help="engine calls per check (default 4)")
    fit.add_argument("--rays", type=int, default=None, help="engine rays (default: params rir)")
    fit.add_argument("--max-iter", type=int, default=4, help="engine checks after the Eyring start (default 4)")
    fit.add_argument("--tolerance", type=float, default=0.03, help="relative T30 deviation to stop at (default 0.03)")
    fit.set_defaults(func=cmd_materials_fit)

    p = sub.add_parser("poses", help="navigability grids and robot/listener samples into data/poses")
    p.add_argument("--scenes", default="data/scenes", help=SCENES_HELP)
    p.add_argument("--out", default="data/poses", help="output folder (default: data/poses)")
    p.set_defaults(func=cmd_poses)

    p = sub.add_parser("rir", help="room impulse responses of every robot/listener pair into data/rir")
    p.add_argument("--poses", default="data/poses", help=POSES_HELP)
    p.add_argument("--scenes", default="data/scenes", help=SCENES_HELP)
    p.add_argument("--out", default="data/rir", help="output folder (default: data/rir)")
    p.set_defaults(func=cmd_rir)

    p = sub.add_parser("labels", help="max-dB labels and acoustic parameters of every IR into data/labels")
    p.add_argument("--rir", default="data/rir", help="the rir stage's folder of IRs (default: data/rir)")
    p.add_argument("--poses", default="data/poses", help="the poses stage's folder: path types and geodesic distances "
                   "(default: data/poses)")
    p.add_argument("--out", default="data/labels", help="output folder (default: data/labels)")
    p.set_defaults(func=cmd_labels)

    p = sub.add_parser("views", help="RGB/depth/id panoramas at every robot position into data/views "
                       "(or views export: one of them as files)")
    p.add_argument("--scenes", default="data/scenes", help=SCENES_HELP)
    p.add_argument("--poses", default="data/poses", help=POSES_HELP)
    p.add_argument("--out", default="data/views", help="output folder (default: data/views)")
    p.set_defaults(func=cmd_views)
    vsub = p.add_subparsers(dest="views_command")
    exp = vsub.add_parser("export", help="write one stored panorama as files: RGB PNG, depth .npy (m, inf: no hit), "
                          "material and category ids as .npy and colour PNG, legend.csv, view.json")
    exp.add_argument("scene_id", metavar="SCENE_ID", help="scene of the robot position (e.g. home_0000)")
    exp.add_argument("pose_id", metavar="POSE_ID", help="robot position, a pose_id of the views table "
                     "(e.g. home_0000-p00000)")
    exp.add_argument("--out", required=True, metavar="DIR", help="folder the files go into (other files there are kept)")
    exp.add_argument("--views", default="data/views", help=VIEWS_HELP)
    exp.set_defaults(func=cmd_views_export)

    p = sub.add_parser("recordings", help="trim, calibrate and level the real recordings of a manifest into "
                       "data/recordings (levels, action profiles, comparison with a model)")
    p.add_argument("--manifest", default=None, help="manifest CSV (default: params recordings.manifest)")
    p.add_argument("--out", default="data/recordings", help="output folder (default: data/recordings)")
    p.set_defaults(func=cmd_recordings)

    p = sub.add_parser("maps", help="acoustic maps of test scenes (simulator) with a panorama per cell into data/maps")
    p.add_argument("--scenes", default="data/scenes", help=SCENES_HELP)
    p.add_argument("--poses", default="data/poses", help=POSES_HELP)
    p.add_argument("--out", default="data/maps", help="output folder (default: data/maps)")
    p.set_defaults(func=cmd_maps)

    p = sub.add_parser("pretrain", help="pretrain the image encoder on the train split's renders (per-pixel depth "
                       "and category) into data/pretrain, for models with weights: sim")
    p.add_argument("--views", default="data/views", help=VIEWS_HELP)
    p.add_argument("--out", default="data/pretrain", help="output folder (default: data/pretrain)")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.set_defaults(func=cmd_pretrain)

    p = sub.add_parser("train", help="train one model of params train.models into data/train/MODEL")
    p.add_argument("model", metavar="MODEL", help="key in params.yaml train.models")
    p.add_argument("--labels", default="data/labels", help=LABELS_HELP)
    p.add_argument("--views", default="data/views", help=VIEWS_HELP)
    p.add_argument("--out", default=None, help="output folder (default: data/train/MODEL)")
    p.add_argument("--device", default=None, choices=["cpu", "cuda"], help="default: CUDA when available")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.set_defaults(func=cmd_train)

    p = sub.add_parser("predict", help="predicted max dB at a listener from a robot panorama (or a --grid heatmap, "
                       "or a --sample-id of the dataset next to its label)")
    p.add_argument("model", metavar="MODEL", nargs="?", default=None,
                   help="key in params train.models (checkpoint data/train/MODEL/best.pt)")
    p.add_argument("--checkpoint", default=None, help="checkpoint file (default: data/train/MODEL/best.pt)")
    p.add_argument("--panorama", default=None, metavar="IMAGE",
                   help="RGB panorama: four 90-degree views side by side, width 4 x height (any resolution)")
    p.add_argument("--depth", default=None, metavar="FILE",
                   help="depth panorama for depth models: .npy (m, inf: no hit) or 16-bit PNG (mm, 0: no hit)")
    p.add_argument("--direction", type=float, default=None, metavar="DEG",
                   help="listener direction, degrees counter-clockwise from the scene's +x axis "
                   "(taken modulo 360: -90 is 270)")
    p.add_argument("--distance", type=float, default=None, metavar="M",
                   help="robot -> listener floor distance, m (>= 0)")
    p.add_argument("--sample-id", default=None, metavar="ID",
                   help="predict a sample of the dataset (its panorama, direction and distance) and print its label")
    p.add_argument("--labels", default="data/labels", help=LABELS_HELP + "; read by --sample-id")
    p.add_argument("--views", default="data/views", help=VIEWS_HELP + "; read by --sample-id")
    p.add_argument("--grid", default=None, metavar="PNG",
                   help="save the prediction over all directions x distances as a heatmap under the panorama")
    p.add_argument("--grid-directions", type=int, default=128, metavar="N",
                   help="heatmap columns, spread evenly over the panorama's width (default: 128)")
    p.add_argument("--grid-distances", type=int, default=41, metavar="N",
                   help="heatmap rows, evenly from the minimum to the maximum distance (default: 41)")
    p.add_argument("--grid-min-distance", type=float, default=None, metavar="M",
                   help="nearest distance of the heatmap, m (default: the model's training range, else 0)")
    p.add_argument("--grid-max-distance", type=float, default=None, metavar="M",
                   help="farthest distance of the heatmap, m (default: the model's training range, else 10)")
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
    p.add_argument("--poses", default="data/poses", help=POSES_HELP)
    p.add_argument("--maps", default="data/maps", help=MAPS_HELP)
    p.add_argument("--train", default="data/train", help=TRAIN_HELP)
    p.add_argument("--recordings", default="data/recordings",
                   help="the recordings stage's folder (action profiles; default: data/recordings)")
    p.set_defaults(func=cmd_plan)

    p = sub.add_parser("evaluate", help="metrics, tables, figures and acoustic maps of every trained model on the "
                       "held-out split into data/evaluate")
    p.add_argument("--labels", default="data/labels", help=LABELS_HELP)
    p.add_argument("--views", default="data/views", help=VIEWS_HELP)
    p.add_argument("--poses", default="data/poses", help=POSES_HELP)
    p.add_argument("--train", default="data/train", help=TRAIN_HELP)
    p.add_argument("--maps", default="data/maps", help="simulator maps of the maps stage (skipped when absent)")
    p.add_argument("--scenes", default="data/scenes", help="scene meshes (walls of the map pictures)")
    p.add_argument("--out", default="data/evaluate", help="output folder (default: data/evaluate)")
    p.set_defaults(func=cmd_evaluate)

    p = sub.add_parser("report", help="data/report/report.md and a self-contained report.html from the outputs")
    p.add_argument("--evaluate", default="data/evaluate", help="the evaluate stage's folder (default: data/evaluate)")
    p.add_argument("--train", default="data/train", help=TRAIN_HELP)
    p.add_argument("--recordings", default="data/recordings",
                   help="the recordings stage's folder (default: data/recordings)")
    p.add_argument("--plan", default="data/plan", help="the plan stage's folder (default: data/plan)")
    p.add_argument("--labels", default="data/labels", help="the labels stage's folder: label fidelity, calibration "
                   "and measured noise (default: data/labels)")
    p.add_argument("--pretrain", default="data/pretrain", help="the pretrain stage's folder (default: data/pretrain)")
    p.add_argument("--out", default="data/report", help="output folder (default: data/report)")
    p.set_defaults(func=cmd_report)

    p = sub.add_parser("pipeline", help="the DVC pipeline as one Prefect flow: dvc repro of each stage in turn, "
                       "the stages' runs inside it (watch it in the UI of prefect server start)")
    p.add_argument("stages", nargs="*", metavar="STAGE", help="stages to run (default: all of dvc.yaml)")
    p.add_argument("--force", action="store_true", help="rerun the stages even when DVC finds them up to date")
    p.set_defaults(func=cmd_pipeline)

    p = sub.add_parser("run-deployment", help="start a run of a Prefect deployment (made by prefect deploy --all) "
                       "and wait for it; fails at once when its work pool does not exist")
    p.add_argument("name", metavar="FLOW/DEPLOYMENT", help="e.g. pipeline/anavi or rir/anavi")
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
    t0, started = time.perf_counter(), time.time()
    try:
        if _uses_prefect(args):
            from flows.api import start_api

            _API = start_api()
            _prestart(args)
        _logging(args.verbose)
        done = args.func(args)
        if isinstance(done, tuple):  # a stage: its run record beside its output folder
            from anavi.io.runs import write_run_record

            stage = " ".join(str(v) for v in (args.command, getattr(args, "model", None)) if v)
            try:
                write_run_record(done[0], stage, done[1], started)
            except OSError as err:  # the stage's output is complete: a missing record is not a failure
                logging.getLogger("anavi").warning("anavi %s: no run record: %s", args.command, err)
    except KeyboardInterrupt:
        print(f"anavi {args.command}: interrupted", file=sys.stderr)
        return 130
    except (ValueError, FileNotFoundError, KeyError) as err:
        if args.traceback:
            raise
        text = str(err.args[0]) if isinstance(err, KeyError) and err.args else str(err)  # KeyError quotes its str
        msg = text.strip().splitlines()[0] if text.strip() else type(err).__name__
        if not re.match(r"anavi [\w-]+: error: ", msg):  # a stage's own line (pipeline) is kept as it is
            msg = f"anavi {args.command}: error: {msg}"
        print(msg, file=sys.stderr)
        return EXIT_BAD_INPUT
    except OSError as err:  # the file system refused a write (disk full, read-only): name the file, no traceback
        if args.traceback:
            raise
        msg = (f"{err.filename}: {err.strerror}" if err.filename and err.strerror
               else str(err).removeprefix(f"[Errno {err.errno}] ").strip().splitlines()[0])
        print(f"anavi {args.command}: error: {msg}", file=sys.stderr)
        return 1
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
