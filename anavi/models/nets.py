"""The ANP (acoustic noise prediction) networks of the paper: a ResNet-18 image encoder, a
direction-distance encoder and an MLP predictor.

Model names (:data:`MODEL_NAMES`) and their image input (:func:`image_channels`):

==============  ================================================  ========
name            image input                                       head
==============  ================================================  ========
heuristic       none (``anavi.models.baselines.Heuristic``)       --
dislinreg       none (``DisLinReg``)                              --
dirdismlp       none (``DirDisMlp``)                              1
pano            panorama RGB, 3 channels                          1
ego             90-degree ego crop RGB, 3 channels                1
pano_depth      panorama metric depth, 1 channel                  1
pano_rgbd       panorama RGB + depth, 4 channels                  1
pano_ceM        panorama RGB, 3 channels                          M logits
==============  ================================================  ========
"""

from __future__ import annotations

import itertools
from pathlib import Path

import torch
import torch.nn.functional as F
from torch import nn

__all__ = [
    "FEATURE_DIM", "IMAGE_MODELS", "MODEL_NAMES", "AnpNet", "ImageEncoder", "WeightsError", "encode_images",
    "image_channels", "load_imagenet_weights", "n_bins",
]

MODEL_NAMES = ("heuristic", "dislinreg", "dirdismlp", "pano", "ego", "pano_depth", "pano_rgbd",
               "pano_ce16", "pano_ce64", "pano_ce128")
IMAGE_MODELS = ("pano", "ego", "pano_depth", "pano_rgbd", "pano_ce16", "pano_ce64", "pano_ce128")
FEATURE_DIM = 512
DIRDIS_DIM = 16
PREDICTOR_SIZES = (FEATURE_DIM + DIRDIS_DIM, 256, 64, 8)


class WeightsError(ValueError):
    """Pretrained weights that cannot be found or loaded."""


def image_channels(name: str) -> int:
    """Channels of a model's image input: 3 (RGB), 1 (depth), 4 (RGB-D); 0 for non-visual models."""
    if name not in MODEL_NAMES:
        raise ValueError(f"unknown model name {name!r}; expected one of {', '.join(MODEL_NAMES)}")
    return {"pano_depth": 1, "pano_rgbd": 4}.get(name, 3 if name in IMAGE_MODELS else 0)


def n_bins(name: str) -> int:
    """Number of classification bins of ``pano_ceM`` models (M); 0 for regression models."""
    return int(name[len("pano_ce"):]) if name.startswith("pano_ce") else 0


class ImageEncoder(nn.Module):
    """torchvision ResNet-18 (``weights=None``) without fc: adaptive average pool -> 512, L2-normalised.

    Parameters
    ----------
    in_channels : 3 (RGB), 1 (depth) or 4 (RGB-D); other than 3 replaces conv1 by a conv of that
        many input channels (initialised from the RGB filters by :func:`load_imagenet_weights`).

    Forward: (N, in_channels, H, W) float -> (N, 512) unit-norm features.
    """

    def __init__(self, in_channels: int = 3) -> None:
        super().__init__()
        if in_channels not in (1, 3, 4):
            raise ValueError(f"ImageEncoder: in_channels must be 1, 3 or 4, got {in_channels}")
        from torchvision.models import (
            resnet18,  # torchvision takes seconds to import: only image models need it
        )

        net = resnet18(weights=None)
        if in_channels != 3:
            net.conv1 = nn.Conv2d(in_channels, 64, kernel_size=7, stride=2, padding=3, bias=False)
        net.fc = nn.Identity()
        self.in_channels = in_channels
        self.net = net

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return F.normalize(self.net(x), dim=1)


