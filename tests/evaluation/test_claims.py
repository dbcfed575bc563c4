"""Scene-level statistics of the vision claims (anavi.evaluation.claims): units, tests, coverage."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest

from anavi.evaluation import claims


def _clustered(rng: np.random.Generator, n_scenes: int, ratio: float = 0.8, scene_sd: float = 0.4):
    """Synthetic per-pair absolute errors with scene effects and a known population ratio.

    Scene s has a reference error scale mu_s (lognormal, sd ``scene_sd``) and 20-30 pairs; the reference's
    errors are Gamma(2) with mean mu_s, the model's are ``0.6 x`` the reference's (paired) plus an independent
    Gamma(2) term of mean ``(ratio - 0.6) mu_s u_s`` with a scene factor u_s of mean 1, so that
    E[model] / E[reference] = ``ratio`` exactly."""
    n = rng.integers(20, 31, size=n_scenes)
    mu = rng.lognormal(0.0, scene_sd, size=n_scenes) * 4.0
    u = rng.lognormal(-0.3**2 / 2, 0.3, size=n_scenes)
    scenes = np.repeat([f"s{i:02d}" for i in range(n_scenes)], n)
    b = rng.gamma(2.0, np.repeat(mu, n) / 2.0)
    a = 0.6 * b + rng.gamma(2.0, np.repeat((ratio - 0.6) * mu * u, n) / 2.0)
    return a, b, scenes


def test_pair_errors_collapse_reciprocal_copies():
    e = claims.pair_errors(["p1", "p1-swap", "p2", "p3-swap", "p3"], ["a", "a", "a", "b", "b"], [1.0, 3.0, 2.0, 4.0, 6.0])
    assert e.pair_id.tolist() == ["p1", "p2", "p3"]
    assert e.abs_err_db.tolist() == [2.0, 2.0, 5.0] and e.n_samples.tolist() == [2, 1, 2]
    assert e.scene_id.tolist() == ["a", "a", "b"]
    with pytest.raises(ValueError, match="pair 'p1'"):
        claims.pair_errors(["p1", "p1-swap"], ["a", "b"], [1.0, 1.0])
    with pytest.raises(ValueError, match="not finite"):
        claims.pair_errors(["p1"], ["a"], [math.nan])


def test_sign_flip_test_is_exact():
    rng = np.random.default_rng(3)
    d = rng.normal(0.3, 1.0, size=11)
    brute = np.mean([abs(np.dot(s, d)) >= abs(d.sum()) - 1e-12 for s in itertools.product([-1, 1], repeat=11)])
    assert claims.sign_flip_test(d) == pytest.approx(brute)
    assert claims.sign_flip_test(np.ones(8)) == pytest.approx(2 / 256)  # all 8 better: only +-all as extreme
    assert claims.sign_flip_test(np.zeros(5)) == 1.0


def test_holm_step_down():
    assert claims.holm([0.01, 0.04, 0.03]) == pytest.approx([0.03, 0.06, 0.06])
    assert claims.holm([0.5, 0.001]) == pytest.approx([0.5, 0.002])


def test_ratio_interval_monte_carlo_error_is_reported_below_tolerance():
    a, b, sc = _clustered(np.random.default_rng(0), 24)
    ri = claims.ratio_interval(a, b, sc, np.random.default_rng(1), mc_tol=0.005)
    assert ri.mc_error < 0.005 and ri.n_boot >= 4000 and ri.n_scenes == 24
    assert ri.low < ri.ratio < ri.high
    assert ri.ratio == pytest.approx(a.sum() / b.sum())


def test_ratio_interval_covers_95_percent_in_simulation():
    """2,000 simulated studies of 24 scenes with a true ratio of 0.8: the nominal 95 % interval must cover
    93-97 % of the time.  The simulation's own standard error is sqrt(0.95 x 0.05 / 2000) = 0.49 points, so
    the band is about +-4 standard errors (a correct interval fails it with probability < 1e-4, one that
    covers 91 % -- the percentile bootstrap's level here -- passes it with probability < 1e-4)."""
    rng = np.random.default_rng(20261224)
    n_sims, hits = 2000, 0
    for _ in range(n_sims):
        a, b, sc = _clustered(rng, 24)
        ri = claims.ratio_interval(a, b, sc, rng, mc_tol=1.0, min_boot=1000, max_boot=1000)
        hits += ri.low <= 0.8 <= ri.high
    coverage = hits / n_sims
    assert 0.93 <= coverage <= 0.97, f"coverage {coverage:.3f} over {n_sims} simulations (sd 0.005)"


def test_compare_family_verdicts_and_holm_levels():
    rng = np.random.default_rng(5)
    a, b, sc = _clustered(rng, 24, ratio=0.65)
    sids = [f"p{i}" for i in range(len(a))]
    same = b * rng.lognormal(0, 0.02, size=len(b))
    worse = b * 1.5
    errs = {name: claims.pair_errors(sids, sc, v) for name, v in
            (("good", a), ("same", same), ("bad", worse), ("ref", b))}
    fam = claims.compare_family(["good", "same", "bad"], "ref", errs, seed=0)
    assert fam["good"].verdict == "better" and fam["good"].adjusted_ci[1] < 1
    assert fam["same"].verdict == "no_clear_difference"
    assert fam["bad"].verdict == "worse" and fam["bad"].ratio == pytest.approx(1.5)
    # Holm: the smallest p value is tested at alpha / 3, the largest at alpha
    levels = sorted(c.adjusted_level for c in fam.values())
    assert levels == pytest.approx([0.95, 1 - 0.05 / 2, 1 - 0.05 / 3])
    good = fam["good"]  # tested first (smallest p) at 1 - alpha / 3: its adjusted interval is the wider one
    assert good.adjusted_level == pytest.approx(1 - 0.05 / 3)
    assert good.adjusted_ci[0] < good.ci95[0] and good.adjusted_ci[1] > good.ci95[1]
    assert good.scenes_better == sum(v > 0 for v in good.scene_mae_diff_db.values())
    assert good.n_pairs == len(a) and good.n_scenes == 24


def test_reference_is_chosen_on_validation_not_on_test():
    rng = np.random.default_rng(9)
    n_scenes, per = 10, 20
    sc = np.repeat([f"s{i}" for i in range(n_scenes)], per)
    sids = [f"p{i}" for i in range(len(sc))]
    true = rng.normal(80, 8, size=len(sc))
    preds = {"law": true + rng.normal(0, 3, size=len(sc)),  # the better one on test ...
             "lin": true + rng.normal(0, 5, size=len(sc)),
             "look": true + rng.normal(0, 2, size=len(sc))}
    val = {"law": 5.0, "lin": 4.0, "look": 1.0}  # ... but lin is better on validation: lin is the reference
    out = claims.vision_claims(sids, sc, true, preds, np.zeros(len(sc), bool), ["look"], ["lin", "law"], val)
    assert out["reference"] == "lin" and "lin 4.00 dB" in out["reference_why"]
    assert set(out["all_pairs"]["comparisons"]) == {"look"} and set(out["others"]) == {"law"}
    assert out["others"]["law"]["verdict"] == "not_tested"
    assert out["no_line_of_sight"]["n_pairs"] == len(sc) and out["all_pairs"]["n_scenes"] == n_scenes
    with pytest.raises(ValueError, match="no validation MAE"):
        claims.choose_reference(["lin"], {"lin": None})
    with pytest.raises(KeyError, match="'ghost'"):
        claims.vision_claims(sids, sc, true, preds, np.zeros(len(sc), bool), ["ghost"], ["lin"], val)
