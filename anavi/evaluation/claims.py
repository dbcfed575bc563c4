"""Scene-level statistics of "model A is more accurate than reference B" on held-out scenes.

Everything here is pure: per-pair absolute errors and their scene ids in, numbers out.

The independent unit is the **scene**: pairs of one scene share its walls, materials and the models'
view of it, so their errors are correlated, and a pair's reciprocal copy (robot and listener swapped:
the same label seen from the other end) is the same evidence again.  Hence

* :func:`pair_errors` -- the copies of a pair become one unit: the mean of their absolute errors;
* :func:`ratio_interval` -- the MAE ratio ``R = sum |e_model| / sum |e_ref|`` over the test pairs with a
  symmetric studentised scene-cluster bootstrap interval (both sums recomputed on every resample; the
  Monte-Carlo error of each bound is estimated and resamples are added until it is small enough);
* :func:`sign_flip_test` -- the exact randomisation test over scenes of the per-scene MAE difference;
* :func:`holm` -- Holm's step-down adjustment across a family of comparisons;
* :func:`compare_family` -- all of it for a pre-registered family against one reference: R, the
  unadjusted and the Holm-adjusted interval, the sign-flip p value (raw and adjusted), "k of N scenes
  better" and a verdict that says "better" only where the adjusted interval lies below 1.

Why studentised: with few clusters a percentile bootstrap under-covers (at 8 scenes a nominal 95 %
interval covers about 87 %).  The bootstrap-t of ``log R`` with a cluster-robust delta-method standard
error corrects for the skew and the scale of the resampled ratio; ``tests/evaluation/test_claims.py``
checks its coverage by simulation (clustered synthetic errors with a known ratio).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np

__all__ = [
    "ComparisonResult", "PairErrors", "RatioInterval", "choose_reference", "compare", "compare_family", "holm",
    "pair_errors", "pair_ids", "ratio_interval", "scene_sums", "sign_flip_test", "vision_claims",
]

#: a pair's reciprocal copy has this suffix on its sample id (``anavi.schemas`` LABELS ``sample_id``)
SWAP_SUFFIX = "-swap"


def pair_ids(sample_ids: Sequence[str]) -> np.ndarray:
    """The simulated pair of each sample: its id without the reciprocal copy's ``-swap`` suffix, (N,) object."""
    return np.asarray([str(s).removesuffix(SWAP_SUFFIX) for s in sample_ids], dtype=object)


@dataclass(frozen=True)
class PairErrors:
    """Absolute errors per independent pair (reciprocal copies averaged), with the pair's scene.

    Attributes
    ----------
    pair_id : (P,) object, sorted
    scene_id : (P,) object, the scene of each pair
    abs_err_db : (P,) float64 mean absolute error over the pair's samples, dB
    n_samples : (P,) int64 samples (1 or 2 copies) behind each pair
    """

    pair_id: np.ndarray
    scene_id: np.ndarray
    abs_err_db: np.ndarray
    n_samples: np.ndarray


def pair_errors(sample_ids: Sequence[str], scene_ids: Sequence[str], abs_err_db: Any) -> PairErrors:
    """Collapse samples to independent pairs: the mean absolute error of a pair's copies.

    Parameters
    ----------
    sample_ids : (N,) sample ids (``{pair}`` and ``{pair}-swap``)
    scene_ids : (N,) scene of each sample (a pair's copies must share it)
    abs_err_db : (N,) absolute errors, dB

    Raises
    ------
    ValueError
        Lengths differ, an error is not finite, or a pair's copies lie in different scenes.
    """
    e = np.asarray(abs_err_db, dtype=np.float64).reshape(-1)
    pid = pair_ids(sample_ids)
    sc = np.asarray(scene_ids, dtype=object).reshape(-1)
    if not (len(pid) == len(sc) == len(e)):
        raise ValueError(f"pair_errors: {len(pid)} sample ids, {len(sc)} scene ids, {len(e)} errors")
    if not np.isfinite(e).all():
        raise ValueError(f"pair_errors: error {int(np.argmax(~np.isfinite(e)))} is not finite")
    uniq, inv = np.unique(pid.astype(str), return_inverse=True)
    counts = np.bincount(inv, minlength=len(uniq))
    sums = np.bincount(inv, weights=e, minlength=len(uniq))
    scene = np.empty(len(uniq), dtype=object)
    scene[inv] = sc
    if (scene[inv] != sc).any():
        bad = pid[int(np.argmax(scene[inv] != sc))]
        raise ValueError(f"pair_errors: the copies of pair {bad!r} lie in different scenes")
    return PairErrors(uniq.astype(object), scene, sums / counts, counts.astype(np.int64))


