"""The checkpoints of the ANP models and baselines, and the module of a model's spec.

* :func:`build_model` -- the ``nn.Module`` of a :class:`~anavi.config.ModelSpec` (baselines included), with
  its ImageNet or ``pretrain`` encoder weights when asked.
* :func:`write_checkpoint` / :func:`read_checkpoint` -- a checkpoint dict (plain data: the spec as a dict,
  tensors, numbers; ``torch.load(weights_only=True)``) to and from a file; :class:`CheckpointError` when
  a file is not one.  Written by :mod:`anavi.models.train`, loaded into a model by
  :func:`anavi.models.predict.load_checkpoint`.
"""

from __future__ import annotations

import io
from pathlib import Path

import torch
from torch import nn

from anavi.config import ModelSpec
from anavi.io import atomic_write_bytes
from anavi.models.baselines import DirDisMlp, DisLinReg, DistanceLaw, Heuristic, OracleGeometry
from anavi.models.nets import LOOK_MODELS, AnpNet, LookNet, image_channels, load_imagenet_weights

__all__ = ["DEFAULT_SIM_WEIGHTS", "IMAGENET_FILE", "CheckpointError", "build_model", "default_imagenet_path",
           "read_checkpoint", "write_checkpoint"]

IMAGENET_FILE = "resnet18-f37072fd.pth"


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


def write_checkpoint(obj: dict, path: Path) -> None:
    """``torch.save`` into memory, then an atomic write (a full disk is a ``WriteError`` naming ``path``)."""
    buf = io.BytesIO()
    torch.save(obj, buf)
    atomic_write_bytes(path, buf.getvalue())


def read_checkpoint(path: Path) -> dict:
    try:
        ck = torch.load(path, map_location="cpu", weights_only=True)
    except FileNotFoundError:
        raise CheckpointError(f"{path}: no such checkpoint") from None
    except Exception as err:  # noqa: BLE001 -- torch raises many types on corrupt files
        raise CheckpointError(f"{path}: not a readable checkpoint ({type(err).__name__})") from None
    if not isinstance(ck, dict) or not {"state_dict", "spec", "epoch", "val_loss"} <= set(ck):
        raise CheckpointError(f"{path}: not an anavi checkpoint (needs state_dict, spec, epoch, val_loss)")
    return ck
