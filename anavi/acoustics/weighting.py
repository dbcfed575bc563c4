"""IEC 61672-1 frequency weightings (A, C, Z): the analogue formulas and the digital filters.

The one home of the standard's constants: the labels' A-weighted level (:mod:`anavi.acoustics.levels`,
a power gain on the FFT bins) and the recordings' sound level meter (:mod:`anavi.recordings.levels`,
digital filters) both take them from here.

Analogue formulas (:func:`weighting_db`, :func:`a_weighting_db`, :func:`a_power_gain`)
    IEC 61672-1:2013 Annex E: f1 = 20.598997 Hz, f2 = 107.65265 Hz, f3 = 737.86223 Hz, f4 = 12194.217 Hz,
    normalised to 0 dB at 1 kHz (A: +2.000 dB, C: +0.062 dB).

Digital filters (:func:`weighting_sos`, :func:`weight`)
    A and C from the analogue poles of IEC 61672-1:2013 Annex E (f1 = 20.598997 Hz, f2 = 107.65265 Hz,
    f3 = 737.86223 Hz, f4 = 12194.217 Hz; A: four zeros at 0 Hz, double poles at f1 and f4, single poles at
    f2 and f3; C: two zeros at 0 Hz, double poles at f1 and f4), mapped to digital filters by the bilinear
    transform (``scipy.signal.bilinear_zpk``) with the f4 pole pre-warped, and normalised to the standard's
    value at 1 kHz.  The bilinear transform squeezes the response towards Nyquist (at 48 kHz a plain
    design is -1.2 dB off at 10 kHz), so the weighting runs at an internal rate of at least
    :data:`MIN_FILTER_RATE_HZ` (the signal is upsampled by an integer factor with ``resample_poly``): the
    magnitude is then within 0.16 dB of the standard up to 12.5 kHz (measured against the analogue
    formula; -0.5 dB at 16 kHz), well inside the class-1 tolerances.  Z is no weighting.
"""

from __future__ import annotations

import math
from functools import lru_cache

import numpy as np
from scipy import signal

__all__ = [
    "MIN_FILTER_RATE_HZ",
    "a_power_gain",
    "a_weighting_db",
    "c_weighting_db",
    "weight",
    "weighting_db",
    "weighting_sos",
]

MIN_FILTER_RATE_HZ = 96000.0  # the weighting filters run at no less than this rate, Hz

# IEC 61672-1:2013 Annex E pole frequencies (Hz) and normalisation constants at 1 kHz (dB).
_F1, _F2, _F3, _F4 = 20.598997, 107.65265, 737.86223, 12194.217
_A1000_DB, _C1000_DB = -2.000, -0.062


def weighting_db(kind: str, f_hz: float | np.ndarray) -> np.ndarray:
    """The standard's A or C weighting (analogue formula of IEC 61672-1 Annex E), dB.

    Parameters
    ----------
    kind : ``"A"``, ``"C"`` or ``"Z"`` (0 dB)
    f_hz : float or array, Hz

    Returns
    -------
    array of the shape of ``f_hz``, dB (``-inf`` at 0 Hz for A and C)
    """
    f2 = np.asarray(f_hz, dtype=np.float64) ** 2
    kind = kind.upper()
    with np.errstate(divide="ignore"):
        if kind == "Z":
            return np.zeros_like(f2)
        if kind == "C":
            r = _F4**2 * f2 / ((f2 + _F1**2) * (f2 + _F4**2))
            return 20.0 * np.log10(r) - _C1000_DB
        if kind == "A":
            return a_weighting_db(f_hz)
    raise ValueError(f"weighting must be A, C or Z, got {kind!r}")


def c_weighting_db(f_hz: float | np.ndarray) -> np.ndarray:
    """:func:`weighting_db` ``("C", f_hz)``."""
    return weighting_db("C", f_hz)


def _oversampling(fs: float) -> int:
    return max(1, math.ceil(MIN_FILTER_RATE_HZ / fs - 1e-9))


