"""What the listener hears: the dB(A) of a recorded robot action at the test listeners, exactly and predicted.

The truth (:func:`exact_levels`)
    The action's calibrated source recording, brought to 1 m in free field (``p_src`` in Pa,
    :func:`anavi.recordings.profiles.source_signal`), convolved with the pair's simulated IR in units of the
    engine's free field at 1 m (``h / a_ff``, :func:`anavi.acoustics.transfer.reference_amplitude`; resampled to
    the recording's rate with the rate ratio as gain, so that its transfer function is kept), then measured with
    the recordings' IEC 61672 code (:func:`anavi.acoustics.weighting.weight` for A, F time weighting
    :func:`anavi.recordings.levels.time_weighted`):

    * ``LAeq = 10 log10( (1 / T) integral p_A(t)^2 dt / p0^2 )`` over the whole convolved signal (the action
      and its reverberant tail), ``T`` the action's duration: the action's energy spread over its duration,
      the steady-state level the octave shortcut estimates;
    * ``LAFmax``: the maximum of the F-weighted (125 ms) mean square of ``p_A``.

    The A-weighting is applied to the source before the room (linear time-invariant filters commute; the
    test ``test_weighting_commutes_with_the_room`` holds the two orders within 0.05 dB).  With several label
    calls per pair the levels are energy means over the calls.

The octave shortcut (:func:`anavi.acoustics.transfer.shortcut_level_db`)
    ``LA = 10 log10 sum_b 10^((L_A,src,b + G_b) / 10)`` with the take's A-weighted octave levels and the IR's
    gains; its error against the truth is the price of working in octaves (reported, target <= 0.5 dB MAE).
    A model's prediction is the same sum with its predicted gains; its LAFmax is the source's LAFmax plus the
    predicted change of LAeq (``LAFmax_src + LA - LAeq_src``).

Pairs are the test split's simulated pairs (reciprocal copies dropped: one IR, one pair).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from fractions import Fraction

import numpy as np
from scipy import signal

from anavi.acoustics.transfer import band_energy, octave_gains_db, shortcut_level_db
from anavi.acoustics.weighting import weight

__all__ = ["P_REF_PA", "ActionSource", "exact_levels", "ir_gains", "prepare_source", "resample_ir", "shortcut_levels"]

#: reference sound pressure, Pa
P_REF_PA = 20e-6
_FAST_TAU_S = 0.125


@dataclass(frozen=True)
class ActionSource:
    """One action's source, ready for convolution.

    Attributes
    ----------
    name : ``robot/action/speed``
    sample_rate : Hz of the take
    a_weighted_pa : (M,) float64 A-weighted pressure at 1 m in free field, Pa, at ``sample_rate``
    duration_s : the take's segment duration ``T``, s
    band_la_db : (B,) A-weighted octave-band levels at 1 m (``LAeq`` per band over ``T``), dB(A); NaN above
        Nyquist
    laeq_db, lafmax_db : the take's own LAeq and LAFmax at 1 m, dB(A)
    """

    name: str
    sample_rate: float
    a_weighted_pa: np.ndarray
    duration_s: float
    band_la_db: np.ndarray
    laeq_db: float
    lafmax_db: float


def _db(mean_square_pa2: float) -> float:
    return 10.0 * math.log10(mean_square_pa2 / P_REF_PA**2) if mean_square_pa2 > 0 else -math.inf


def _fast_max(y: np.ndarray, fs: float) -> float:
    a = math.exp(-1.0 / (_FAST_TAU_S * fs))
    return float(signal.lfilter([1.0 - a], [1.0, -a], y * y).max())


def prepare_source(name: str, pressure_pa: np.ndarray, sample_rate: float, bands_hz) -> ActionSource:
    """A-weight a take (Pa at 1 m) once and measure its octave levels: an :class:`ActionSource`.

    Parameters
    ----------
    pressure_pa : (M,) float, the take's segment, Pa at 1 m in free field
    sample_rate : Hz
    bands_hz : (B,) octave band centres, Hz (the gains' bands)
    """
    x = np.asarray(pressure_pa, dtype=np.float64)
    fs = float(sample_rate)
    if x.ndim != 1 or x.size < 2 or not np.isfinite(x).all():
        raise ValueError(f"action {name}: the source take must be a finite 1-D signal")
    y, rate = weight(x, fs, "A")
    k = round(rate / fs)
    ya = signal.resample_poly(y, 1, k) if k > 1 else y  # back to the take's rate (A-weighted content < fs / 2)
    ya = ya[: x.size]
    t = x.size / fs
    e_b = band_energy(ya, fs, bands_hz, where=f"action {name}")
    with np.errstate(divide="ignore", invalid="ignore"):
        band = 10.0 * np.log10(e_b / (fs * t) / P_REF_PA**2)
    return ActionSource(name, fs, ya, t, band, _db(float(np.sum(ya * ya)) / (fs * t)), _db(_fast_max(y, rate)))


def resample_ir(ir: np.ndarray, ir_rate: float, rate: float) -> np.ndarray:
    """An IR at ``ir_rate`` as a filter at ``rate`` with the same transfer function below both Nyquists:
    ``resample_poly`` times ``ir_rate / rate``.  (N,) -> (N * rate / ir_rate,) float64."""
    h = np.asarray(ir, dtype=np.float64)
    if float(ir_rate) == float(rate):
        return h
    fr = Fraction(float(rate) / float(ir_rate)).limit_denominator(10000)
    return signal.resample_poly(h, fr.numerator, fr.denominator) * (float(ir_rate) / float(rate))


def exact_levels(ir_free_field: np.ndarray, source: ActionSource) -> tuple[float, float]:
    """(LAeq, LAFmax) at the listener, dB(A): the source convolved with the IR (see the module docstring).

    Parameters
    ----------
    ir_free_field : (N,) the IR in units of the free field at 1 m, already at ``source.sample_rate``
        (:func:`resample_ir` of ``ir / a_ff``)
    source : :class:`ActionSource`
    """
    y = signal.fftconvolve(source.a_weighted_pa, ir_free_field)
    fs = source.sample_rate
    return _db(float(np.sum(y * y)) / (fs * source.duration_s)), _db(_fast_max(y, fs))


def shortcut_levels(source: ActionSource, gains_db: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(LAeq, LAFmax) at the listener by the octave shortcut from gains ``(..., B)`` dB: (...) each, dB(A)."""
    la = shortcut_level_db(source.band_la_db, gains_db)
    return la, source.lafmax_db + (la - source.laeq_db)


def ir_gains(ir: np.ndarray, ir_rate: float, reference_energy: np.ndarray, bands_hz) -> np.ndarray:
    """(B,) the IR's own octave gains, dB (:func:`anavi.acoustics.transfer.octave_gains_db`)."""
    return octave_gains_db(ir, ir_rate, reference_energy, bands_hz)


# ------------------------------------------------------------------------------------------ the test pairs
#: the pseudo-model of the simulator's own gains through the octave shortcut (its error: the shortcut's)
SHORTCUT = "octave_shortcut"
#: the one-dB-scale target of the shortcut's MAE against exact convolution, dB
SHORTCUT_TARGET_DB = 0.5
LISTENER_COLUMNS = ("sample_id", "scene_id", "action", "model", "true_laeq_db", "true_lafmax_db", "pred_laeq_db",
                    "pred_lafmax_db")


@dataclass(frozen=True)
class ListenerPair:
    """One simulated test pair: its label calls' IRs (engine units) and the engine's free-field reference.

    Attributes
    ----------
    sample_id, scene_id : ids (the pair's own sample: reciprocal copies are not pairs of their own)
    irs : one (N_c,) float IR per label call, at ``ir_rate`` Hz
    amplitude : :func:`anavi.acoustics.transfer.reference_amplitude` of the engine's free-field IR at 1 m
    reference_energy : (B,) its band energies in the gains' bands
    """

    sample_id: str
    scene_id: str
    irs: tuple[np.ndarray, ...]
    ir_rate: float
    amplitude: float
    reference_energy: np.ndarray


def _energy_mean_db(levels: list[float]) -> float:
    v = np.asarray(levels, dtype=np.float64)
    return float(10.0 * np.log10(np.mean(10.0 ** (v / 10.0))))


def listener_rows(pairs: list[ListenerPair], sources: list[ActionSource], pred_gains: dict[str, dict[str, np.ndarray]],
                  bands_hz, progress=None) -> list[dict]:
    """Every (pair, action, model) of the test split: exact levels and predictions, dB(A).

    Parameters
    ----------
    pairs : the test pairs
    sources : the actions
    pred_gains : model -> sample_id -> (B,) predicted gains, dB (a model without a pair's prediction is skipped)
    bands_hz : (B,) the gains' bands
    progress : optional callable ``progress(n_done)`` after each pair

    Returns
    -------
    rows with :data:`LISTENER_COLUMNS`; model :data:`SHORTCUT` is the octave shortcut with the simulated gains.
    """
    rows: list[dict] = []
    for i, pair in enumerate(pairs):
        gains = [octave_gains_db(ir, pair.ir_rate, pair.reference_energy, bands_hz) for ir in pair.irs]
        filters: dict[float, list[np.ndarray]] = {}
        for src in sources:
            if src.sample_rate not in filters:
                filters[src.sample_rate] = [resample_ir(ir / pair.amplitude, pair.ir_rate, src.sample_rate)
                                            for ir in pair.irs]
            exact = [exact_levels(h, src) for h in filters[src.sample_rate]]
            true_eq, true_fmax = _energy_mean_db([e[0] for e in exact]), _energy_mean_db([e[1] for e in exact])
            short = [shortcut_levels(src, g) for g in gains]
            base = {"sample_id": pair.sample_id, "scene_id": pair.scene_id, "action": src.name,
                    "true_laeq_db": true_eq, "true_lafmax_db": true_fmax}
            rows.append({**base, "model": SHORTCUT, "pred_laeq_db": _energy_mean_db([float(s[0]) for s in short]),
                         "pred_lafmax_db": _energy_mean_db([float(s[1]) for s in short])})
            for model, by_sample in pred_gains.items():
                g = by_sample.get(pair.sample_id)
                if g is None:
                    continue
                la, lf = shortcut_levels(src, g)
                rows.append({**base, "model": model, "pred_laeq_db": float(la), "pred_lafmax_db": float(lf)})
        if progress is not None:
            progress(i + 1)
    return rows


def mae_interval(abs_err: np.ndarray, scene_ids, rng: np.random.Generator, mc_tol: float = 0.005,
                 min_boot: int = 4000) -> tuple[float, float]:
    """95 % interval of an MAE at the level of scenes: the MAE is the ratio ``sum |e| / sum 1`` over pairs, so
    :func:`anavi.evaluation.claims.ratio_interval` (studentised scene-cluster bootstrap) gives it; dB."""
    from anavi.evaluation.claims import ratio_interval

    a = np.asarray(abs_err, dtype=np.float64)
    ri = ratio_interval(a, np.ones_like(a), scene_ids, rng, mc_tol=mc_tol, min_boot=min_boot)
    return ri.low, ri.high


def listener_summary(rows: list[dict], primary: list[str], reference: str | None, seed: int = 0, alpha: float = 0.05,
                     mc_tol: float = 0.005, min_boot: int = 4000) -> dict:
    """Per action: every model's listener dB(A) errors, the shortcut's, and the claim family.

    Parameters
    ----------
    rows : :func:`listener_rows`
    primary : the pre-registered models (those with predictions here)
    reference : the reference run (chosen on validation before the test split is read), or None

    Returns
    -------
    ``{action: {"models": {model: {mae_laeq_db, mae_laeq_ci95 (:func:`mae_interval`), bias_laeq_db, mae_lafmax_db,
    n_pairs, n_scenes}}, "shortcut": {mae_db, p95_db, max_db, target_db, met}, "comparisons": {model:
    ComparisonResult dict (LAeq absolute errors, Holm over ``primary``)}, "reference": reference}}``
    """
    from anavi.evaluation.claims import compare_family, pair_errors

    out: dict[str, dict] = {}
    actions = list(dict.fromkeys(r["action"] for r in rows))
    for a_i, action in enumerate(actions):
        sub = [r for r in rows if r["action"] == action]
        models = list(dict.fromkeys(r["model"] for r in sub))
        res: dict[str, dict] = {}
        errors = {}
        for m_i, model in enumerate(models):
            mr = sorted((r for r in sub if r["model"] == model), key=lambda r: r["sample_id"])
            e_eq = np.array([r["pred_laeq_db"] - r["true_laeq_db"] for r in mr])
            e_f = np.array([r["pred_lafmax_db"] - r["true_lafmax_db"] for r in mr])
            scenes = np.array([r["scene_id"] for r in mr], dtype=object)
            lo, hi = mae_interval(np.abs(e_eq), scenes, np.random.default_rng([seed, a_i, m_i]), mc_tol, min_boot)
            res[model] = {"mae_laeq_db": float(np.mean(np.abs(e_eq))), "mae_laeq_ci95": [lo, hi],
                          "bias_laeq_db": float(np.mean(e_eq)), "mae_lafmax_db": float(np.mean(np.abs(e_f))),
                          "n_pairs": len(mr), "n_scenes": len(set(scenes))}
            errors[model] = pair_errors([r["sample_id"] for r in mr], scenes, np.abs(e_eq))
        entry: dict = {"models": res, "reference": reference}
        if SHORTCUT in res:
            e = np.array([abs(r["pred_laeq_db"] - r["true_laeq_db"]) for r in sub if r["model"] == SHORTCUT])
            entry["shortcut"] = {"mae_db": float(e.mean()), "p95_db": float(np.quantile(e, 0.95)),
                                 "max_db": float(e.max()), "target_db": SHORTCUT_TARGET_DB,
                                 "met": bool(e.mean() <= SHORTCUT_TARGET_DB)}
        family = [m for m in primary if m in errors]
        if reference in errors and family:
            entry["comparisons"] = {m: c.to_dict() for m, c in compare_family(
                family, reference, errors, seed=seed + 101 * (a_i + 1), alpha=alpha, mc_tol=mc_tol,
                min_boot=min_boot).items()}
        out[action] = entry
    return out


def gain_errors(sample_ids, scene_ids, true_gains: np.ndarray, preds: dict[str, np.ndarray], keys) -> dict:
    """Per model, the MAE of the predicted gains per band over the test pairs (reciprocal copies averaged), dB.

    Parameters
    ----------
    true_gains : (N, B) the labels' gains, dB; preds : model -> (N, B) predictions (same rows); keys : (B,) names

    Returns
    -------
    ``{model: {key: MAE dB (None where no finite pair), "mean": mean over bands}}``
    """
    from anavi.evaluation.claims import pair_errors

    out = {}
    for model, p in preds.items():
        row: dict[str, float | None] = {}
        for b, key in enumerate(keys):
            err = np.abs(np.asarray(p, float)[:, b] - np.asarray(true_gains, float)[:, b])
            ok = np.isfinite(err)
            row[key] = float(pair_errors(np.asarray(sample_ids)[ok], np.asarray(scene_ids)[ok],
                                         err[ok]).abs_err_db.mean()) if ok.any() else None
        vals = [v for v in row.values() if v is not None]
        row["mean"] = float(np.mean(vals)) if vals else None
        out[model] = row
    return out
