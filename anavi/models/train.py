"""Training loop and checkpoints of the ANP models and baselines (inference: :mod:`anavi.models.predict`).

* :class:`ModelSpec` -- one model's configuration (name, weights, image size, optimiser, schedule).
* :func:`build_model` -- the ``nn.Module`` of a spec (baselines included).
* :func:`train_model` -- Huber (regression) or cross-entropy (``pano_ceM``) training with AdamW and a
  StepLR stepped once per epoch, seeded, early stopping on the validation loss, best checkpoint
  ``best.pt`` and resumable ``last.pt``, per-epoch ``metrics.csv``.  Frozen-encoder models train the
  head on encoder features computed once per stored image.
* :func:`outputs_to_db` -- model outputs to dB, shared by training's validation and inference.
  Checkpoints store the training samples' distance and direction range
  (:class:`anavi.models.inputs.TrainRange`), which :mod:`anavi.models.predict` checks queries against.
"""

from __future__ import annotations

import csv
import io
import math
import os
import time
from pathlib import Path
from typing import Any

import numpy as np
import torch
import torch.nn.functional as F
from torch import nn
from torch.utils.data import DataLoader
from tqdm.auto import tqdm

from anavi.config import ModelSpec
from anavi.io import atomic_write_bytes, write_error
from anavi.models.baselines import DirDisMlp, DisLinReg, DistanceLaw, Heuristic, OracleGeometry
from anavi.models.bins import DB_RANGE, bin_centroid
from anavi.models.data import AnpDataset
from anavi.models.features import dataset_features
from anavi.models.gains import fit_gain_head
from anavi.models.inputs import TrainRange
from anavi.models.nets import (
    CLOSED_FORM_MODELS,
    LOOK_MODELS,
    AnpNet,
    LookNet,
    image_channels,
    load_imagenet_weights,
    n_bins,
)

__all__ = [
    "IMAGENET_FILE", "TORCH_THREADS", "CheckpointError", "ModelSpec", "build_model", "default_imagenet_path",
    "deterministic_torch", "outputs_to_db", "train_model",
]

IMAGENET_FILE = "resnet18-f37072fd.pth"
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

class CheckpointError(ValueError):
    """A checkpoint that cannot be loaded: corrupt, or of another model."""


def default_imagenet_path() -> Path:
    """``torch.hub.get_dir()/checkpoints/resnet18-f37072fd.pth``: where torchvision caches the weights."""
    return Path(torch.hub.get_dir()) / "checkpoints" / IMAGENET_FILE


#: where ``weights: sim`` looks for the pretrain stage's encoder when ``weights_path`` is not set
DEFAULT_SIM_WEIGHTS = "data/pretrain/encoder.pt"


def _input_kind(name: str) -> str:
    return {1: "depth", 3: "rgb", 4: "rgbd"}[image_channels(name)]


def build_model(spec: ModelSpec, load_weights: bool = True) -> nn.Module:
    """The module of a spec.  With ``load_weights``, ``weights: imagenet`` loads the encoder from
    ``spec.weights_path`` or :func:`default_imagenet_path` (never downloaded) and ``weights: sim`` from the
    ``pretrain`` stage's checkpoint (``spec.weights_path`` or :data:`DEFAULT_SIM_WEIGHTS`).

    Raises
    ------
    FileNotFoundError
        When ImageNet weights are requested and the expected local file does not exist.
    anavi.models.nets.WeightsError
        ``weights: sim`` without a pretrain output, or a pretrain checkpoint of another encoder or input.
    """
    if spec.name == "heuristic":
        return Heuristic()
    if spec.name == "dislinreg":
        return DisLinReg()
    if spec.name == "distance_law":
        return DistanceLaw()
    if spec.name == "dirdismlp":
        return DirDisMlp()
    if spec.name == "oracle_geometry":
        return OracleGeometry()
    if spec.name in LOOK_MODELS:
        model = LookNet(spec.name, image_height=spec.image_height, frozen=spec.frozen, aux=spec.aux_weight > 0)
    else:
        model = AnpNet(spec.name, frozen=spec.frozen)
    if spec.weights == "sim" and load_weights:
        from anavi.models.pretrain import load_sim_weights

        size = (spec.image_height, spec.image_width) if spec.name != "ego" else None
        load_sim_weights(model.encoder, spec.weights_path or DEFAULT_SIM_WEIGHTS, _input_kind(spec.name), size)
    if spec.weights == "imagenet" and load_weights:
        path = Path(spec.weights_path) if spec.weights_path else default_imagenet_path()
        if not path.is_file():
            raise FileNotFoundError(f"model {spec.name}: ImageNet weights requested but {path} does not exist "
                                    f"(place torchvision's {IMAGENET_FILE} there or set weights_path)")
        load_imagenet_weights(model.encoder, path)
    return model


