"""Frozen-encoder features, computed once per (encoder, input, panorama) and shared by every model.

A frozen encoder's output depends only on its weights, the input (kind and size) and the panorama.  So
every model on the same encoder (``pano``, ``pano_ce16/64/128``, ... with the same weights) and every
stage (train, evaluate, maps, plan) can share its features: :func:`dataset_features` keeps them in a
content-addressed cache on disk, ``$ANAVI_CACHE`` or ``.anavi/cache`` under the working directory.  The
cache is not a DVC output: DVC still decides what reruns; the cache only saves recomputation, and a
cached tensor is bit-identical to a fresh one (CPU inference is deterministic), so results do not depend
on whether it was warm.  The key is a SHA-256 of the encoder's weights, the model kind, the input size
and the exact images (their stored bytes), never of file names or times.

Per-panorama features: the paper's :class:`~anavi.models.nets.AnpNet` -> (n, 512) float32;
:class:`~anavi.models.nets.LookNet` -> ``map`` (n, 256, h/16, w/16) float16, ``global`` (n, 512) float32
and, for depth models, ``profile`` (n, 8, w) float16.  AnpNet's feature is LookNet's ``global`` (the same
pooled, normalised layer-4 output of the same encoder on the same images, bit for bit): whichever of the two
computes first stores both entries (``pano`` pays for ``look_rgb``'s features and the other way round).
"""

from __future__ import annotations

import hashlib
import logging
import os
from pathlib import Path
from typing import Any

import torch

from anavi.models.nets import LookNet, look_encode

__all__ = ["CACHE_ENV", "ENCODE_BATCH", "cache_dir", "dataset_features", "encode_batches", "encoder_digest"]

log = logging.getLogger("anavi")

CACHE_ENV = "ANAVI_CACHE"
FORMAT = "anavi-features-2"  # 2: every batch padded to ENCODE_BATCH images


def cache_dir() -> Path:
    """``$ANAVI_CACHE``, or ``.anavi/cache`` under the working directory."""
    return Path(os.environ.get(CACHE_ENV) or Path.cwd() / ".anavi" / "cache")


def encoder_digest(encoder: torch.nn.Module) -> str:
    """SHA-256 (hex) of an encoder's state dict: names, shapes, dtypes and bytes, in name order."""
    h = hashlib.sha256()
    for name, t in sorted(encoder.state_dict().items()):
        t = t.detach().cpu().contiguous()
        h.update(f"{name}:{tuple(t.shape)}:{t.dtype}".encode())
        h.update(t.numpy().tobytes() if t.dtype != torch.bfloat16 else t.float().numpy().tobytes())
    return h.hexdigest()


def _quantise(out: Any) -> Any:
    """The stored precision of LookNet features (float16 map and profile): fresh and cached are identical."""
    if isinstance(out, dict):
        return {k: (v.half() if k in ("map", "profile") else v.float()) for k, v in out.items()}
    return out.float()


#: Images per encoder batch, everywhere (training's cached features, evaluate, maps, plan, predict).  The
#: CPU kernels of a convolution pick their algorithm by the batch's size, so an image's features differ
#: in their last bits between a batch of 7 and one of 64; with neighbours of the same batch size they do
#: not.  Every batch is therefore padded to this size (zero images, whose outputs are dropped): an
#: image's features are a function of the image and the encoder only, whichever stage, cache or batch
#: computed them.
ENCODE_BATCH = 16


