"""An image encoder that encodes each distinct input image once (the planner's fixed-listener maps).

* :class:`MemoEncoder` -- wraps an encoder; in eval mode its output depends on the image alone, so it is
  memoised by the image's bytes.
* :func:`memoise_encoder` -- put a :class:`MemoEncoder` around a model's encoder, in place.
"""

from __future__ import annotations

import hashlib

import torch
from torch import nn

__all__ = ["MemoEncoder", "memoise_encoder"]


class MemoEncoder(nn.Module):
    """``inner``'s features of each distinct image (B, C, H, W), computed once and kept by the image's bytes."""

    memoised = True

    def __init__(self, inner: nn.Module) -> None:
        super().__init__()
        self.inner = inner
        self.memo: dict[bytes, torch.Tensor] = {}

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        keys = [hashlib.sha1(xi.detach().cpu().numpy().tobytes()).digest() for xi in x]
        todo = [i for i, k in enumerate(keys) if k not in self.memo]
        if todo:
            for i, f in zip(todo, self.inner(x[todo])):
                self.memo[keys[i]] = f
        return torch.stack([self.memo[k] for k in keys])


def memoise_encoder(model) -> None:
    """Let ``model`` encode each distinct input image once (in place; models without an encoder are left).

    The fixed-listener maps of a scene share their cells, so :func:`anavi.maps.model_map` feeds the same
    panoramas once per listener; an ``AnpNet`` computes ``head(encoder(image), dirdis)``, and in eval mode
    the encoder's output depends on the image alone, so it is memoised by the image's bytes.
    """
    enc = getattr(model, "encoder", None)
    if not isinstance(enc, nn.Module) or getattr(enc, "memoised", False) or hasattr(model, "encode"):
        return  # LookNet reads the encoder's maps, not its forward: model_map encodes each panorama once
    model.encoder = MemoEncoder(enc)
