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
look_rgb        panorama RGB, read along the bearing (LookNet)     1 (+3 aux)
look_depth      panorama depth, read along the bearing             1 (+3 aux)
look_rgbd       panorama RGB + depth, read along the bearing       1 (+3 aux)
oracle_geometry none: distance + the map's geometry (a reference)  --
==============  ================================================  ========

The paper's models (``pano*``, ``ego``) feed ``[direction / 360, distance / 10]`` to a Linear(2 -> 16),
so their prediction jumps at 0/360 degrees; the direction-aware :class:`LookNet` encodes the bearing
periodically (sin, cos) and by *where it looks*: the encoder's layer-3 feature map is read along the
listener's bearing (:mod:`anavi.models.bearing`), next to the global feature, and the depth models also
compare the distance with how far the depth panorama reaches in that direction.
"""

from __future__ import annotations

import itertools
from pathlib import Path

import torch
import torch.nn.functional as F
from torch import nn

from anavi.models.bearing import (
    PROFILE_BINS,
    bearing_sincos,
    depth_profile,
    log_ratio,
    profile_at,
    read_columns,
)

__all__ = [
    "CLOSED_FORM_MODELS", "DEPTH_MODELS", "DISTANCE_ONLY_MODELS", "FEATURE_DIM", "IMAGE_MODELS", "LOOK_MODELS", "MODEL_NAMES", "AnpNet", "ImageEncoder", "LookNet",
    "WeightsError", "encode_images", "image_channels", "load_imagenet_weights", "n_bins",
]

MODEL_NAMES = ("heuristic", "dislinreg", "distance_law", "dirdismlp", "oracle_geometry", "pano", "ego", "pano_depth", "pano_rgbd",
               "pano_ce16", "pano_ce64", "pano_ce128", "look_rgb", "look_depth", "look_rgbd")
LOOK_MODELS = ("look_rgb", "look_depth", "look_rgbd")
#: models fitted in closed form (least squares or none): no epochs, no seeds
CLOSED_FORM_MODELS = ("heuristic", "dislinreg", "distance_law", "oracle_geometry")
#: models that read nothing but the pair's bearing and distance: the candidates of the vision claims' reference
DISTANCE_ONLY_MODELS = ("dislinreg", "distance_law", "dirdismlp")
IMAGE_MODELS = ("pano", "ego", "pano_depth", "pano_rgbd", "pano_ce16", "pano_ce64", "pano_ce128", *LOOK_MODELS)
#: models whose image input includes depth
DEPTH_MODELS = ("pano_depth", "pano_rgbd", "look_depth", "look_rgbd")
MAP_CHANNELS = 256  # ResNet-18 layer 3: the map LookNet reads (stride 16)
LOCAL_CHANNELS = 32  # LookNet's features per read location of that map
FEATURE_DIM = 512
DIRDIS_DIM = 16
PREDICTOR_SIZES = (FEATURE_DIM + DIRDIS_DIM, 256, 64, 8)


class WeightsError(ValueError):
    """Pretrained weights that cannot be found or loaded."""


def image_channels(name: str) -> int:
    """Channels of a model's image input: 3 (RGB), 1 (depth), 4 (RGB-D); 0 for non-visual models."""
    if name not in MODEL_NAMES:
        raise ValueError(f"unknown model name {name!r}; expected one of {', '.join(MODEL_NAMES)}")
    return {"pano_depth": 1, "pano_rgbd": 4, "look_depth": 1, "look_rgbd": 4}.get(name, 3 if name in IMAGE_MODELS else 0)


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

    def maps(self, x: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """(layer-3 map (N, 256, H/16, W/16), global feature (N, 512) as :meth:`forward`) in one pass."""
        n = self.net
        x = n.maxpool(n.relu(n.bn1(n.conv1(x))))
        m3 = n.layer3(n.layer2(n.layer1(x)))
        g = torch.flatten(n.avgpool(n.layer4(m3)), 1)
        return m3, F.normalize(g, dim=1)


def load_weights_file(path: Path, missing: str):
    """``torch.load(path, weights_only=True)`` on the CPU; :class:`WeightsError` with ``missing`` when the file
    does not exist, or naming the file when torch cannot read it."""
    if not path.is_file():
        raise WeightsError(missing)
    try:
        return torch.load(path, map_location="cpu", weights_only=True)
    except Exception as err:  # noqa: BLE001 -- torch raises many types on corrupt files
        raise WeightsError(f"{path}: not a readable torch checkpoint ({type(err).__name__})") from None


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
    state = load_weights_file(path, f"{path}: no such ImageNet weights file")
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


class LookNet(nn.Module):
    """Direction-aware ANP model: looks where the listener is.

    Inputs: the panorama (RGB, depth or RGB-D, as :func:`image_channels`), the bearing and the distance
    (``dirdis`` (N, 2) as every model, decoded to degrees and metres here).  Per sample it reads

    * the encoder's layer-3 feature map along the bearing (:func:`~anavi.models.bearing.read_columns`:
      3 columns of 22.5 degrees at 64 x 256 px, every row), each location LayerNorm -> Linear -> 32 (shared
      weights) -> all locations Linear -> 256;
    * the global (pooled layer-4) feature -> Linear -> 64;
    * the bearing as sin and cos, ``r / 10`` and ``log r``;
    * depth models: the depth panorama's nearest surface per row band along the bearing
      (:func:`~anavi.models.bearing.profile_at`), as ``log(depth / r)`` (> 0: the view reaches past the
      listener) and depth / 10 m;

    then a 2-layer MLP (Linear -> BatchNorm -> GELU, 256 and 64) -> a correction added to a distance law
    ``a + b r / 10 + c log10 r`` (``base``, fitted in closed form on the training labels by
    :meth:`fit_base` before training; the correction's layer starts at zero, so an untrained model is the
    distance fit and training learns what the view adds to it).  With ``aux`` three more
    outputs predict the pair's line of sight and same room (logits) and log10 geodesic distance from the
    same 64 features (training only; :data:`~anavi.models.baselines.GEOMETRY_KEYS`).

    ``forward(dirdis, image)`` -> (N, 1 + 3 aux); ``encode(image)`` -> the per-panorama features
    (``map``, ``global``, ``profile``) that ``head(features, dirdis)`` reads, so frozen encoders are
    run once per panorama.
    """

    def __init__(self, name: str, image_height: int = 64, frozen: bool = True, aux: bool = True) -> None:
        super().__init__()
        if name not in LOOK_MODELS:
            raise ValueError(f"LookNet: {name!r} is not a direction-aware model ({', '.join(LOOK_MODELS)})")
        if image_height % 16 or image_height < 16:
            raise ValueError(f"LookNet: image_height must be a multiple of 16, got {image_height}")

        self.name, self.n_bins, self.frozen, self.aux = name, 0, bool(frozen), bool(aux)
        self.uses_depth = name in DEPTH_MODELS
        self.encoder = ImageEncoder(image_channels(name))
        rows = image_height // 16
        self.rows = rows
        # each read location (3 columns x rows of the map) -> LOCAL_CHANNELS with weights shared over the
        # locations, then all of them -> 256: a quarter of the multiply-adds of one linear layer on all of it
        self.point = nn.Sequential(nn.LayerNorm(MAP_CHANNELS), nn.Linear(MAP_CHANNELS, LOCAL_CHANNELS), nn.GELU())
        self.local = nn.Sequential(nn.Linear(LOCAL_CHANNELS * rows * 3, 256), nn.GELU())
        self.glob = nn.Sequential(nn.Linear(FEATURE_DIM, 64), nn.GELU())
        extra = 4 + (2 * PROFILE_BINS if self.uses_depth else 0)
        self.trunk = nn.Sequential(_block(256 + 64 + extra, 256), _block(256, 64))
        self.out = nn.Linear(64, 1 + (3 if self.aux else 0))
        with torch.no_grad():
            self.out.weight[0].zero_()
            self.out.bias[0] = 0.0
        self.register_buffer("base", torch.zeros(3))  # (a, b, c) of the distance law, y units (dB / 128)
        if self.frozen:
            self.encoder.requires_grad_(False)
            self.encoder.eval()

    def train(self, mode: bool = True) -> LookNet:
        super().train(mode)
        if self.frozen:
            self.encoder.eval()
        return self

    @staticmethod
    def _base_features(r: torch.Tensor) -> torch.Tensor:
        """(N,) distances, m -> (N, 3) [1, r / 10, log10 r] of the distance law."""
        return torch.stack([torch.ones_like(r), r / 10.0, torch.log10(r)], dim=1)

    def fit_base(self, dirdis: torch.Tensor, y: torch.Tensor) -> LookNet:
        """Least squares of the training labels ``y`` (N,) (dB / 128) on the distance law's features of
        ``dirdis[:, 1] * 10`` m (``torch.linalg.lstsq``); the model then predicts a correction to it."""
        r = (dirdis[:, 1].double() * 10.0).clamp_min(0.05)
        if r.numel() < 3:
            raise ValueError("LookNet.fit_base: needs at least 3 samples")
        sol = torch.linalg.lstsq(self._base_features(r), y.double().reshape(-1, 1), driver="gelsd").solution
        self.base.copy_(sol.reshape(3).to(self.base.dtype))
        return self

    def encode(self, image: torch.Tensor) -> dict[str, torch.Tensor]:
        """Per-panorama features of normalised images (N, C, H, W): ``map`` (N, 256, H/16, W/16),
        ``global`` (N, 512) and, for depth models, ``profile`` (N, 8, W) (depth / 10 m, the last channel)."""
        return look_encode(self.encoder, image, self.uses_depth)

    def embedding(self, features: dict[str, torch.Tensor], dirdis: torch.Tensor) -> torch.Tensor:
        """(N, 64) trunk features of a batch: what the output layer (and a gain head) reads."""
        return self._trunk(features, dirdis)[0]

    def _trunk(self, features: dict[str, torch.Tensor], dirdis: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        deg = dirdis[:, 0] * 360.0
        r = (dirdis[:, 1] * 10.0).clamp_min(0.05)
        cols = read_columns(features["map"].float(), deg)  # (N, 3 * 256 * rows): [offset, channel, row]
        cols = cols.view(len(deg), 3, MAP_CHANNELS, self.rows).transpose(2, 3)  # (N, 3, rows, 256)
        local = self.local(self.point(cols).flatten(1))
        parts = [local, self.glob(features["global"].float()),
                 bearing_sincos(deg), (r / 10.0)[:, None], torch.log(r)[:, None]]
        if self.uses_depth:
            d = profile_at(features["profile"].float(), deg) * 10.0  # m
            parts += [log_ratio(d, r), d / 10.0]
        return self.trunk(torch.cat(parts, dim=1)), r

    def head(self, features: dict[str, torch.Tensor], dirdis: torch.Tensor) -> torch.Tensor:
        z, r = self._trunk(features, dirdis)
        out = self.out(z)
        base = self._base_features(r) @ self.base.to(out.dtype)
        return torch.cat([out[:, :1] + base[:, None], out[:, 1:]], dim=1)

    def forward(self, dirdis: torch.Tensor, image: torch.Tensor | None = None) -> torch.Tensor:
        if image is None:
            raise ValueError(f"LookNet {self.name}: an image batch is required")
        return self.head(self.encode(image), dirdis)


def look_encode(encoder: ImageEncoder, image: torch.Tensor, uses_depth: bool) -> dict[str, torch.Tensor]:
    """LookNet's per-panorama features of normalised images (N, C, H, W) by ``encoder``: ``map`` (N, 256,
    H/16, W/16), ``global`` (N, 512, AnpNet's feature with the same encoder) and, with ``uses_depth``,
    ``profile`` (N, 8, W) (depth / 10 m, the last channel)."""
    m3, g = encoder.maps(image)
    out = {"map": m3, "global": g}
    if uses_depth:
        out["profile"] = depth_profile(image[:, -1:])
    return out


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
