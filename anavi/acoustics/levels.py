"""Energy levels of an impulse response (IR), with the same reference as the paper's label.

``energy_db = 10 log10(sum(ir^2) / (rho c)) + db_offset``.  By Parseval ``sum(ir^2)`` is the mean of
``|W_k|^2`` over the N FFT bins, so ``energy_db`` is the paper's intensity averaged over frequency
instead of maximised: a flat-spectrum IR (a unit impulse) has ``energy_db == max_db`` (93.77 dB),
and ``energy_db <= max_db`` whenever the label is not clipped.  ``a_weighted_db`` is the same mean
after weighting ``|W(f)|^2`` by the IEC 61672-1 A-weighting power gain (so 0 Hz counts zero), and
``band_energy_db_<fc>`` the same sum restricted to the FFT bins of the octave band
``[fc / sqrt 2, fc sqrt 2)`` (brick-wall masks: the bands partition the spectrum exactly).  Levels
are not clipped; a band with zero energy is ``-inf``, a band above Nyquist ``nan``.

Conventions of the IR (shape, units, checks) as in :mod:`anavi.acoustics.ir`.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from functools import lru_cache

import numpy as np

from anavi.acoustics.ir import _as_ir, _bin_weights, _check_rate, _intensity_db, _params, _power
from anavi.acoustics.weighting import a_power_gain
from anavi.config import LabelsParams

__all__ = ["a_weighted_db", "band_energy_db", "energy_db", "octave_band_edges"]


def energy_db(ir: np.ndarray, params: LabelsParams | None = None, *, where: str = "ir") -> float:
    """Broadband energy level ``10 log10(sum(ir^2) / (rho c)) + db_offset``, dB (not clipped).

    Equal to the paper's intensity averaged over the N FFT bins (Parseval), so a unit impulse gives
    the same 93.77 dB as its :func:`max_db`, and ``energy_db <= max_db`` unless the label is clipped.

    Parameters
    ----------
    ir : (N,) float
    params : LabelsParams, optional

    Returns
    -------
    float, dB
    """
    x = _as_ir(ir, where)
    return float(_intensity_db(float((x * x).sum()), _params(params), clip=False))


@lru_cache(maxsize=8)
def _a_bin_weights(n: int, fs: float) -> np.ndarray:
    """A-weighting power gain times the bin multiplicity at the rfft bins of an N-sample IR (read-only)."""
    w = _bin_weights(n) * a_power_gain(np.fft.rfftfreq(n, 1.0 / fs))
    w.flags.writeable = False
    return w


def _a_energy(power: np.ndarray, n: int, fs: float) -> float:
    """``(1/N) sum over all N FFT bins of 10**(A(f)/10) |W|^2``."""
    return float((_a_bin_weights(n, fs) * power).sum()) / n


def a_weighted_db(ir: np.ndarray, sample_rate: float, params: LabelsParams | None = None,
                  *, where: str = "ir") -> float:
    """A-weighted energy level: :func:`energy_db` of the IR heard through the A-weighting, dB.

    ``10 log10((1/N) sum_k 10**(A(f_k)/10) |W_k|^2 / (rho c)) + db_offset`` over all N FFT bins
    (``f_k`` = the bin's absolute frequency), i.e. the weighting is applied in the frequency domain
    and the energy summed by Parseval.  Sub-audio content (0 Hz included) counts almost nothing.

    Parameters
    ----------
    ir : (N,) float
    sample_rate : float, Hz
    params : LabelsParams, optional

    Returns
    -------
    float, dB (``-inf`` if the IR has no energy away from 0 Hz)
    """
    x = _as_ir(ir, where)
    fs = _check_rate(sample_rate, where)
    e = _a_energy(_power(x), x.size, fs)
    return float(_intensity_db(e, _params(params), clip=False))


def exact_octave_centre(fc_hz: float) -> float:
    """The base-2 octave centre ``1000 x 2^k`` a nominal centre stands for (63 -> 62.5, 31.5 -> 31.25, 16000 ->
    16000), Hz; a centre more than 5 % off every base-2 octave is kept as it is."""
    k = round(math.log2(fc_hz / 1000.0))
    exact = 1000.0 * 2.0**k
    return exact if abs(fc_hz / exact - 1.0) <= 0.05 else fc_hz


def octave_band_edges(fc_hz: float) -> tuple[float, float]:
    """Base-2 octave band edges ``(fc / sqrt 2, fc * sqrt 2)`` of the exact centre (:func:`exact_octave_centre`:
    the nominal 63 Hz band is 44.2-88.4 Hz), Hz, so that adjacent nominal bands tile without overlap."""
    fc = exact_octave_centre(fc_hz)
    return fc / math.sqrt(2.0), fc * math.sqrt(2.0)


def _band_energy(power: np.ndarray, n: int, fs: float, bands: Sequence[float]) -> np.ndarray:
    freqs = np.fft.rfftfreq(n, 1.0 / fs)
    wp = _bin_weights(n) * power
    csum = np.concatenate([[0.0], np.cumsum(wp)])
    out = np.empty(len(bands))
    for i, fc in enumerate(bands):
        lo, hi = octave_band_edges(fc)
        if lo >= fs / 2:
            out[i] = math.nan
            continue
        k0, k1 = np.searchsorted(freqs, [lo, hi], side="left")
        out[i] = (csum[k1] - csum[k0]) / n if k1 > k0 else math.nan
    return out


def band_energy_db(ir: np.ndarray, sample_rate: float, params: LabelsParams | None = None,
                   *, where: str = "ir") -> np.ndarray:
    """Energy level per octave band (brick-wall FFT masks ``[fc/sqrt 2, fc sqrt 2)``), dB.

    Same reference as :func:`energy_db`; the band energies of all bands tiling the spectrum sum to
    the broadband energy.

    Parameters
    ----------
    ir : (N,) float
    sample_rate : float, Hz
    params : LabelsParams, optional
        ``octave_bands_hz`` gives the centre frequencies.

    Returns
    -------
    (B,) float64, dB per band in ``octave_bands_hz`` order; ``-inf`` for a silent band, ``nan`` for a
    band with no FFT bin (above Nyquist or narrower than the bin spacing).
    """
    p = _params(params)
    x = _as_ir(ir, where)
    fs = _check_rate(sample_rate, where)
    return _intensity_db(_band_energy(_power(x), x.size, fs, p.octave_bands_hz), p, clip=False)
