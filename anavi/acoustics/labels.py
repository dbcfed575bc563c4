"""The paper's max-dB label of an impulse response (IR), and every acoustic parameter of it at once.

Conventions of the IR (shape, units, checks) as in :mod:`anavi.acoustics.ir`; the levels are in
:mod:`anavi.acoustics.levels`, the decay measures in :mod:`anavi.acoustics.decay`;
:func:`acoustic_parameters` computes the label and all of them from one FFT.

The label (paper appendix "More details on Room Impulse Response (RIR)"; docs/acoustics-facts.md, "The label")
    ``W = FFT(ir)`` (full, unnormalised FFT of the raw samples), ``I(f) = |W(f)|^2 / (rho c)``,
    ``I_max = max_f I(f)`` clipped to ``intensity_clip``, ``dB = 10 log10(I_max) + db_offset`` and
    ``y = dB / db_norm`` clamped to [0, 1].  For a real IR ``|W|`` is symmetric, so the maximum is
    taken over the ``rfft`` bins (0 .. fs/2), which hold every distinct value of the full FFT: the
    result is the paper's to rounding (tested against ``np.fft.fft``).  Note that the 0 Hz bin is
    ``(sum ir)^2``: same-room labels are mostly set by it (measured, docs/acoustics-facts.md, "What the label
    measures"), hence
    :func:`max_db_frequency_hz` and the audible-band variant :func:`audible_max_db` (the same maximum
    over the bins with ``audible_band_hz[0] <= f <= audible_band_hz[1]``).

Timing (2-core Xeon, 4 s IR at 44.1 kHz): :func:`acoustic_parameters` about 32 ms, of which the six
band filters with their EDCs take about 25 ms; :func:`max_db` about 2-3 ms.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from anavi.acoustics.decay import (
    RANGES_DB,
    _band_t30,
    _c50,
    _decay_time,
    _direct_peak,
    _drr,
    _edc,
    _longest_s,
    _onset,
    _unit_peak,
)
from anavi.acoustics.ir import _DEFAULT, _as_ir, _check_rate, _intensity_db, _params, _power
from anavi.acoustics.levels import _a_energy, _band_energy
from anavi.acoustics.transfer import band_tag as _band_tag
from anavi.acoustics.transfer import gain_keys, octave_gains_db
from anavi.config import LabelsParams

__all__ = [
    "DECAY_KEYS",
    "PAPER_MODES_DB",
    "PARAMETER_KEYS",
    "acoustic_parameters",
    "audible_max_db",
    "combine_decay_status",
    "max_db",
    "max_db_batch",
    "max_db_frequency_hz",
    "normalised_label",
    "parameter_keys",
]


#: The modes of the paper's label histogram, dB (section "Acoustic Noise Prediction (ANP)", paragraph "Data":
#: docs/acoustics-facts.md, "The paper's label distribution").
PAPER_MODES_DB: tuple[float, ...] = (68.0, 110.0)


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


# ----------------------------------------------------------------------------------- all at once
def parameter_keys(params: LabelsParams | None = None) -> tuple[str, ...]:
    """Keys of :func:`acoustic_parameters`, in order, for the bands of ``params`` (``octave_bands_hz`` for the
    band energies and T30, ``gain_bands_hz`` for the transfer gains)."""
    p = _params(params)
    bands = p.octave_bands_hz
    return (
        "max_db", "y", "max_db_freq_hz",
        "audible_max_db", "audible_y", "audible_max_db_freq_hz",
        "energy_db", "a_weighted_db",
        "t30_s", "t20_s", "edt_s",
        "c50_db", "drr_db", "onset_s",
        *(f"band_energy_db_{_band_tag(fc)}" for fc in bands),
        *(f"band_t30_s_{_band_tag(fc)}" for fc in bands),
        *gain_keys(p.gain_bands_hz),
    )


#: Keys of :func:`acoustic_parameters` with the default ``octave_bands_hz`` (125 .. 4000 Hz).
#: Units are in the names: dB (``_db``, ``max_db``), s (``_s``), Hz (``_hz``); ``y`` and
#: ``audible_y`` are the normalised labels in [0, 1].
PARAMETER_KEYS: tuple[str, ...] = parameter_keys(_DEFAULT)

#: The broadband decay keys, in the order :func:`acoustic_parameters` reports them in ``decay_status``
DECAY_KEYS: tuple[str, ...] = ("t30_s", "t20_s", "edt_s")


def _status(reasons: dict[str, str]) -> str:
    """``"ok"``, or ``"<key>:<reason>"`` of every decay key whose reason is not ok, ``;``-separated in order."""
    bad = [f"{k}:{r}" for k, r in reasons.items() if r != "ok"]
    return ";".join(bad) or "ok"


def combine_decay_status(statuses: Sequence[str], keys: Sequence[str] = ()) -> str:
    """The ``decay_status`` of a mean over calls: a key is ``nan`` in the mean when it is in one call, so
    each key not ok in some call is listed with its reason in the first such call.

    Parameters
    ----------
    statuses : sequence of str
        ``decay_status`` of each call (:func:`acoustic_parameters`).
    keys : sequence of str
        The order to list them in (:func:`parameter_keys`, the order of :func:`acoustic_parameters`); keys
        not in it follow in the order first seen.

    Returns
    -------
    str
        ``"ok"`` or ``"<key>:<reason>;..."``.
    """
    reasons: dict[str, str] = {}
    for status in statuses:
        for item in status.split(";"):
            if item != "ok":
                key, _, reason = item.partition(":")
                reasons.setdefault(key, reason)
    rank = {k: i for i, k in enumerate(keys)}
    order = sorted(reasons, key=lambda k: rank.get(k, len(rank)))  # stable: unknown keys keep their order
    return _status({k: reasons[k] for k in order})


def acoustic_parameters(ir: np.ndarray, sample_rate: float, params: LabelsParams | None = None,
                        *, reference_energy: np.ndarray | None = None, where: str = "ir") -> dict[str, float | str]:
    """The label and every acoustic parameter of one IR, computed with one FFT, and why a decay time is nan.

    Parameters
    ----------
    ir : (N,) float
        Impulse response samples.
    sample_rate : float, Hz
    params : LabelsParams, optional
    reference_energy : (B,) float, optional
        :func:`anavi.acoustics.transfer.band_energy` of the engine's free-field IR at 1 m in the bands
        ``gain_bands_hz``; without it the gains are NaN.
    where : str
        Named in error messages.

    Returns
    -------
    dict[str, float | str]
        Keys :func:`parameter_keys` (``PARAMETER_KEYS`` for the default bands), in that order, floats:
        ``max_db`` (dB, the paper's label), ``y`` ([0, 1]), ``max_db_freq_hz`` (Hz),
        ``audible_max_db`` (dB), ``audible_y``, ``audible_max_db_freq_hz`` (Hz), ``energy_db`` (dB),
        ``a_weighted_db`` (dB), ``t30_s`` (T30, s), ``t20_s`` (s), ``edt_s`` (s), ``c50_db`` (dB),
        ``drr_db`` (dB), ``onset_s`` (s, time of the onset from sample 0), ``band_energy_db_<fc>``
        (dB), ``band_t30_s_<fc>`` (s), ``gain_db_<fc>`` (dB re the free field at 1 m,
        :func:`anavi.acoustics.transfer.octave_gains_db`).  ``nan``/``inf`` as described in the module docstring;
        then ``decay_status`` (str): ``"ok"`` when every decay time (``t30_s``, ``t20_s``, ``edt_s``,
        ``band_t30_s_<fc>``) is defined, else ``"<key>:<reason>"`` of each ``nan`` one, ``;``-separated
        (reasons: :data:`anavi.acoustics.decay.DECAY_REASONS`).  No decay time exceeds what the IR can show (:func:`anavi.acoustics.decay._longest_s`).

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
    b_t30, b_why = _band_t30(xn, fs, bands, onset)
    decays = {k: _decay_time(edc, ok, fs, *RANGES_DB[k.removesuffix("_s")],
                             _longest_s(n, fs, RANGES_DB[k.removesuffix("_s")][1]))
              for k in DECAY_KEYS}
    if reference_energy is None:
        gains = np.full(len(p.gain_bands_hz), math.nan)
    else:
        gains = octave_gains_db(x, fs, reference_energy, p.gain_bands_hz, where=where)
    values: list[float] = [
        label, normalised_label(label, p), k_max * fs / n,
        aud, normalised_label(aud, p), aud_f,
        float(_intensity_db(float((x * x).sum()), p, clip=False)),
        float(_intensity_db(_a_energy(power, n, fs), p, clip=False)),
        *(decays[k][0] for k in DECAY_KEYS),
        _c50(e, onset, fs, p), _drr(e, _direct_peak(a_abs, onset, fs), fs, p), onset / fs,
        *(float(v) for v in b_energy), *(float(v) for v in b_t30),
        *(float(v) for v in gains),
    ]
    out: dict[str, float | str] = dict(zip(parameter_keys(p), values, strict=True))
    reasons = {k: decays[k][1] for k in DECAY_KEYS}
    reasons.update({f"band_t30_s_{_band_tag(fc)}": r for fc, r in zip(bands, b_why)})
    out["decay_status"] = _status(reasons)
    return out