def load_imagenet_weights(encoder: ImageEncoder, path: str | Path) -> ImageEncoder:
    """Load a local torchvision ResNet-18 state dict (e.g. ``resnet18-f37072fd.pth``) into an encoder.

    ``fc.*`` entries are ignored.  For a 1-channel (depth) encoder conv1 becomes the mean of the RGB
    filters; for a 4-channel (RGB-D) encoder the RGB filters are kept and the depth filter is their mean
    (so no layer is left freshly initialised).  Loaded with ``torch.load(weights_only=True)``; never
    downloads.

    Raises
    ------
    WeightsError
        When the file is missing, unreadable, or not a ResNet-18 state dict.
    """
    path = Path(path)
    if not path.is_file():
        raise WeightsError(f"{path}: no such ImageNet weights file")
    try:
        state = torch.load(path, map_location="cpu", weights_only=True)
    except Exception as err:  # noqa: BLE001 -- torch raises many types on corrupt files
        raise WeightsError(f"{path}: not a readable torch state dict ({type(err).__name__})") from None
    if isinstance(state, dict) and "state_dict" in state and isinstance(state["state_dict"], dict):
        state = state["state_dict"]
    if not isinstance(state, dict) or "conv1.weight" not in state:
        raise WeightsError(f"{path}: not a ResNet-18 state dict (no 'conv1.weight')")
    state = {k: v for k, v in state.items() if not k.startswith("fc.")}
    w = state["conv1.weight"]
    if w.shape != (64, 3, 7, 7):
        raise WeightsError(f"{path}: conv1.weight has shape {tuple(w.shape)}, expected (64, 3, 7, 7)")
    if encoder.in_channels == 1:
        state["conv1.weight"] = w.mean(dim=1, keepdim=True)
    elif encoder.in_channels == 4:
        state["conv1.weight"] = torch.cat([w, w.mean(dim=1, keepdim=True)], dim=1)
    try:
        encoder.net.load_state_dict(state, strict=True)
    except RuntimeError as err:
        raise WeightsError(f"{path}: does not match ResNet-18 ({str(err).splitlines()[0]})") from None
    return encoder


def _block(n_in: int, n_out: int) -> nn.Sequential:
    return nn.Sequential(nn.Linear(n_in, n_out), nn.BatchNorm1d(n_out), nn.GELU())


class AnpNet(nn.Module):
    """ANP model: image encoder (512) + Linear(2 -> 16) dirdis encoder -> predictor 528 -> 256 -> 64 -> 8
    (Linear -> BatchNorm1d -> GELU blocks) -> Linear(8 -> 1) (regression of y = dB/128, no sigmoid) or
    Linear(8 -> M) logits (``pano_ceM``).

    Parameters
    ----------
    name : an image model name of :data:`IMAGE_MODELS`
    frozen : freeze the encoder (``requires_grad`` False, always in eval mode)

    ``forward(dirdis (N, 2), image (N, C, H, W))`` -> (N, 1) or (N, M);
    ``head(features (N, 512), dirdis (N, 2))`` runs the same model on cached encoder features.
    """

    def __init__(self, name: str, frozen: bool = False) -> None:
        super().__init__()
        if name not in IMAGE_MODELS:
            raise ValueError(f"AnpNet: {name!r} is not an image model ({', '.join(IMAGE_MODELS)})")
        self.name = name
        self.n_bins = n_bins(name)
        self.frozen = bool(frozen)
        self.encoder = ImageEncoder(image_channels(name))
        self.dirdis_encoder = nn.Linear(2, DIRDIS_DIM)
        s = PREDICTOR_SIZES
        self.predictor = nn.Sequential(*[_block(a, b) for a, b in itertools.pairwise(s)])
        self.out = nn.Linear(s[-1], self.n_bins or 1)
        if self.frozen:
            self.encoder.requires_grad_(False)
            self.encoder.eval()

    def train(self, mode: bool = True) -> AnpNet:
        super().train(mode)
        if self.frozen:
            self.encoder.eval()
        return self

    def head(self, features: torch.Tensor, dirdis: torch.Tensor) -> torch.Tensor:
        z = torch.cat([features, self.dirdis_encoder(dirdis)], dim=1)
        return self.out(self.predictor(z))

    def forward(self, dirdis: torch.Tensor, image: torch.Tensor | None = None) -> torch.Tensor:
        if image is None:
            raise ValueError(f"AnpNet {self.name}: an image batch is required")
        return self.head(self.encoder(image), dirdis)


def encode_images(model: AnpNet | ImageEncoder, images: torch.Tensor, batch_size: int = 64) -> torch.Tensor:
    """Encoder features of normalised images, under ``torch.no_grad`` in eval mode.

    Parameters
    ----------
    model : an :class:`AnpNet` (its encoder is used) or an :class:`ImageEncoder`
    images : (N, C, H, W) float tensor (on the model's device)

    Returns
    -------
    (N, 512) float tensor of unit-norm features.
    """
    enc = model.encoder if isinstance(model, AnpNet) else model
    was_training = enc.training
    enc.eval()
    try:
        with torch.no_grad():
            out = [enc(images[i:i + batch_size]) for i in range(0, len(images), batch_size)]
    finally:
        enc.train(was_training and not getattr(model, "frozen", False))
    return torch.cat(out) if out else images.new_zeros((0, FEATURE_DIM))