def encode_batches(model: torch.nn.Module, images: Any, n: int, device: torch.device, encode: Any = None) -> Any:
    """Per-image features of ``n`` images (``images(index)`` -> normalised (b, C, H, W)), in eval mode, in
    batches of :data:`ENCODE_BATCH` (the last one padded with zero images): a tensor (AnpNet) or a dict of
    tensors (LookNet; or whatever ``encode(x)`` returns), on the CPU, at the stored precision; row ``i`` is
    image ``i``'s, bit for bit the same whatever ``n`` and the other images are."""
    batch = ENCODE_BATCH
    enc = model.encoder
    was = enc.training
    enc.eval()
    parts: list[Any] = []
    try:
        with torch.no_grad():
            for i in range(0, n, batch):
                x = images(torch.arange(i, min(i + batch, n))).to(device)
                b = x.shape[0]
                if b < batch:
                    x = torch.cat([x, x.new_zeros((batch - b, *x.shape[1:]))])
                out = encode(x) if encode else model.encode(x) if isinstance(model, LookNet) else enc(x)
                out = {k: v[:b].cpu() for k, v in out.items()} if isinstance(out, dict) else out[:b].cpu()
                parts.append(_quantise(out))
    finally:
        enc.train(was and not getattr(model, "frozen", False))
    if not parts:
        return torch.zeros((0, 512)) if not isinstance(model, LookNet) else {}
    if isinstance(parts[0], dict):
        return {k: torch.cat([p[k] for p in parts]) for k in parts[0]}
    return torch.cat(parts)


def _key(kind: str, ds: Any, digest: str) -> str:
    """Cache key of one kind of features (``global`` or ``look:<uses depth>``) of an encoder (its
    :func:`encoder_digest`) on a dataset's images."""
    h = hashlib.sha256(FORMAT.encode())
    h.update(f"{kind}|{ds.name if ds.name == 'ego' else ''}|{ds.size}|{ds.channels}|".encode())
    h.update(digest.encode())
    h.update(ds.content_digest().encode())
    return h.hexdigest()[:32]


def _look_kind(ds: Any) -> str:
    """The LookNet feature kind of a dataset's input: depth profiles where the input has a depth channel
    (LookNet's ``uses_depth``: depth and RGB-D models)."""
    return f"look:{ds.channels in (1, 4)}"


def _encode_both(model: torch.nn.Module, ds: Any, device: torch.device) -> dict[str, torch.Tensor]:
    """LookNet's features of every image of ``ds`` with an AnpNet's encoder (their pooled ``global`` entry
    is what the AnpNet reads)."""
    depth = ds.channels in (1, 4)
    return encode_batches(model, ds.images, ds.n_images, device,
                          encode=lambda x: look_encode(model.encoder, x, depth))


def _load(path: Path) -> Any:
    """A cached features file, or None when it is missing or unreadable (then it is recomputed)."""
    if not path.is_file():
        return None
    try:
        return torch.load(path, map_location="cpu", weights_only=True)
    except Exception as err:  # noqa: BLE001 -- a broken cache file is recomputed, never trusted
        log.warning("features: unreadable cache file %s (%s): recomputing", path, type(err).__name__)
        return None


def _store(path: Path, value: Any) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    torch.save(value, tmp)
    tmp.replace(path)


def dataset_features(model: torch.nn.Module, ds: Any, device: torch.device, use_cache: bool = True) -> Any:
    """The frozen encoder's features of every stored image of an :class:`~anavi.models.data.AnpDataset`,
    from the on-disk cache when another model or stage computed them already.

    Returns a (n_images, 512) tensor (AnpNet) or a dict of per-image tensors (LookNet, see the module
    docstring).
    """
    is_look = isinstance(model, LookNet)
    if not ds.n_images or not use_cache:
        return encode_batches(model, ds.images, ds.n_images, device)
    folder = cache_dir() / "features"
    digest = encoder_digest(model.encoder)
    look_path = folder / f"{_key(_look_kind(ds), ds, digest)}.pt"
    global_path = folder / f"{_key('global', ds, digest)}.pt"
    for path in (look_path,) if is_look else (global_path, look_path):
        out = _load(path)
        if out is not None:
            log.info("features: %d images from the cache (%s)", ds.n_images, path.name)
            return out if is_look or path == global_path else out["global"]
    shared = hasattr(model.encoder, "maps") and (is_look or ds.name != "ego")
    if not shared:  # an encoder without LookNet's maps, or ego views (no LookNet reads them)
        out = encode_batches(model, ds.images, ds.n_images, device)
        _store(global_path, out)
        return out
    both = encode_batches(model, ds.images, ds.n_images, device) if is_look else _encode_both(model, ds, device)
    _store(look_path, both)
    _store(global_path, both["global"])
    return both if is_look else both["global"]
