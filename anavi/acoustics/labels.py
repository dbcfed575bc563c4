"""The paper's max-dB label and standard room-acoustic parameters of an impulse response (IR).

Everything here is a pure function of a mono IR ``ir`` ((N,) float, arbitrary linear units as the
simulator writes them), its ``sample_rate`` (Hz) and a :class:`~anavi.config.LabelsParams`.
Computation is in float64 whatever the input dtype.

The label (paper appendix, eqs. 2-7; FACTS.md "The label")
    ``W = FFT(ir)`` (full, unnormalised FFT of the raw samples), ``I(f) = |W(f)|^2 / (rho c)``,
    ``I_max = max_f I(f)`` clipped to ``intensity_clip``, ``dB = 10 log10(I_max) + db_offset`` and
    ``y = dB / db_norm`` clamped to [0, 1].  For a real IR ``|W|`` is symmetric, so the maximum is
    taken over the ``rfft`` bins (0 .. fs/2), which hold every distinct value of the full FFT: the
    result is the paper's to rounding (tested against ``np.fft.fft``).  Note that the 0 Hz bin is
    ``(sum ir)^2``: FACTS.md measured that same-room labels are mostly set by it, hence
    :func:`max_db_frequency_hz` and the audible-band variant :func:`audible_max_db` (the same maximum
    over the bins with ``audible_band_hz[0] <= f <= audible_band_hz[1]``).

Levels (same reference as the label)
    ``energy_db = 10 log10(sum(ir^2) / (rho c)) + db_offset``.  By Parseval ``sum(ir^2)`` is the mean of
    ``|W_k|^2`` over the N FFT bins, so ``energy_db`` is the paper's intensity averaged over frequency
    instead of maximised: a flat-spectrum IR (a unit impulse) has ``energy_db == max_db`` (93.77 dB),
    and ``energy_db <= max_db`` whenever the label is not clipped.  ``a_weighted_db`` is the same mean
    after weighting ``|W(f)|^2`` by the IEC 61672-1 A-weighting power gain (so 0 Hz counts zero), and
    ``band_energy_db_<fc>`` the same sum restricted to the FFT bins of the octave band
    ``[fc / sqrt 2, fc sqrt 2)`` (brick-wall masks: the bands partition the spectrum exactly).  Levels
    are not clipped; a band with zero energy is ``-inf``, a band above Nyquist ``nan``.

Decay (ISO 3382-1 style; all computed on ``ir / max|ir|``, so they do not depend on its scale)
    * Onset: the first sample whose ``|ir|`` reaches -20 dB of ``max |ir|``; the direct sound is the
      largest ``|ir|`` within 1 ms after the onset.
    * Energy decay curve (EDC): Schroeder backward integration of ``ir^2`` from the onset, in dB re
      its value at the onset.  Noise floor handling (a simplified Lundeby et al. 1995 iteration):
      ``ir^2`` is averaged in 10 ms blocks; the noise is the mean of the last 10 % of the IR; a line
      fitted (dB vs s) from the loudest block down to 10 dB above the noise gives the crosspoint with
      the noise; the block length is then set to 1/5 of the time of a 10 dB decay, and up to five
      times the noise is re-estimated from the samples after "crosspoint + 10 dB of decay" (at least
      the last 10 %), the late slope re-fitted over the 20 dB range ending 5 dB above the noise, and
      the crosspoint moved.  The integration stops at the crosspoint and the energy of the fitted
      exponential beyond it is added (Lundeby's compensation).  An IR whose last 10 % is more than
      120 dB below its loudest block is taken as noise-free: it is integrated to its last sample above
      that level, with the same compensation from a fit over the whole decay.  An IR whose loudest
      block is less than 20 dB above its noise has no usable decay: all decay times are ``nan``.
    * ``T30``/``T20``/``EDT``: least-squares line through the EDC (dB vs s) between -5 and -35 dB,
      -5 and -25 dB, 0 and -10 dB, extrapolated to -60 dB (``-60 / slope``).  ``nan`` unless the EDC
      ends (at the crosspoint, compensation included) at least 10 dB below the lower limit, as
      ISO 3382-1 asks of the noise floor: T30 needs 45 dB of decay above the noise, T20 35 dB, EDT
      20 dB; an IR cut short before that is ``nan`` too.  Also ``nan`` if the slope is not negative.
    * Per octave band: zero-phase Butterworth band-pass (order 3, ``sosfiltfilt``, i.e. an effective
      6th-order magnitude response ``|H|^2``) at ``fc / sqrt 2 .. fc sqrt 2`` (a high-pass when the
      upper edge is at or above 0.99 Nyquist, ``nan`` when the lower edge is), then the same EDC and
      T30, from the broadband onset.
    * ``C50 = 10 log10(E[t0, t0 + c50_ms) / E[t0 + c50_ms, end))`` with ``t0`` the onset;
      ``DRR = 10 log10(E[direct window] / E[after the window])``, the window being
      ``+-direct_window_ms`` around the direct-sound peak.  Both are ``+inf`` when the late part is
      silent.

Timing (2-core Xeon, 4 s IR at 44.1 kHz): :func:`acoustic_parameters` about 32 ms, of which the six
band filters with their EDCs take about 25 ms; :func:`max_db` about 2-3 ms.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from functools import lru_cache
from typing import NamedTuple

import numpy as np
from scipy import signal

from anavi.config import LabelsParams

__all__ = [
    "PARAMETER_KEYS",
    "IRError",
    "a_weighted_db",
    "a_weighting_db",
    "acoustic_parameters",
    "audible_max_db",
    "band_energy_db",
    "band_t20",
    "band_t30",
    "c50",
    "drr",
    "edt",
    "energy_db",
    "energy_decay_curve",
    "max_db",
    "max_db_batch",
    "max_db_frequency_hz",
    "normalised_label",
    "octave_band_edges",
    "onset_index",
    "parameter_keys",
    "rt60_t30",
    "t20",
    "validate_ir",
]


class IRError(ValueError):
    """An impulse response that cannot be analysed; the message names where it came from."""


_DEFAULT = LabelsParams()

# IEC 61672-1:2013 Annex E: pole frequencies (Hz) and the 1 kHz normalisation of the A-weighting.
_F1, _F2, _F3, _F4 = 20.598997, 107.65265, 737.86223, 12194.217
_A1000_DB = -2.000

_BLOCK_S = 0.010            # initial block length of the envelope for the noise floor estimate
_NOISE_TAIL = 0.10          # noise is first estimated from this last fraction of the IR
_NOISE_FREE_DB = 120.0      # last 10 % this far below the loudest block: a noise-free IR
_MIN_RANGE_DB = 20.0        # loudest block less than this above the noise: no usable decay
_MARGIN_DB = 10.0          # the EDC must end this far below the bottom of a fit range (ISO 3382-1)
_ONSET_DB = -20.0           # ISO 3382-1 onset threshold re the peak
_PEAK_SEARCH_S = 1e-3       # the direct-sound peak is searched this long after the onset
_BAND_ORDER = 3             # Butterworth order of each octave band-pass (doubled by filtfilt)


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


# ------------------------------------------------------------------------------------ the label
def max_db(ir: np.ndarray, params: LabelsParams | None = None, *, where: str = "ir") -> float:
    """The paper's label: max over frequency of the IR's intensity, in dB (eqs. 2-6).

    Parameters
    ----------
    ir : (N,) float
        Impulse response samples (raw simulator units).
    params : LabelsParams, optional
        ``rho_kg_m3``, ``c_m_s``, ``intensity_clip``, ``db_offset``; defaults if omitted.
    where : str
        Named in error messages.

    Returns
    -------
    float
        ``10 log10(clip(max_f |FFT(ir)|^2 / (rho c))) + 120``, dB, in [0, 128] with the defaults.
    """
    p = _params(params)
    return _label(float(_power(_as_ir(ir, where)).max()), p)


def normalised_label(db: float | np.ndarray, params: LabelsParams | None = None) -> float | np.ndarray:
    """Training target ``y = db / db_norm`` clamped to [0, 1] (eq. 7); ``nan`` stays ``nan``.

    Parameters
    ----------
    db : float or array
        Label(s) in dB.

    Returns
    -------
    float or array (same shape as ``db``)
    """
    y = np.clip(np.asarray(db, dtype=np.float64) / _params(params).db_norm, 0.0, 1.0)
    return float(y) if y.ndim == 0 else y


def max_db_frequency_hz(ir: np.ndarray, sample_rate: float, *, where: str = "ir") -> float:
    """Frequency (Hz, >= 0) of the FFT bin that sets :func:`max_db` (the lowest one on ties).

    Parameters
    ----------
    ir : (N,) float
    sample_rate : float, Hz

    Returns
    -------
    float
        ``k * sample_rate / N`` for the maximising rfft bin ``k``; 0.0 when the DC gain sets the label.
    """
    x = _as_ir(ir, where)
    fs = _check_rate(sample_rate, where)
    return float(np.argmax(_power(x))) * fs / x.size


def _audible(power: np.ndarray, n: int, fs: float, p: LabelsParams) -> tuple[float, float]:
    """(audible max dB, its frequency Hz) from rfft power; (nan, nan) when no bin is in the band."""
    k_lo = math.ceil(p.audible_band_hz[0] * n / fs - 1e-9)
    k_hi = min(math.floor(p.audible_band_hz[1] * n / fs + 1e-9), power.size - 1)
    if k_hi < k_lo:
        return math.nan, math.nan
    k = k_lo + int(np.argmax(power[k_lo:k_hi + 1]))
    return _label(float(power[k]), p), k * fs / n


def audible_max_db(ir: np.ndarray, sample_rate: float, params: LabelsParams | None = None,
                   *, where: str = "ir") -> float:
    """:func:`max_db` restricted to the FFT bins with ``audible_band_hz[0] <= |f| <= audible_band_hz[1]``.

    Parameters
    ----------
    ir : (N,) float
    sample_rate : float, Hz
    params : LabelsParams, optional

    Returns
    -------
    float
        dB, same clip and reference as :func:`max_db`; ``nan`` when the IR is too short to have an FFT
        bin in the band (bin spacing ``sample_rate / N``).  Always ``<= max_db``.
    """
    p = _params(params)
    x = _as_ir(ir, where)
    return _audible(_power(x), x.size, _check_rate(sample_rate, where), p)[0]


def max_db_batch(irs: Sequence[np.ndarray] | np.ndarray, params: LabelsParams | None = None,
                 *, max_samples_per_fft: int = 1 << 23) -> np.ndarray:
    """:func:`max_db` of many IRs: IRs of equal length share one batched FFT.

    Parameters
    ----------
    irs : sequence of (N_i,) float, or (B, N) array
        IRs (lengths may differ; they are never zero-padded, since padding would change the bins).
    params : LabelsParams, optional
    max_samples_per_fft : int
        Memory cap: at most this many samples go through one ``rfft`` call.

    Returns
    -------
    (B,) float64
        Labels in dB, in input order.
    """
    p = _params(params)
    arrays = [_as_ir(a, f"irs[{i}]") for i, a in enumerate(irs)]
    out = np.empty(len(arrays))
    by_len: dict[int, list[int]] = {}
    for i, a in enumerate(arrays):
        by_len.setdefault(a.size, []).append(i)
    for n, idx in by_len.items():
        step = max(1, max_samples_per_fft // n)
        for s in range(0, len(idx), step):
            rows = idx[s:s + step]
            w = np.fft.rfft(np.stack([arrays[i] for i in rows]), axis=-1)
            pmax = (w.real * w.real + w.imag * w.imag).max(axis=-1)
            out[rows] = _intensity_db(pmax, p, clip=True)
    return out


# ------------------------------------------------------------------------------------- levels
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
        return 10.0 * np.log10(_a_power(np.asarray(f_hz, dtype=np.float64)))


def _a_power(f: np.ndarray) -> np.ndarray:
    """A-weighting power gain ``10**(A(f)/10)`` (0 at 0 Hz)."""
    f2 = f * f
    ra2 = (_F4**4 * f2**4) / ((f2 + _F1**2) ** 2 * (f2 + _F2**2) * (f2 + _F3**2) * (f2 + _F4**2) ** 2)
    return ra2 * 10.0 ** (-_A1000_DB / 10.0)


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
    w = _bin_weights(n) * _a_power(np.fft.rfftfreq(n, 1.0 / fs))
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


def octave_band_edges(fc_hz: float) -> tuple[float, float]:
    """Base-2 octave band edges ``(fc / sqrt 2, fc * sqrt 2)``, Hz."""
    return fc_hz / math.sqrt(2.0), fc_hz * math.sqrt(2.0)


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


# -------------------------------------------------------------------------------------- decay
def onset_index(ir: np.ndarray, *, where: str = "ir") -> int:
    """Index of the first sample with ``|ir| >= max|ir| * 10**(-20/20)`` (ISO 3382-1 onset)."""
    return _onset(np.abs(_as_ir(ir, where)))


def _unit_peak(x: np.ndarray) -> np.ndarray:
    """``x / max|x|``: decay measures are ratios, and this keeps ``x**2`` from underflowing."""
    return x / np.abs(x).max()


def _onset(a: np.ndarray) -> int:
    return int(np.argmax(a >= a.max() * 10.0 ** (_ONSET_DB / 20.0)))


def _direct_peak(a: np.ndarray, onset: int, fs: float) -> int:
    m = max(1, round(_PEAK_SEARCH_S * fs))
    return onset + int(np.argmax(a[onset:onset + m + 1]))


def _blocks(e: np.ndarray, blk: int) -> tuple[np.ndarray, np.ndarray]:
    """Mean of ``e`` in consecutive blocks of ``blk`` samples and the block centres (in samples)."""
    nb = e.size // blk
    return e[:nb * blk].reshape(nb, blk).mean(axis=1), (np.arange(nb) + 0.5) * blk


def _linfit(t: np.ndarray, y: np.ndarray) -> tuple[float, float]:
    """Least-squares ``y = a + b t``; returns (a, b)."""
    tm, ym = t.mean(), y.mean()
    dt = t - tm
    b = float((dt * (y - ym)).sum() / (dt * dt).sum())  # not np.dot: BLAS is slow on these CPUs
    return float(ym - b * tm), b


def _first_below(levels: np.ndarray, start: int, threshold: float) -> int:
    """First index >= start with ``levels < threshold``; ``len(levels)`` if none."""
    hit = np.flatnonzero(levels[start:] < threshold)
    return start + int(hit[0]) if hit.size else levels.size


class _Truncation(NamedTuple):
    n_keep: int        # samples of e (from the onset) to integrate
    tail: float        # energy (sum of squared samples) of the fitted exponential beyond n_keep
    usable: bool       # False: no decay above the noise floor


def _tail_energy(a: float, b: float, t_s: float, fs: float) -> float:
    """Energy beyond ``t_s`` of the per-sample energy ``10**((a + b t)/10)`` (b in dB/s, < 0)."""
    if not b < 0:
        return 0.0
    k = -b * math.log(10.0) / 10.0                    # 1/s
    return 10.0 ** ((a + b * t_s) / 10.0) * fs / k


def _truncation(e: np.ndarray, fs: float) -> _Truncation:
    """Where to stop the Schroeder integral of ``e = ir[onset:]^2`` (see the module docstring)."""
    m = e.size
    blk = max(1, round(_BLOCK_S * fs))
    if m // blk < 4:
        return _Truncation(m, 0.0, True)
    be, tb = _blocks(e, blk)
    top = float(be.max())
    i_top = int(np.argmax(be))
    floor = top * 1e-15
    noise = float(e[int(m * (1.0 - _NOISE_TAIL)):].mean())

    if noise <= top * 10.0 ** (-_NOISE_FREE_DB / 10.0):
        # Noise-free: integrate to the last sample above the threshold, compensate with the decay fit.
        n_keep = int(np.flatnonzero(e > top * 10.0 ** (-_NOISE_FREE_DB / 10.0))[-1]) + 1
        last = min(n_keep // blk, be.size)
        tail = 0.0
        if last - i_top >= 2:
            a, b = _linfit(tb[i_top:last] / fs, 10.0 * np.log10(be[i_top:last] + floor))
            tail = _tail_energy(a, b, n_keep / fs, fs)
        return _Truncation(n_keep, tail, True)

    lv = 10.0 * np.log10(be + floor)
    ln = 10.0 * math.log10(noise)
    if lv[i_top] - ln < _MIN_RANGE_DB:
        return _Truncation(m, 0.0, False)
    j = _first_below(lv, i_top, ln + 10.0)
    if j - i_top < 2:
        j = min(be.size, i_top + 2)
    a, b = _linfit(tb[i_top:j] / fs, lv[i_top:j])
    if not b < 0:
        return _Truncation(m, 0.0, False)
    tc = min(max((ln - a) / b, 0.0), m / fs)
    # Lundeby step 5: 1/5 of a 10 dB decay per block (1 sample .. 50 ms).
    blk = int(min(max(round(fs * (10.0 / -b) / 5.0), 1), round(0.05 * fs)))
    be, tb = _blocks(e, blk)
    if be.size >= 4:
        lv = 10.0 * np.log10(be + floor)
        i_top = int(np.argmax(be))
        for _ in range(5):
            start = min(int((tc - 10.0 / b) * fs), int(m * (1.0 - _NOISE_TAIL)))
            ln = 10.0 * math.log10(max(float(e[start:].mean()), floor))
            hi = _first_below(lv, i_top, ln + 25.0)
            lo = _first_below(lv, hi, ln + 5.0)
            if lo - hi >= 2:
                a2, b2 = _linfit(tb[hi:lo] / fs, lv[hi:lo])
                if b2 < 0:
                    a, b = a2, b2
            tc_new = min(max((ln - a) / b, 0.0), m / fs)
            done = abs(tc_new - tc) < blk / fs
            tc = tc_new
            if done:
                break
    n_keep = min(max(round(tc * fs), 1), m)
    return _Truncation(n_keep, _tail_energy(a, b, n_keep / fs, fs), True)


def _edc(e: np.ndarray, fs: float) -> tuple[np.ndarray, bool]:
    """Linear EDC re its first value (1.0 first) over the kept samples, and whether it is usable."""
    tr = _truncation(e, fs)
    s = np.cumsum(e[:tr.n_keep][::-1])[::-1] + tr.tail
    return s / s[0], tr.usable


def _decay_time(edc: np.ndarray, usable: bool, fs: float, hi_db: float, lo_db: float) -> float:
    """-60 / slope (s) of the LS line through the EDC (dB) between ``hi_db`` and ``lo_db``.

    ``edc`` is the linear EDC of :func:`_edc` (non-increasing, 1.0 first); ``nan`` when the EDC does
    not end at least ``_MARGIN_DB`` below ``lo_db``, fewer than 3 samples lie in the range, or the
    slope is not negative.
    """
    if not usable or edc[-1] > 10.0 ** ((lo_db - _MARGIN_DB) / 10.0):
        return math.nan
    neg = -edc                                      # non-decreasing
    i_lo = int(np.searchsorted(neg, -(10.0 ** (lo_db / 10.0)), side="left"))
    if i_lo >= edc.size:
        return math.nan
    i_hi = int(np.searchsorted(neg, -(10.0 ** (hi_db / 10.0)), side="left"))
    if i_lo - i_hi < 2:
        return math.nan
    seg = edc[i_hi:i_lo + 1]
    if not (seg > 0).all():
        return math.nan
    _, b = _linfit(np.arange(i_hi, i_lo + 1) / fs, 10.0 * np.log10(seg))
    return -60.0 / b if b < 0 else math.nan


def energy_decay_curve(ir: np.ndarray, sample_rate: float, *, where: str = "ir") -> np.ndarray:
    """Schroeder energy decay curve from the onset, noise-truncated and compensated, dB.

    Parameters
    ----------
    ir : (N,) float
    sample_rate : float, Hz

    Returns
    -------
    (M,) float64
        EDC in dB re its value at the onset (0 dB first), sample ``i`` at ``(onset + i) / sample_rate``
        seconds; ``M`` stops at the noise crosspoint (see the module docstring).
    """
    x = _unit_peak(_as_ir(ir, where))
    fs = _check_rate(sample_rate, where)
    with np.errstate(divide="ignore"):
        return 10.0 * np.log10(_edc(x[_onset(np.abs(x)):] ** 2, fs)[0])


def _decay_times(x: np.ndarray, fs: float) -> tuple[float, float, float]:
    x = _unit_peak(x)
    edc, ok = _edc(x[_onset(np.abs(x)):] ** 2, fs)
    return (_decay_time(edc, ok, fs, -5.0, -35.0), _decay_time(edc, ok, fs, -5.0, -25.0),
            _decay_time(edc, ok, fs, 0.0, -10.0))


def rt60_t30(ir: np.ndarray, sample_rate: float, *, where: str = "ir") -> float:
    """Reverberation time from the EDC's -5..-35 dB line (T30), s; ``nan`` if it does not decay 35 dB."""
    return _decay_times(_as_ir(ir, where), _check_rate(sample_rate, where))[0]


