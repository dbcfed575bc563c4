"""The ``evaluate`` stage: every trained model on the held-out split -> ``data/evaluate/``.

* :func:`plan_evaluate` -- which runs of ``data/train`` to evaluate (params ``evaluate.models``, else
  ``train.models``, else every run folder holding a ``best.pt``);
* :func:`predict_run` -- one unit: load a run's ``best.pt``, predict the split's samples (dB);
* :func:`map_scene` -- one unit: the acoustic maps of ``evaluate.map_models`` on one scene's simulator
  maps (``data/maps``), their error maps and pictures, :func:`anavi.evaluation.map_metrics.maps_metrics` of all of them;
* :func:`finish_evaluate` -- metrics (:func:`anavi.evaluation.metrics.evaluate_models`) into
  ``evaluation.json`` (everything: curves, breakdowns, bootstrap comparisons, label noise, maps) and
  the compact ``metrics.json`` (per model MAE, RMSE, accuracy within 1/3/5 dB, gain vs the best baseline;
  the noise ceiling: :func:`anavi.evaluation.metrics.compact_metrics`), what ``dvc metrics show`` prints:
  ``metrics/<model>.json`` (one row per model: :func:`anavi.evaluation.dvc_metrics.model_metrics`), tables
  (``tables/*.md``, ``tables/*.csv``), figures and their ``dvc plots`` CSVs (``plots/``), every prediction
  (``predictions.parquet``) and ``summary.json`` (inputs, files).

Outputs (``data/evaluate/``): ``metrics.json``, ``metrics/<model>.json``, ``evaluation.json``; ``tables/{models,eps_accuracy,vs_baselines,by_distance,
by_line_of_sight,by_same_room,by_scene,labels}.{md,csv}`` and ``tables/ablations.md``;
``plots/{distance_vs_db,eps_accuracy,ablations,label_histogram}.png`` with
``plots/{distance_vs_db,eps_accuracy,label_histogram}.csv``; ``predictions.parquet``; ``summary.json``;
with the ``maps`` stage's output: ``maps/<map_id>.png`` (simulator, ``evaluate.map_models`` and their error
maps, cells >= ``evaluate.mark_db`` outlined), ``tables/maps.{md,csv}`` and a ``maps`` entry in ``evaluation.json``.
"""

from __future__ import annotations

import json
import logging
import math
import time
from pathlib import Path
from typing import Any

import numpy as np
import pyarrow as pa
import pyarrow.dataset as pads

from anavi.acoustics.labels import PARAMETER_KEYS
from anavi.config import EvaluateParams, TrainParams, block_dict
from anavi.evaluation.claims import vision_claims
from anavi.evaluation.dvc_metrics import METRICS_DIR, model_metrics
from anavi.evaluation.map_metrics import map_errors, maps_metrics  # noqa: F401 (the flow's: stages.maps_metrics)
from anavi.evaluation.metrics import (
    BASELINE_COLUMNS,
    BREAKDOWN_COLUMNS,
    DB_NORM,
    EVALUATION_FILE,
    LABEL_KEYS,
    METRICS_FILE,
    MODEL_COLUMNS,
    EvalSamples,
    baseline_rows,
    breakdown_rows,
    compact_metrics,
    eps_rows,
    evaluate_models,
    fmt,
    geometry_recovered,
    jsonable,
    label_distribution_summary,
    model_rows,
    seed_spread,
    to_csv,
    to_markdown,
)
from anavi.evaluation.plots import (
    ablation_groups,
    ablations_png,
    distance_rows,
    distance_vs_db_png,
    eps_curves_png,
    histogram_rows,
    label_histogram_png,
)
from anavi.io import atomic_write_bytes, read_dataset, samples_dir, write_table
from anavi.schemas import POSES, PREDICTIONS, labels_schema
from anavi.stages.listener import evaluate_listener, scene_mesh
from anavi.stages.train import seed_checkpoints

log = logging.getLogger("anavi")

