"""Training loop of the ANP models and baselines (checkpoints and the module of a spec:
:mod:`anavi.models.checkpoint`; batches, losses and outputs in dB: :mod:`anavi.models.batches`; inference:
:mod:`anavi.models.predict`).

* :func:`train_model` -- Huber (regression) or cross-entropy (``pano_ceM``) training with AdamW and a
  StepLR stepped once per epoch, seeded, early stopping on the validation loss, best checkpoint
  ``best.pt`` and resumable ``last.pt``, per-epoch ``metrics.csv``.  Frozen-encoder models train the
  head on encoder features computed once per stored image.
* :func:`deterministic_torch` -- fixed CPU threads and deterministic kernels.
  Checkpoints store the training samples' distance and direction range
  (:class:`anavi.models.inputs.TrainRange`), which :mod:`anavi.models.predict` checks queries against.
"""

from __future__ import annotations

import csv
import math
import os
import time
from pathlib import Path

import numpy as np
import torch
from torch import nn
from torch.utils.data import DataLoader
from tqdm.auto import tqdm

from anavi.config import ModelSpec
from anavi.io import write_error
from anavi.models.batches import (
    FeatureBatches,
    batch_loss,
    cached_features,
    collate,
    evaluate,
    forward,
    pick_device,
)
from anavi.models.checkpoint import CheckpointError, build_model, read_checkpoint, write_checkpoint
from anavi.models.data import AnpDataset
from anavi.models.gains import fit_gain_head
from anavi.models.inputs import TrainRange
from anavi.models.nets import CLOSED_FORM_MODELS, AnpNet, LookNet, n_bins

__all__ = ["TORCH_THREADS", "deterministic_torch", "train_model"]

#: Columns of ``metrics.csv``: what the data and the spec determine (epoch timings go to the run record).
METRICS_FIELDS = ("epoch", "train_loss", "val_loss", "val_mae_db", "lr")
#: Intra-op threads of torch on the CPU in the stages.  How a float reduction is split over threads changes its
#: last bits, so the count is fixed here instead of following the machine's cores or ``OMP_NUM_THREADS`` (which
#: Dask sets to 1 in its workers): the same data and spec give the same checkpoint bytes.
TORCH_THREADS = 2


def deterministic_torch(threads: int = TORCH_THREADS) -> None:
    """Make torch reproducible run to run: :data:`TORCH_THREADS` CPU threads, deterministic algorithms.

    On CUDA the deterministic algorithms need cuBLAS's fixed workspace (``CUBLAS_WORKSPACE_CONFIG``, set here
    unless given); operations without a deterministic CUDA kernel warn instead of failing.
    """
    os.environ.setdefault("CUBLAS_WORKSPACE_CONFIG", ":4096:8")
    torch.set_num_threads(threads)
    torch.use_deterministic_algorithms(True, warn_only=torch.cuda.is_available())


def _gain_head(model: nn.Module, spec: ModelSpec, train_data, val_data, train_ds: AnpDataset, val_ds: AnpDataset,
               device) -> dict:
    """``{"gain_head": state}`` of the model's gain head fitted on the training labels' octave gains
    (:mod:`anavi.models.gains`), or ``{}`` for a model without one or labels without gains."""
    head = fit_gain_head(model, spec.name, train_data, val_data, train_ds.gains, val_ds.gains, train_ds.gain_keys,
                         device)
    return {} if head is None else {"gain_head": head.state()}


def _append_metrics(path: Path, row: dict) -> None:
    new = not path.exists()
    try:
        with path.open("a", newline="") as fh:
            w = csv.DictWriter(fh, fieldnames=METRICS_FIELDS)
            if new:
                w.writeheader()
            w.writerow({k: row[k] for k in METRICS_FIELDS})
    except OSError as err:
        raise write_error(path, err) from None


def _seed(seed: int) -> None:
    torch.manual_seed(seed)
    np.random.seed(seed % 2**32)