def _device(device: str | torch.device | None) -> torch.device:
    if device is None:
        return torch.device("cuda" if torch.cuda.is_available() else "cpu")
    return torch.device(device)


class _Features:
    """Batches of cached encoder features for head-only training of frozen-encoder models (a tensor per
    stored image, or LookNet's dict of them)."""

    def __init__(self, ds: AnpDataset, feats: torch.Tensor | dict[str, torch.Tensor]) -> None:
        self.ds, self.feats = ds, feats

    def __len__(self) -> int:
        return len(self.ds)

    def __getitems__(self, indices: list[int]) -> dict[str, Any]:
        idx = torch.as_tensor(indices, dtype=torch.int64)
        rows = self.ds.image_index[idx]
        feats = ({k: v[rows] for k, v in self.feats.items()} if isinstance(self.feats, dict) else self.feats[rows])
        return {"dirdis": self.ds.dirdis[idx], "y": self.ds.y[idx], "bin": self.ds.bins[idx],
                "geo": self.ds.geo[idx], "features": feats}

    def __getitem__(self, i: int) -> dict[str, torch.Tensor]:
        return {k: v[0] for k, v in self.__getitems__([int(i)]).items()}


def _collate(batch: Any) -> Any:
    return batch


def _cache_features(model: nn.Module, ds: AnpDataset, device: torch.device) -> Any:
    """A frozen encoder's features of every stored image (shared across models: anavi.models.features)."""
    return dataset_features(model, ds, device)


def _to(x: Any, device: torch.device) -> Any:
    return {k: v.to(device) for k, v in x.items()} if isinstance(x, dict) else x.to(device)


def _outputs(model: nn.Module, batch: dict[str, Any], device: torch.device) -> torch.Tensor:
    dirdis = batch["dirdis"].to(device)
    if isinstance(model, OracleGeometry):
        return model(dirdis, batch["geo"].to(device))
    if "features" in batch:
        return model.head(_to(batch["features"], device), dirdis)
    if "image" in batch:
        return model(dirdis, batch["image"].to(device))
    return model(dirdis)


def _loss(out: torch.Tensor, batch: dict[str, torch.Tensor], m: int, delta: float, device,
          aux_weight: float = 0.0) -> torch.Tensor:
    """Huber on y (regression, output column 0) or cross-entropy on the bin (``pano_ceM``); plus, with
    ``aux_weight`` and auxiliary outputs (columns 1-3), BCE on line of sight and same room and Huber on
    log10 geodesic distance, each weighted by ``aux_weight``."""
    if m:
        return F.cross_entropy(out, batch["bin"].to(device))
    loss = F.huber_loss(out[:, 0], batch["y"].to(device), delta=delta)
    if aux_weight > 0 and out.shape[1] == 4:
        geo = batch["geo"].to(device)
        aux = (F.binary_cross_entropy_with_logits(out[:, 1], geo[:, 0])
               + F.binary_cross_entropy_with_logits(out[:, 2], geo[:, 1])
               + F.huber_loss(out[:, 3], geo[:, 2], delta=0.5))
        loss = loss + aux_weight * aux
    return loss


def outputs_to_db(out: torch.Tensor, m: int) -> np.ndarray:
    """Model outputs (N, 1) regression or (N, m) logits -> (N,) float64 dB in [0, 128].

    Regression: ``128 * y_hat`` clamped; ``pano_ceM`` (``m`` > 0): the centroid of the argmax bin.
    """
    if m:
        return bin_centroid(out.argmax(dim=1).cpu().numpy(), m)
    return np.clip(out[:, 0].double().cpu().numpy() * DB_RANGE, 0.0, DB_RANGE)


def _evaluate(model: nn.Module, data, m: int, delta: float, device, batch_size: int = 256
              ) -> tuple[float, np.ndarray]:
    """(mean loss, predicted dB (N,)) over a dataset in eval mode."""
    model.eval()
    losses, preds, n = 0.0, [], 0
    with torch.no_grad():
        for i in range(0, len(data), batch_size):
            batch = data.__getitems__(list(range(i, min(i + batch_size, len(data)))))
            out = _outputs(model, batch, device)
            k = len(batch["y"])
            losses += float(_loss(out, batch, m, delta, device)) * k
            n += k
            preds.append(outputs_to_db(out, m))
    return losses / max(n, 1), np.concatenate(preds) if preds else np.zeros(0)


