"""Gain heads: every model's prediction of the octave-band transfer gains re free field at 1 m.

The labels carry, per pair, the IR's gain in each octave band relative to the engine's free field at 1 m
(``gain_db_<fc>``, :mod:`anavi.acoustics.transfer`): what turns a recorded action's spectrum into the level at
the listener.  A gain head maps a model's own view of a pair to that (K,) vector with one ridge regression per
band, fitted in closed form on the training split after the model is trained (its weights are frozen then),
the ridge strength chosen on the validation split's mean absolute error:

==================  ======================================================================================
model               features of the gain head
==================  ======================================================================================
heuristic           none: the free-field law ``-20 log10 max(r, 0.1 m)`` in every band (not fitted)
dislinreg           ``r / 10``: a straight line in distance per band
distance_law        ``r / 10, log10 r``: the per-band distance law (the distance-only baseline of the gains)
dirdismlp           ``r / 10, log10 r, sin, cos`` of the bearing
oracle_geometry     its map-geometry design (line of sight, same room, detour, their slopes): a reference
look_*              the trained LookNet's 64 trunk features (what it reads along the bearing, the global
                    view, depth reach) and ``r / 10, log10 r``
==================  ======================================================================================

``pano*``/``ego`` have no gain head (their predictor mixes the image and the pair in one MLP).  The head is
stored in the model's ``best.pt`` (``gain_head``: :meth:`GainHead.state`) and read back by
:meth:`GainHead.from_state`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
import torch
from torch import nn

from anavi.models.baselines import MIN_DISTANCE_M, OracleGeometry
from anavi.models.bearing import bearing_sincos
from anavi.models.nets import LOOK_MODELS, LookNet

__all__ = ["GAIN_HEAD_MODELS", "RIDGE_GRID", "GainHead", "fit_gain_head", "gain_features", "predict_gains"]

#: models that get a gain head, and the kind of its features
GAIN_HEAD_MODELS: dict[str, str] = {"heuristic": "free_field", "dislinreg": "line", "distance_law": "distance_law",
                                    "dirdismlp": "bearing_distance", "oracle_geometry": "oracle",
                                    **{m: "look" for m in LOOK_MODELS}}
#: ridge strengths tried (on standardised features, times the number of training samples)
RIDGE_GRID = (1e-6, 1e-4, 1e-3, 1e-2, 3e-2, 0.1, 0.3, 1.0)


def _distance(dirdis: torch.Tensor) -> torch.Tensor:
    """(N, 2) [direction / 360, distance / 10] -> (N,) float64 distance, m, clipped to >= 0.1 m."""
    return torch.clamp(dirdis[:, 1].double() * 10.0, min=MIN_DISTANCE_M)


def gain_features(model: nn.Module, kind: str, batch: dict[str, Any], device: torch.device | str = "cpu"
                  ) -> torch.Tensor:
    """(N, F) float64 features of a batch for a gain head of ``kind`` (F = 0 for ``free_field``).

    ``batch``: as the training loops see it (``dirdis`` (N, 2); ``geo`` (N, 3) for the oracle; ``features``
    (cached encoder outputs) or ``image`` (N, C, H, W) for the look models).
    """
    dirdis = batch["dirdis"].to(device)
    r = _distance(dirdis)
    if kind == "free_field":
        return r.new_zeros((len(r), 0))
    if kind == "line":
        return (r / 10.0)[:, None]
    if kind == "distance_law":
        return torch.stack([r / 10.0, torch.log10(r)], dim=1)
    if kind == "bearing_distance":
        return torch.cat([torch.stack([r / 10.0, torch.log10(r)], dim=1),
                          bearing_sincos(dirdis[:, 0].double() * 360.0).double()], dim=1)
    if kind == "oracle":
        return OracleGeometry.features(dirdis, batch["geo"].to(device))[:, 1:]
    if kind == "look":
        if not isinstance(model, LookNet):
            raise TypeError(f"gain head 'look' needs a LookNet, got {type(model).__name__}")
        with torch.no_grad():
            feats = {k: v.to(device) for k, v in batch["features"].items()} if "features" in batch \
                else model.encode(batch["image"].to(device))
            z = model.embedding(feats, dirdis).double()
        return torch.cat([z, torch.stack([r / 10.0, torch.log10(r)], dim=1)], dim=1)
    raise ValueError(f"unknown gain head kind {kind!r}")


@dataclass
class GainHead:
    """Per-band ridge regression ``G = ((x - mean) / scale) @ weight + bias`` (dB), or the free-field law.

    Attributes
    ----------
    kind : feature kind (:data:`GAIN_HEAD_MODELS`)
    keys : (K,) labels columns predicted (``gain_db_<fc>``)
    weight : (F, K) float64; bias : (K,); mean, scale : (F,) feature standardisation
    ridge : the chosen ridge strength; val_mae_db : (K,) validation MAE per band, dB (NaN when not scored)
    """

    kind: str
    keys: tuple[str, ...]
    weight: np.ndarray
    bias: np.ndarray
    mean: np.ndarray
    scale: np.ndarray
    ridge: float
    val_mae_db: np.ndarray

    def predict_features(self, x: torch.Tensor, dirdis: torch.Tensor) -> np.ndarray:
        """(N, F) features (and the batch's ``dirdis``) -> (N, K) float64 gains, dB."""
        if self.kind == "free_field":
            r = _distance(dirdis).cpu().numpy()
            return np.repeat((-20.0 * np.log10(r))[:, None], len(self.keys), axis=1)
        z = (x.cpu().numpy() - self.mean) / self.scale
        return z @ self.weight + self.bias

    def state(self) -> dict:
        """What ``best.pt`` stores (tensors and plain values: loadable with ``weights_only=True``)."""
        return {"kind": self.kind, "keys": list(self.keys), "weight": torch.from_numpy(self.weight),
                "bias": torch.from_numpy(self.bias), "mean": torch.from_numpy(self.mean),
                "scale": torch.from_numpy(self.scale), "ridge": float(self.ridge),
                "val_mae_db": torch.from_numpy(self.val_mae_db)}

    @classmethod
    def from_state(cls, s: dict) -> GainHead:
        return cls(s["kind"], tuple(s["keys"]), s["weight"].double().numpy(), s["bias"].double().numpy(),
                   s["mean"].double().numpy(), s["scale"].double().numpy(), float(s["ridge"]),
                   s["val_mae_db"].double().numpy())


def _collect(model: nn.Module, kind: str, data, device, batch_size: int = 512) -> tuple[torch.Tensor, torch.Tensor]:
    xs, ds = [], []
    for i in range(0, len(data), batch_size):
        batch = data.__getitems__(list(range(i, min(i + batch_size, len(data)))))
        xs.append(gain_features(model, kind, batch, device).cpu())
        ds.append(batch["dirdis"])
    return torch.cat(xs), torch.cat(ds)


def _ridge(x: np.ndarray, y: np.ndarray, lam: float) -> tuple[np.ndarray, float]:
    """Ridge of one band: (weights (F,), intercept) on standardised x (N, F), y (N,)."""
    n, f = x.shape
    ym = float(y.mean())
    if f == 0:
        return np.zeros(0), ym
    a = x.T @ x + lam * n * np.eye(f)
    w = np.linalg.solve(a, x.T @ (y - ym))
    return w, ym


def fit_gain_head(model: nn.Module, name: str, train_data, val_data, train_gains: torch.Tensor,
                  val_gains: torch.Tensor, keys: tuple[str, ...], device: torch.device | str = "cpu"
                  ) -> GainHead | None:
    """Fit the gain head of a trained model (None for a model without one, or labels without gains).

    Parameters
    ----------
    model : the trained model (eval mode is set here)
    name : its network name (:data:`GAIN_HEAD_MODELS`)
    train_data, val_data : what the training loop iterates (datasets or cached-feature views, ``__getitems__``)
    train_gains, val_gains : (N, K) float gains of those samples, dB (NaN or inf: not used for that band)
    keys : (K,) the gains' labels columns

    Returns
    -------
    GainHead with the ridge strength of :data:`RIDGE_GRID` of lowest mean validation MAE over bands.
    """
    kind = GAIN_HEAD_MODELS.get(name)
    if kind is None or not keys or train_gains.shape[1] == 0:
        return None
    model.eval()
    xt, _ = _collect(model, kind, train_data, device)
    xv, dv = _collect(model, kind, val_data, device)
    gt, gv = train_gains.double().numpy(), val_gains.double().numpy()
    k = gt.shape[1]
    xt_n, xv_n = xt.numpy(), xv.numpy()
    mean = xt_n.mean(axis=0) if xt_n.shape[1] else np.zeros(0)
    scale = xt_n.std(axis=0) if xt_n.shape[1] else np.zeros(0)
    scale = np.where(scale > 1e-12, scale, 1.0)
    zt, zv = (xt_n - mean) / scale, (xv_n - mean) / scale

    def score(weight: np.ndarray, bias: np.ndarray) -> np.ndarray:
        pred = zv @ weight + bias if kind != "free_field" else None
        head = GainHead(kind, keys, weight, bias, mean, scale, 0.0, np.full(k, np.nan))
        pred = head.predict_features(xv, dv) if pred is None else pred
        err = np.abs(pred - gv)
        err[~np.isfinite(gv)] = np.nan
        with np.errstate(invalid="ignore"):
            return np.array([np.nanmean(err[:, b]) if np.isfinite(err[:, b]).any() else np.nan for b in range(k)])

    if kind == "free_field":
        w0, b0 = np.zeros((0, k)), np.zeros(k)
        return GainHead(kind, keys, w0, b0, mean, scale, 0.0, score(w0, b0))
    best = None
    for lam in RIDGE_GRID:
        weight, bias = np.zeros((zt.shape[1], k)), np.full(k, np.nan)
        for b in range(k):
            ok = np.isfinite(gt[:, b])
            if ok.sum() < 2:
                continue
            weight[:, b], bias[b] = _ridge(zt[ok], gt[ok, b], lam)
        mae = score(weight, bias)
        m = float(np.nanmean(mae)) if np.isfinite(mae).any() else math.inf
        if best is None or m < best[0] - 1e-12:
            best = (m, lam, weight, bias, mae)
    _, lam, weight, bias, mae = best
    return GainHead(kind, keys, weight, bias, mean, scale, float(lam), mae)


def predict_gains(model: nn.Module, head: GainHead, data, device: torch.device | str = "cpu",
                  batch_size: int = 512) -> np.ndarray:
    """(N, K) predicted gains (dB) of every sample of ``data`` (a dataset or a cached-feature view)."""
    model.eval()
    x, d = _collect(model, head.kind, data, device, batch_size)
    return head.predict_features(x, d)
