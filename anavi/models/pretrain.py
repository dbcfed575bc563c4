"""An image encoder that is not random without ImageNet: pretrained on our own renders.

The renderer gives every panorama free per-pixel targets: metric depth and the Matterport3D category of
the surface hit.  :class:`PretrainNet` is the models' ResNet-18 encoder (4 input channels: RGB-D) with a
small feature-pyramid decoder that predicts, at 1/8 of the input resolution,

* depth (m / 10, clipped at 10 m; no hit = 1) -- L1 loss;
* the mpcat40 category (42 classes; no hit = ``void``) -- cross-entropy, weighted by ``category_weight``.

Inputs go through **modality dropout**: each training panorama is shown as RGB only, depth only or RGB-D
(probabilities ``modality_dropout``), a missing modality being zeros.  So one checkpoint serves every
image model: an RGB model's conv1 takes the RGB filters, a depth model's the depth filter -- exactly what
the 4-channel encoder computes with the other channels at zero (:func:`load_sim_weights`) -- and RGB-only
panoramas must be turned into depth and categories, i.e. the encoder learns geometry from appearance.

:func:`pretrain` trains it on the train split's panoramas (seeded, deterministic on the CPU) and
returns the checkpoint and per-epoch metrics; the validation panoramas measure depth error and category
accuracy in RGB-only mode against the trivial predictors (the training mean depth, the most frequent
category).
"""

from __future__ import annotations

import math
import time
from pathlib import Path
from typing import Any

import numpy as np
import torch
import torch.nn.functional as F
from torch import nn
from tqdm.auto import tqdm

from anavi.models.nets import ImageEncoder, WeightsError, load_weights_file

__all__ = ["FORMAT", "INPUTS", "N_CATEGORIES", "PretrainNet", "load_sim_weights", "pretrain", "pretrain_targets",
           "read_checkpoint"]

FORMAT = "anavi-pretrain-1"
#: the inputs one checkpoint serves, and the conv1 input channels each takes from the RGB-D filters
INPUTS = {"rgb": (0, 1, 2), "depth": (3,), "rgbd": (0, 1, 2, 3)}
N_CATEGORIES = 42  # mpcat40 indices 0..41; no hit -> 0 (void)
STRIDE = 8


