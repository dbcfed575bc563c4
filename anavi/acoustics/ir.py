"""What every computation on an impulse response (IR) starts from: its checks and the spectrum core.

Everything in :mod:`anavi.acoustics.labels` (the paper's label), :mod:`anavi.acoustics.levels` (energy
levels) and :mod:`anavi.acoustics.decay` (decay times, clarity, DRR) is a pure function of a mono IR ``ir``
((N,) float, arbitrary linear units as the simulator writes them), its ``sample_rate`` (Hz) and a
:class:`~anavi.config.LabelsParams`; computation is in float64 whatever the input dtype.  This module holds
what they share: :func:`validate_ir` (and :class:`IRError`, naming where a bad IR came from), the sample rate
check, and ``|W_k|^2`` of the unnormalised FFT at the rfft bins with the bins' multiplicity and the paper's
intensity in dB (``10 log10(|W|^2 / (rho c)) + db_offset``, optionally clipped to ``intensity_clip``).
"""

from __future__ import annotations

import math

import numpy as np

from anavi.config import LabelsParams

__all__ = ["IRError", "validate_ir"]


class IRError(ValueError):
    """An impulse response that cannot be analysed; the message names where it came from."""


_DEFAULT = LabelsParams()

def _params(params: LabelsParams | None) -> LabelsParams:
    return _DEFAULT if params is None else params


# ------------------------------------------------------------------------------------ validation
def validate_ir(ir: np.ndarray, where: str = "ir") -> None:
    """Raise :class:`IRError` naming ``where`` unless ``ir`` is a usable impulse response.

    Parameters
    ----------
    ir : (N,) real array
        Impulse response samples.
    where : str
        What to name in the message (file, row, ...).

    Raises
    ------
    IRError
        Wrong number of dimensions, empty, not real numbers, non-finite samples, or all zeros.
    """
    a = np.asarray(ir)
    if a.ndim != 1:
        raise IRError(f"{where}: impulse response must be a 1-D (N,) array, got shape {a.shape}")
    if a.size == 0:
        raise IRError(f"{where}: impulse response is empty")
    if a.dtype == np.bool_ or not (np.issubdtype(a.dtype, np.floating) or np.issubdtype(a.dtype, np.integer)):
        raise IRError(f"{where}: impulse response must hold real numbers, got dtype {a.dtype}")
    finite = np.isfinite(a)
    if not finite.all():
        bad = np.flatnonzero(~finite)
        raise IRError(f"{where}: impulse response has {bad.size} non-finite sample(s) (first at index {bad[0]})")
    if not a.any():
        raise IRError(f"{where}: impulse response is all zeros")


def _as_ir(ir: np.ndarray, where: str) -> np.ndarray:
    validate_ir(ir, where)
    return np.asarray(ir, dtype=np.float64)


def _check_rate(sample_rate: float, where: str) -> float:
    fs = float(sample_rate)
    if not (math.isfinite(fs) and fs > 0):
        raise IRError(f"{where}: sample_rate must be a positive number of Hz, got {sample_rate!r}")
    return fs


# --------------------------------------------------------------------------------- spectrum core
def _power(x: np.ndarray) -> np.ndarray:
    """|W_k|^2 of the unnormalised FFT at the rfft bins k = 0 .. N//2, shape (N//2 + 1,)."""
    w = np.fft.rfft(x)
    return w.real * w.real + w.imag * w.imag


def _bin_weights(n: int) -> np.ndarray:
    """How many full-FFT bins each rfft bin stands for (1 at 0 Hz and at Nyquist, else 2)."""
    w = np.full(n // 2 + 1, 2.0)
    w[0] = 1.0
    if n % 2 == 0:
        w[-1] = 1.0
    return w


def _intensity_db(power: float | np.ndarray, p: LabelsParams, clip: bool) -> np.ndarray:
    """dB of ``power / (rho c)`` re ``10**(-db_offset/10)``, clipped to ``intensity_clip`` if asked."""
    i = np.asarray(power, dtype=np.float64) / (p.rho_kg_m3 * p.c_m_s)
    if clip:
        i = np.clip(i, p.intensity_clip[0], p.intensity_clip[1])
    with np.errstate(divide="ignore"):
        return 10.0 * np.log10(i) + p.db_offset


def _label(power_max: float, p: LabelsParams) -> float:
    return float(_intensity_db(power_max, p, clip=True))