BREAKDOWN_TABLES = ("by_distance", "by_line_of_sight", "by_same_room", "by_scene")


def plan_evaluate(cfg: EvaluateParams, train: TrainParams | None, train_dir: str | Path) -> list[tuple[str, str]]:
    """(run name, checkpoint path) of every run to evaluate, in params order.

    Raises
    ------
    FileNotFoundError
        A listed run has no ``best.pt`` (names the file), or no run exists at all.
    KeyError
        A pre-registered model (``primary``) or a reference candidate is not among the runs (names it).
    """
    train_dir = Path(train_dir)
    if cfg.models:
        runs = list(cfg.models)
    elif train is not None and train.models:
        runs = list(train.models)
    else:
        runs = sorted(p.parent.name for p in train_dir.glob("*/best.pt"))
        if not runs:
            raise FileNotFoundError(f"{train_dir}: no trained model (no */best.pt; run the train stage)")
    out = []
    for run in runs:
        ck = train_dir / run / "best.pt"
        if not ck.is_file():
            raise FileNotFoundError(f"{ck}: no checkpoint of model {run!r} (run the train stage)")
        out.append((run, str(ck)))
    for key, names in (("primary", cfg.primary), ("reference_candidates", cfg.reference_candidates)):
        for run in names:
            if run not in runs:
                raise KeyError(f"evaluate.{key}: {run!r} is not an evaluated model (evaluated: {', '.join(runs)})")
    return out


def read_samples(labels_dir: str | Path, poses_dir: str | Path, split: str):
    """The held-out samples of ``split``: labels joined with the poses' line of sight and same room.

    A swapped sample (``{sample_id}-swap``, reciprocity) takes the flags of its pose pair (both are symmetric).

    Returns
    -------
    (EvalSamples, labels table in the same order, calls per label (median of ``n_calls``))

    Raises
    ------
    anavi.models.data.DataError
        No labels for the split, or a sample without a poses row (names it).
    """
    from anavi.models.data import DataError, load_split

    labels, _ = load_split(labels_dir, None, split)
    poses = read_dataset(samples_dir(poses_dir), POSES, filter=pads.field("split") == split)
    flags = {sid: (los, same) for sid, los, same in zip(poses.column("sample_id").to_pylist(),
                                                       poses.column("line_of_sight").to_pylist(),
                                                       poses.column("same_room").to_pylist())}
    sids = labels.column("sample_id").to_pylist()
    los, same = [], []
    for sid in sids:
        key = sid.removesuffix("-swap")
        if key not in flags:
            raise DataError(f"{samples_dir(poses_dir)}: no poses row for sample {sid!r} of split {split!r}")
        los.append(flags[key][0])
        same.append(flags[key][1])

    def col(name: str) -> np.ndarray:
        return labels.column(name).to_numpy(zero_copy_only=False)

    samples = EvalSamples(
        sample_id=np.asarray(sids, dtype=object), scene_id=col("scene_id").astype(object),
        pose_id=col("pose_id").astype(object), distance_m=col("distance_m").astype(np.float64),
        direction_deg=col("direction_deg").astype(np.float64), true_db=col("max_db").astype(np.float64),
        line_of_sight=np.asarray(los, dtype=bool), same_room=np.asarray(same, dtype=bool))
    calls = int(np.median(col("n_calls"))) if labels.num_rows else 1
    return samples, labels, max(calls, 1)


def _device(name: str) -> str:
    if name == "auto":
        import torch

        return "cuda" if torch.cuda.is_available() else "cpu"
    return name


#: bearings either side of the 0/360-degree seam, degrees (the seam test)
SEAM_DEG = (359.9, 0.1)