def _gain_head(model: nn.Module, spec: ModelSpec, train_data, val_data, train_ds: AnpDataset, val_ds: AnpDataset,
               device) -> dict:
    """``{"gain_head": state}`` of the model's gain head fitted on the training labels' octave gains
    (:mod:`anavi.models.gains`), or ``{}`` for a model without one or labels without gains."""
    head = fit_gain_head(model, spec.name, train_data, val_data, train_ds.gains, val_ds.gains, train_ds.gain_keys,
                         device)
    return {} if head is None else {"gain_head": head.state()}


def _save(obj: dict, path: Path) -> None:
    """``torch.save`` into memory, then an atomic write (a full disk is a ``WriteError`` naming ``path``)."""
    buf = io.BytesIO()
    torch.save(obj, buf)
    atomic_write_bytes(path, buf.getvalue())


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
    dev = _device(device)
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
        val_loss, pred = _evaluate(model, val_ds, m, spec.huber_delta, dev)
        mae = float(np.mean(np.abs(pred - val_ds.max_db))) if len(pred) else float("nan")
        head = _gain_head(model, spec, train_ds, val_ds, train_ds, val_ds, dev)
        secs = time.perf_counter() - t0
        _save({**base, "state_dict": model.state_dict(), "epoch": 0, "val_loss": val_loss, **head}, best_path)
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
        ck = _read(last_path)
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
        train_data = _Features(train_ds, _cache_features(model, train_ds, dev))
        val_data = _Features(val_ds, _cache_features(model, val_ds, dev))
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
                            collate_fn=_collate, drop_last=drop_last)
        model.train()
        tot, n = 0.0, 0
        for batch in loader:
            opt.zero_grad(set_to_none=True)
            loss = _loss(_outputs(model, batch, dev), batch, m, spec.huber_delta, dev, spec.aux_weight)
            loss.backward()
            opt.step()
            k = len(batch["y"])
            tot += float(loss.detach()) * k
            n += k
        t_train += time.perf_counter() - t0
        n_seen += n
        lr = opt.param_groups[0]["lr"]
        sched.step()  # once per epoch
        val_loss, pred = _evaluate(model, val_data, m, spec.huber_delta, dev)
        mae = float(np.mean(np.abs(pred - val_ds.max_db))) if len(pred) else float("nan")
        if val_loss < best_loss:
            best_loss, best_epoch, bad, best_state = val_loss, epoch, 0, trainable_state()
        else:
            bad += 1
        _append_metrics(metrics, {"epoch": epoch, "train_loss": tot / max(n, 1), "val_loss": val_loss,
                                  "val_mae_db": mae, "lr": lr})
        epoch_s.append(round(time.perf_counter() - t0, 3))
        _save({**base, "state_dict": trainable_state(), "optimizer": opt.state_dict(),
               "scheduler": sched.state_dict(), "epoch": epoch, "val_loss": val_loss, "best_val_loss": best_loss,
               "best_epoch": best_epoch, "bad_epochs": bad, "best_state": best_state}, last_path)
        bar.set_postfix(train=f"{tot / max(n, 1):.4f}", val=f"{val_loss:.4f}", mae_db=f"{mae:.2f}")
        run += 1
    bar.close()
    if best_state is not None:  # the best epoch's model, whole (a frozen encoder included): best.pt
        model.load_state_dict(best_state, strict=not frozen)
        head = _gain_head(model, spec, train_data, val_data, train_ds, val_ds, dev)
        _save({**base, "state_dict": model.state_dict(), "epoch": best_epoch, "val_loss": best_loss, **head},
              best_path)
    best_mae = float("nan")
    if best_path.exists():
        with metrics.open() as fh:
            rows = [r for r in csv.DictReader(fh) if int(r["epoch"]) == best_epoch]
        best_mae = float(rows[-1]["val_mae_db"]) if rows else best_mae
    return {"best_epoch": best_epoch, "best_val_loss": best_loss, "best_val_mae_db": best_mae, "epochs_run": run,
            "last_epoch": start + run - 1, "train_samples_per_s": n_seen / t_train if t_train > 0 else float("nan"),
            "epoch_seconds": epoch_s, "checkpoint": str(best_path), "metrics": str(metrics), **ranged}


def _read(path: Path) -> dict:
    try:
        ck = torch.load(path, map_location="cpu", weights_only=True)
    except FileNotFoundError:
        raise CheckpointError(f"{path}: no such checkpoint") from None
    except Exception as err:  # noqa: BLE001 -- torch raises many types on corrupt files
        raise CheckpointError(f"{path}: not a readable checkpoint ({type(err).__name__})") from None
    if not isinstance(ck, dict) or not {"state_dict", "spec", "epoch", "val_loss"} <= set(ck):
        raise CheckpointError(f"{path}: not an anavi checkpoint (needs state_dict, spec, epoch, val_loss)")
    return ck