def t20(ir: np.ndarray, sample_rate: float, *, where: str = "ir") -> float:
    """Reverberation time from the EDC's -5..-25 dB line (T20), s; ``nan`` if it does not decay 25 dB."""
    return _decay_times(_as_ir(ir, where), _check_rate(sample_rate, where))[1]


def edt(ir: np.ndarray, sample_rate: float, *, where: str = "ir") -> float:
    """Early decay time from the EDC's 0..-10 dB line, times 6, s; ``nan`` if it does not decay 10 dB."""
    return _decay_times(_as_ir(ir, where), _check_rate(sample_rate, where))[2]


@lru_cache(maxsize=256)
def _band_sos(fc: float, fs: float) -> np.ndarray | None:
    lo, hi = octave_band_edges(fc)
    nyq = fs / 2.0
    if lo >= 0.99 * nyq:
        return None
    if hi >= 0.99 * nyq:
        return signal.butter(_BAND_ORDER, lo, btype="highpass", fs=fs, output="sos")
    return signal.butter(_BAND_ORDER, [lo, hi], btype="bandpass", fs=fs, output="sos")


def _band_t30(x: np.ndarray, fs: float, bands: Sequence[float], onset: int,
              hi_db: float = -5.0, lo_db: float = -35.0) -> np.ndarray:
    # Trailing exact zeros (a zero-padded IR) carry nothing but filter ringing: drop them and keep
    # 50 ms of zeros after the last non-zero sample for the ringing; 5 ms of zeros before sample 0
    # give the zero-phase filter a zero state at the start whatever x[0] is.
    n = min(x.size, int(np.flatnonzero(x)[-1]) + 1)
    pre, post = max(1, round(0.005 * fs)), max(1, round(0.05 * fs))
    xp = np.concatenate([np.zeros(pre), x[:n], np.zeros(post)])
    stop = pre + min(x.size, n + post)
    out = np.full(len(bands), math.nan)
    for i, fc in enumerate(bands):
        sos = _band_sos(float(fc), fs)
        if sos is None:
            continue
        y = signal.sosfiltfilt(sos, xp, padtype=None)[pre + onset:stop]
        e = y * y
        if not e.any():
            continue
        edc, ok = _edc(e, fs)
        out[i] = _decay_time(edc, ok, fs, hi_db, lo_db)
    return out