def predict_run(run: str, checkpoint: str | Path, labels_dir: str | Path, views_dir: str | Path, split: str,
                device: str = "cpu", batch_size: int = 256) -> dict[str, Any]:
    """One unit: the predictions of run ``run`` on every sample of ``split``, of its chosen checkpoint
    (``best.pt``) and of every seed's (the spread), and the seam test.

    The seam test predicts every sample again with its bearing at 359.9 and at 0.1 degrees (same
    panorama, same distance): a model that treats the bearing as an angle gives nearly the same level,
    the paper's ``direction / 360`` input jumps.  (``ego`` crops by the direction, so its seam test
    recrops: its image features are those of the original direction, the two crops being 0.2 degrees
    apart.)

    Returns
    -------
    dict with ``model`` (run name), ``network``, ``spec`` (JSON), ``sample_ids`` (N,), ``pred_db`` (N,) list
    of float dB, ``seed_pred_db`` (seed -> (N,) list), ``seam_jump_db`` (mean |pred(359.9) - pred(0.1)|, dB,
    None for models without a bearing input), ``n_images``, ``seconds``; with a gain head
    (:mod:`anavi.models.gains`) ``gain_keys`` (K,), ``pred_gains`` (N, K) dB and ``gain_val_mae_db`` (its
    validation MAE, mean over bands), else None.

    Raises
    ------
    anavi.models.checkpoint.CheckpointError, anavi.models.data.DataError
        Unreadable checkpoint, or views missing for a sample (names the file or pose).
    """
    from anavi.models.data import AnpDataset, load_split
    from anavi.models.nets import CLOSED_FORM_MODELS, IMAGE_MODELS
    from anavi.models.predict import load_checkpoint, predict, predict_gains_of

    t0 = time.perf_counter()
    model, spec = load_checkpoint(checkpoint)
    visual = spec.name in IMAGE_MODELS
    labels, views = load_split(labels_dir, views_dir if visual else None, split)
    ds = AnpDataset(labels, views, spec)
    dev = _device(device)
    pred = predict(model, ds, device=dev, batch_size=batch_size)
    gains = predict_gains_of(model, ds, device=dev)
    head = getattr(model, "gain_head", None)
    seeds = {}
    for ck in seed_checkpoints(Path(checkpoint).parent):
        seed_model, seed_spec = load_checkpoint(ck)
        seeds[str(seed_spec.seed)] = [float(x) for x in predict(seed_model, ds, device=dev, batch_size=batch_size)]
    seam = None
    if spec.name not in CLOSED_FORM_MODELS:
        sides = []
        for deg in SEAM_DEG:
            ds.dirdis[:, 0] = deg / 360.0
            sides.append(predict(model, ds, device=dev, batch_size=batch_size))
        ds.dirdis[:, 0] = torch_from(ds.direction_deg / 360.0)
        seam = float(np.mean(np.abs(sides[0] - sides[1])))
    secs = time.perf_counter() - t0
    log.info("evaluate %s (%s): %d samples, %d images, %d seed(s), %.1f s", run, spec.name, len(ds), ds.n_images,
             len(seeds), secs)
    return {"model": run, "network": spec.name, "spec": json.loads(spec.model_dump_json()),
            "val_mae_db": validation_mae(checkpoint),
            "sample_ids": list(ds.sample_ids), "pred_db": [float(x) for x in pred], "seed_pred_db": seeds,
            "seam_jump_db": seam, "n_images": ds.n_images, "seconds": secs,
            "gain_keys": list(head.keys) if head is not None else None,
            "pred_gains": gains.tolist() if gains is not None else None,
            "gain_val_mae_db": float(np.nanmean(head.val_mae_db)) if head is not None
            and np.isfinite(head.val_mae_db).any() else None}


def validation_mae(checkpoint: str | Path) -> float | None:
    """The run's validation MAE, dB, from the train stage's ``summary.json`` beside ``checkpoint``
    (``best_val_mae_db``: the chosen seed's, on the val split); None when the file or the value is missing."""
    path = Path(checkpoint).parent / "summary.json"
    if not path.is_file():
        return None
    v = json.loads(path.read_text()).get("best_val_mae_db")
    return float(v) if isinstance(v, (int, float)) and math.isfinite(v) else None