def scene_sums(scene_ids: Sequence[str], values: Any) -> tuple[list[str], np.ndarray, np.ndarray]:
    """(sorted scene ids, (S,) sum of ``values`` per scene, (S,) count per scene)."""
    sc = np.asarray(scene_ids, dtype=object).astype(str)
    uniq, inv = np.unique(sc, return_inverse=True)
    v = np.asarray(values, dtype=np.float64)
    return uniq.tolist(), np.bincount(inv, weights=v, minlength=len(uniq)), np.bincount(inv, minlength=len(uniq))


@dataclass(frozen=True)
class RatioInterval:
    """``R = sum a / sum b`` over units with a scene-cluster bootstrap interval.

    Attributes
    ----------
    ratio : R
    low, high : the interval's bounds (NaN with fewer than 3 scenes)
    level : its confidence level (0.95: a 95 % interval)
    n_boot : resamples drawn
    mc_error : the larger Monte-Carlo standard error of the two bounds (from batch means of the resamples)
    n_scenes : clusters
    method : ``studentised`` (bootstrap-t of log R)
    """

    ratio: float
    low: float
    high: float
    level: float
    n_boot: int
    mc_error: float
    n_scenes: int
    method: str = "studentised"


def _log_ratio_se(a: np.ndarray, b: np.ndarray, weights: np.ndarray | None = None) -> np.ndarray:
    """Cluster-robust delta-method standard error of ``log(sum a / sum b)`` over the last axis.

    ``a``, ``b`` : (..., S) cluster sums; ``weights`` : (..., S) how often each cluster is present (a
    bootstrap resample's counts; default 1 each).  With ``A``, ``B`` the weighted totals,
    ``se^2 = n / (n - 1) * sum_s w_s (a_s / A - b_s / B)^2`` over the ``n = sum w`` clusters present (the
    linearisation of ``log A - log B`` with the usual small-sample factor).
    """
    w = np.ones_like(a) if weights is None else weights
    n = w.sum(axis=-1)
    za = a / (w * a).sum(axis=-1, keepdims=True)
    zb = b / (w * b).sum(axis=-1, keepdims=True)
    return np.sqrt(n / (n - 1) * np.sum(w * (za - zb) ** 2, axis=-1))


def _bootstrap_t(a: np.ndarray, b: np.ndarray, n_boot: int, rng: np.random.Generator) -> np.ndarray:
    """(n_boot,) bootstrap-t statistics ``(log R* - log R) / se*`` of scene resamples (multinomial counts);
    resamples whose ratio or standard error is not finite (all errors 0) are dropped."""
    s = len(a)
    counts = rng.multinomial(s, np.full(s, 1.0 / s), size=n_boot).astype(np.float64)  # (B, S)
    log_r = np.log(a.sum() / b.sum())
    with np.errstate(divide="ignore", invalid="ignore"):
        log_rb = np.log((counts @ a) / (counts @ b))
        t = (log_rb - log_r) / _log_ratio_se(a[None, :], b[None, :], counts)
    return t[np.isfinite(t)]