def band_t30(ir: np.ndarray, sample_rate: float, params: LabelsParams | None = None,
             *, where: str = "ir") -> np.ndarray:
    """T30 per octave band (zero-phase order-3 Butterworth band-pass, then the broadband method), s.

    Parameters
    ----------
    ir : (N,) float
    sample_rate : float, Hz
    params : LabelsParams, optional
        ``octave_bands_hz`` gives the centre frequencies.

    Returns
    -------
    (B,) float64, s; ``nan`` for a band above Nyquist or one that does not decay 35 dB.
    """
    p = _params(params)
    x = _as_ir(ir, where)
    fs = _check_rate(sample_rate, where)
    x = _unit_peak(x)
    return _band_t30(x, fs, p.octave_bands_hz, _onset(np.abs(x)))


def band_t20(ir: np.ndarray, sample_rate: float, params: LabelsParams | None = None,
             *, where: str = "ir") -> np.ndarray:
    """T20 per octave band (the EDC's -5..-25 dB line, band-passed as :func:`band_t30`), s.

    Returns
    -------
    (B,) float64, s; ``nan`` for a band above Nyquist or one that does not decay 25 dB.
    """
    p = _params(params)
    x = _unit_peak(_as_ir(ir, where))
    fs = _check_rate(sample_rate, where)
    return _band_t30(x, fs, p.octave_bands_hz, _onset(np.abs(x)), -5.0, -25.0)