def torch_from(x: np.ndarray):
    import torch

    return torch.from_numpy(np.asarray(x, dtype=np.float32))


def _align_values(samples, result: dict, values: list[float]) -> np.ndarray:
    return _align(samples, {**result, "pred_db": values})


def _align(samples, result: dict) -> np.ndarray:
    order = {sid: i for i, sid in enumerate(result["sample_ids"])}
    missing = [s for s in samples.sample_id if s not in order]
    if missing or len(order) != len(samples):
        raise ValueError(f"model {result['model']}: predictions do not cover the split's samples "
                         f"(e.g. {missing[0] if missing else 'extra samples'!r})")
    pred = np.asarray(result["pred_db"], dtype=np.float64)
    return pred[[order[s] for s in samples.sample_id]]


def label_distributions(labels_dir: str | Path) -> dict[str, np.ndarray]:
    """``max_db`` (dB) of every labelled sample: ``all`` and one entry per split present."""
    table = read_dataset(samples_dir(labels_dir), labels_schema(PARAMETER_KEYS))
    db = table.column("max_db").to_numpy()
    split = np.asarray(table.column("split").to_pylist(), dtype=object)
    out = {"all": db}
    for s in ("train", "val", "test"):
        if (split == s).any():
            out[s] = db[split == s]
    return out


def _write_table(out: Path, name: str, rows: list[dict], columns, md_headers=None, md: bool = True) -> list[str]:
    files = [f"tables/{name}.csv"]
    atomic_write_bytes(out / files[0], to_csv(rows, columns))
    if md:
        files.append(f"tables/{name}.md")
        atomic_write_bytes(out / files[1], to_markdown(rows, columns, md_headers).encode())
    return files


def write_tables(metrics: dict, labels: dict, out_dir: str | Path) -> list[str]:
    """Markdown and CSV tables of ``metrics`` (and the label distribution) under ``out_dir/tables``."""
    out = Path(out_dir)
    files = _write_table(out, "models", model_rows(metrics), MODEL_COLUMNS)
    files += _write_table(out, "vs_baselines", baseline_rows(metrics), BASELINE_COLUMNS)
    for name in BREAKDOWN_TABLES:
        files += _write_table(out, name, breakdown_rows(metrics, name), BREAKDOWN_COLUMNS)
    eps_long = eps_rows(metrics)
    files += _write_table(out, "eps_accuracy", eps_long, ("series", "eps", "eps_db", "accuracy"), md=False)
    wide = [{"model": run, **{k: m["eps_accuracy"][k] for k in metrics["eps_keys"]}}
            for run, m in metrics["models"].items()]
    if metrics["label_noise"].get("measured"):
        wide += [{"model": f"label noise ceiling ({kind})", **metrics["label_noise"][kind]}
                 for kind in ("perfect", "resimulation")]
    heads = ["model"] + [f"{e * DB_NORM:.3g} dB" for e in metrics["eps_grid"]]
    files.append("tables/eps_accuracy.md")
    atomic_write_bytes(out / files[-1], to_markdown(wide, ["model", *metrics["eps_keys"]], heads).encode())
    rows = model_rows(metrics)
    parts = []
    for title, runs in ablation_groups({r: m["network"] for r, m in metrics["models"].items()}).items():
        parts.append(f"**{title}**\n\n" + to_markdown([r for r in rows if r["model"] in runs], MODEL_COLUMNS))
    files.append("tables/ablations.md")
    atomic_write_bytes(out / files[-1], ("\n".join(parts) if parts else "not run (fewer than two "
                                         "models of any ablation group)\n").encode())
    lab_rows = [{"series": k, **v} for k, v in labels.items()]
    files += _write_table(out, "labels", lab_rows, ("series", *LABEL_KEYS))
    return files


