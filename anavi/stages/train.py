"""Glue of the ``train`` stage: one model of ``params.yaml`` ``train.models`` -> ``data/train/<key>/``.

``train_run`` reads the train and val splits of the ``labels`` and ``views`` stage outputs, trains the
model with :func:`anavi.models.train.train_model` and writes, into ``data/train/<key>/``:

* ``best.pt`` -- state dict + model spec of the epoch with the lowest validation loss
  (``torch.load(weights_only=True)``; :func:`anavi.models.predict.load_checkpoint`);
* ``metrics.csv`` -- one row per epoch (``dvc plots`` reads it);
* ``summary.json`` -- spec, data fingerprint, best epoch, validation MAE, every seed's result, and the
  training samples' distance and direction range (``train_range``, also in the checkpoint): what the data and
  the spec determine (timings, throughput and whether the run resumed go to the run record
  ``data/train/<key>.run.json``);
* ``last.pt`` while training runs (resumable); it is removed once the run has finished.

A run folder whose ``run.json`` names the same spec and the same training data resumes from its
``last.pt``; any other content is cleared first, so a changed model or dataset never mixes runs.
"""

from __future__ import annotations

import hashlib
import json
import logging
import shutil
import time
from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.compute as pc

from anavi.config import ModelSpec, TrainParams
from anavi.io import atomic_write_bytes, samples_dir

log = logging.getLogger("anavi")

RUN_FILES = ("best.pt", "last.pt", "metrics.csv", "summary.json", "run.json")


def data_fingerprint(*stage_dirs: str | Path) -> str:
    """SHA-256 (16 hex chars) of every Parquet shard under the ``samples`` folders of ``stage_dirs``.

    Paths are taken relative to each stage folder, so the same data in another clone has the same print.
    """
    h = hashlib.sha256()
    for d in stage_dirs:
        root = samples_dir(d)
        for f in sorted(root.rglob("*.parquet")):
            h.update(str(f.relative_to(root)).encode())
            h.update(hashlib.sha256(f.read_bytes()).digest())
    return h.hexdigest()[:16]


def _prepare_run_dir(out: Path, run: dict) -> bool:
    """Make ``out`` hold only files of ``run``; True when a ``last.pt`` of the same run can be resumed."""
    out.mkdir(parents=True, exist_ok=True)
    marker = out / "run.json"
    same = False
    if marker.is_file():
        try:
            same = json.loads(marker.read_text()) == run
        except ValueError:
            same = False
    if not same:
        stale = [p for p in out.iterdir() if p.name in RUN_FILES or p.name.startswith((".", "seed-"))]
        if stale:
            log.info("train: %s holds another run (other spec or data): starting afresh", out)
        for p in stale:
            shutil.rmtree(p) if p.is_dir() else p.unlink()
        atomic_write_bytes(marker, json.dumps(run, indent=2, sort_keys=True).encode())
    return same and any(out.glob("seed-*/last.pt"))


def train_scenes(labels_tr, spec: ModelSpec):
    """The training rows of ``spec``: all of them, or ``train_fraction`` of the train scenes (at least one),
    chosen with ``spec.seed`` (the data-size ablation)."""
    if spec.train_fraction >= 1.0:
        return labels_tr
    scenes = sorted(set(labels_tr.column("scene_id").to_pylist()))
    k = max(1, round(spec.train_fraction * len(scenes)))
    rng = np.random.default_rng([spec.seed, 0x5CE7E5])
    keep = sorted(scenes[i] for i in rng.choice(len(scenes), k, replace=False))
    return labels_tr.filter(pc.is_in(labels_tr.column("scene_id"), value_set=pa.array(keep)))