def _ratio_db(num: float, den: float) -> float:
    if den <= 0.0:
        return math.inf
    return 10.0 * math.log10(num / den) if num > 0 else -math.inf


def c50(ir: np.ndarray, sample_rate: float, params: LabelsParams | None = None,
        *, where: str = "ir") -> float:
    """Clarity ``10 log10(E[t0, t0 + c50_ms) / E[t0 + c50_ms, end))``, dB, ``t0`` = onset.

    Parameters
    ----------
    ir : (N,) float
    sample_rate : float, Hz
    params : LabelsParams, optional
        ``c50_ms`` (50 by default).

    Returns
    -------
    float, dB; ``+inf`` when nothing arrives after ``t0 + c50_ms``.
    """
    p = _params(params)
    x = _as_ir(ir, where)
    fs = _check_rate(sample_rate, where)
    x = _unit_peak(x)
    return _c50(x * x, _onset(np.abs(x)), fs, p)


def _c50(e: np.ndarray, onset: int, fs: float, p: LabelsParams) -> float:
    split = onset + round(p.c50_ms * 1e-3 * fs)
    return _ratio_db(float(e[onset:split].sum()), float(e[split:].sum()))


def drr(ir: np.ndarray, sample_rate: float, params: LabelsParams | None = None,
        *, where: str = "ir") -> float:
    """Direct-to-reverberant ratio, dB.

    The direct sound is the largest ``|ir|`` within 1 ms after the onset (first sample at -20 dB of
    the peak); its window is ``peak +- direct_window_ms``; the reverberant part is everything after the
    window (the samples before it are pre-delay and are ignored).

    Parameters
    ----------
    ir : (N,) float
    sample_rate : float, Hz
    params : LabelsParams, optional
        ``direct_window_ms`` (2.5 by default).

    Returns
    -------
    float, dB; ``+inf`` when nothing follows the direct window.
    """
    p = _params(params)
    x = _as_ir(ir, where)
    fs = _check_rate(sample_rate, where)
    x = _unit_peak(x)
    a = np.abs(x)
    return _drr(x * x, _direct_peak(a, _onset(a), fs), fs, p)


