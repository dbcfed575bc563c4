"""Metrics on hand-made arrays: epsilon-accuracy (inclusive boundary, float rounding), MAE/RMSE/R^2,
breakdowns, baseline comparison, label-noise ceiling, and the stable keys of metrics.json."""

import json
import math

import numpy as np
import pytest

from anavi.evaluation import metrics


def test_eps_accuracy_hand_made_and_inclusive_boundary():
    true = np.array([64.0, 64.0, 64.0, 64.0])
    pred = np.array([64.0, 65.0, 63.0, 65.5])  # errors 0, 1, 1, 1.5 dB
    # eps = 1/128 is exactly 1 dB: the two 1-dB errors are inside (<=), the 1.5-dB one is not
    assert metrics.epsilon_accuracy(true, pred, 1 / 128) == pytest.approx(0.75)
    assert metrics.epsilon_accuracy(true, pred, 0.5 / 128) == pytest.approx(0.25)
    assert metrics.epsilon_accuracy(true, pred, 2 / 128) == pytest.approx(1.0)
    np.testing.assert_allclose(metrics.epsilon_accuracy(true, pred, [0.5 / 128, 1 / 128, 2 / 128]), [0.25, 0.75, 1.0])


def test_eps_accuracy_boundary_survives_float_rounding():
    # y = 0.8 and y_hat = 0.7 are exactly eps = 0.1 apart, but 0.8 - 0.7 = 0.10000000000000009 in floats
    assert abs(0.8 - 0.7) > 0.1
    true, pred = np.array([0.8 * 128]), np.array([0.7 * 128])
    assert metrics.epsilon_accuracy(true, pred, 0.1) == 1.0
    # just outside the boundary (1e-6 dB more) is a miss
    assert metrics.epsilon_accuracy(true, pred - 1e-6, 0.1) == 0.0


def test_eps_accuracy_clips_to_label_range_and_rejects_bad_input():
    # a prediction of 140 dB is clipped to 128 as the normalised target y is
    assert metrics.epsilon_accuracy([127.5], [140.0], 1 / 128) == 1.0
    with pytest.raises(ValueError, match="pred_db: value 1 is not finite"):
        metrics.epsilon_accuracy([1.0, 2.0], [1.0, np.nan], 0.1)
    with pytest.raises(ValueError, match="2 values but pred_db has 3"):
        metrics.epsilon_accuracy([1.0, 2.0], [1.0, 2.0, 3.0], 0.1)
    with pytest.raises(ValueError, match="> 0"):
        metrics.epsilon_accuracy([1.0], [1.0], 0.0)
    assert math.isnan(metrics.epsilon_accuracy([], [], 0.1))


def test_default_grid_is_the_papers_plus_1_3_5_db():
    assert set(metrics.EPS_GRID_PAPER) <= set(metrics.DEFAULT_EPS_GRID)
    assert {1 / 128, 3 / 128, 5 / 128} <= set(metrics.DEFAULT_EPS_GRID)
    assert len(metrics.DEFAULT_EPS_GRID) == 15 and list(metrics.DEFAULT_EPS_GRID) == sorted(metrics.DEFAULT_EPS_GRID)
    assert metrics.eps_key(0.001) == "eps_0_001" and metrics.eps_key(1 / 128) == "eps_0_0078125" and metrics.eps_key(1.0) == "eps_1"


def test_summary_closed_form():
    true = np.array([10.0, 20.0, 30.0, 40.0])
    pred = np.array([12.0, 18.0, 33.0, 40.0])  # errors +2, -2, +3, 0
    s = metrics.summary(true, pred)
    assert s["n"] == 4
    assert s["mae_db"] == pytest.approx(7 / 4)
    assert s["rmse_db"] == pytest.approx(math.sqrt(17 / 4))
    assert s["bias_db"] == pytest.approx(3 / 4)
    assert s["r2"] == pytest.approx(1 - 17 / 500)  # SS_tot = 225 + 25 + 25 + 225
    assert s["acc_1db"] == 0.25 and s["acc_3db"] == 1.0 and s["acc_5db"] == 1.0
    assert math.isnan(metrics.summary([5.0, 5.0], [5.0, 6.0])["r2"])  # constant labels: R^2 undefined
    assert metrics.summary([], [])["n"] == 0