class PretrainNet(nn.Module):
    """ResNet-18 RGB-D encoder + decoder: ``forward(x (N, 4, H, W))`` -> (depth (N, 1, H/8, W/8) in [0, 1],
    category logits (N, 42, H/8, W/8)).  H and W must be multiples of 32."""

    def __init__(self) -> None:
        super().__init__()
        self.encoder = ImageEncoder(4)
        self.lat2 = nn.Conv2d(128, 64, 1)
        self.lat3 = nn.Conv2d(256, 64, 1)
        self.lat4 = nn.Conv2d(512, 64, 1)
        self.fuse = nn.Sequential(nn.Conv2d(64, 64, 3, padding=1), nn.BatchNorm2d(64), nn.GELU())
        self.depth = nn.Conv2d(64, 1, 1)
        self.category = nn.Conv2d(64, N_CATEGORIES, 1)

    def forward(self, x: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        n = self.encoder.net
        x = n.maxpool(n.relu(n.bn1(n.conv1(x))))
        c2 = n.layer2(n.layer1(x))
        c3 = n.layer3(c2)
        c4 = n.layer4(c3)
        size = tuple(c2.shape[-2:])
        f = self.fuse(self.lat2(c2) + _up(self.lat3(c3), size) + _up(self.lat4(c4), size))
        return torch.sigmoid(self.depth(f)), self.category(f)


def _up(t: torch.Tensor, size: tuple[int, int]) -> torch.Tensor:
    return F.interpolate(t, size=size, mode="bilinear", align_corners=False)


def pretrain_targets(depth: torch.Tensor, category: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
    """Targets at 1/8 resolution: mean normalised depth (N, 1, H/8, W/8) and the most frequent category
    (N, H/8, W/8) int64 of each 8 x 8 block (``category`` (N, H, W) int, -1 = no hit -> 0)."""
    d = F.avg_pool2d(depth.float(), STRIDE)
    c = category.long().clamp_min(0)
    onehot = F.one_hot(c, N_CATEGORIES).permute(0, 3, 1, 2).float()
    return d, F.avg_pool2d(onehot, STRIDE).argmax(dim=1)


def _mask(n: int, probs: dict[str, float], gen: torch.Generator) -> torch.Tensor:
    """(n, 4) 0/1 channel masks: each sample RGB-D, RGB only or depth only with ``probs``."""
    names = ("rgbd", "rgb", "depth")
    p = torch.tensor([probs[k] for k in names], dtype=torch.float64)
    pick = torch.multinomial(p / p.sum(), n, replacement=True, generator=gen)
    masks = torch.tensor([[1, 1, 1, 1], [1, 1, 1, 0], [0, 0, 0, 1]], dtype=torch.float32)
    return masks[pick]


def _epoch_metrics(net: PretrainNet, x: torch.Tensor, depth_t: torch.Tensor, cat_t: torch.Tensor,
                   mean_depth: float, top_category: int, batch: int = 64) -> dict[str, float]:
    """Validation in RGB-only mode: depth MAE (m) and category accuracy, and the trivial predictors'."""
    net.eval()
    err, hit, n = 0.0, 0.0, 0
    with torch.no_grad():
        for i in range(0, len(x), batch):
            xb = x[i:i + batch].clone()
            xb[:, 3] = 0.0
            d, c = net(xb)
            err += float((d - depth_t[i:i + batch]).abs().sum()) * 10.0
            hit += float((c.argmax(1) == cat_t[i:i + batch]).float().sum())
            n += depth_t[i:i + batch].numel()
    return {"val_depth_mae_m": err / max(n, 1), "val_category_acc": hit / max(n, 1),
            "val_depth_mae_m_trivial": float((depth_t - mean_depth).abs().mean()) * 10.0,
            "val_category_acc_trivial": float((cat_t == top_category).float().mean())}


def pretrain(train: tuple[torch.Tensor, torch.Tensor, torch.Tensor], val: tuple[torch.Tensor, torch.Tensor, torch.Tensor],
             cfg: Any, progress: bool = True, log=None) -> tuple[dict, list[dict]]:
    """Train :class:`PretrainNet` on panoramas.

    Parameters
    ----------
    train, val : (images (N, 4, H, W) float32 -- ImageNet-normalised RGB and depth m / 10 as the models
        see them --, depth targets (N, 1, H, W) in [0, 1], categories (N, H, W) int16, -1 = no hit)
    cfg : the ``pretrain`` params block (epochs, batch_size, lr, weight_decay, modality_dropout,
        category_weight, seed)
    progress : a tqdm bar over steps

    Returns
    -------
    (checkpoint dict -- format, encoder ``state_dict``, ``inputs``, ``image_size``, the config, final metrics --,
    per-epoch metric rows).
    """
    torch.manual_seed(cfg.seed)
    gen = torch.Generator().manual_seed(cfg.seed)
    x, depth, cat = train
    if len(x) < 2:
        raise ValueError(f"pretrain: needs at least 2 training panoramas, got {len(x)}")
    d_t, c_t = pretrain_targets(depth, cat)
    vd_t, vc_t = pretrain_targets(val[1], val[2])
    mean_depth = float(d_t.mean())
    top = int(torch.bincount(c_t.flatten(), minlength=N_CATEGORIES).argmax())
    net = PretrainNet()
    opt = torch.optim.AdamW(net.parameters(), lr=cfg.lr, weight_decay=cfg.weight_decay)
    steps_per_epoch = math.ceil(len(x) / cfg.batch_size)
    total = cfg.epochs * steps_per_epoch
    sched = torch.optim.lr_scheduler.OneCycleLR(opt, max_lr=cfg.lr, total_steps=total, pct_start=0.15)
    rows: list[dict] = []
    bar = tqdm(total=total, desc="pretrain", disable=not progress, leave=False)
    for epoch in range(cfg.epochs):
        net.train()
        t0 = time.perf_counter()
        order = torch.randperm(len(x), generator=gen)
        tot_d = tot_c = 0.0
        for s in range(steps_per_epoch):
            idx = order[s * cfg.batch_size:(s + 1) * cfg.batch_size]
            if len(idx) < 2:  # BatchNorm needs 2 samples
                continue
            xb = x[idx] * _mask(len(idx), cfg.modality_dropout, gen)[:, :, None, None]
            pd, pc = net(xb)
            ld = F.l1_loss(pd, d_t[idx])
            lc = F.cross_entropy(pc, c_t[idx])
            loss = ld + cfg.category_weight * lc
            opt.zero_grad(set_to_none=True)
            loss.backward()
            opt.step()
            sched.step()
            tot_d += float(ld.detach()) * len(idx)
            tot_c += float(lc.detach()) * len(idx)
            bar.update(1)
        row = {"epoch": epoch, "train_depth_l1": tot_d / len(x), "train_category_ce": tot_c / len(x),
               **_epoch_metrics(net, val[0], vd_t, vc_t, mean_depth, top), "seconds": time.perf_counter() - t0}
        rows.append(row)
        if log is not None:
            log.info("pretrain epoch %d: depth L1 %.4f, category CE %.3f; val (RGB only) depth MAE %.2f m "
                     "(trivial %.2f), category acc %.3f (trivial %.3f)", epoch, row["train_depth_l1"],
                     row["train_category_ce"], row["val_depth_mae_m"], row["val_depth_mae_m_trivial"],
                     row["val_category_acc"], row["val_category_acc_trivial"])
    bar.close()
    ck = {"format": FORMAT, "encoder": "resnet18", "inputs": list(INPUTS), "in_channels": 4,
          "image_size": [int(x.shape[2]), int(x.shape[3])], "state_dict": net.encoder.net.state_dict(),
          "decoder": {k: v for k, v in net.state_dict().items() if not k.startswith("encoder.")},
          "config": cfg.model_dump(),  # the last epoch's metrics without its wall time: the same bytes every run
          "metrics": {k: v for k, v in rows[-1].items() if k != "seconds"} if rows else {}}
    return ck, rows


def read_checkpoint(path: str | Path) -> dict:
    """A ``pretrain`` checkpoint (``torch.load(weights_only=True)``).

    Raises
    ------
    WeightsError
        Missing, unreadable, or not an anavi pretrain checkpoint.
    """
    path = Path(path)
    ck = load_weights_file(path, f"{path}: no pretrained encoder (weights: sim needs the pretrain stage: anavi pretrain)")
    if not isinstance(ck, dict) or ck.get("format") != FORMAT or "state_dict" not in ck:
        raise WeightsError(f"{path}: not an anavi pretrain checkpoint (format {FORMAT})")
    return ck


def load_sim_weights(encoder: ImageEncoder, path: str | Path, input_kind: str,
                     image_size: tuple[int, int] | None = None) -> ImageEncoder:
    """Load a pretrained RGB-D encoder into an encoder of ``input_kind`` (``rgb``, ``depth`` or ``rgbd``).

    conv1 takes the checkpoint's filters of the input's channels (:data:`INPUTS`), which is what the
    pretrained 4-channel encoder computes when the other channels are zero, as in its modality dropout.

    Raises
    ------
    WeightsError
        A checkpoint of another encoder, of inputs that do not include ``input_kind``, of another image
        size (the features' scale differs), or whose weights do not fit.
    """
    ck = read_checkpoint(path)
    if ck.get("encoder") != "resnet18":
        raise WeightsError(f"{path}: a pretrained {ck.get('encoder')!r} encoder, the models use resnet18")
    if input_kind not in ck.get("inputs", []):
        raise WeightsError(f"{path}: pretrained for inputs {ck.get('inputs')}, not {input_kind!r}")
    want = len(INPUTS[input_kind])
    if encoder.in_channels != want:
        raise WeightsError(f"{path}: input {input_kind!r} needs a {want}-channel encoder, got {encoder.in_channels}")
    if image_size is not None and list(image_size) != list(ck.get("image_size", [])):
        raise WeightsError(f"{path}: pretrained at {ck.get('image_size')} px, the model reads {list(image_size)} px "
                           "(set pretrain.image_height/width to the model's)")
    state = dict(ck["state_dict"])
    w = state["conv1.weight"]
    if w.shape[1] != 4:
        raise WeightsError(f"{path}: conv1.weight has {w.shape[1]} input channels, expected 4")
    state["conv1.weight"] = w[:, list(INPUTS[input_kind])].clone()
    try:
        encoder.net.load_state_dict(state, strict=True)
    except RuntimeError as err:
        raise WeightsError(f"{path}: does not fit ResNet-18 ({str(err).splitlines()[0]})") from None
    return encoder


def predict_maps(ck: dict, x: torch.Tensor) -> tuple[np.ndarray, np.ndarray]:
    """Depth (N, H/8, W/8, m) and category (N, H/8, W/8) predicted by a checkpoint's full net (pictures)."""
    net = PretrainNet()
    net.encoder.net.load_state_dict(ck["state_dict"])
    net.load_state_dict({**{f"encoder.net.{k}": v for k, v in ck["state_dict"].items()}, **ck["decoder"]})
    net.eval()
    with torch.no_grad():
        d, c = net(x)
    return d[:, 0].numpy() * 10.0, c.argmax(1).numpy()