def _drr(e: np.ndarray, peak: int, fs: float, p: LabelsParams) -> float:
    h = round(p.direct_window_ms * 1e-3 * fs)
    return _ratio_db(float(e[max(0, peak - h):peak + h + 1].sum()), float(e[peak + h + 1:].sum()))


# ----------------------------------------------------------------------------------- all at once
def _band_tag(fc: float) -> str:
    return str(int(fc)) if float(fc).is_integer() else f"{fc:g}".replace(".", "p")


def parameter_keys(params: LabelsParams | None = None) -> tuple[str, ...]:
    """Keys of :func:`acoustic_parameters`, in order, for the bands of ``params``."""
    bands = _params(params).octave_bands_hz
    return (
        "max_db", "y", "max_db_freq_hz",
        "audible_max_db", "audible_y", "audible_max_db_freq_hz",
        "energy_db", "a_weighted_db",
        "rt60_s", "t20_s", "edt_s",
        "c50_db", "drr_db", "onset_s",
        *(f"band_energy_db_{_band_tag(fc)}" for fc in bands),
        *(f"band_t30_s_{_band_tag(fc)}" for fc in bands),
    )


#: Keys of :func:`acoustic_parameters` with the default ``octave_bands_hz`` (125 .. 4000 Hz).
#: Units are in the names: dB (``_db``, ``max_db``), s (``_s``), Hz (``_hz``); ``y`` and
#: ``audible_y`` are the normalised labels in [0, 1].
PARAMETER_KEYS: tuple[str, ...] = parameter_keys(_DEFAULT)


