"""Decay measures of an impulse response (IR): onset, energy decay curve, T30/T20/EDT, per-band T30, C50, DRR.

ISO 3382-1 style; all computed on ``ir / max|ir|``, so they do not depend on its scale.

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
      -5 and -25 dB, 0 and -10 dB, extrapolated to -60 dB (``-60 / slope``).  A measure the IR cannot
      show is ``nan``, with one of :data:`DECAY_REASONS` saying why (:func:`decay_report`):
      ``no_decay`` (the loudest block less than 20 dB above the noise, a decay or fitted line that does
      not fall, or an EDC of fewer than 3 samples: flat noise, a lone impulse); ``too_short_decay_range``
      (the EDC, noise-truncated and compensated, does not end at least 10 dB below the lower limit of
      the range, as ISO 3382-1 asks of the noise floor: T30 needs 45 dB of decay above the noise, T20
      35 dB, EDT 20 dB; an IR cut short before that is ``nan`` too); ``too_few_samples`` (fewer than 3
      EDC samples in the range: a decay faster than the sampling resolves); ``exceeds_ir_length`` (an
      estimate whose fitted line, started at 0 dB, would not reach the bottom of its range within the IR,
      ``T > (N / fs) 60 / |lo|``, which the IR cannot show: the stepwise EDC of a sparse IR gives EDTs of
      many times its length; see :func:`_longest_s`).
    * Per octave band: zero-phase Butterworth band-pass (order 3, ``sosfiltfilt``, i.e. an effective
      6th-order magnitude response ``|H|^2``) at ``fc / sqrt 2 .. fc sqrt 2`` (a high-pass when the
      upper edge is at or above 0.99 Nyquist, ``nan`` with reason ``above_nyquist`` when the lower edge
      is), then the same EDC and T30 with the same rules, from the broadband onset.
    * ``C50 = 10 log10(E[t0, t0 + c50_ms) / E[t0 + c50_ms, end))`` with ``t0`` the onset;
      ``DRR = 10 log10(E[direct window] / E[after the window])``, the window being
      ``+-direct_window_ms`` around the direct-sound peak.  Both are ``+inf`` when the late part is
      silent.

Conventions of the IR (shape, units, checks) as in :mod:`anavi.acoustics.ir`.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from functools import lru_cache
from typing import NamedTuple

import numpy as np
from scipy import signal

from anavi.acoustics.ir import _as_ir, _check_rate, _params
from anavi.acoustics.levels import octave_band_edges
from anavi.config import LabelsParams

__all__ = [
    "DECAY_REASONS",
    "band_t20",
    "band_t30",
    "c50",
    "decay_report",
    "drr",
    "edt",
    "energy_decay_curve",
    "onset_index",
    "t20",
    "t30",
]

_BLOCK_S = 0.010            # initial block length of the envelope for the noise floor estimate
_NOISE_TAIL = 0.10          # noise is first estimated from this last fraction of the IR
_NOISE_FREE_DB = 120.0      # last 10 % this far below the loudest block: a noise-free IR
_MIN_RANGE_DB = 20.0        # loudest block less than this above the noise: no usable decay
_MARGIN_DB = 10.0          # the EDC must end this far below the bottom of a fit range (ISO 3382-1)
_ONSET_DB = -20.0           # ISO 3382-1 onset threshold re the peak
_PEAK_SEARCH_S = 1e-3       # the direct-sound peak is searched this long after the onset
_BAND_ORDER = 3             # Butterworth order of each octave band-pass (doubled by filtfilt)

#: Why a decay measure is ``nan`` (``"ok"``: it is not); see the module docstring.
DECAY_REASONS: tuple[str, ...] = ("ok", "no_decay", "too_short_decay_range", "too_few_samples",
                                  "exceeds_ir_length", "above_nyquist")
#: (hi dB, lo dB) of the EDC range of each broadband measure
RANGES_DB: dict[str, tuple[float, float]] = {"t30": (-5.0, -35.0), "t20": (-5.0, -25.0), "edt": (0.0, -10.0)}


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


def _decay_time(edc: np.ndarray, usable: bool, fs: float, hi_db: float, lo_db: float,
                max_s: float = math.inf) -> tuple[float, str]:
    """(-60 / slope in s of the LS line through the EDC (dB) between ``hi_db`` and ``lo_db``, reason).

    ``edc`` is the linear EDC of :func:`_edc` (non-increasing, 1.0 first); ``max_s`` the longest time the
    IR can show for this range (:func:`_longest_s`), s.  The time is ``nan`` with a reason of :data:`DECAY_REASONS` other than ``"ok"`` when the
    decay is unusable or shorter than 3 samples, the EDC does not end at least ``_MARGIN_DB`` below
    ``lo_db``, fewer than 3 samples lie in the range, the slope is not negative or the time exceeds
    ``max_s``.
    """
    if not usable or edc.size < 3:
        return math.nan, "no_decay"
    if edc[-1] > 10.0 ** ((lo_db - _MARGIN_DB) / 10.0):
        return math.nan, "too_short_decay_range"
    neg = -edc                                      # non-decreasing
    i_lo = int(np.searchsorted(neg, -(10.0 ** (lo_db / 10.0)), side="left"))
    if i_lo >= edc.size:
        return math.nan, "too_short_decay_range"
    i_hi = int(np.searchsorted(neg, -(10.0 ** (hi_db / 10.0)), side="left"))
    if i_lo - i_hi < 2:
        return math.nan, "too_few_samples"
    seg = edc[i_hi:i_lo + 1]
    if not (seg > 0).all():
        return math.nan, "too_few_samples"
    _, b = _linfit(np.arange(i_hi, i_lo + 1) / fs, 10.0 * np.log10(seg))
    if not b < 0:
        return math.nan, "no_decay"
    t = -60.0 / b
    return (t, "ok") if t <= max_s else (math.nan, "exceeds_ir_length")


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


def _longest_s(n: int, fs: float, lo_db: float) -> float:
    """The longest decay time (s) an IR of ``n`` samples can show for a range ending at ``lo_db`` (dB, < 0):
    ``(n / fs) * 60 / |lo_db|``, the time of a line from 0 dB at the onset that reaches ``lo_db`` exactly at the
    IR's end (EDT <= 6 x the IR's length, T20 <= 2.4 x, T30 <= 1.71 x).  A longer estimate is ``nan``, reason
    ``exceeds_ir_length``: its fitted decay would not reach the bottom of its own range within the IR.  The
    one place that sets this bound.

    Why not the IR's length itself: the engine ends an IR when its energy does, so a room's ordinary decay
    times often exceed it (at full scale, median IR 0.51 s), and a 0.6 s EDT measured on a 0.5 s IR that falls
    45 dB is a measurement, not an extrapolation beyond the IR; that rule blanked about 45 % of each measure
    of 286 full-scale IRs, this one 16 % (T30), 5 % (T20), 0 % (EDT), while the stepwise EDCs of sparse IRs
    (EDT 4-24 s on 0.4-0.6 s IRs) stay ``nan``."""
    return n / fs * 60.0 / abs(lo_db)


def _decay_times(x: np.ndarray, fs: float) -> dict[str, tuple[float, str]]:
    """``{"t30" | "t20" | "edt": (s, reason)}`` of an IR (see :func:`decay_report`)."""
    x = _unit_peak(x)
    onset = _onset(np.abs(x))
    edc, ok = _edc(x[onset:] ** 2, fs)
    return {k: _decay_time(edc, ok, fs, hi, lo, _longest_s(x.size, fs, lo)) for k, (hi, lo) in RANGES_DB.items()}


def decay_report(ir: np.ndarray, sample_rate: float, *, where: str = "ir") -> dict[str, tuple[float, str]]:
    """T30, T20 and EDT of an IR with the reason of each: ``{"t30": (s, reason), "t20": ..., "edt": ...}``.

    Parameters
    ----------
    ir : (N,) float
    sample_rate : float, Hz

    Returns
    -------
    dict
        Time in s (``nan`` unless its reason is ``"ok"``) and a reason of :data:`DECAY_REASONS`.  No time
        exceeds what the IR can show, ``(N / sample_rate) 60 / |lo|`` for a range ending at ``lo`` dB.
    """
    return _decay_times(_as_ir(ir, where), _check_rate(sample_rate, where))


def t30(ir: np.ndarray, sample_rate: float, *, where: str = "ir") -> float:
    """Reverberation time from the EDC's -5..-35 dB line (T30), s; ``nan`` if the IR does not show it."""
    return decay_report(ir, sample_rate, where=where)["t30"][0]


