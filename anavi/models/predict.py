"""Inference of the ANP models and baselines from their checkpoints, in dB.

* :func:`load_checkpoint` -- a ``best.pt``/``last.pt`` checkpoint into a model in eval mode, with its spec.
* :func:`predict` -- every sample of a dataset (one encoding per stored image).
* :func:`predict_one` -- one listener for one robot panorama; :func:`predict_grid` -- a grid of listener
  directions x distances for one panorama (one encoding).

Checkpoints store the training samples' distance and direction range
(:class:`anavi.models.inputs.TrainRange`); a query outside it gets an ``OutOfRangeWarning``.  The model is
built by :func:`anavi.models.checkpoint.build_model` and its outputs turned into dB by
:func:`anavi.models.batches.outputs_to_db`, as in training.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np
import torch
from torch import nn

from anavi.config import ModelSpec
from anavi.models.batches import (
    FeatureBatches,
    cached_features,
    evaluate,
    outputs_to_db,
    pick_device,
    to_device,
)
from anavi.models.checkpoint import CheckpointError, build_model, read_checkpoint
from anavi.models.data import AnpDataset, normalise_images, prepare_image
from anavi.models.gains import GAIN_HEAD_MODELS, GainHead, gain_features, predict_gains
from anavi.models.inputs import TrainRange, check_depth, check_panorama, warn_outside
from anavi.models.nets import DEPTH_MODELS, IMAGE_MODELS, AnpNet, LookNet, encode_images, image_channels

__all__ = ["load_checkpoint", "predict", "predict_gains_of", "predict_grid", "predict_one", "predict_one_gains"]


def load_checkpoint(path: str | Path, expect_name: str | None = None) -> tuple[nn.Module, ModelSpec]:
    """Load a ``best.pt``/``last.pt`` checkpoint (``torch.load(weights_only=True)``) into a model in eval mode.

    Parameters
    ----------
    path : checkpoint file
    expect_name : when given, the checkpoint's model name must be this

    Returns
    -------
    (model on CPU in eval mode, its ModelSpec).  ``model.train_range`` is the checkpoint's
    :class:`~anavi.models.inputs.TrainRange` (None for checkpoints written without one); ``model.gain_head``
    its :class:`~anavi.models.gains.GainHead` (None for a model without one).

    Raises
    ------
    CheckpointError
        Corrupt or missing file, another model name, or weights that do not fit the spec's model.
    """
    path = Path(path)
    ck = read_checkpoint(path)
    try:
        spec = ModelSpec(**ck["spec"])
    except Exception as err:  # noqa: BLE001 -- pydantic ValidationError and TypeError
        raise CheckpointError(f"{path}: invalid spec ({str(err).splitlines()[0]})") from None
    if expect_name is not None and spec.name != expect_name:
        raise CheckpointError(f"{path}: checkpoint of model {spec.name!r}, expected {expect_name!r}")
    model = build_model(spec, load_weights=False)
    try:
        model.load_state_dict(ck["state_dict"])
    except RuntimeError as err:
        raise CheckpointError(f"{path}: weights do not fit model {spec.name!r} ({str(err).splitlines()[0]})") from None
    model.eval()
    try:
        model.gain_head = GainHead.from_state(ck["gain_head"]) if "gain_head" in ck else None
    except (KeyError, TypeError, AttributeError):
        raise CheckpointError(f"{path}: invalid gain_head") from None
    try:
        model.train_range = TrainRange.from_dict(ck.get("train_range"))
    except (KeyError, TypeError, ValueError):
        raise CheckpointError(f"{path}: invalid train_range (needs distance_m, direction_deg, direction_sectors, "
                              "n_samples)") from None
    return model, spec


def predict(model: nn.Module, ds: AnpDataset, device: str | torch.device | None = None,
            batch_size: int = 256) -> np.ndarray:
    """Predicted max dB of every sample of ``ds``, shape (N,) float64.

    Regression: ``128 * y_hat`` clamped to [0, 128]; ``pano_ceM``: the centroid of the argmax bin.
    Image models run their encoder once per stored image (one panorama serves all its listeners), in
    eval mode, which gives the same numbers as a forward pass per sample.
    """
    dev = pick_device(device)
    model = model.to(dev).eval()
    m = getattr(model, "n_bins", 0)
    data = FeatureBatches(ds, cached_features(model, ds, dev)) if isinstance(model, (AnpNet, LookNet)) else ds
    _, pred = evaluate(model, data, m, 0.1, dev, batch_size)
    return pred


def predict_gains_of(model: nn.Module, ds: AnpDataset, device: str | torch.device | None = None) -> np.ndarray | None:
    """Predicted octave gains re free field at 1 m of every sample of ``ds``: (N, K) float64 dB in the order of
    ``model.gain_head.keys``; None for a model without a gain head."""
    head = getattr(model, "gain_head", None)
    if head is None:
        return None
    dev = pick_device(device)
    model = model.to(dev).eval()
    data = FeatureBatches(ds, cached_features(model, ds, dev)) if isinstance(model, (AnpNet, LookNet)) else ds
    return predict_gains(model, head, data, dev)


def predict_one_gains(checkpoint: str | Path | tuple[nn.Module, ModelSpec], panorama_rgb: np.ndarray | None,
                      direction_deg: float, distance_m: float, depth_m: np.ndarray | None = None) -> np.ndarray:
    """Predicted octave gains re free field at 1 m at one listener: (K,) float64 dB (``model.gain_head.keys``).

    Inputs, checks and warnings as :func:`predict_one`.

    Raises
    ------
    ValueError
        As :func:`predict_one`, or a model without a gain head (``pano*``, ``ego``, checkpoints written before
        gain heads existed).
    """
    model, spec = load_checkpoint(checkpoint) if isinstance(checkpoint, (str, Path)) else checkpoint
    head = getattr(model, "gain_head", None)
    if head is None:
        raise ValueError(f"model {spec.name}: its checkpoint has no gain head (models with one: "
                         f"{', '.join(GAIN_HEAD_MODELS)}; retrain to add it)")
    d, dirdis, dev = _query(model, spec, panorama_rgb, direction_deg, distance_m, depth_m, "predict_one_gains")
    batch: dict[str, Any] = {"dirdis": dirdis}
    if isinstance(model, LookNet):
        from anavi.models.features import encode_batches

        rgb, dep = prepare_image(spec.name, (spec.image_height, spec.image_width), rgb=panorama_rgb,
                                 depth_m=depth_m, direction_deg=d)
        img = normalise_images(None if rgb is None else rgb[None], None if dep is None else dep[None])
        batch["features"] = to_device(encode_batches(model, lambda idx: img, 1, dev), dev)
    x = gain_features(model, head.kind, batch, dev)
    return head.predict_features(x, dirdis)[0]


def _query(model: nn.Module, spec: ModelSpec, panorama_rgb, direction_deg, distance_m, depth_m, caller: str
           ) -> tuple[float, torch.Tensor, torch.device]:
    """The checks of one query (numbers, images, the oracle, the training range) and its model input:
    ``(direction modulo 360, dirdis (1, 2), the model's device)``; the model is put in eval mode."""
    d, r = _check_query(direction_deg, distance_m, caller)
    _no_oracle(spec, caller)
    _check_images(spec, panorama_rgb, depth_m, caller)
    warn_outside(getattr(model, "train_range", None), [d], [r], spec.name, stacklevel=4)  # the caller's caller
    model.eval()
    dev = next((p.device for p in model.parameters()), torch.device("cpu"))
    return d, torch.tensor([[d / 360.0, r / 10.0]], dtype=torch.float32), dev


def _check_query(direction_deg: float, distance_m: float, caller: str) -> tuple[float, float]:
    """(direction modulo 360, distance) as floats, or ValueError naming ``caller``."""
    try:
        d, r = float(direction_deg), float(distance_m)
    except (TypeError, ValueError):
        raise ValueError(f"{caller}: direction_deg and distance_m must be numbers") from None
    if not math.isfinite(d):
        raise ValueError(f"{caller}: direction_deg must be finite, got {direction_deg!r}")
    if not math.isfinite(r) or r < 0:
        raise ValueError(f"{caller}: distance_m must be finite and >= 0, got {distance_m!r}")
    return d % 360.0, r


def _check_images(spec: ModelSpec, panorama_rgb: np.ndarray | None, depth_m: np.ndarray | None,
                  caller: str) -> None:
    """ValueError for a panorama or depth the model cannot read (shape, aspect, depth values)."""
    if spec.name not in IMAGE_MODELS:
        return
    aspect = spec.image_width / spec.image_height
    if image_channels(spec.name) != 1 and panorama_rgb is not None:
        check_panorama(panorama_rgb, aspect, f"{caller}: panorama")
    if spec.name in DEPTH_MODELS and depth_m is not None:
        check_depth(depth_m, aspect, f"{caller}: depth_m")


def _no_oracle(spec: ModelSpec, caller: str) -> None:
    if spec.name == "oracle_geometry":
        raise ValueError(f"{caller}: oracle_geometry needs the pair's map geometry (line of sight, same room, "
                         "geodesic distance), not a panorama: it is evaluated on the dataset only")


def predict_one(checkpoint: str | Path | tuple[nn.Module, ModelSpec], panorama_rgb: np.ndarray | None,
                direction_deg: float, distance_m: float, depth_m: np.ndarray | None = None) -> float:
    """Predicted max dB at a listener for one robot panorama.

    Parameters
    ----------
    checkpoint : checkpoint path, or ``(model, spec)`` from :func:`load_checkpoint`
    panorama_rgb : (H, 4W, 3) uint8 panorama of any size (resized to the model's input); None for
        non-visual and depth-only models
    direction_deg : listener direction, degrees CCW from +x; taken modulo 360 (e.g. -90 -> 270)
    distance_m : horizontal robot -> listener distance, m (>= 0)
    depth_m : (H, 4W) metric depth, m (> 0; inf: no hit), for ``pano_depth`` / ``pano_rgbd``

    Returns
    -------
    float, dB in [0, 128].

    Raises
    ------
    ValueError
        NaN/infinite direction or distance, negative distance, a missing image, an image that is not a
        panorama (width / height off the model's 4 by more than 5 %), or depth values that are not > 0 m.

    Warns
    -----
    OutOfRangeWarning
        When the distance or direction lies outside the checkpoint's training range.
    """
    model, spec = load_checkpoint(checkpoint) if isinstance(checkpoint, (str, Path)) else checkpoint
    d, dirdis, dev = _query(model, spec, panorama_rgb, direction_deg, distance_m, depth_m, "predict_one")
    with torch.no_grad():
        if spec.name in IMAGE_MODELS:
            rgb, dep = prepare_image(spec.name, (spec.image_height, spec.image_width), rgb=panorama_rgb,
                                     depth_m=depth_m, direction_deg=d)
            img = normalise_images(None if rgb is None else rgb[None], None if dep is None else dep[None])
            if isinstance(model, LookNet):
                from anavi.models.features import encode_batches

                out = model.head(to_device(encode_batches(model, lambda idx: img, 1, dev), dev), dirdis.to(dev))
            else:
                out = model(dirdis.to(dev), img.to(dev))
        else:
            out = model(dirdis.to(dev))
    return float(outputs_to_db(out, getattr(model, "n_bins", 0))[0])


def _slice(x: Any, i: int, j: int) -> Any:
    return {k: v[i:j] for k, v in x.items()} if isinstance(x, dict) else x[i:j]


def predict_grid(checkpoint: str | Path | tuple[nn.Module, ModelSpec], panorama_rgb: np.ndarray | None,
                 directions_deg: np.ndarray, distances_m: np.ndarray, depth_m: np.ndarray | None = None,
                 batch_size: int = 4096) -> np.ndarray:
    """Predicted max dB over a grid of listener directions x distances for one robot panorama.

    The panorama is encoded once (once per direction for ``ego``, whose crop follows the direction);
    the head then runs on every (direction, distance) pair.

    Parameters
    ----------
    checkpoint : checkpoint path, or ``(model, spec)`` from :func:`load_checkpoint`
    panorama_rgb : (H, 4W, 3) uint8 panorama of any size; None for non-visual and depth-only models
    directions_deg : (D,) listener directions, degrees CCW from +x (taken modulo 360)
    distances_m : (R,) horizontal distances, m (finite, >= 0)
    depth_m : (H, 4W) metric depth, m, for ``pano_depth`` / ``pano_rgbd``

    Returns
    -------
    (D, R) float64 array of dB in [0, 128].

    Raises
    ------
    ValueError
        No directions or distances, non-finite directions, negative or non-finite distances, a missing
        image, or an image or depth that :func:`predict_one` refuses.

    Warns
    -----
    OutOfRangeWarning
        When some distances or directions lie outside the checkpoint's training range.
    """
    model, spec = load_checkpoint(checkpoint) if isinstance(checkpoint, (str, Path)) else checkpoint
    dirs = np.asarray(directions_deg, dtype=np.float64).ravel()
    dists = np.asarray(distances_m, dtype=np.float64).ravel()
    if dirs.size == 0 or dists.size == 0:
        raise ValueError(f"predict_grid: needs at least one direction and one distance, got {dirs.size} x {dists.size}")
    if not np.isfinite(dirs).all():
        raise ValueError("predict_grid: directions must be finite")
    if not np.isfinite(dists).all() or (dists < 0).any():
        raise ValueError("predict_grid: distances must be finite and >= 0 m")
    dirs = np.mod(dirs, 360.0)
    _no_oracle(spec, "predict_grid")
    _check_images(spec, panorama_rgb, depth_m, "predict_grid")
    warn_outside(getattr(model, "train_range", None), dirs, dists, spec.name)
    dd, rr = np.meshgrid(dirs, dists, indexing="ij")  # (D, R)
    dirdis = torch.from_numpy(np.stack([dd.ravel() / 360.0, rr.ravel() / 10.0], 1).astype(np.float32))
    m = getattr(model, "n_bins", 0)
    model.eval()
    dev = next((p.device for p in model.parameters()), torch.device("cpu"))
    with torch.no_grad():
        if spec.name in IMAGE_MODELS:
            size = (spec.image_height, spec.image_width)
            if spec.name == "ego":
                imgs = [prepare_image("ego", size, rgb=panorama_rgb, direction_deg=d)[0] for d in dirs]
                feats = encode_images(model, normalise_images(torch.stack(imgs), None).to(dev))
                feats = feats.repeat_interleave(len(dists), dim=0)  # row k = direction k // R
            else:
                rgb, dep = prepare_image(spec.name, size, rgb=panorama_rgb, depth_m=depth_m)
                img = normalise_images(None if rgb is None else rgb[None], None if dep is None else dep[None])
                if isinstance(model, LookNet):
                    from anavi.models.features import encode_batches

                    one = encode_batches(model, lambda idx: img, 1, dev)  # the stored precision, as in training
                    feats = {k: v.to(dev).expand(len(dirdis), *v.shape[1:]) for k, v in one.items()}
                else:
                    feats = encode_images(model, img.to(dev)).expand(len(dirdis), -1)
            outs = [model.head(_slice(feats, i, i + batch_size), dirdis[i:i + batch_size].to(dev))
                    for i in range(0, len(dirdis), batch_size)]
        else:
            outs = [model(dirdis[i:i + batch_size].to(dev)) for i in range(0, len(dirdis), batch_size)]
    return outputs_to_db(torch.cat(outs), m).reshape(len(dirs), len(dists))