def train_run(key: str, params: TrainParams, labels_dir: str | Path, views_dir: str | Path,
              out_dir: str | Path, device: str | None = None, progress: bool = True) -> dict:
    """Train model ``key`` of ``params.models`` on the train split, validating on the val split.

    Every seed of the spec (``seed``, ``seed + 1``, ... ``n_seeds``) trains into ``seed-<s>/`` (``best.pt``,
    ``metrics.csv``); the one with the lowest validation loss is the model: its checkpoint and metrics are
    copied to ``best.pt`` and ``metrics.csv`` of ``out_dir``.

    Parameters
    ----------
    key : run name in ``params.models`` (the output folder's name)
    params : the ``train`` block
    labels_dir, views_dir : the ``labels`` and ``views`` stage folders
    out_dir : ``data/train/<key>``
    device : ``cpu``, ``cuda`` or None (CUDA when available)
    progress : tqdm bars over epochs

    Returns
    -------
    The summary written to ``summary.json`` (``seeds``: each seed's best epoch and validation loss/MAE;
    ``chosen_seed``) plus the facts of this run that are not written (``resumed``, ``train_samples_per_s``,
    ``seconds_data``, ``seconds_train``, ``epoch_seconds``).

    Raises
    ------
    KeyError
        ``key`` is not in ``params.models``.
    anavi.models.data.DataError, anavi.io.SchemaError
        Missing splits, missing views, bad labels, or shards of another schema version (names the file).
    anavi.models.nets.WeightsError
        ``weights: sim`` without the pretrain stage's encoder, or one of another encoder or input.
    """
    import torch

    from anavi.models.checkpoint import build_model
    from anavi.models.data import AnpDataset, load_split
    from anavi.models.nets import IMAGE_MODELS
    from anavi.models.train import deterministic_torch, train_model

    deterministic_torch()  # fixed CPU threads, deterministic kernels: the same data give the same checkpoint
    spec: ModelSpec = params.spec(key)
    out = Path(out_dir)
    visual = spec.name in IMAGE_MODELS
    build_model(spec.for_seed(spec.seed))  # fail fast (missing pretrain output, wrong weights) before any work
    t0 = time.perf_counter()
    labels_tr, views_tr = load_split(labels_dir, views_dir if visual else None, "train")
    labels_tr = train_scenes(labels_tr, spec)
    labels_va, views_va = load_split(labels_dir, views_dir if visual else None, "val")
    train_ds = AnpDataset(labels_tr, views_tr, spec)
    val_ds = AnpDataset(labels_va, views_va, spec)
    t_data = time.perf_counter() - t0
    weights = [spec.weights_path or "data/pretrain/encoder.pt"] if spec.weights == "sim" else []
    fingerprint = data_fingerprint(labels_dir, *([views_dir] if visual else [])) + (
        "-" + _file_digest(weights[0]) if weights else "")
    run = {"key": key, "spec": spec.model_dump(), "data": fingerprint}
    resumable = _prepare_run_dir(out, run)
    log.info("train %s (%s): %d train / %d val samples, %d / %d images, %d seed(s), data %s%s", key, spec.name,
             len(train_ds), len(val_ds), train_ds.n_images, val_ds.n_images, spec.n_seeds, fingerprint,
             ", resuming" if resumable else "")
    t1 = time.perf_counter()
    seeds = {}
    for s in spec.seeds:
        result = train_model(spec.for_seed(s), train_ds, val_ds, out / f"seed-{s}", device=device, progress=progress)
        (out / f"seed-{s}" / "last.pt").unlink(missing_ok=True)  # finished: only best.pt is kept
        seeds[s] = result
    seconds = time.perf_counter() - t1
    chosen = min(seeds, key=lambda s: (seeds[s]["best_val_loss"], s))
    result = seeds[chosen]
    for name in ("best.pt", "metrics.csv"):
        shutil.copyfile(out / f"seed-{chosen}" / name, out / name)
    dev = device or ("cuda" if torch.cuda.is_available() else "cpu")
    summary = {
        "key": key, "model": spec.name, "spec": spec.model_dump(), "data_fingerprint": fingerprint,
        "n_train": len(train_ds), "n_val": len(val_ds), "n_train_images": train_ds.n_images,
        "n_val_images": val_ds.n_images, "n_train_scenes": len(set(labels_tr.column("scene_id").to_pylist())),
        "device": str(dev), "torch": torch.__version__,
        "chosen_seed": chosen, "best_epoch": result["best_epoch"],
        "best_val_loss": result["best_val_loss"], "best_val_mae_db": result["best_val_mae_db"],
        "last_epoch": result["last_epoch"],
        "seeds": {str(s): {k: r[k] for k in ("best_epoch", "best_val_loss", "best_val_mae_db", "last_epoch")}
                  for s, r in seeds.items()},
        "train_range": result["train_range"],
    }
    atomic_write_bytes(out / "summary.json", json.dumps(summary, indent=2, allow_nan=True).encode())
    log.info("train %s: seed %d chosen of %s, best epoch %d, val MAE %.2f dB, %.1f s", key, chosen,
             list(seeds), result["best_epoch"], result["best_val_mae_db"], seconds)
    run_facts = {"resumed": resumable, "epochs_run": {str(s): r["epochs_run"] for s, r in seeds.items()},
                 "train_samples_per_s": result["train_samples_per_s"], "seconds_data": round(t_data, 3),
                 "seconds_train": round(seconds, 3),
                 "epoch_seconds": {str(s): r["epoch_seconds"] for s, r in seeds.items()}}
    return {**summary, **run_facts}


def _file_digest(path: str | Path) -> str:
    p = Path(path)
    return hashlib.sha256(p.read_bytes()).hexdigest()[:16] if p.is_file() else "missing"


def seed_checkpoints(run_dir: str | Path) -> list[Path]:
    """Every seed's ``best.pt`` of a train run folder, in seed order (the run's own ``best.pt`` when the
    folder has no ``seed-*`` runs, as written before seeds existed)."""
    run_dir = Path(run_dir)
    seeds = sorted((p for p in run_dir.glob("seed-*/best.pt")), key=lambda p: int(p.parent.name.split("-", 1)[1]))
    return seeds or ([run_dir / "best.pt"] if (run_dir / "best.pt").is_file() else [])