def acoustic_parameters(ir: np.ndarray, sample_rate: float, params: LabelsParams | None = None,
                        *, where: str = "ir") -> dict[str, float]:
    """The label and every acoustic parameter of one IR, computed with one FFT.

    Parameters
    ----------
    ir : (N,) float
        Impulse response samples.
    sample_rate : float, Hz
    params : LabelsParams, optional
    where : str
        Named in error messages.

    Returns
    -------
    dict[str, float]
        Keys :func:`parameter_keys` (``PARAMETER_KEYS`` for the default bands), in that order:
        ``max_db`` (dB, the paper's label), ``y`` ([0, 1]), ``max_db_freq_hz`` (Hz),
        ``audible_max_db`` (dB), ``audible_y``, ``audible_max_db_freq_hz`` (Hz), ``energy_db`` (dB),
        ``a_weighted_db`` (dB), ``rt60_s`` (T30, s), ``t20_s`` (s), ``edt_s`` (s), ``c50_db`` (dB),
        ``drr_db`` (dB), ``onset_s`` (s, time of the onset from sample 0), ``band_energy_db_<fc>``
        (dB), ``band_t30_s_<fc>`` (s).  ``nan``/``inf`` as described in the module docstring.

    Raises
    ------
    IRError
        Unusable IR or sample rate.
    """
    p = _params(params)
    x = _as_ir(ir, where)
    fs = _check_rate(sample_rate, where)
    n = x.size
    power = _power(x)
    k_max = int(np.argmax(power))
    label = _label(float(power[k_max]), p)
    aud, aud_f = _audible(power, n, fs, p)
    xn = _unit_peak(x)                     # decay measures on the peak-normalised IR
    a_abs = np.abs(xn)
    e = xn * xn
    onset = _onset(a_abs)
    edc, ok = _edc(e[onset:], fs)
    bands = p.octave_bands_hz
    b_energy = _intensity_db(_band_energy(power, n, fs, bands), p, clip=False)
    b_t30 = _band_t30(xn, fs, bands, onset)
    values: list[float] = [
        label, normalised_label(label, p), k_max * fs / n,
        aud, normalised_label(aud, p), aud_f,
        float(_intensity_db(float((x * x).sum()), p, clip=False)),
        float(_intensity_db(_a_energy(power, n, fs), p, clip=False)),
        _decay_time(edc, ok, fs, -5.0, -35.0), _decay_time(edc, ok, fs, -5.0, -25.0),
        _decay_time(edc, ok, fs, 0.0, -10.0),
        _c50(e, onset, fs, p), _drr(e, _direct_peak(a_abs, onset, fs), fs, p), onset / fs,
        *(float(v) for v in b_energy), *(float(v) for v in b_t30),
    ]
    return dict(zip(parameter_keys(p), values, strict=True))
