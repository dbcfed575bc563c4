"""Metrics of max-dB predictions on held-out samples: epsilon-accuracy, MAE, RMSE, R^2 and breakdowns.

Everything here is pure: arrays of true and predicted labels in dB in, numbers out.

*epsilon-accuracy* (the paper's metric) is the fraction of samples with ``|y - y_hat| <= eps`` in
normalised units ``y = dB / 128`` (so ``eps = 1/128`` is 1 dB).  The boundary is inclusive.  The
comparison is made in dB, ``|dB - dB_hat| <= eps * 128 + 1e-9`` (:data:`TOL_DB`): the tolerance of
1e-9 dB absorbs float rounding (``0.8 - 0.7`` is ``0.10000000000000009`` in binary floating point,
so a sample exactly ``eps = 0.1`` away would otherwise be counted as a miss) and is far below any
difference a label can resolve.  True and predicted labels are clipped to ``[0, db_norm]`` first,
as the normalised target ``y`` is.

The JSON produced by :func:`evaluate_models` has stable keys (:data:`SUMMARY_KEYS`,
:data:`MODEL_KEYS`, :func:`eps_key`); NaN values (R^2 of a constant group, an empty group) are
written as ``null``.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from anavi.acoustics.labels import PAPER_MODES_DB  # re-exported: the paper's modes

__all__ = [
    "BASELINE_COLUMNS",
    "BREAKDOWNS",
    "BREAKDOWN_COLUMNS",
    "COMPACT_KEYS",
    "DB_NORM",
    "DEFAULT_EPS_GRID",
    "EPS_DB_KEYS",
    "EPS_EXTRA",
    "EPS_GRID_PAPER",
    "EVALUATION_FILE",
    "LABEL_KEYS",
    "METRICS_FILE",
    "MODEL_COLUMNS",
    "MODEL_KEYS",
    "PAPER_MODES_DB",
    "SUMMARY_KEYS",
    "TOL_DB",
    "EvalSamples",
    "baseline_comparison",
    "baseline_rows",
    "breakdown",
    "breakdown_rows",
    "compact_metrics",
    "distance_bin_keys",
    "distance_bins",
    "eps_key",
    "eps_rows",
    "epsilon_accuracy",
    "evaluate_models",
    "fmt",
    "geometry_recovered",
    "jsonable",
    "label_distribution",
    "label_distribution_summary",
    "label_modes",
    "label_noise_ceiling",
    "model_rows",
    "seed_spread",
    "summary",
    "to_csv",
    "to_markdown",
]

DB_NORM = 128.0  # y = dB / 128 (labels lie in [0, 128] dB: docs/acoustics-facts.md, "The label")
TOL_DB = 1e-9  # inclusive-boundary tolerance of epsilon-accuracy, dB
EPS_GRID_PAPER: tuple[float, ...] = (0.001, 0.007, 0.009, 0.01, 0.02, 0.025, 0.03, 0.07, 0.1, 0.3, 0.5, 1.0)
EPS_EXTRA: tuple[float, ...] = (1 / 128, 3 / 128, 5 / 128)  # 1, 3 and 5 dB
DEFAULT_EPS_GRID: tuple[float, ...] = tuple(sorted(set(EPS_GRID_PAPER) | set(EPS_EXTRA)))
EPS_DB_KEYS: dict[str, float] = {"acc_1db": 1 / 128, "acc_3db": 3 / 128, "acc_5db": 5 / 128}

# keys of summary(): the numbers of one group of samples
SUMMARY_KEYS: tuple[str, ...] = ("n", "mae_db", "rmse_db", "bias_db", "r2", "acc_1db", "acc_3db", "acc_5db")
# keys of one model's entry in evaluate_models()["models"]
MODEL_KEYS: tuple[str, ...] = (*SUMMARY_KEYS, "network", "eps_accuracy", "by_distance", "by_line_of_sight",
                               "by_same_room", "by_scene", "vs_baselines")
BREAKDOWNS: dict[str, dict[bool, str]] = {
    "by_line_of_sight": {True: "line_of_sight", False: "no_line_of_sight"},
    "by_same_room": {True: "same_room", False: "other_room"},
}


def eps_key(eps: float) -> str:
    """The JSON key of an epsilon: ``eps_`` + its shortest decimal form with ``.`` -> ``_``.

    ``0.001`` -> ``eps_0_001``, ``1/128`` -> ``eps_0_0078125``, ``1.0`` -> ``eps_1`` (no dots, so that
    ``dvc metrics show`` does not split the key).
    """
    if not (math.isfinite(eps) and eps > 0):
        raise ValueError(f"eps_key: epsilon must be finite and > 0, got {eps!r}")
    return "eps_" + f"{eps:.10g}".replace(".", "_")


def _clean(true_db: Any, pred_db: Any, db_norm: float) -> tuple[np.ndarray, np.ndarray]:
    t = np.asarray(true_db, dtype=np.float64).reshape(-1)
    p = np.asarray(pred_db, dtype=np.float64).reshape(-1)
    if t.shape != p.shape:
        raise ValueError(f"true_db has {t.size} values but pred_db has {p.size}")
    for name, v in (("true_db", t), ("pred_db", p)):
        if not np.isfinite(v).all():
            raise ValueError(f"{name}: value {int(np.argmax(~np.isfinite(v)))} is not finite")
    return np.clip(t, 0.0, db_norm), np.clip(p, 0.0, db_norm)


def epsilon_accuracy(true_db: Any, pred_db: Any, eps: float | Sequence[float],
                     db_norm: float = DB_NORM) -> np.ndarray:
    """Fraction of samples with ``|true - pred| / db_norm <= eps`` (inclusive, see the module notes).

    Parameters
    ----------
    true_db, pred_db : (N,) labels and predictions, dB (clipped to [0, db_norm])
    eps : one epsilon or (E,) epsilons, normalised units (1/128 = 1 dB)
    db_norm : normalisation of ``y = dB / db_norm``, dB

    Returns
    -------
    (E,) float64 fractions in [0, 1] (shape () for a scalar eps); NaN for N = 0.
    """
    t, p = _clean(true_db, pred_db, db_norm)
    e = np.asarray(eps, dtype=np.float64)
    if (e <= 0).any() or not np.isfinite(e).all():
        raise ValueError(f"epsilon_accuracy: epsilons must be finite and > 0, got {e.tolist()}")
    if t.size == 0:
        return np.full(e.shape, np.nan)
    err = np.abs(t - p)
    return (err[None, :] <= e.reshape(-1, 1) * db_norm + TOL_DB).mean(axis=1).reshape(e.shape)


def summary(true_db: Any, pred_db: Any, db_norm: float = DB_NORM) -> dict[str, float]:
    """n, MAE, RMSE, mean error (bias, pred - true), R^2 and accuracy within 1/3/5 dB of a group.

    Parameters
    ----------
    true_db, pred_db : (N,) dB

    Returns
    -------
    dict with :data:`SUMMARY_KEYS`; dB for ``mae_db``/``rmse_db``/``bias_db``; ``r2`` =
    1 - SS_res / SS_tot (NaN when N < 2 or the labels are constant); every value NaN when N = 0.
    """
    t, p = _clean(true_db, pred_db, db_norm)
    n = int(t.size)
    if n == 0:
        return {"n": 0, **{k: math.nan for k in SUMMARY_KEYS[1:]}}
    err = p - t
    ss_tot = float(np.sum((t - t.mean()) ** 2))
    r2 = 1.0 - float(np.sum(err**2)) / ss_tot if n >= 2 and ss_tot > 0 else math.nan
    acc = epsilon_accuracy(t, p, list(EPS_DB_KEYS.values()), db_norm)
    return {"n": n, "mae_db": float(np.mean(np.abs(err))), "rmse_db": float(np.sqrt(np.mean(err**2))),
            "bias_db": float(np.mean(err)), "r2": r2, **dict(zip(EPS_DB_KEYS, map(float, acc)))}


def distance_bins(distance_m: Any, edges_m: Sequence[float]) -> np.ndarray:
    """Bin index of each distance: ``k`` for ``edges[k] <= r < edges[k+1]``; the last bin is open (``>= edges[-1]``).

    Parameters
    ----------
    distance_m : (N,) distances, m
    edges_m : ascending bin edges, m (at least one)

    Returns
    -------
    (N,) int64 in [-1, len(edges) - 1]; -1 for distances below ``edges[0]``.
    """
    e = np.asarray(edges_m, dtype=np.float64)
    if e.ndim != 1 or e.size == 0 or (np.diff(e) <= 0).any():
        raise ValueError(f"distance bin edges must be strictly ascending, got {list(edges_m)}")
    return np.searchsorted(e, np.asarray(distance_m, dtype=np.float64), side="right").astype(np.int64) - 1


def distance_bin_keys(edges_m: Sequence[float]) -> list[str]:
    """JSON keys of the distance bins: ``0_2m``, ``2_4m``, ..., ``10m_up`` (``.`` in an edge -> ``p``)."""
    f = [f"{float(x):g}".replace(".", "p") for x in edges_m]
    return [f"{a}_{b}m" for a, b in itertools.pairwise(f)] + [f"{f[-1]}m_up"]


def breakdown(keys: Sequence[str], true_db: Any, pred_db: Any, order: Sequence[str] | None = None,
              db_norm: float = DB_NORM) -> dict[str, dict[str, float]]:
    """:func:`summary` of each group of samples sharing a key.

    Parameters
    ----------
    keys : (N,) group key of each sample
    true_db, pred_db : (N,) dB
    order : keys to report, in this order (groups without samples get ``n = 0`` and NaN); default:
        the sorted keys present
    """
    k = np.asarray(keys, dtype=object)
    t, p = _clean(true_db, pred_db, db_norm)
    if k.shape != t.shape:
        raise ValueError(f"breakdown: {k.size} keys for {t.size} samples")
    names = list(order) if order is not None else sorted(set(k.tolist()))
    return {name: summary(t[k == name], p[k == name], db_norm) for name in names}


def label_noise_ceiling(eps: Sequence[float], sd_db: float, db_norm: float = DB_NORM) -> dict[str, np.ndarray]:
    """epsilon-accuracy that label noise alone allows.

    A simulated label is the expected level plus a random error of sd ``sd_db`` (Gaussian).  A
    predictor that knows the expected level exactly has error ``N(0, sd)``: its accuracy is
    ``P(|N(0, sd)| <= eps_dB) = erf(eps_dB / (sd sqrt 2))`` (``perfect``).  Two independent
    simulations of the same pair differ by ``N(0, sqrt(2) sd)`` (``resimulation``: how often the
    simulator agrees with itself).

    Parameters
    ----------
    eps : (E,) epsilons, normalised units
    sd_db : label noise standard deviation, dB (> 0)

    Returns
    -------
    {"perfect": (E,), "resimulation": (E,)} fractions in [0, 1].
    """
    if not (math.isfinite(sd_db) and sd_db > 0):
        raise ValueError(f"label_noise_ceiling: sd_db must be > 0, got {sd_db!r}")
    from scipy.special import erf

    e_db = np.asarray(eps, dtype=np.float64) * db_norm
    return {"perfect": erf(e_db / (sd_db * math.sqrt(2.0))),
            "resimulation": erf(e_db / (2.0 * sd_db))}


def baseline_comparison(true_db: Any, pred_db: Any, base_db: Any, sample_ids: Sequence[str], scene_ids: Sequence[str],
                        rng: np.random.Generator, min_boot: int = 4000, mc_tol: float = 0.005,
                        db_norm: float = DB_NORM) -> dict[str, Any]:
    """How a model compares with a baseline on the same samples, at the level of pairs and scenes.

    A pair's reciprocal copy is the same label seen from the other end, so the copies of a pair are one unit
    (:func:`anavi.evaluation.claims.pair_errors`); pairs of one scene are correlated, so every interval is
    over scenes (:func:`anavi.evaluation.claims.compare`): ``ratio`` = MAE(model) / MAE(baseline) over the
    pairs (< 1: the model is more accurate) with its studentised scene-bootstrap 95 % interval
    ``ratio_ci95`` (and that interval's Monte-Carlo error), ``p_sign`` (exact sign-flip test over scenes),
    ``scenes_better`` of ``n_scenes``, ``n_pairs``; ``mae_gain_db`` = MAE(baseline) - MAE(model), dB;
    ``acc_*_gain`` = accuracy(model) - accuracy(baseline) within 1/3/5 dB; ``scene_gains_db`` per scene.
    These are descriptive: no verdict (the verdicts are the pre-registered family's, ``claims``).

    Parameters
    ----------
    true_db, pred_db, base_db : (N,) dB
    sample_ids, scene_ids : (N,) the samples' ids (``{pair}`` / ``{pair}-swap``) and scenes
    """
    from anavi.evaluation.claims import compare, pair_errors

    t, p = _clean(true_db, pred_db, db_norm)
    _, b = _clean(true_db, base_db, db_norm)
    if t.size == 0:
        raise ValueError("baseline_comparison: no samples")
    em, eb = (pair_errors(sample_ids, scene_ids, np.abs(x - t)) for x in (p, b))
    c = compare("model", "baseline", em, eb, rng, mc_tol=mc_tol, min_boot=min_boot)
    sm, sb = summary(t, p, db_norm), summary(t, b, db_norm)
    return {"mae_gain_db": c.ref_mae_db - c.mae_db, "ratio": c.ratio, "ratio_ci95": list(c.ci95),
            "ratio_ci95_mc_error": c.ci95_mc_error, "p_sign": c.p_sign, "rmse_gain_db": sb["rmse_db"] - sm["rmse_db"],
            **{f"{k}_gain": sm[k] - sb[k] for k in EPS_DB_KEYS}, "scenes_better": c.scenes_better,
            "n_scenes": c.n_scenes, "n_pairs": c.n_pairs, "scene_gains_db": c.scene_mae_diff_db}


def seed_spread(true_db: Any, seed_preds: Mapping[str, Any], db_norm: float = DB_NORM) -> dict[str, Any]:
    """MAE and accuracy within 1/3/5 dB of each seed's predictions, with their mean and sd over seeds."""
    rows = {seed: summary(true_db, pred, db_norm) for seed, pred in seed_preds.items()}
    out: dict[str, Any] = {"n_seeds": len(rows), "seeds": sorted(rows, key=lambda k: int(k) if k.isdigit() else k)}
    for key in ("mae_db", "rmse_db", *EPS_DB_KEYS):
        vals = np.array([rows[s][key] for s in out["seeds"]], dtype=np.float64)
        out[key] = vals.tolist()
        out[f"{key}_mean"] = float(vals.mean()) if len(vals) else math.nan
        out[f"{key}_sd"] = float(vals.std(ddof=1)) if len(vals) > 1 else math.nan
    return out


@dataclass(frozen=True)
class EvalSamples:
    """The held-out samples a model is judged on (all arrays of shape (N,)).

    Attributes
    ----------
    sample_id, scene_id, pose_id : identifiers (``labels`` table)
    distance_m : horizontal robot -> listener distance, m
    direction_deg : listener direction, degrees
    true_db : the label ``max_db``, dB
    line_of_sight, same_room : booleans from the ``poses`` table
    """

    sample_id: np.ndarray
    scene_id: np.ndarray
    pose_id: np.ndarray
    distance_m: np.ndarray
    direction_deg: np.ndarray
    true_db: np.ndarray
    line_of_sight: np.ndarray
    same_room: np.ndarray

    def __post_init__(self) -> None:
        n = len(self.sample_id)
        for name in ("scene_id", "pose_id", "distance_m", "direction_deg", "true_db", "line_of_sight",
                     "same_room"):
            if len(getattr(self, name)) != n:
                raise ValueError(f"EvalSamples: {name} has {len(getattr(self, name))} values, sample_id has {n}")

    def __len__(self) -> int:
        return len(self.sample_id)


def jsonable(x: Any) -> Any:
    """NaN/inf -> None, numpy scalars -> Python, floats rounded to 6 decimals (stable diffs)."""
    if isinstance(x, Mapping):
        return {str(k): jsonable(v) for k, v in x.items()}
    if isinstance(x, (list, tuple, np.ndarray)):
        return [jsonable(v) for v in x]
    if isinstance(x, (bool, np.bool_)):
        return bool(x)
    if isinstance(x, (int, np.integer)):
        return int(x)
    if isinstance(x, (float, np.floating)):
        return round(float(x), 6) if math.isfinite(x) else None
    return x


def evaluate_models(samples: EvalSamples, preds: Mapping[str, Any], networks: Mapping[str, str],
                    eps_grid: Sequence[float] = DEFAULT_EPS_GRID, distance_edges_m: Sequence[float] = (0, 2, 4, 6, 8, 10),
                    baselines: Sequence[str] = ("heuristic", "dislinreg"), label_noise: Mapping[str, Any] | None = None,
                    n_boot: int = 4000, seed: int = 0, db_norm: float = DB_NORM, mc_tol: float = 0.005) -> dict[str, Any]:
    """Every metric of every model, as JSON-able data (the content of ``evaluation.json``).

    Parameters
    ----------
    samples : the held-out samples
    preds : run name -> (N,) predicted dB, in the order of ``samples``
    networks : run name -> network name (``pano``, ``heuristic``, ...)
    eps_grid : epsilons of the accuracy curve, normalised units
    distance_edges_m : ascending distance bin edges, m (the last bin is open)
    baselines : network names of the distance baselines every model is compared with (when run)
    label_noise : the measured noise of these labels (``anavi.acoustics.label_quality.LabelNoise`` as a
        dict: ``label_sd_db`` with its interval ``label_sd_ci_db``, ``call_sd_db``, ``calls``, ...); None
        when it was not measured (no label-noise ceiling then, see :func:`label_noise_ceiling`)
    n_boot, seed, mc_tol : the least scene-bootstrap resamples (more are drawn until the Monte-Carlo error of
        each bound is below ``mc_tol``) and the seed of :func:`baseline_comparison`

    Returns
    -------
    dict with keys ``n_samples``, ``n_scenes``, ``scenes``, ``eps_grid``, ``eps_keys``,
    ``distance_bins``, ``label_noise``, ``baselines`` (run names used as baselines), ``models``
    (run name -> :data:`MODEL_KEYS`).
    """
    n = len(samples)
    if n == 0:
        raise ValueError("evaluate_models: no samples")
    eps = sorted(float(e) for e in eps_grid)
    keys = [eps_key(e) for e in eps]
    bins = distance_bins(samples.distance_m, distance_edges_m)
    bin_keys = distance_bin_keys(distance_edges_m)
    bin_of = np.array([bin_keys[i] if i >= 0 else "below" for i in bins], dtype=object)
    groups = {name: np.array([labels[bool(v)] for v in getattr(samples, name.removeprefix("by_"))], dtype=object)
              for name, labels in BREAKDOWNS.items()}
    scenes = sorted(set(np.asarray(samples.scene_id).tolist()))
    base_runs = [r for r in preds if networks.get(r) in baselines]
    out_models: dict[str, Any] = {}
    for k, (run, pred) in enumerate(preds.items()):
        p = np.asarray(pred, dtype=np.float64)
        if p.shape != (n,):
            raise ValueError(f"model {run}: {p.size} predictions for {n} samples")
        entry: dict[str, Any] = dict(summary(samples.true_db, p, db_norm))
        entry["network"] = networks.get(run, run)
        entry["eps_accuracy"] = dict(zip(keys, epsilon_accuracy(samples.true_db, p, eps, db_norm).tolist()))
        entry["by_distance"] = breakdown(bin_of, samples.true_db, p, order=bin_keys, db_norm=db_norm)
        for name, labels in BREAKDOWNS.items():
            entry[name] = breakdown(groups[name], samples.true_db, p, order=list(labels.values()), db_norm=db_norm)
        entry["by_scene"] = breakdown(samples.scene_id, samples.true_db, p, order=scenes, db_norm=db_norm)
        entry["vs_baselines"] = {
            b: baseline_comparison(samples.true_db, p, preds[b], samples.sample_id, samples.scene_id,
                                   np.random.default_rng([seed, k, j]), n_boot, mc_tol, db_norm)
            for j, b in enumerate(base_runs) if b != run}
        out_models[run] = entry
    noise: dict[str, Any] = {"measured": False, "sd_db": None}
    sd = float((label_noise or {}).get("label_sd_db", float("nan")))
    if math.isfinite(sd) and sd > 0:
        ceiling = label_noise_ceiling(eps, sd, db_norm)
        noise = {**dict(label_noise), "measured": True, "sd_db": sd,
                 "perfect": dict(zip(keys, ceiling["perfect"].tolist())),
                 "resimulation": dict(zip(keys, ceiling["resimulation"].tolist()))}
    from anavi.evaluation.claims import pair_ids

    return jsonable({
        "n_samples": n, "n_pairs": len(set(pair_ids(samples.sample_id).tolist())), "n_scenes": len(scenes), "scenes": scenes, "eps_grid": eps, "eps_keys": keys,
        "distance_bins": bin_keys, "distance_edges_m": [float(e) for e in distance_edges_m],
        "label_noise": noise, "baselines": base_runs, "models": out_models,
    })


# ------------------------------------------------------------------------------------- compact metrics
#: Files of the ``evaluate`` stage: the compact metrics (committed to git; ``dvc metrics`` shows their per-model
#: files, :mod:`anavi.evaluation.dvc_metrics`) and the full evaluation (:func:`evaluate_models` plus labels and
#: maps) that the report reads.
METRICS_FILE, EVALUATION_FILE = "metrics.json", "evaluation.json"
#: Per model in the compact ``metrics.json`` (and ``metrics/<model>.json``), besides ``ratio_vs_reference``.
COMPACT_KEYS: tuple[str, ...] = ("mae_db", "rmse_db", "acc_1db", "acc_3db", "acc_5db")


def compact_metrics(metrics: Mapping[str, Any]) -> dict[str, Any]:
    """The few numbers per model that ``dvc metrics show`` / ``diff`` print, from an :func:`evaluate_models` result.

    Returns
    -------
    ``{"n_pairs", "n_scenes", "reference", "models": {run: {COMPACT_KEYS..., "ratio_vs_reference"}},
    "noise_ceiling": {"acc_1db", "acc_3db", "acc_5db"}}``: ``ratio_vs_reference`` = MAE(model) / MAE(reference)
    over the test pairs, the reference being the claims' (chosen on validation, ``metrics["claims"]``; None
    without claims); the noise ceiling is the accuracy a predictor of the expected level reaches against
    the noisy labels (:func:`label_noise_ceiling`, ``perfect``); with the listener's dB(A) evaluated,
    ``listener``: per action the octave shortcut's MAE and each model's LAeq MAE against exact convolution, dB.
    Everything else (curves, breakdowns, intervals) stays in the full result.
    """
    models = metrics["models"]
    ref = (metrics.get("claims") or {}).get("reference")
    ref_mae = models[ref]["mae_db"] if ref in models else None
    out = {}
    for run, m in models.items():
        ratio = m["mae_db"] / ref_mae if ref_mae and m["mae_db"] is not None else None
        out[run] = {**{k: m[k] for k in COMPACT_KEYS}, "ratio_vs_reference": ratio}
    sd = metrics["label_noise"].get("sd_db")
    ceiling = (dict(zip(EPS_DB_KEYS, label_noise_ceiling(list(EPS_DB_KEYS.values()), sd)["perfect"].tolist()))
               if sd else dict.fromkeys(EPS_DB_KEYS))  # no measured noise: no ceiling
    compact = {"n_pairs": metrics.get("n_pairs"), "n_scenes": metrics["n_scenes"], "reference": ref,
               "models": out, "noise_ceiling": ceiling}
    li = metrics.get("listener")
    if li:  # per action: the octave shortcut's error and each model's listener LAeq MAE, dB(A)
        compact["listener"] = {a: {"shortcut_mae_db": (e.get("shortcut") or {}).get("mae_db"),
                                   **{m: v["mae_laeq_db"] for m, v in e["models"].items() if m != "octave_shortcut"}}
                               for a, e in li["actions"].items()}
    return jsonable(compact)


# ------------------------------------------------------------------------------------------------ tables
MODEL_COLUMNS: tuple[str, ...] = ("model", "network", *SUMMARY_KEYS)
BREAKDOWN_COLUMNS: tuple[str, ...] = ("model", "breakdown", "group", *SUMMARY_KEYS)
BASELINE_COLUMNS: tuple[str, ...] = ("model", "baseline", "ratio", "ratio_ci95_low", "ratio_ci95_high",
                                     "mae_gain_db", "p_sign", "acc_1db_gain", "acc_3db_gain", "acc_5db_gain",
                                     "scenes_better", "n_scenes", "n_pairs")


def model_rows(metrics: Mapping[str, Any]) -> list[dict[str, Any]]:
    """One row per model (:data:`MODEL_COLUMNS`) of an :func:`evaluate_models` result."""
    return [{"model": run, **{k: m[k] for k in MODEL_COLUMNS[1:]}} for run, m in metrics["models"].items()]


def eps_rows(metrics: Mapping[str, Any]) -> list[dict[str, Any]]:
    """Long table of the accuracy curves: series (model or label-noise ceiling), eps, eps_db, accuracy (plus the label-noise ceilings)."""
    rows = []
    for run, m in metrics["models"].items():
        for e, k in zip(metrics["eps_grid"], metrics["eps_keys"]):
            rows.append({"series": run, "eps": e, "eps_db": round(e * DB_NORM, 6), "accuracy": m["eps_accuracy"][k]})
    for kind in ("perfect", "resimulation"):
        for e, k in zip(metrics["eps_grid"], metrics["eps_keys"]):
            if metrics["label_noise"].get("measured"):
                rows.append({"series": f"label_noise_{kind}", "eps": e, "eps_db": round(e * DB_NORM, 6),
                             "accuracy": metrics["label_noise"][kind][k]})
    return rows


def breakdown_rows(metrics: Mapping[str, Any], name: str) -> list[dict[str, Any]]:
    """Long table (:data:`BREAKDOWN_COLUMNS`) of one breakdown (``by_distance``, ``by_scene``, ...)."""
    return [{"model": run, "breakdown": name, "group": g, **s}
            for run, m in metrics["models"].items() for g, s in m[name].items()]


def baseline_rows(metrics: Mapping[str, Any]) -> list[dict[str, Any]]:
    """One row per (model, baseline) pair (:data:`BASELINE_COLUMNS`)."""
    rows = []
    for run, m in metrics["models"].items():
        for b, c in m["vs_baselines"].items():
            lo, hi = c["ratio_ci95"]
            rows.append({"model": run, "baseline": b, "ratio": c["ratio"], "ratio_ci95_low": lo, "ratio_ci95_high": hi,
                         "mae_gain_db": c["mae_gain_db"], "p_sign": c["p_sign"],
                         **{f"{k}_gain": c[f"{k}_gain"] for k in EPS_DB_KEYS},
                         "scenes_better": c["scenes_better"], "n_scenes": c["n_scenes"], "n_pairs": c["n_pairs"]})
    return rows


def fmt(value: Any, key: str = "") -> str:
    """A table cell: dB values (a key containing ``_db``) to 2 decimals, parameters that step by orders of
    magnitude or in small steps (a key containing ``lambda``; speeds, ``*_m_s``) to 3 significant digits (so
    lambda 0.0001 and 0.0003, or 0.25 m/s, print as they are), seconds (``seconds``, ``*_s``) to 1 decimal,
    other numbers (accuracies, R^2) to 3, integers as they are, None / NaN as ``n/a``.

    The report and the tables use this one formatter, so their numbers equal ``evaluation.json`` (and the
    compact ``metrics.json``) rounded.
    """
    if value is None or (isinstance(value, float) and not math.isfinite(value)):
        return "n/a"
    if isinstance(value, (bool, str)):
        return str(value)
    if isinstance(value, (int, np.integer)):
        return str(int(value))
    if "_db" in key:  # mae_db, d_exposure_db_mean, ...
        return f"{float(value):.2f}"
    if "lambda" in key or key.endswith("_m_s"):
        return f"{float(value):.3g}"
    if key == "seconds" or key.endswith("_s"):
        return f"{float(value):.1f}"
    return f"{float(value):.3f}"


def to_markdown(rows: Sequence[Mapping[str, Any]], columns: Sequence[str],
                headers: Sequence[str] | None = None) -> str:
    """A GitHub-flavoured markdown table of ``rows`` (cells by :func:`fmt`; text left, numbers right)."""
    heads = list(headers) if headers is not None else list(columns)
    if not rows:
        return "| " + " | ".join(heads) + " |\n| " + " | ".join("---" for _ in heads) + " |\n"
    cells = [[fmt(r.get(c), c) for c in columns] for r in rows]
    numeric = [all(_is_number(r.get(c)) for r in rows) for c in columns]
    lines = ["| " + " | ".join(heads) + " |",
             "| " + " | ".join("---:" if n else "---" for n in numeric) + " |"]
    lines += ["| " + " | ".join(c.replace("|", "\\|") for c in row) + " |" for row in cells]
    return "\n".join(lines) + "\n"


def _is_number(v: Any) -> bool:
    return v is None or (isinstance(v, (int, float, np.integer, np.floating)) and not isinstance(v, bool))


def to_csv(rows: Sequence[Mapping[str, Any]], columns: Sequence[str]) -> bytes:
    """CSV bytes of ``rows`` (full precision; None -> empty cell)."""
    import csv
    import io

    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=list(columns), extrasaction="ignore", lineterminator="\n")
    w.writeheader()
    for r in rows:
        w.writerow({c: "" if r.get(c) is None else r.get(c) for c in columns})
    return buf.getvalue().encode()


# --------------------------------------------------------------------------------- label distribution
LABEL_KEYS: tuple[str, ...] = ("n", "mean_db", "sd_db", "min_db", "p05_db", "p50_db", "p95_db", "max_db",
                               "frac_ge_96db", "mode1_db", "mode2_db")


def label_modes(db: Any, bin_db: float = 2.0, smooth_bins: int = 5, min_prominence: float = 0.1) -> list[float]:
    """Modes of a label distribution: peaks of its ``bin_db`` histogram smoothed over ``smooth_bins`` bins.

    A peak counts when its prominence is at least ``min_prominence`` of the highest bin.  Returns up to
    two bin centres, dB, ascending (the paper reports two: 68 and 110 dB).
    """
    from scipy.signal import find_peaks

    v = np.asarray(db, dtype=np.float64)
    if v.size == 0:
        return []
    edges = np.arange(0.0, DB_NORM + bin_db, bin_db)
    counts, _ = np.histogram(np.clip(v, 0, DB_NORM), bins=edges)
    smooth = np.convolve(counts, np.ones(smooth_bins) / smooth_bins, mode="same")
    padded = np.concatenate([[0.0], smooth, [0.0]])  # a peak at either end still counts
    peaks, props = find_peaks(padded, prominence=min_prominence * smooth.max())
    top = peaks[np.argsort(props["prominences"])[::-1][:2]] - 1
    return sorted(float(edges[i] + bin_db / 2) for i in top)


def label_distribution(db: Any, loud_db: float = 96.0) -> dict[str, float]:
    """Summary (:data:`LABEL_KEYS`) of labels in dB: moments, 5/50/95 % quantiles, the share at or above
    ``loud_db`` and up to two modes (:func:`label_modes`; NaN when absent)."""
    v = np.asarray(db, dtype=np.float64)
    if v.size == 0:
        return {"n": 0, **{k: math.nan for k in LABEL_KEYS[1:]}}
    modes = label_modes(v) + [math.nan, math.nan]
    q = np.percentile(v, [5, 50, 95])
    return {"n": int(v.size), "mean_db": float(v.mean()), "sd_db": float(v.std()), "min_db": float(v.min()),
            "p05_db": float(q[0]), "p50_db": float(q[1]), "p95_db": float(q[2]), "max_db": float(v.max()),
            "frac_ge_96db": float(np.mean(v >= loud_db)), "mode1_db": modes[0], "mode2_db": modes[1]}


def label_distribution_summary(db_by_split: Mapping[str, Any]) -> dict[str, dict[str, float]]:
    """:func:`label_distribution` of each series (``all``, ``train``, ...), JSON-able (NaN -> None)."""
    return jsonable({k: label_distribution(v) for k, v in db_by_split.items()})


def geometry_recovered(metrics: dict) -> dict[str, float | None]:
    """Per model, the share of the geometry's information it recovers: (MAE(DisLinReg) - MAE(model)) /
    (MAE(DisLinReg) - MAE(oracle_geometry)) -- 0 at the distance fit, 1 at the map's knowledge; None when
    either reference is not evaluated (or the oracle is no better than the distance fit)."""
    models = metrics["models"]
    ref = next((r for r, m in models.items() if m["network"] == "dislinreg"), None)
    oracle = next((r for r, m in models.items() if m["network"] == "oracle_geometry"), None)
    if ref is None or oracle is None:
        return {r: None for r in models}
    span = models[ref]["mae_db"] - models[oracle]["mae_db"]
    if not span or span <= 0:
        return {r: None for r in models}
    return {r: (models[ref]["mae_db"] - m["mae_db"]) / span for r, m in models.items()}
