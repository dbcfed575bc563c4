"""Batches of a dataset through a model, shared by training (:mod:`anavi.models.train`) and inference
(:mod:`anavi.models.predict`).

* :func:`pick_device` -- the torch device of a ``device`` argument (None: CUDA when available, else CPU).
* :class:`FeatureBatches` -- batches of cached encoder features, for frozen-encoder models.
* :func:`forward` -- a model's outputs on one batch; :func:`batch_loss` -- its training loss.
* :func:`outputs_to_db` -- model outputs to dB; :func:`evaluate` -- mean loss and predicted dB over a dataset.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np
import torch
import torch.nn.functional as F
from torch import nn

from anavi.models.baselines import OracleGeometry
from anavi.models.bins import DB_RANGE, bin_centroid
from anavi.models.features import dataset_features

if TYPE_CHECKING:
    from anavi.models.data import AnpDataset

__all__ = ["FeatureBatches", "batch_loss", "cached_features", "collate", "evaluate", "forward", "outputs_to_db",
           "pick_device", "to_device"]


def pick_device(device: str | torch.device | None) -> torch.device:
    """The torch device of ``device``; None picks CUDA when available, else CPU."""
    if device is None:
        return torch.device("cuda" if torch.cuda.is_available() else "cpu")
    return torch.device(device)


class FeatureBatches:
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


def collate(batch: Any) -> Any:
    """The batch as :meth:`FeatureBatches.__getitems__` or the dataset made it (DataLoader's ``collate_fn``)."""
    return batch


def cached_features(model: nn.Module, ds: AnpDataset, device: torch.device) -> Any:
    """A frozen encoder's features of every stored image (shared across models: anavi.models.features)."""
    return dataset_features(model, ds, device)


def to_device(x: Any, device: torch.device) -> Any:
    """A tensor, or a dict of them, on ``device``."""
    return {k: v.to(device) for k, v in x.items()} if isinstance(x, dict) else x.to(device)


def forward(model: nn.Module, batch: dict[str, Any], device: torch.device) -> torch.Tensor:
    """The model's outputs on one batch: (N, k) (cached features, an image, or distance and direction only)."""
    dirdis = batch["dirdis"].to(device)
    if isinstance(model, OracleGeometry):
        return model(dirdis, batch["geo"].to(device))
    if "features" in batch:
        return model.head(to_device(batch["features"], device), dirdis)
    if "image" in batch:
        return model(dirdis, batch["image"].to(device))
    return model(dirdis)


def batch_loss(out: torch.Tensor, batch: dict[str, torch.Tensor], m: int, delta: float, device,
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


def evaluate(model: nn.Module, data, m: int, delta: float, device, batch_size: int = 256
             ) -> tuple[float, np.ndarray]:
    """(mean loss, predicted dB (N,)) over a dataset in eval mode."""
    model.eval()
    losses, preds, n = 0.0, [], 0
    with torch.no_grad():
        for i in range(0, len(data), batch_size):
            batch = data.__getitems__(list(range(i, min(i + batch_size, len(data)))))
            out = forward(model, batch, device)
            k = len(batch["y"])
            losses += float(batch_loss(out, batch, m, delta, device)) * k
            n += k
            preds.append(outputs_to_db(out, m))
    return losses / max(n, 1), np.concatenate(preds) if preds else np.zeros(0)