def ratio_interval(a: Any, b: Any, scene_ids: Sequence[str], rng: np.random.Generator, level: float = 0.95,
                   mc_tol: float = 0.005, min_boot: int = 4000, max_boot: int = 256_000) -> RatioInterval:
    """The ratio ``sum a / sum b`` with a studentised scene-cluster bootstrap interval.

    Per resample the scenes are drawn with replacement (all pairs of a drawn scene together) and both
    sums are recomputed; ``t* = (log R* - log R) / se*`` with the cluster-robust delta-method standard
    error (:func:`_log_ratio_se`); the symmetric bootstrap-t interval is ``R exp(-+ q se)`` with ``q`` the
    ``level`` quantile of ``|t*|`` (symmetric in log R: in simulation it covers 94-95 % at 8-24 scenes where
    the equal-tailed one covers 92-94 %, see ``tests/evaluation/test_claims.py``).  Resamples
    double from ``min_boot`` until the Monte-Carlo error of each bound (batch means over 16 batches) is
    below ``mc_tol`` or ``max_boot`` is reached.

    Parameters
    ----------
    a, b : (P,) per-pair absolute errors of the model and of the reference, dB (> 0 sums)
    scene_ids : (P,) scene of each pair
    level : confidence level in (0, 1)
    mc_tol : target Monte-Carlo standard error of each bound (ratio units)

    Returns
    -------
    :class:`RatioInterval`; bounds NaN with fewer than 3 scenes.
    """
    if not 0 < level < 1:
        raise ValueError(f"ratio_interval: level must lie in (0, 1), got {level}")
    scenes, sa, _ = scene_sums(scene_ids, a)
    _, sb, _ = scene_sums(scene_ids, b)
    if sb.sum() <= 0:
        raise ValueError("ratio_interval: the reference's errors sum to 0 (no ratio)")
    r = float(sa.sum() / sb.sum())
    n = len(scenes)
    if n < 3 or sa.sum() <= 0:
        return RatioInterval(r, math.nan, math.nan, level, 0, math.nan, n)
    se = float(_log_ratio_se(sa, sb))
    ts = np.empty(0)
    n_boot, mc = min_boot, math.inf
    while True:
        ts = np.concatenate([ts, _bootstrap_t(sa, sb, n_boot - len(ts), rng)])
        q = float(np.quantile(np.abs(ts), level))
        low, high = r * math.exp(-q * se), r * math.exp(q * se)
        # bound = r exp(+-q se): its Monte-Carlo error is bound * se * se(q); the full-sample quantile's
        # standard error is the sd of 16 batch quantiles / sqrt(16)
        qs = np.array([np.quantile(np.abs(x), level) for x in np.array_split(ts, 16)])
        mc = float(high * se * qs.std(ddof=1) / math.sqrt(len(qs)))
        if mc < mc_tol or n_boot >= max_boot:
            break
        n_boot = min(2 * n_boot, max_boot)
    return RatioInterval(r, float(low), float(high), level, len(ts), mc, n)


def sign_flip_test(d: Any, rng: np.random.Generator | None = None, max_exact: int = 40,
                   n_random: int = 200_000) -> float:
    """Two-sided randomisation p value of ``mean(d) = 0`` by flipping the sign of each scene's difference.

    Under the null hypothesis (the two models are exchangeable within a scene) each per-scene difference
    is as likely positive as negative; ``p = P(|mean d*| >= |mean d|)`` over all ``2^S`` sign patterns,
    the observed one included.  Exact for ``S <= max_exact`` (meet in the middle: the sums of two halves,
    sorted), else ``n_random`` random patterns (plus the observed one).

    Parameters
    ----------
    d : (S,) per-scene differences (e.g. MAE(reference) - MAE(model), dB)

    Returns
    -------
    p in (0, 1]; 1.0 when every difference is 0 or there are no scenes.
    """
    x = np.asarray(d, dtype=np.float64).reshape(-1)
    if x.size == 0 or not np.any(x):
        return 1.0
    obs = abs(float(x.sum())) - 1e-9 * float(np.abs(x).sum())  # ties with the observed sum count
    if x.size > max_exact:
        rng = rng or np.random.default_rng(0)
        signs = rng.choice([-1.0, 1.0], size=(n_random, x.size))
        hits = int(np.sum(np.abs(signs @ x) >= obs))
        return (hits + 1) / (n_random + 1)
    half = x.size // 2

    def all_sums(v: np.ndarray) -> np.ndarray:
        out = np.zeros(1)
        for val in v:
            out = np.concatenate([out + val, out - val])
        return out

    left, right = all_sums(x[:half]), np.sort(all_sums(x[half:]))
    # count pairs with l + r >= obs or l + r <= -obs
    ge = len(right) - np.searchsorted(right, obs - left, side="left")
    le = np.searchsorted(right, -obs - left, side="right")
    return float((ge.sum() + le.sum()) / (len(left) * len(right)))