def t20(ir: np.ndarray, sample_rate: float, *, where: str = "ir") -> float:
    """Reverberation time from the EDC's -5..-25 dB line (T20), s; ``nan`` if the IR does not show it."""
    return decay_report(ir, sample_rate, where=where)["t20"][0]


def edt(ir: np.ndarray, sample_rate: float, *, where: str = "ir") -> float:
    """Early decay time from the EDC's 0..-10 dB line, times 6, s; ``nan`` if the IR does not show it."""
    return decay_report(ir, sample_rate, where=where)["edt"][0]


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
              hi_db: float = -5.0, lo_db: float = -35.0) -> tuple[np.ndarray, list[str]]:
    """((B,) decay times in s, B reasons of :data:`DECAY_REASONS`) per band of the peak-normalised ``x``."""
    # Trailing exact zeros (a zero-padded IR) carry nothing but filter ringing: drop them and keep
    # 50 ms of zeros after the last non-zero sample for the ringing; 5 ms of zeros before sample 0
    # give the zero-phase filter a zero state at the start whatever x[0] is.
    n = min(x.size, int(np.flatnonzero(x)[-1]) + 1)
    pre, post = max(1, round(0.005 * fs)), max(1, round(0.05 * fs))
    xp = np.concatenate([np.zeros(pre), x[:n], np.zeros(post)])
    stop = pre + min(x.size, n + post)
    max_s = _longest_s(x.size, fs, lo_db)
    out = np.full(len(bands), math.nan)
    reasons = ["no_decay"] * len(bands)
    for i, fc in enumerate(bands):
        sos = _band_sos(float(fc), fs)
        if sos is None:
            reasons[i] = "above_nyquist"
            continue
        y = signal.sosfiltfilt(sos, xp, padtype=None)[pre + onset:stop]
        e = y * y
        if not e.any():
            continue
        edc, ok = _edc(e, fs)
        out[i], reasons[i] = _decay_time(edc, ok, fs, hi_db, lo_db, max_s)
    return out, reasons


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
    (B,) float64, s; ``nan`` for a band above Nyquist or one whose decay the IR does not show (the rules
    of the broadband T30: 45 dB of decay above the noise, no longer than the IR).
    """
    p = _params(params)
    x = _as_ir(ir, where)
    fs = _check_rate(sample_rate, where)
    x = _unit_peak(x)
    return _band_t30(x, fs, p.octave_bands_hz, _onset(np.abs(x)))[0]


def band_t20(ir: np.ndarray, sample_rate: float, params: LabelsParams | None = None,
             *, where: str = "ir") -> np.ndarray:
    """T20 per octave band (the EDC's -5..-25 dB line, band-passed as :func:`band_t30`), s.

    Returns
    -------
    (B,) float64, s; ``nan`` for a band above Nyquist or one whose decay the IR does not show (35 dB
    above the noise, no longer than the IR).
    """
    p = _params(params)
    x = _unit_peak(_as_ir(ir, where))
    fs = _check_rate(sample_rate, where)
    return _band_t30(x, fs, p.octave_bands_hz, _onset(np.abs(x)), -5.0, -25.0)[0]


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