def test_distance_bins_and_breakdown():
    r = np.array([0.5, 1.99, 2.0, 7.0, 12.0])
    np.testing.assert_array_equal(metrics.distance_bins(r, [0, 2, 4, 6, 8, 10]), [0, 0, 1, 3, 5])
    assert metrics.distance_bin_keys([0, 2, 4]) == ["0_2m", "2_4m", "4m_up"]
    assert metrics.distance_bin_keys([0, 0.5]) == ["0_0p5m", "0p5m_up"]
    with pytest.raises(ValueError, match="strictly ascending"):
        metrics.distance_bins(r, [0, 2, 2])
    b = metrics.breakdown(["a", "b", "a"], [10.0, 20.0, 30.0], [11.0, 20.0, 27.0], order=["a", "b", "c"])
    assert list(b) == ["a", "b", "c"]
    assert b["a"]["n"] == 2 and b["a"]["mae_db"] == pytest.approx(2.0) and b["b"]["mae_db"] == 0.0
    assert b["c"]["n"] == 0 and math.isnan(b["c"]["mae_db"])


def test_label_noise_ceiling():
    c = metrics.label_noise_ceiling([1 / 128, 3 / 128], 0.81)
    # P(|N(0, 0.81)| <= 1) = erf(1 / (0.81 sqrt 2)); resimulation has sd sqrt(2) * 0.81
    assert c["perfect"][0] == pytest.approx(math.erf(1 / (0.81 * math.sqrt(2))))
    assert c["resimulation"][0] == pytest.approx(math.erf(1 / (2 * 0.81)))
    assert c["perfect"][1] > 0.99
    rng = np.random.default_rng(0)
    noise = rng.normal(0, 0.81, 200_000)
    assert np.mean(np.abs(noise) <= 1.0) == pytest.approx(c["perfect"][0], abs=0.005)


