"""Seeds derived from names: the same parts give the same seed in every process, clone and Python run."""

from __future__ import annotations

import hashlib
from typing import Any

__all__ = ["stable_seed"]


def stable_seed(*parts: Any) -> int:
    """A 63-bit seed from any printable parts (independent of Python's hash randomisation).

    ``sha256`` of the parts' ``str`` joined by ``\\x1f``; its first 8 bytes, little-endian, shifted right by one
    (so the seed fits a signed int64, as ``numpy.random.default_rng`` and Arrow want it).
    """
    digest = hashlib.sha256("\x1f".join(str(p) for p in parts).encode()).digest()
    return int.from_bytes(digest[:8], "little") >> 1
