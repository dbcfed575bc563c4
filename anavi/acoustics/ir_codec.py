"""How IRs are stored in the ``rir`` table: trimmed at a floor re their peak, 16-bit PCM + a scale.

16-bit PCM relative to the peak keeps ~96 dB of range, more than the default -90 dB trim floor;
the paper's label of a stored IR differs from the float IR's by < 0.05 dB (tested).
"""

from __future__ import annotations

import numpy as np


def encode_ir(ir: np.ndarray, floor_db: float) -> tuple[np.ndarray, float]:
    """Trim an IR after its last sample above ``floor_db`` re its peak and quantise to int16 PCM.

    Returns ``(pcm (M,) int16, scale)`` with ``ir[:M] ~= pcm * scale / 32767``.
    """
    ir = np.asarray(ir, dtype=np.float64)
    peak = float(np.max(np.abs(ir))) if ir.size else 0.0
    if peak == 0.0 or not np.isfinite(peak):
        return np.zeros(0, np.int16), 0.0
    above = np.flatnonzero(np.abs(ir) >= peak * 10 ** (floor_db / 20))
    kept = ir[: int(above[-1]) + 1]
    return np.round(kept / peak * 32767).astype(np.int16), peak


def decode_ir(pcm: np.ndarray, scale: float, length: int | None = None) -> np.ndarray:
    """(M,) float64 IR from its stored int16 PCM and scale.

    A silent IR is stored with no samples and scale 0; given its simulated ``length`` it decodes to
    that many zeros (which the labels stage rejects as all zeros).
    """
    if float(scale) == 0.0 and length:
        return np.zeros(int(length))
    return np.asarray(pcm, dtype=np.float64) * (float(scale) / 32767.0)
