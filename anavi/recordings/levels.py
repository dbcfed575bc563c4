"""Sound levels of a recording: calibration, IEC 61672-1 weightings, fast time weighting, dB SPL.

Units and references
    Samples ``x`` are full-scale digital units.  A calibration offset ``offset_db`` turns them into sound
    pressure: ``L = 20 log10(rms(x)) + offset_db`` is dB SPL re 20 uPa (``p = x * 20e-6 * 10**(offset_db/20)``
    Pa).  Uncalibrated recordings use ``offset_db = 0``: their levels are dB re full scale (dBFS, an RMS of 1
    reads 0 dB) and must be flagged as such by the caller.

Calibration (:func:`tone_calibration`)
    A recording of a calibrator (e.g. 94 dB SPL at 1 kHz) gives ``offset_db = level_db - 20 log10(rms)``
    over its steady part (the longest run of 100 ms blocks within 1 dB of the median level of the
    blocks less than 2 dB below the loudest).  It must be a tone: its Welch
    spectrum peaks within ``tolerance`` (relative) of the nominal frequency, with at least ``purity`` of the
    power (DC excluded) within +-max(tolerance x f, 3 bins) of the peak; otherwise the calibration is refused.

Frequency weightings
    IEC 61672-1 A and C filters of :mod:`anavi.acoustics.weighting` (:func:`~anavi.acoustics.weighting.weight`).

Time weighting and levels (:func:`levels`)
    Fast (F): exponential averaging of the squared weighted signal with tau = 125 ms,
    ``y[n] = a y[n-1] + (1 - a) x[n]^2``, ``a = exp(-1 / (tau fs))``, started at zero ``preroll_s`` before
    the segment (the filters and the average run over the pre-roll, as a sound level meter that was on
    before the event).  ``LXFmax`` is the maximum of ``10 log10(y)`` within the segment, ``LXeq`` the
    energy mean over it, ``LXpeak`` the largest ``|x|`` (``LCpeak`` on the oversampled C-weighted signal).

Octave-band levels (:func:`band_levels`)
    The segment's FFT (zero-padded to at least one second: 1 Hz bins) split into the brick-wall octave bands
    ``[fc / sqrt 2, fc sqrt 2)`` of :data:`anavi.acoustics.transfer.GAIN_BANDS_HZ` (63 Hz - 8 kHz) by
    :func:`anavi.acoustics.transfer.band_energy`; ``L_b = 10 log10(E_b / N) + offset_db`` with ``E_b`` the band's
    share of ``sum x^2`` and ``N`` the segment's samples, so that the bands' energies add up to ``LZeq`` of the
    part of the spectrum they cover (Parseval).  A-weighted bands weight the bins by the power gain
    :func:`anavi.acoustics.weighting.a_power_gain` (the analogue IEC 61672-1 curve, not the digital filter of
    ``LAeq``: they agree within ~0.1 dB below 8 kHz).  The FFT sees the segment alone (no pre-roll).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from scipy import signal

from anavi.acoustics.labels import max_db
from anavi.acoustics.transfer import GAIN_BANDS_HZ, band_energy, band_tag
from anavi.acoustics.weighting import a_power_gain, weight
from anavi.config import LabelsParams
from anavi.recordings.audio import RecordingError

__all__ = [
    "FAST_TAU_S",
    "P_REF_PA",
    "ToneCalibration",
    "band_keys",
    "band_levels",
    "energy_mean_db",
    "levels",
    "time_weighted",
    "tone_calibration",
]

P_REF_PA = 20e-6  # reference sound pressure, Pa
FAST_TAU_S = 0.125  # IEC 61672-1 fast time constant, s

_PAPER = LabelsParams()  # the paper's constants (rho, c, clip, 120 dB offset) for fft_max_db

_STEADY_BLOCK_S = 0.1
_STEADY_WITHIN_DB = 1.0
_MIN_TONE_S = 0.25


def time_weighted(x: np.ndarray, sample_rate: float, tau_s: float = FAST_TAU_S) -> np.ndarray:
    """Exponential time weighting of ``x^2``: ``y[n] = a y[n-1] + (1 - a) x[n]^2``, ``a = exp(-1/(tau fs))``.

    Parameters
    ----------
    x : (N,) float, (weighted) signal
    sample_rate : float, Hz
    tau_s : float, time constant, s (0.125 fast, 1.0 slow)

    Returns
    -------
    (N,) float64 mean square, starting from 0 before the first sample.
    """
    a = math.exp(-1.0 / (tau_s * float(sample_rate)))
    return signal.lfilter([1.0 - a], [1.0, -a], np.asarray(x, dtype=np.float64) ** 2)


def _db_power(ms: float, offset_db: float) -> float:
    return 10.0 * math.log10(ms) + offset_db if ms > 0 else -math.inf


def _db_amp(a: float, offset_db: float) -> float:
    return 20.0 * math.log10(a) + offset_db if a > 0 else -math.inf


def energy_mean_db(levels_db: np.ndarray, durations_s: np.ndarray) -> float:
    """Energy (time-weighted power) mean of levels: ``10 log10(sum T_i 10^(L_i/10) / sum T_i)``, dB."""
    lv, t = np.asarray(levels_db, dtype=np.float64), np.asarray(durations_s, dtype=np.float64)
    return float(10.0 * np.log10(np.sum(t * 10.0 ** (lv / 10.0)) / np.sum(t)))


def levels(x: np.ndarray, sample_rate: float, start_s: float, end_s: float, offset_db: float = 0.0,
           *, preroll_s: float = 1.0) -> dict[str, float]:
    """Levels of the segment ``[start_s, end_s)`` of a recording.

    Parameters
    ----------
    x : (N,) float, the whole recording, full scale
    sample_rate : float, Hz
    start_s, end_s : float, s, the segment (``0 <= start_s < end_s``)
    offset_db : float, calibration: dB SPL = dBFS + offset_db (0: uncalibrated, levels in dBFS)
    preroll_s : float, s, how long before the segment the filters and the fast average start

    Returns
    -------
    dict with ``laeq_db, lceq_db, lzeq_db, lafmax_db, lcfmax_db, lzfmax_db, lcpeak_db, lzpeak_db`` (dB SPL or
    dBFS per ``offset_db``), ``fft_max_db`` and ``fft_max_db_unclipped`` (the paper's label formula on the
    segment's digital samples, dB, independent of calibration) and ``loudness_lufs`` (BS.1770 integrated
    loudness of the segment, LUFS; NaN when the segment is shorter than 0.4 s, -inf when gated silent).
    """
    fs = float(sample_rate)
    x = np.asarray(x, dtype=np.float64)
    i0, i1 = round(start_s * fs), round(end_s * fs)
    i0, i1 = max(0, i0), min(x.size, i1)
    if i1 <= i0:
        raise RecordingError(f"empty segment [{start_s:.3f}, {end_s:.3f}) s")
    p0 = max(0, i0 - round(preroll_s * fs))
    win = x[p0:i1]
    seg = x[i0:i1]
    out: dict[str, float] = {}
    for kind in ("A", "C", "Z"):
        y, rate = weight(win, fs, kind)
        k = round(rate / fs)
        s0 = (i0 - p0) * k
        ys = y[s0:]
        tag = kind.lower()
        out[f"l{tag}eq_db"] = _db_power(float(np.mean(ys * ys)), offset_db)
        out[f"l{tag}fmax_db"] = _db_power(float(time_weighted(y, rate)[s0:].max()), offset_db)
        if kind != "A":
            out[f"l{tag}peak_db"] = _db_amp(float(np.abs(ys).max()), offset_db)
    out["fft_max_db"] = max_db(seg, _PAPER)
    w = np.fft.rfft(seg)
    pmax = float((w.real**2 + w.imag**2).max()) / (_PAPER.rho_kg_m3 * _PAPER.c_m_s)
    out["fft_max_db_unclipped"] = 10.0 * math.log10(pmax) + _PAPER.db_offset if pmax > 0 else -math.inf
    out["loudness_lufs"] = _lufs(seg, fs)
    return out


def band_keys(bands_hz: Sequence[float] = GAIN_BANDS_HZ) -> tuple[str, ...]:
    """The keys :func:`band_levels` returns: ``band_lzeq_db_<tag>`` per band, then ``band_laeq_db_<tag>``."""
    return tuple(f"band_l{w}eq_db_{band_tag(fc)}" for w in ("z", "a") for fc in bands_hz)


def band_levels(x: np.ndarray, sample_rate: float, start_s: float, end_s: float, offset_db: float = 0.0,
                bands_hz: Sequence[float] = GAIN_BANDS_HZ) -> dict[str, float]:
    """Octave-band equivalent levels (Z and A) of the segment ``[start_s, end_s)`` of a recording.

    Parameters
    ----------
    x : (N,) float, the whole recording, full scale
    sample_rate : float, Hz
    start_s, end_s : float, s, the segment (the samples ``round(start_s fs) .. round(end_s fs) - 1``, as
        :func:`levels`)
    offset_db : float, calibration: dB SPL = dBFS + offset_db (0: uncalibrated, levels in dBFS)
    bands_hz : (B,) octave band centres, Hz (default :data:`anavi.acoustics.transfer.GAIN_BANDS_HZ`)

    Returns
    -------
    dict of :func:`band_keys` -> dB (SPL or FS per ``offset_db``): ``band_lzeq_db_<tag>`` is
    ``10 log10(E_b / N) + offset_db`` with ``E_b`` the segment's energy (full scale^2 x samples) in the band and
    ``N`` its length in samples; ``band_laeq_db_<tag>`` the same with the bins weighted by
    :func:`~anavi.acoustics.weighting.a_power_gain`.  NaN for a band whose lower edge is at or above Nyquist;
    ``-inf`` for a silent band.
    """
    fs = float(sample_rate)
    x = np.asarray(x, dtype=np.float64)
    i0, i1 = max(0, round(start_s * fs)), min(x.size, round(end_s * fs))
    if i1 <= i0:
        raise RecordingError(f"empty segment [{start_s:.3f}, {end_s:.3f}) s")
    seg = x[i0:i1]
    n = max(seg.size, math.ceil(fs))  # band_energy's own padding, done here so that A weights the same bins
    padded = np.concatenate([seg, np.zeros(n - seg.size)])
    spec = np.fft.rfft(padded)
    a_weighted = np.fft.irfft(spec * np.sqrt(a_power_gain(np.fft.rfftfreq(n, 1.0 / fs))), n)
    out: dict[str, float] = {}
    for w, sig in (("z", padded), ("a", a_weighted)):
        if not sig.any():  # silent (band_energy refuses an all-zero signal)
            e = np.array([math.nan if fc / math.sqrt(2.0) >= fs / 2 else 0.0 for fc in bands_hz])
        else:
            e = band_energy(sig, fs, bands_hz, where="recording segment")
        with np.errstate(divide="ignore", invalid="ignore"):
            db = 10.0 * np.log10(e / seg.size) + offset_db
        for fc, v in zip(bands_hz, db):
            out[f"band_l{w}eq_db_{band_tag(fc)}"] = float(v)
    return out


def _lufs(seg: np.ndarray, fs: float) -> float:
    import pyloudnorm

    meter = pyloudnorm.Meter(round(fs))
    if seg.size < round(meter.block_size * fs) + 1:
        return math.nan
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # pyloudnorm warns about clipped input; clipping is flagged elsewhere
        return float(meter.integrated_loudness(seg))


# --------------------------------------------------------------------------------- calibration
@dataclass(frozen=True)
class ToneCalibration:
    """The calibration a reference-tone recording gives.

    Attributes
    ----------
    offset_db : float, dB SPL = dBFS + offset_db
    tone_dbfs : float, RMS level of the tone's steady part, dBFS
    peak_hz : float, frequency of the spectral peak, Hz
    purity : float, fraction of the power (DC excluded) near the peak
    steady_s : float, length of the steady part used, s
    """

    offset_db: float
    tone_dbfs: float
    peak_hz: float
    purity: float
    steady_s: float


def tone_calibration(x: np.ndarray, sample_rate: float, level_db: float, freq_hz: float = 1000.0, *,
                     where: str = "calibration", tolerance: float = 0.05, purity: float = 0.9,
                     silence_dbfs: float = -80.0) -> ToneCalibration:
    """Calibration offset from a recording of a reference tone of known level.

    Parameters
    ----------
    x : (N,) float, the tone recording, full scale
    sample_rate : float, Hz
    level_db : float, dB SPL of the calibrator (e.g. 94.0)
    freq_hz : float, Hz, its nominal frequency (e.g. 1000.0)
    where : named in errors (the calibration file and the row using it)
    tolerance : the peak must lie within ``tolerance * freq_hz`` of ``freq_hz``
    purity : least fraction of the power within +-max(tolerance x f, 3 bins) of the peak
    silence_dbfs : a recording whose peak is below this is an absent tone

    Returns
    -------
    ToneCalibration

    Raises
    ------
    RecordingError
        ``calibration tone absent`` (silent, or no steady part of 0.25 s) or ``not a tone`` (peak elsewhere,
        or too little of the power near it).
    """
    fs = float(sample_rate)
    x = np.asarray(x, dtype=np.float64)
    if not freq_hz > 0 or freq_hz >= fs / 2:
        raise RecordingError(f"{where}: calibration_hz {freq_hz:g} Hz must lie between 0 and Nyquist ({fs / 2:g} Hz)")
    peak = float(np.abs(x).max()) if x.size else 0.0
    if peak <= 0 or 20 * math.log10(peak) < silence_dbfs:
        raise RecordingError(f"{where}: calibration tone absent (the recording is silent)")
    blk = max(1, round(_STEADY_BLOCK_S * fs))
    nb = x.size // blk
    if nb < 1:
        raise RecordingError(f"{where}: calibration tone absent (recording shorter than {_STEADY_BLOCK_S} s)")
    ms = np.mean(x[: nb * blk].reshape(nb, blk) ** 2, axis=1)
    with np.errstate(divide="ignore"):
        lv = 10.0 * np.log10(ms)
    ref = float(np.median(lv[lv >= lv.max() - 2.0]))
    steady = np.abs(lv - ref) <= _STEADY_WITHIN_DB
    # the longest run of steady blocks
    edges = np.flatnonzero(np.diff(np.concatenate([[0], steady.astype(np.int8), [0]])))
    starts, ends = edges[0::2], edges[1::2]
    j = int(np.argmax(ends - starts))
    b0, b1 = int(starts[j]), int(ends[j])
    if (b1 - b0) * blk / fs < _MIN_TONE_S:
        raise RecordingError(f"{where}: calibration tone absent (no steady part of {_MIN_TONE_S} s; "
                             "is it a tone recording?)")
    part = x[b0 * blk: b1 * blk]
    part = part - part.mean()
    nperseg = min(part.size, 1 << math.floor(math.log2(max(8.0, fs / 4))))
    f, pxx = signal.welch(part, fs=fs, nperseg=nperseg, window="hann", detrend=False)
    pxx[f < 20.0] = 0.0
    total = float(pxx.sum())
    if total <= 0:
        raise RecordingError(f"{where}: calibration tone absent (no power above 20 Hz)")
    kpk = int(np.argmax(pxx))
    fpk = float(f[kpk])
    if abs(fpk - freq_hz) > tolerance * freq_hz:
        raise RecordingError(f"{where}: not a tone at {freq_hz:g} Hz (spectral peak at {fpk:.0f} Hz)")
    half = max(tolerance * freq_hz, 3 * fs / nperseg)
    near = float(pxx[np.abs(f - fpk) <= half].sum()) / total
    if near < purity:
        raise RecordingError(f"{where}: not a tone (only {100 * near:.0f}% of its power lies near {fpk:.0f} Hz, "
                             f"{100 * purity:.0f}% needed)")
    tone_dbfs = 10.0 * math.log10(float(np.mean(part**2)))
    return ToneCalibration(offset_db=float(level_db) - tone_dbfs, tone_dbfs=tone_dbfs, peak_hz=fpk, purity=near,
                           steady_s=part.size / fs)