def holm(pvalues: Sequence[float]) -> list[float]:
    """Holm's step-down adjusted p values (same order as given): ``max_{j <= k} min(1, (m - j + 1) p_(j))``."""
    p = np.asarray(pvalues, dtype=np.float64)
    m = len(p)
    order = np.argsort(p, kind="stable")
    adj = np.empty(m)
    running = 0.0
    for rank, i in enumerate(order):
        running = max(running, min(1.0, (m - rank) * p[i]))
        adj[i] = running
    return adj.tolist()


@dataclass(frozen=True)
class ComparisonResult:
    """One model against the reference on the test pairs (every number JSON-able).

    ``ratio`` (R = MAE model / MAE reference over pairs; < 1: the model is better) with its 95 % interval
    ``ci95``; ``adjusted_ci`` at the Holm level of the comparison's rank (``adjusted_level``); ``p_ratio``
    (the bootstrap-t two-sided p value of R = 1, what Holm adjusts into ``p_ratio_holm``); ``p_sign`` (the
    exact sign-flip p value over scenes) and ``p_sign_holm``; ``scenes_better`` of ``n_scenes``;
    ``n_pairs``; ``mae_db`` and ``ref_mae_db`` over pairs; ``verdict``: ``better`` (adjusted interval below
    1), ``worse`` (above 1), ``no_clear_difference`` or ``not_tested`` (not in a pre-registered family).
    """

    model: str
    reference: str
    n_pairs: int
    n_scenes: int
    mae_db: float
    ref_mae_db: float
    ratio: float
    ci95: tuple[float, float]
    ci95_mc_error: float
    n_boot: int
    p_ratio: float
    p_sign: float
    scenes_better: int
    scene_mae_diff_db: dict[str, float]
    adjusted_level: float | None = None
    adjusted_ci: tuple[float, float] | None = None
    p_ratio_holm: float | None = None
    p_sign_holm: float | None = None
    verdict: str = "not_tested"

    def to_dict(self) -> dict[str, Any]:
        d = asdict(self)
        for k in ("ci95", "adjusted_ci"):
            d[k] = list(d[k]) if d[k] is not None else None
        return d


def _p_ratio(a: np.ndarray, b: np.ndarray, scene_ids: np.ndarray, rng: np.random.Generator, n_boot: int) -> float:
    """Two-sided bootstrap-t p value of ``R = 1``: the smallest alpha whose symmetric interval excludes 1."""
    _, sa, _ = scene_sums(scene_ids, a)
    _, sb, _ = scene_sums(scene_ids, b)
    if len(sa) < 3 or sa.sum() <= 0:
        return math.nan
    se = float(_log_ratio_se(sa, sb))
    if se == 0:
        return 0.0 if sa.sum() != sb.sum() else 1.0
    t_obs = abs(math.log(sa.sum() / sb.sum())) / se  # the observed |t| of the null value log R = 0
    ts = np.abs(_bootstrap_t(sa, sb, n_boot, rng))
    # 1 lies outside the symmetric (1 - alpha) interval when |t_obs| exceeds the (1 - alpha) quantile of |t*|
    return float(min(1.0, (np.sum(ts >= t_obs) + 1) / (len(ts) + 1)))