@lru_cache(maxsize=32)
def weighting_sos(kind: str, sample_rate: float) -> tuple[np.ndarray, int]:
    """Digital A or C weighting filter for a signal at ``sample_rate``.

    Parameters
    ----------
    kind : ``"A"`` or ``"C"``
    sample_rate : float, Hz, of the signal

    Returns
    -------
    sos : (3, 6) or (2, 6) float64 second-order sections at the internal rate ``k * sample_rate``
    k : int, the upsampling factor (``ceil(MIN_FILTER_RATE_HZ / sample_rate)``, at least 1)
    """
    kind = kind.upper()
    k = _oversampling(float(sample_rate))
    fs = float(sample_rate) * k
    w = 2.0 * math.pi
    f4 = fs / math.pi * math.tan(math.pi * _F4 / fs)  # pre-warped: the f4 corner lands where the standard has it
    if kind == "A":
        zeros, poles = [0.0] * 4, [-w * _F1] * 2 + [-w * _F2, -w * _F3] + [-w * f4] * 2
    elif kind == "C":
        zeros, poles = [0.0] * 2, [-w * _F1] * 2 + [-w * f4] * 2
    else:
        raise ValueError(f"weighting filter must be A or C, got {kind!r}")
    z, p, g = signal.bilinear_zpk(zeros, poles, 1.0, fs)
    sos = signal.zpk2sos(z, p, g)
    _, h = signal.sosfreqz(sos, worN=[1000.0], fs=fs)
    target = 10.0 ** (float(weighting_db(kind, 1000.0)) / 20.0)
    sos[0, :3] *= target / abs(h[0])
    return sos, k


def weight(x: np.ndarray, sample_rate: float, kind: str) -> tuple[np.ndarray, float]:
    """A-, C- or Z-weighted signal.

    Parameters
    ----------
    x : (N,) float
    sample_rate : float, Hz
    kind : ``"A"``, ``"C"`` or ``"Z"``

    Returns
    -------
    y : (N * k,) float64, at the internal rate (Z: ``x`` itself, k = 1)
    rate : float, Hz, the rate of ``y``
    """
    x = np.asarray(x, dtype=np.float64)
    if kind.upper() == "Z":
        return x, float(sample_rate)
    sos, k = weighting_sos(kind, float(sample_rate))
    up = signal.resample_poly(x, k, 1) if k > 1 else x
    return signal.sosfilt(sos, up), float(sample_rate) * k


def a_weighting_db(f_hz: float | np.ndarray) -> np.ndarray:
    """IEC 61672-1 A-weighting ``A(f) = 20 log10 R_A(f) + 2.00`` dB (``-inf`` at 0 Hz).

    ``R_A(f) = f4^2 f^4 / ((f^2 + f1^2) sqrt((f^2 + f2^2)(f^2 + f3^2)) (f^2 + f4^2))`` with
    f1..f4 = 20.598997, 107.65265, 737.86223, 12194.217 Hz (Annex E of the standard).

    Parameters
    ----------
    f_hz : float or array, Hz (sign ignored)

    Returns
    -------
    array of the shape of ``f_hz``, dB
    """
    with np.errstate(divide="ignore"):
        return 10.0 * np.log10(a_power_gain(np.asarray(f_hz, dtype=np.float64)))


def a_power_gain(f: np.ndarray) -> np.ndarray:
    """A-weighting power gain ``10**(A(f)/10) = R_A(f)^2 10**(2.00/10)`` (0 at 0 Hz), of (F,) Hz.

    What a power spectrum is multiplied by (:func:`anavi.acoustics.levels.a_weighted_db`); the dB forms
    (:func:`a_weighting_db`, :func:`weighting_db` ``("A", f)``, the 1 kHz normalisation of the digital A
    filter) are computed from it.
    """
    f2 = f * f
    ra2 = (_F4**4 * f2**4) / ((f2 + _F1**2) ** 2 * (f2 + _F2**2) * (f2 + _F3**2) * (f2 + _F4**2) ** 2)
    return ra2 * 10.0 ** (-_A1000_DB / 10.0)