def train_model(spec: ModelSpec, train_ds: AnpDataset, val_ds: AnpDataset, out_dir: str | Path,
                device: str | torch.device | None = None, progress: bool = True) -> dict:
    """Train (or fit) one model and write ``best.pt``, ``last.pt`` and ``metrics.csv`` to ``out_dir``.

    Parameters
    ----------
    spec : the model
    train_ds, val_ds : datasets built with the same spec
    out_dir : output folder; a ``last.pt`` of the same spec there resumes training after its epoch
    device : torch device; None picks CUDA when available, else CPU
    progress : show a tqdm bar over epochs

    Returns
    -------
    dict with ``best_epoch``, ``best_val_loss``, ``epochs_run`` (this call), ``last_epoch``,
    ``best_val_mae_db``, ``train_samples_per_s``, ``epoch_seconds`` (this call's epochs, s), ``checkpoint``
    (path of best.pt), ``metrics`` (path), ``train_range`` (:meth:`TrainRange.to_dict` of the training
    samples, also stored in the checkpoints; None for the heuristic, which is not fitted).
    """
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    dev = pick_device(device)
    _seed(spec.seed)
    m = n_bins(spec.name)
    metrics = out / "metrics.csv"
    best_path, last_path = out / "best.pt", out / "last.pt"
    model = build_model(spec).to(dev)
    train_range = None if spec.name == "heuristic" else TrainRange.of(train_ds.direction_deg, train_ds.distance_m)
    base = {"spec": spec.model_dump(), **({"train_range": train_range.to_dict()} if train_range else {})}
    ranged = {"train_range": train_range.to_dict() if train_range else None}

    if spec.name in CLOSED_FORM_MODELS:  # closed form: no epochs
        t0 = time.perf_counter()
        if spec.name in ("dislinreg", "distance_law"):
            model.fit(train_ds.dirdis.to(dev), train_ds.y.to(dev))
        if spec.name == "oracle_geometry":
            if not torch.isfinite(train_ds.geo).all():
                raise ValueError("oracle_geometry: the labels have no line_of_sight/same_room/geodesic_m columns")
            model.fit(train_ds.dirdis.to(dev), train_ds.geo.to(dev), train_ds.y.to(dev))
        val_loss, pred = evaluate(model, val_ds, m, spec.huber_delta, dev)
        mae = float(np.mean(np.abs(pred - val_ds.max_db))) if len(pred) else float("nan")
        head = _gain_head(model, spec, train_ds, val_ds, train_ds, val_ds, dev)
        secs = time.perf_counter() - t0
        write_checkpoint({**base, "state_dict": model.state_dict(), "epoch": 0, "val_loss": val_loss, **head}, best_path)
        metrics.unlink(missing_ok=True)
        _append_metrics(metrics, {"epoch": 0, "train_loss": float("nan"), "val_loss": val_loss, "val_mae_db": mae,
                                  "lr": 0.0})
        return {"best_epoch": 0, "best_val_loss": val_loss, "best_val_mae_db": mae, "epochs_run": 0, "last_epoch": 0,
                "train_samples_per_s": float("nan"), "epoch_seconds": [round(secs, 3)],
                "checkpoint": str(best_path), "metrics": str(metrics), **ranged}

    if len(train_ds) < 2:
        raise ValueError(f"train_model {spec.name}: needs at least 2 training samples, got {len(train_ds)}")
    params = [p for p in model.parameters() if p.requires_grad]
    opt = torch.optim.AdamW(params, lr=spec.lr, weight_decay=spec.weight_decay)
    sched = torch.optim.lr_scheduler.StepLR(opt, step_size=spec.lr_step_epochs, gamma=spec.lr_gamma)
    frozen = isinstance(model, (AnpNet, LookNet)) and model.frozen

    def trainable_state() -> dict:
        """The state that training changes (a frozen encoder is rebuilt from the spec: its weights file or
        its seeded initialisation), copied."""
        return {k: v.detach().clone() for k, v in model.state_dict().items()
                if not (frozen and k.startswith("encoder."))}

    start, best_loss, best_epoch, bad, best_state = 0, math.inf, -1, 0, None
    if last_path.exists():
        ck = read_checkpoint(last_path)
        if ck.get("spec") != spec.model_dump():
            raise CheckpointError(f"{last_path}: written for another spec; remove it or use another out_dir")
        model.load_state_dict(ck["state_dict"], strict=not frozen)
        opt.load_state_dict(ck["optimizer"])
        sched.load_state_dict(ck["scheduler"])
        start, best_loss, best_epoch, bad = ck["epoch"] + 1, ck["best_val_loss"], ck["best_epoch"], ck["bad_epochs"]
        best_state = ck.get("best_state")
    else:
        metrics.unlink(missing_ok=True)
        if isinstance(model, LookNet):  # a correction to the distance law fitted on the training labels
            model.fit_base(train_ds.dirdis, train_ds.y)
        elif not m:  # start regression outputs at the training mean of y (else Huber's linear region crawls)
            final = model.out if isinstance(model, AnpNet) else model.net[-1]
            with torch.no_grad():
                final.bias[0].fill_(float(train_ds.y.mean()))

    train_data, val_data = train_ds, val_ds
    if frozen:  # features once per stored image
        train_data = FeatureBatches(train_ds, cached_features(model, train_ds, dev))
        val_data = FeatureBatches(val_ds, cached_features(model, val_ds, dev))
    drop_last = len(train_ds) % spec.batch_size == 1  # BatchNorm cannot train on a batch of one


    epochs = range(start, spec.epochs)
    bar = tqdm(epochs, desc=f"train {spec.name}", disable=not progress, leave=False)
    n_seen, t_train, run, epoch_s = 0, 0.0, 0, []
    for epoch in bar:
        if bad >= spec.patience:
            break
        t0 = time.perf_counter()
        gen = torch.Generator().manual_seed(spec.seed + epoch)  # same order whether resumed or not
        loader = DataLoader(train_data, batch_size=spec.batch_size, shuffle=True, generator=gen,
                            collate_fn=collate, drop_last=drop_last)
        model.train()
        tot, n = 0.0, 0
        for batch in loader:
            opt.zero_grad(set_to_none=True)
            loss = batch_loss(forward(model, batch, dev), batch, m, spec.huber_delta, dev, spec.aux_weight)
            loss.backward()
            opt.step()
            k = len(batch["y"])
            tot += float(loss.detach()) * k
            n += k
        t_train += time.perf_counter() - t0
        n_seen += n
        lr = opt.param_groups[0]["lr"]
        sched.step()  # once per epoch
        val_loss, pred = evaluate(model, val_data, m, spec.huber_delta, dev)
        mae = float(np.mean(np.abs(pred - val_ds.max_db))) if len(pred) else float("nan")
        if val_loss < best_loss:
            best_loss, best_epoch, bad, best_state = val_loss, epoch, 0, trainable_state()
        else:
            bad += 1
        _append_metrics(metrics, {"epoch": epoch, "train_loss": tot / max(n, 1), "val_loss": val_loss,
                                  "val_mae_db": mae, "lr": lr})
        epoch_s.append(round(time.perf_counter() - t0, 3))
        write_checkpoint({**base, "state_dict": trainable_state(), "optimizer": opt.state_dict(),
               "scheduler": sched.state_dict(), "epoch": epoch, "val_loss": val_loss, "best_val_loss": best_loss,
               "best_epoch": best_epoch, "bad_epochs": bad, "best_state": best_state}, last_path)
        bar.set_postfix(train=f"{tot / max(n, 1):.4f}", val=f"{val_loss:.4f}", mae_db=f"{mae:.2f}")
        run += 1
    bar.close()
    if best_state is not None:  # the best epoch's model, whole (a frozen encoder included): best.pt
        model.load_state_dict(best_state, strict=not frozen)
        head = _gain_head(model, spec, train_data, val_data, train_ds, val_ds, dev)
        write_checkpoint({**base, "state_dict": model.state_dict(), "epoch": best_epoch, "val_loss": best_loss, **head},
              best_path)
    best_mae = float("nan")
    if best_path.exists():
        with metrics.open() as fh:
            rows = [r for r in csv.DictReader(fh) if int(r["epoch"]) == best_epoch]
        best_mae = float(rows[-1]["val_mae_db"]) if rows else best_mae
    return {"best_epoch": best_epoch, "best_val_loss": best_loss, "best_val_mae_db": best_mae, "epochs_run": run,
            "last_epoch": start + run - 1, "train_samples_per_s": n_seen / t_train if t_train > 0 else float("nan"),
            "epoch_seconds": epoch_s, "checkpoint": str(best_path), "metrics": str(metrics), **ranged}