def compare(model: str, reference: str, err_model: PairErrors, err_ref: PairErrors, rng: np.random.Generator,
            level: float = 0.95, mc_tol: float = 0.005, min_boot: int = 4000) -> ComparisonResult:
    """R, its interval, the p values and the per-scene picture of one model against the reference.

    ``err_model`` and ``err_ref`` must hold the same pairs (same order, as :func:`pair_errors` sorts them).
    """
    if not np.array_equal(err_model.pair_id, err_ref.pair_id):
        raise ValueError(f"compare {model} vs {reference}: the two error sets hold different pairs")
    a, b, sc = err_model.abs_err_db, err_ref.abs_err_db, err_model.scene_id
    ri = ratio_interval(a, b, sc, rng, level=level, mc_tol=mc_tol, min_boot=min_boot)
    scenes, sa, counts = scene_sums(sc, a)
    _, sb, _ = scene_sums(sc, b)
    diff = (sb - sa) / counts  # per-scene MAE(reference) - MAE(model), dB
    return ComparisonResult(
        model=model, reference=reference, n_pairs=len(a), n_scenes=len(scenes), mae_db=float(a.mean()),
        ref_mae_db=float(b.mean()), ratio=ri.ratio, ci95=(ri.low, ri.high), ci95_mc_error=ri.mc_error,
        n_boot=ri.n_boot, p_ratio=_p_ratio(a, b, sc, rng, max(ri.n_boot, min_boot)), p_sign=sign_flip_test(diff, rng),
        scenes_better=int(np.sum(diff > 0)), scene_mae_diff_db=dict(zip(scenes, diff.tolist())))


def compare_family(models: Sequence[str], reference: str, errors: Mapping[str, PairErrors], seed: int = 0,
                   alpha: float = 0.05, mc_tol: float = 0.005, min_boot: int = 4000) -> dict[str, ComparisonResult]:
    """A pre-registered family: every model of ``models`` against ``reference``, Holm-adjusted.

    Holm orders the comparisons by their bootstrap p value ``p_ratio``; the comparison of rank ``k``
    (from 0) is tested at level ``alpha / (m - k)``, so its adjusted interval has level ``1 - alpha / (m - k)``;
    the verdict is ``better`` only when the Holm-adjusted p value is below ``alpha`` and that interval's
    upper bound is below 1 (``worse``: its lower bound above 1).  The sign-flip p values are adjusted the same
    way and reported beside.

    Parameters
    ----------
    models : the family (run names), fixed before the test split is read
    reference : the reference's run name
    errors : run name -> :class:`PairErrors` on the same pairs
    seed : seeds one generator per comparison (``[seed, k]``)
    """
    if not models:
        return {}
    res = {m: compare(m, reference, errors[m], errors[reference], np.random.default_rng([seed, k]), 1 - alpha,
                      mc_tol, min_boot) for k, m in enumerate(models)}
    p_ratio = [res[m].p_ratio if math.isfinite(res[m].p_ratio) else 1.0 for m in models]
    adj_ratio, adj_sign = holm(p_ratio), holm([res[m].p_sign for m in models])
    order = np.argsort(p_ratio, kind="stable")
    rank = {models[i]: r for r, i in enumerate(order)}
    out = {}
    for k, m in enumerate(models):
        lev = 1.0 - alpha / (len(models) - rank[m])
        ri = ratio_interval(errors[m].abs_err_db, errors[reference].abs_err_db, errors[m].scene_id,
                            np.random.default_rng([seed, k, 1]), level=lev, mc_tol=mc_tol, min_boot=min_boot)
        verdict = "no_clear_difference"
        if adj_ratio[k] < alpha and ri.high < 1:
            verdict = "better"
        elif adj_ratio[k] < alpha and ri.low > 1:
            verdict = "worse"
        out[m] = ComparisonResult(**{**asdict(res[m]), "ci95": res[m].ci95, "adjusted_level": lev,
                                     "adjusted_ci": (ri.low, ri.high), "p_ratio_holm": adj_ratio[k],
                                     "p_sign_holm": adj_sign[k], "verdict": verdict})
    return out