def test_baseline_comparison_counts_pairs_and_scenes():
    """A pair's reciprocal copy (``-swap``) is one unit with its pair; the ratio is MAE over pairs."""
    rng = np.random.default_rng(1)
    n_pairs = 300
    scenes = np.repeat([f"s{k}" for k in range(10)], n_pairs // 10)
    sids = [f"p{i}" for i in range(n_pairs)]
    true = rng.uniform(40, 90, n_pairs)
    good = true + rng.normal(0, 1, n_pairs)
    bad = true + rng.normal(0, 6, n_pairs)
    twice = lambda x: np.concatenate([x, x])
    c = metrics.baseline_comparison(twice(true), twice(good), twice(bad), sids + [f"{s}-swap" for s in sids],
                                    twice(scenes), np.random.default_rng(0))
    assert c["n_pairs"] == n_pairs and c["n_scenes"] == 10 and c["scenes_better"] == 10
    want = np.abs(good - true).sum() / np.abs(bad - true).sum()
    assert c["ratio"] == pytest.approx(want) and c["ratio_ci95"][0] < want < c["ratio_ci95"][1] < 1
    assert c["p_sign"] == pytest.approx(2 / 1024) and c["ratio_ci95_mc_error"] < 0.005
    assert c["mae_gain_db"] == pytest.approx(np.abs(bad - true).mean() - np.abs(good - true).mean())
    assert "verdict" not in c  # descriptive: verdicts belong to the pre-registered family


def test_scene_bootstrap_on_hand_made_scenes():
    """Ten scenes: the model is 2 dB better in nine and 6 dB worse in one.  Samples within a scene are
    alike, so the interval must come from resampling scenes: wide enough to hold the scene-level
    spread (a per-sample bootstrap of 1,000 samples would be very narrow)."""
    scenes = np.repeat([f"s{k}" for k in range(10)], 100)
    sids = [f"p{i}" for i in range(1000)]
    true = np.full(1000, 70.0)
    base = true + 4.0
    gain = np.where(scenes == "s9", -6.0, 2.0)
    model = true + 4.0 - gain
    c = metrics.baseline_comparison(true, model, base, sids, scenes, np.random.default_rng(0))
    assert c["mae_gain_db"] == pytest.approx(1.2) and c["ratio"] == pytest.approx(2.8 / 4.0)
    assert c["scene_gains_db"] == {**{f"s{k}": pytest.approx(2.0) for k in range(9)}, "s9": pytest.approx(-6.0)}
    lo, hi = c["ratio_ci95"]
    assert lo < 0.6 and hi > 0.95 and c["scenes_better"] == 9  # one bad scene in ten: no firm conclusion
    one = metrics.baseline_comparison(true[:100], model[:100], base[:100], sids[:100], scenes[:100],
                                      np.random.default_rng(0))
    assert np.isnan(one["ratio_ci95"][0]) and one["n_scenes"] == 1


def test_seed_spread():
    true = np.array([70.0, 80.0, 90.0])
    s = metrics.seed_spread(true, {"42": true + 1, "43": true + 2, "44": true + 3})
    assert s["n_seeds"] == 3 and s["seeds"] == ["42", "43", "44"] and s["mae_db"] == [1.0, 2.0, 3.0]
    assert s["mae_db_mean"] == pytest.approx(2.0) and s["mae_db_sd"] == pytest.approx(1.0)


def _samples(n=40, seed=0):
    rng = np.random.default_rng(seed)
    r = rng.uniform(0.5, 12, n)
    return metrics.EvalSamples(
        sample_id=np.array([f"s{i}" for i in range(n)], dtype=object),
        scene_id=np.array(["home_0003", "office_0004"] * (n // 2), dtype=object),
        pose_id=np.array([f"p{i // 4}" for i in range(n)], dtype=object), distance_m=r,
        direction_deg=rng.uniform(0, 360, n), true_db=110 - 20 * np.log10(r) + rng.normal(0, 3, n),
        line_of_sight=np.arange(n) % 2 == 0, same_room=np.arange(n) % 3 != 0)


def test_metrics_json_keys_are_stable():
    s = _samples()
    preds = {"heuristic": 120 - 20 * np.log10(s.distance_m), "dislinreg": np.full(len(s), 90.0),
             "pano": s.true_db + 1.0}
    nets = {"heuristic": "heuristic", "dislinreg": "dislinreg", "pano": "pano"}
    noise = {"fidelity": "reference", "calls": 2, "call_sd_db": 0.9, "label_sd_db": 0.64, "label_sd_ci_db": [0.5, 0.9]}
    m = metrics.evaluate_models(s, preds, nets, label_noise=noise, n_boot=50)
    json.dumps(m, allow_nan=False)  # strict JSON: NaN written as null
    assert list(m) == ["n_samples", "n_pairs", "n_scenes", "scenes", "eps_grid", "eps_keys", "distance_bins", "distance_edges_m",
                       "label_noise", "baselines", "models"]
    assert m["eps_keys"] == [metrics.eps_key(e) for e in metrics.DEFAULT_EPS_GRID]
    assert m["distance_bins"] == ["0_2m", "2_4m", "4_6m", "6_8m", "8_10m", "10m_up"]
    assert m["baselines"] == ["heuristic", "dislinreg"]
    assert list(m["label_noise"]) == [*noise, "measured", "sd_db", "perfect", "resimulation"]
    for run, e in m["models"].items():
        assert list(e) == list(metrics.MODEL_KEYS), run
        assert list(e["eps_accuracy"]) == m["eps_keys"]
        assert list(e["by_distance"]) == m["distance_bins"]
        assert list(e["by_line_of_sight"]) == ["line_of_sight", "no_line_of_sight"]
        assert list(e["by_same_room"]) == ["same_room", "other_room"]
        assert list(e["by_scene"]) == ["home_0003", "office_0004"]
        for group in e["by_distance"].values():
            assert list(group) == list(metrics.SUMMARY_KEYS)
    assert list(m["models"]["pano"]["vs_baselines"]) == ["heuristic", "dislinreg"]
    assert list(m["models"]["heuristic"]["vs_baselines"]) == ["dislinreg"]  # never against itself
    assert list(m["models"]["pano"]["vs_baselines"]["dislinreg"]) == [
        "mae_gain_db", "ratio", "ratio_ci95", "ratio_ci95_mc_error", "p_sign", "rmse_gain_db", "acc_1db_gain",
        "acc_3db_gain", "acc_5db_gain", "scenes_better", "n_scenes", "n_pairs", "scene_gains_db"]
    # the numbers are the summary of the same arrays
    assert m["models"]["pano"]["mae_db"] == pytest.approx(1.0) and m["models"]["pano"]["acc_1db"] == 1.0
    assert m["models"]["pano"]["vs_baselines"]["dislinreg"]["ratio"] < 1
    # a second run gives the same JSON (seeded bootstrap)
    assert json.dumps(metrics.evaluate_models(s, preds, nets, label_noise=noise, n_boot=50)) == json.dumps(m)


def test_evaluate_models_measured_label_noise_and_errors():
    s = _samples()
    noise = {"fidelity": "reference", "calls": 4, "call_sd_db": 0.8, "label_sd_db": 0.4, "label_sd_ci_db": [0.35, 0.47]}
    m = metrics.evaluate_models(s, {"pano": s.true_db}, {"pano": "pano"}, label_noise=noise, n_boot=1)
    assert m["label_noise"]["measured"] and m["label_noise"]["sd_db"] == pytest.approx(0.4)
    assert m["label_noise"]["calls"] == 4 and m["label_noise"]["label_sd_ci_db"] == [0.35, 0.47]
    assert m["label_noise"]["perfect"][metrics.eps_key(1 / 128)] == pytest.approx(0.9876, abs=1e-3)  # erf(1/(0.4 sqrt 2))
    unmeasured = metrics.evaluate_models(s, {"pano": s.true_db}, {"pano": "pano"}, n_boot=1)
    assert unmeasured["label_noise"] == {"measured": False, "sd_db": None}
    assert not any(r["series"].startswith("label_noise") for r in metrics.eps_rows(unmeasured))
    assert m["baselines"] == [] and m["models"]["pano"]["vs_baselines"] == {}
    with pytest.raises(ValueError, match="model pano: 3 predictions for 40 samples"):
        metrics.evaluate_models(s, {"pano": np.zeros(3)}, {"pano": "pano"})


def test_label_distribution_finds_two_modes():
    rng = np.random.default_rng(0)
    db = np.concatenate([rng.normal(68, 4, 3000), rng.normal(110, 3, 2000)])
    d = metrics.label_distribution(db)
    assert d["mode1_db"] == pytest.approx(68, abs=3) and d["mode2_db"] == pytest.approx(110, abs=3)
    assert d["n"] == 5000 and d["frac_ge_96db"] == pytest.approx(0.4, abs=0.02)
    one = metrics.label_distribution(rng.normal(80, 5, 2000))
    assert one["mode1_db"] == pytest.approx(80, abs=3) and math.isnan(one["mode2_db"])


def test_tables_markdown_and_csv():
    rows = [{"model": "pano", "mae_db": 1.23456, "acc_1db": 0.5, "n": 3, "r2": None}]
    md = metrics.to_markdown(rows, ["model", "mae_db", "acc_1db", "n", "r2"])
    assert md.splitlines()[1] == "| --- | ---: | ---: | ---: | ---: |"
    assert md.splitlines()[2] == "| pano | 1.23 | 0.500 | 3 | n/a |"
    assert metrics.to_csv(rows, ["model", "mae_db", "r2"]).decode() == "model,mae_db,r2\npano,1.23456,\n"


def test_compact_metrics_keep_a_few_numbers_per_model():
    s = _samples()
    preds = {"heuristic": 120 - 20 * np.log10(s.distance_m), "dislinreg": np.full(len(s), 90.0),
             "pano": s.true_db + 1.0}
    m = metrics.evaluate_models(s, preds, {k: k for k in preds}, n_boot=20,
                                label_noise={"label_sd_db": 0.4, "n_pairs": 30})
    m["claims"] = {"reference": "dislinreg"}  # chosen on validation by the evaluate stage
    c = metrics.compact_metrics(m)
    assert list(c) == ["n_pairs", "n_scenes", "reference", "models", "noise_ceiling"]
    assert list(c["models"]) == list(preds) and c["reference"] == "dislinreg"
    for run, row in c["models"].items():
        assert list(row) == [*metrics.COMPACT_KEYS, "ratio_vs_reference"]
        assert row["mae_db"] == m["models"][run]["mae_db"] and row["acc_3db"] == m["models"][run]["acc_3db"]
        assert row["ratio_vs_reference"] == pytest.approx(m["models"][run]["mae_db"] / m["models"]["dislinreg"]["mae_db"],
                                                          abs=2e-6)
    assert c["models"]["dislinreg"]["ratio_vs_reference"] == 1.0
    want = metrics.label_noise_ceiling([1 / 128, 3 / 128, 5 / 128], 0.4)["perfect"]  # the measured labels' sd
    np.testing.assert_allclose(list(c["noise_ceiling"].values()), want, atol=1e-6)
    assert list(c["noise_ceiling"]) == ["acc_1db", "acc_3db", "acc_5db"]
    no_ref = metrics.compact_metrics(metrics.evaluate_models(s, {"pano": preds["pano"]}, {"pano": "pano"}, n_boot=1))
    assert no_ref["models"]["pano"]["ratio_vs_reference"] is None and no_ref["reference"] is None
