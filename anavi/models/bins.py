"""Bins of the classification ablation: ``m`` equal bins of max dB over [0, 128] dB.

Bin ``k`` (0..m-1) covers ``[k * 128/m, (k+1) * 128/m)`` dB (the last bin also holds 128 dB); its
centroid is the bin's middle.  Values outside [0, 128] dB are clipped into the end bins.
"""

from __future__ import annotations

import numpy as np

DB_RANGE = 128.0  # labels lie in [0, 128] dB (docs/acoustics-facts.md, "The label")

__all__ = ["DB_RANGE", "bin_centroid", "db_to_bin"]


def _check_m(m: int) -> int:
    if isinstance(m, bool) or not isinstance(m, (int, np.integer)) or m < 1:
        raise ValueError(f"bins: m must be a positive integer, got {m!r}")
    return int(m)


def db_to_bin(db: float | np.ndarray, m: int) -> np.ndarray:
    """Bin index of max dB values.

    Parameters
    ----------
    db : float or (N,) array, dB (clipped to [0, 128]; NaN is an error)
    m : int, number of bins

    Returns
    -------
    int64 array of the shape of ``db``, values in 0..m-1.
    """
    m = _check_m(m)
    x = np.asarray(db, dtype=np.float64)
    if np.isnan(x).any():
        raise ValueError("db_to_bin: db contains NaN")
    idx = np.floor(np.clip(x, 0.0, DB_RANGE) / DB_RANGE * m).astype(np.int64)
    return np.clip(idx, 0, m - 1)


def bin_centroid(index: int | np.ndarray, m: int) -> np.ndarray:
    """Centroid of bins, dB: ``(index + 0.5) * 128 / m``.

    Parameters
    ----------
    index : int or (N,) int array in 0..m-1
    m : int, number of bins

    Returns
    -------
    float64 array of the shape of ``index``, dB.
    """
    m = _check_m(m)
    i = np.asarray(index)
    if i.size and (i.min() < 0 or i.max() >= m):
        raise ValueError(f"bin_centroid: index outside 0..{m - 1}")
    return (i.astype(np.float64) + 0.5) * (DB_RANGE / m)