def measured_label_noise(labels_dir: str | Path, split: str) -> dict | None:
    """The measured noise of ``split``'s labels (``labels/summary.json``: the fidelity of the split's
    labels and its noise check), or None when the rir stage did not measure it."""
    path = Path(labels_dir) / "summary.json"
    if not path.is_file():
        return None
    summary = json.loads(path.read_text())
    fid = summary.get("splits", {}).get(split, {}).get("fidelity")
    return summary.get("noise", {}).get(fid) if fid else None


def finish_evaluate(cfg: EvaluateParams, results: list[dict], labels_dir: str | Path, poses_dir: str | Path,
                    out_dir: str | Path, maps: dict | None = None, rir_dir: str | Path | None = None,
                    recordings_dir: str | Path | None = None, maps_dir: str | Path | None = None,
                    scenes_dir: str | Path | None = None) -> dict:
    """Metrics, tables, figures and predictions of the finished units into ``out_dir``.

    Parameters
    ----------
    cfg : the ``evaluate`` block
    results : :func:`predict_run` results, in plan order
    labels_dir, poses_dir : the ``labels`` and ``poses`` stage folders
    out_dir : the (staging) output folder
    maps : :func:`anavi.evaluation.map_metrics.maps_metrics` of the acoustic maps (their pictures already in ``out_dir/maps``), or None
    rir_dir, recordings_dir : the ``rir`` and ``recordings`` folders for the listener's dB(A)
        (:func:`anavi.stages.listener.evaluate_listener`); None skips it
    maps_dir, scenes_dir : the ``maps`` and ``scenes`` folders for its dB(A) maps (None: none)

    Returns
    -------
    The full metrics (the content of ``evaluation.json``).
    """
    out = Path(out_dir)
    t0 = time.perf_counter()
    samples, labels, _ = read_samples(labels_dir, poses_dir, cfg.split)
    preds = {r["model"]: _align(samples, r) for r in results}
    networks = {r["model"]: r["network"] for r in results}
    metrics = evaluate_models(samples, preds, networks, cfg.eps_grid, cfg.distance_bins_m, cfg.baselines,
                              measured_label_noise(labels_dir, cfg.split), cfg.bootstrap, cfg.seed, mc_tol=cfg.mc_tol)
    val_mae = {r["model"]: r.get("val_mae_db") for r in results}
    metrics["val_mae_db"] = jsonable(val_mae)
    if cfg.primary or cfg.reference_candidates:
        metrics["claims"] = jsonable(vision_claims(
            samples.sample_id, samples.scene_id, samples.true_db, preds, samples.line_of_sight, cfg.primary,
            cfg.reference_candidates, val_mae, cfg.seed, cfg.alpha, cfg.mc_tol,
            cfg.bootstrap))
    metrics["seeds"] = jsonable({r["model"]: seed_spread(samples.true_db, {s: _align_values(samples, r, v)
                                                                               for s, v in r["seed_pred_db"].items()})
                                   for r in results if len(r.get("seed_pred_db") or {}) > 1})
    metrics["seam_jump_db"] = jsonable({r["model"]: r.get("seam_jump_db") for r in results})
    metrics["geometry_recovered"] = jsonable(geometry_recovered(metrics))
    dists = label_distributions(labels_dir)
    metrics["labels"] = label_distribution_summary(dists)
    metrics["split"] = cfg.split
    if maps is not None:
        metrics["maps"] = maps
    listener, listener_files = evaluate_listener(cfg, results, labels, rir_dir, recordings_dir, out, maps_dir,
                                                 poses_dir, scenes_dir)
    if listener is not None:
        metrics["listener"] = listener
    atomic_write_bytes(out / EVALUATION_FILE, json.dumps(metrics, indent=1, allow_nan=False).encode())
    atomic_write_bytes(out / METRICS_FILE, json.dumps(compact_metrics(metrics), indent=1, allow_nan=False).encode())
    per_model = model_metrics(metrics)  # dvc metrics show: one file (row) per model, the same keys (columns)
    for run, row in per_model.items():
        atomic_write_bytes(out / METRICS_DIR / f"{run}.json", json.dumps(row, indent=1, allow_nan=False).encode())
    files = [METRICS_FILE, *(f"{METRICS_DIR}/{run}.json" for run in per_model), EVALUATION_FILE,
             *write_tables(metrics, metrics["labels"], out), *listener_files]
    if maps is not None:
        files += _write_table(out, "maps", maps["maps"], MAP_COLUMNS)
        files += sorted(f"maps/{p.name}" for p in (out / "maps").glob("*.png"))

    (out / "plots").mkdir(parents=True, exist_ok=True)
    (out / "maps").mkdir(parents=True, exist_ok=True)  # a DVC output of its own: present (maybe empty) every run
    titles = {r: f"{r} (MAE {fmt(m['mae_db'], 'mae_db')} dB)" for r, m in metrics["models"].items()}
    figs = {
        "distance_vs_db": distance_vs_db_png(samples.distance_m, samples.true_db, preds, titles),
        "eps_accuracy": eps_curves_png(metrics),
        "ablations": ablations_png(metrics, ablation_groups(networks)),
        "label_histogram": label_histogram_png({k: v for k, v in dists.items() if k != "all"}),
    }
    for name, png in figs.items():
        if png is not None:
            files.append(f"plots/{name}.png")
            atomic_write_bytes(out / files[-1], png)
    csvs = {
        "distance_vs_db": (distance_rows(list(samples.sample_id), samples.distance_m, samples.true_db, preds),
                           ("series", "sample_id", "distance_m", "db")),
        "eps_accuracy": (eps_rows(metrics), ("series", "eps", "eps_db", "accuracy")),
        "label_histogram": (histogram_rows({k: v for k, v in dists.items() if k != "all"}),
                            ("series", "db", "count", "density")),
    }
    for name, (rows, cols) in csvs.items():
        files.append(f"plots/{name}.csv")
        atomic_write_bytes(out / files[-1], to_csv(rows, cols))

    n = len(samples)
    table = pa.table({
        "sample_id": np.tile(samples.sample_id, len(preds)).tolist(),
        "scene_id": np.tile(samples.scene_id, len(preds)).tolist(),
        "split": [cfg.split] * (n * len(preds)),
        "pose_id": np.tile(samples.pose_id, len(preds)).tolist(),
        "model": [r for r in preds for _ in range(n)],
        "network": [networks[r] for r in preds for _ in range(n)],
        "distance_m": np.tile(samples.distance_m, len(preds)),
        "direction_deg": np.tile(samples.direction_deg, len(preds)),
        "line_of_sight": np.tile(samples.line_of_sight, len(preds)),
        "same_room": np.tile(samples.same_room, len(preds)),
        "true_db": np.tile(samples.true_db, len(preds)),
        "pred_db": np.concatenate([preds[r] for r in preds]) if preds else np.zeros(0),
        "error_db": np.concatenate([preds[r] - samples.true_db for r in preds]) if preds else np.zeros(0),
    })
    write_table(table, out / "predictions.parquet", PREDICTIONS, params=block_dict(cfg))
    files.append("predictions.parquet")
    secs = time.perf_counter() - t0
    summary = {"split": cfg.split, "n_samples": n, "models": list(preds), "networks": networks,
               "specs": {r["model"]: r["spec"] for r in results}, "files": files}
    atomic_write_bytes(out / "summary.json", json.dumps(summary, indent=1).encode())
    best = min(preds, key=lambda r: metrics["models"][r]["mae_db"] or math.inf) if preds else None
    log.info("evaluate: %d models on %d %s samples; best MAE %s (%s dB); wrote %d files in %.1f s", len(preds), n,
             cfg.split, best, fmt(metrics["models"][best]["mae_db"], "mae_db") if best else "n/a", len(files), secs)
    return metrics


