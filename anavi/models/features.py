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
and, for depth models, ``profile`` (n, 8, w) float16.
"""

from __future__ import annotations

import hashlib
import logging
import os
from pathlib import Path
from typing import Any

import torch

from anavi.models.nets import LookNet

__all__ = ["CACHE_ENV", "cache_dir", "dataset_features", "encode_batches", "encoder_digest"]

log = logging.getLogger("anavi")

CACHE_ENV = "ANAVI_CACHE"
FORMAT = "anavi-features-1"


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


def encode_batches(model: torch.nn.Module, images: Any, n: int, device: torch.device, batch: int = 64) -> Any:
    """Per-image features of ``n`` images (``images(index)`` -> normalised (b, C, H, W)), in eval mode,
    batch by batch: a tensor (AnpNet) or a dict of tensors (LookNet), on the CPU, at the stored precision."""
    enc = model.encoder
    was = enc.training
    enc.eval()
    parts: list[Any] = []
    try:
        with torch.no_grad():
            for i in range(0, n, batch):
                x = images(torch.arange(i, min(i + batch, n))).to(device)
                out = model.encode(x) if isinstance(model, LookNet) else enc(x)
                parts.append(_quantise({k: v.cpu() for k, v in out.items()} if isinstance(out, dict) else out.cpu()))
    finally:
        enc.train(was and not getattr(model, "frozen", False))
    if not parts:
        return torch.zeros((0, 512)) if not isinstance(model, LookNet) else {}
    if isinstance(parts[0], dict):
        return {k: torch.cat([p[k] for p in parts]) for k in parts[0]}
    return torch.cat(parts)


def _key(model: torch.nn.Module, ds: Any) -> str:
    h = hashlib.sha256(FORMAT.encode())
    kind = f"look:{model.uses_depth}" if isinstance(model, LookNet) else "global"
    h.update(f"{kind}|{ds.name if ds.name == 'ego' else ''}|{ds.size}|{ds.channels}|".encode())
    h.update(encoder_digest(model.encoder).encode())
    h.update(ds.content_digest().encode())
    return h.hexdigest()[:32]


def dataset_features(model: torch.nn.Module, ds: Any, device: torch.device, use_cache: bool = True) -> Any:
    """The frozen encoder's features of every stored image of an :class:`~anavi.models.data.AnpDataset`,
    from the on-disk cache when another model or stage computed them already.

    Returns a (n_images, 512) tensor or a dict of per-image tensors (see the module docstring).
    """
    if not ds.n_images:
        return encode_batches(model, ds.images, 0, device)
    path = cache_dir() / "features" / f"{_key(model, ds)}.pt" if use_cache else None
    if path is not None and path.is_file():
        try:
            out = torch.load(path, map_location="cpu", weights_only=True)
            log.info("features: %d images from the cache (%s)", ds.n_images, path.name)
            return out
        except Exception as err:  # noqa: BLE001 -- a broken cache file is recomputed, never trusted
            log.warning("features: unreadable cache file %s (%s): recomputing", path, type(err).__name__)
    out = encode_batches(model, ds.images, ds.n_images, device)
    if path is not None:
        path.parent.mkdir(parents=True, exist_ok=True)
        tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
        torch.save(out, tmp)
        tmp.replace(path)
    return out
