"""Glue of the ``train`` stage: one model of ``params.yaml`` ``train.models`` -> ``data/train/<key>/``.

``train_run`` reads the train and val splits of the ``labels`` and ``views`` stage outputs, trains the
model with :func:`anavi.models.train.train_model` and writes, into ``data/train/<key>/``:

* ``best.pt`` -- state dict + model spec of the epoch with the lowest validation loss
  (``torch.load(weights_only=True)``; :func:`anavi.models.train.load_checkpoint`);
* ``metrics.csv`` -- one row per epoch (``dvc plots`` reads it);
* ``summary.json`` -- spec, data fingerprint, best epoch, validation MAE (what the data and the spec
  determine: timings, throughput and whether the run resumed go to the run record ``data/train/<key>.run.json``);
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
        stale = [p for p in out.iterdir() if p.name in RUN_FILES or p.name.startswith(".")]
        if stale:
            log.info("train: %s holds another run (other spec or data): starting afresh", out)
        for p in stale:
            shutil.rmtree(p) if p.is_dir() else p.unlink()
        atomic_write_bytes(marker, json.dumps(run, indent=2, sort_keys=True).encode())
    return same and (out / "last.pt").is_file()


def train_run(key: str, params: TrainParams, labels_dir: str | Path, views_dir: str | Path,
              out_dir: str | Path, device: str | None = None, progress: bool = True) -> dict:
    """Train model ``key`` of ``params.models`` on the train split, validating on the val split.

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
    The summary written to ``summary.json`` plus the facts of this run that are not written (``resumed``,
    ``train_samples_per_s``, ``seconds_data``, ``seconds_train``, ``epoch_seconds``).

    Raises
    ------
    KeyError
        ``key`` is not in ``params.models``.
    anavi.models.data.DataError, anavi.io.SchemaError
        Missing splits, missing views, bad labels, or shards of another schema version (names the file).
    """
    import torch

    from anavi.models.data import AnpDataset, load_split
    from anavi.models.nets import IMAGE_MODELS
    from anavi.models.train import deterministic_torch, train_model

    deterministic_torch()  # fixed CPU threads, deterministic kernels: the same data give the same checkpoint
    spec: ModelSpec = params.spec(key)
    out = Path(out_dir)
    visual = spec.name in IMAGE_MODELS
    t0 = time.perf_counter()
    labels_tr, views_tr = load_split(labels_dir, views_dir if visual else None, "train")
    labels_va, views_va = load_split(labels_dir, views_dir if visual else None, "val")
    train_ds = AnpDataset(labels_tr, views_tr, spec)
    val_ds = AnpDataset(labels_va, views_va, spec)
    t_data = time.perf_counter() - t0
    fingerprint = data_fingerprint(labels_dir, *([views_dir] if visual else []))
    run = {"key": key, "spec": spec.model_dump(), "data": fingerprint}
    resumable = _prepare_run_dir(out, run)
    log.info("train %s (%s): %d train / %d val samples, %d / %d images, data %s%s", key, spec.name,
             len(train_ds), len(val_ds), train_ds.n_images, val_ds.n_images, fingerprint,
             ", resuming from last.pt" if resumable else "")
    t1 = time.perf_counter()
    result = train_model(spec, train_ds, val_ds, out, device=device, progress=progress)
    seconds = time.perf_counter() - t1
    (out / "last.pt").unlink(missing_ok=True)  # finished: only best.pt is kept
    dev = device or ("cuda" if torch.cuda.is_available() else "cpu")
    summary = {
        "key": key, "model": spec.name, "spec": spec.model_dump(), "data_fingerprint": fingerprint,
        "n_train": len(train_ds), "n_val": len(val_ds), "n_train_images": train_ds.n_images,
        "n_val_images": val_ds.n_images, "device": str(dev), "torch": torch.__version__,
        "best_epoch": result["best_epoch"], "best_val_loss": result["best_val_loss"],
        "best_val_mae_db": result["best_val_mae_db"], "last_epoch": result["last_epoch"],
    }
    atomic_write_bytes(out / "summary.json", json.dumps(summary, indent=2, allow_nan=True).encode())
    log.info("train %s: best epoch %d, val MAE %.2f dB, %.1f s", key, result["best_epoch"],
             result["best_val_mae_db"], seconds)
    run_facts = {"resumed": resumable, "epochs_run": result["epochs_run"],
                 "train_samples_per_s": result["train_samples_per_s"], "seconds_data": round(t_data, 3),
                 "seconds_train": round(seconds, 3), "epoch_seconds": result["epoch_seconds"]}
    return {**summary, **run_facts}