def choose_reference(candidates: Sequence[str], val_mae_db: Mapping[str, float | None]) -> tuple[str, str]:
    """The reference of the vision claims: the candidate of lowest **validation** MAE (ties: the first listed).

    Returns
    -------
    (run name, why) -- ``why`` one sentence naming every candidate's validation MAE.

    Raises
    ------
    ValueError
        No candidate has a finite validation MAE (names the candidates).
    """
    known = {c: float(v) for c in candidates if (v := val_mae_db.get(c)) is not None and math.isfinite(v)}
    if not known:
        raise ValueError(f"choose_reference: no validation MAE for any of {', '.join(candidates) or '(none)'}")
    ref = min(known, key=lambda c: (known[c], list(candidates).index(c)))
    listed = ", ".join(f"{c} {v:.2f} dB" for c, v in known.items())
    return ref, (f"lowest validation MAE among the distance-only models ({listed}); chosen before the test split "
                 f"is read")


def vision_claims(sample_ids: Sequence[str], scene_ids: Sequence[str], true_db: Any, preds: Mapping[str, Any],
                  line_of_sight: Any, primary: Sequence[str], candidates: Sequence[str],
                  val_mae_db: Mapping[str, float | None], seed: int = 0, alpha: float = 0.05, mc_tol: float = 0.005,
                  min_boot: int = 4000, db_norm: float = 128.0) -> dict[str, Any]:
    """The pre-registered claims "these models are more accurate than the best distance-only model".

    The reference is chosen on validation (:func:`choose_reference`); ``primary`` (fixed in ``params.yaml``
    before the test split is read) is one Holm family on all test pairs and one on the pairs without line of
    sight (where vision has to matter); every other model gets the same numbers unadjusted, with
    ``verdict: not_tested``.

    Parameters
    ----------
    sample_ids, scene_ids : (N,) test samples (a pair and its ``-swap`` copy form one unit)
    true_db : (N,) labels, dB
    preds : run name -> (N,) predictions, dB (the primary models and every candidate among them)
    line_of_sight : (N,) bool
    primary, candidates : run names
    val_mae_db : run name -> validation MAE, dB (the train stage's ``best_val_mae_db``)

    Returns
    -------
    JSON-able dict: ``reference``, ``reference_why``, ``candidates_val_mae_db``, ``primary``, ``alpha``,
    ``all_pairs`` and ``no_line_of_sight`` (each ``n_pairs``, ``n_scenes`` and ``comparisons``: run name ->
    :meth:`ComparisonResult.to_dict`), ``others`` (run name -> unadjusted comparison on all pairs).

    Raises
    ------
    KeyError
        A primary model or the reference has no predictions (names it).
    """
    ref, why = choose_reference(candidates, val_mae_db)
    for run in (*primary, ref):
        if run not in preds:
            raise KeyError(f"vision_claims: no test predictions of {run!r} (evaluated: {', '.join(preds)})")
    t = np.clip(np.asarray(true_db, dtype=np.float64), 0.0, db_norm)
    sid, sc = np.asarray(sample_ids, dtype=object), np.asarray(scene_ids, dtype=object)
    nlos = ~np.asarray(line_of_sight, dtype=bool)
    out: dict[str, Any] = {"reference": ref, "reference_why": why, "primary": list(primary), "alpha": alpha,
                           "candidates_val_mae_db": {c: val_mae_db.get(c) for c in candidates}}
    for name, mask in (("all_pairs", np.ones(len(t), dtype=bool)), ("no_line_of_sight", nlos)):
        errs = {r: pair_errors(sid[mask], sc[mask], np.abs(np.clip(np.asarray(p, dtype=np.float64)[mask], 0, db_norm)
                                                           - t[mask])) for r, p in preds.items()}
        e_ref = errs[ref]
        fam = compare_family([r for r in primary if r != ref], ref, errs, seed, alpha, mc_tol, min_boot)
        out[name] = {"n_pairs": len(e_ref.pair_id), "n_scenes": len(set(e_ref.scene_id.tolist())),
                     "comparisons": {r: c.to_dict() for r, c in fam.items()}}
        if name == "all_pairs":
            out["others"] = {r: compare(r, ref, errs[r], e_ref, np.random.default_rng([seed, 99, k]), 1 - alpha,
                                        mc_tol, min_boot).to_dict()
                             for k, r in enumerate(preds) if r not in primary and r != ref}
    return out