# ------------------------------------------------------------------------------------------ acoustic maps
MAP_COLUMNS = ("map_id", "scene_id", "kind", "model", "network", "spacing_m", "n_cells", "mae_db", "rmse_db",
               "bias_db", "loud_cells_true", "loud_cells_pred", "loud_cells_both", "loud_precision", "loud_recall")


def plan_map_scenes(cfg: EvaluateParams, units: list[tuple[str, str]], maps_dir: str | Path) -> list[str]:
    """Scene ids of the simulator maps in ``maps_dir`` (index order), after checking that every
    ``cfg.map_models`` run is among the evaluated ``units``.

    Raises
    ------
    KeyError
        A map model that is not evaluated (names it and the evaluated runs).
    anavi.maps.MapError
        A missing or unreadable maps index.
    """
    from anavi.maps.index import load_index

    runs = [r for r, _ in units]
    for run in cfg.map_models:
        if run not in runs:
            raise KeyError(f"evaluate.map_models: {run!r} is not an evaluated model (evaluated: {', '.join(runs)})")
    return list(dict.fromkeys(e["scene_id"] for e in load_index(maps_dir).get("maps", [])))


def map_scene(scene_id: str, cfg: EvaluateParams, checkpoints: dict[str, str], maps_dir: str | Path,
              poses_dir: str | Path, scenes_dir: str | Path | None, out_dir: str | Path) -> list[dict[str, Any]]:
    """One unit: the maps of ``cfg.map_models`` on every simulator map of one scene, their error maps and
    pictures (``maps/<map_id>.png``: simulator and models with cells >= ``cfg.mark_db`` outlined, and
    model - simulator below).

    Returns
    -------
    one row (:data:`MAP_COLUMNS`) per (map, model): the scene's effective cell spacing (m, the ``maps`` index's
    ``spacing_m``: ``maps.spacing_m`` grown until at most ``maps.max_cells_per_scene`` cells remain); MAE / RMSE /
    bias (model - simulator) over the cells where both have a value, dB; cells at or above ``mark_db`` in the
    simulator's map, the model's and both, with the precision and recall of the model's loud cells
    (:func:`anavi.evaluation.map_metrics.map_errors`; NaN where undefined).
    """
    from anavi.maps.cells import load_grid
    from anavi.maps.index import load_index, load_maps
    from anavi.maps.levelmap import difference
    from anavi.maps.model_maps import model_map
    from anavi.maps.pictures import map_png
    from anavi.models.predict import load_checkpoint

    t0 = time.perf_counter()
    grid = load_grid(poses_dir, scene_id)
    mesh = scene_mesh(scenes_dir, scene_id)
    models = {run: load_checkpoint(checkpoints[run]) for run in cfg.map_models}
    rows = []
    out = Path(out_dir)
    spacing = next((e.get("spacing_m") for e in load_index(maps_dir).get("scenes", []) if e.get("scene_id") == scene_id),
                   None)
    for sim in load_maps(maps_dir, scene_id=scene_id):
        predicted = [model_map(model, spec, maps_dir, sim, name=run) for run, (model, spec) in models.items()]
        for run, pm in zip(models, predicted):
            errors = map_errors(sim.max_db, difference(pm, sim).max_db, pm.max_db, cfg.mark_db)
            rows.append({"map_id": sim.map_id, "scene_id": scene_id, "kind": sim.kind, "model": run,
                         "network": models[run][1].name, "spacing_m": spacing, **errors})
        titles = ["simulator", *models]
        png = map_png(grid, [sim, *predicted], titles, reference=sim, mesh=mesh, mark_db=cfg.mark_db,
                      suptitle=f"{sim.map_id}: {sim.kind.replace('_', ' ')} map, scene {scene_id}")
        atomic_write_bytes(out / "maps" / f"{sim.map_id or scene_id + '-' + sim.kind}.png", png)
    log.info("evaluate maps %s: %d maps x %d models in %.1f s", scene_id, len(rows) // max(len(models), 1),
             len(models), time.perf_counter() - t0)
    return rows
