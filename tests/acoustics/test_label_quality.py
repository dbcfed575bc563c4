"""Label quality: path types, stratified check subsets, the measured noise and the bias calibration."""

from __future__ import annotations

import math

import numpy as np
import pytest

from anavi.acoustics.label_quality import calibrate, measure_noise, path_type, select_check_poses
from anavi.acoustics.labels import max_db
from anavi.schemas import PATH_TYPES


def test_path_type():
    assert path_type(True, True) == "line_of_sight"
    assert path_type(True, False) == "line_of_sight"
    assert path_type(False, True) == "same_room"
    assert path_type(False, False) == "other_room"


def _pairs(rng, n_poses=40, per_pose=10):
    kinds = rng.choice(PATH_TYPES, size=(n_poses, per_pose), p=[0.6, 0.3, 0.1])
    return [(f"p{i:03d}", str(k)) for i in range(n_poses) for k in kinds[i]]


def test_check_poses_are_whole_positions_stratified_and_seeded():
    pairs = _pairs(np.random.default_rng(0))
    poses = select_check_poses(pairs, 30, np.random.default_rng(1))
    assert poses == select_check_poses(pairs, 30, np.random.default_rng(1))
    chosen = [k for p, k in pairs if p in set(poses)]
    assert len(chosen) >= 30
    counts = {t: chosen.count(t) for t in PATH_TYPES}
    assert all(counts[t] >= 10 for t in PATH_TYPES), counts  # other_room is 10 % of pairs, yet a third is asked
    assert select_check_poses(pairs, 0, np.random.default_rng(1)) == []


def test_check_subset_larger_than_the_split_is_an_error():
    with pytest.raises(ValueError, match="31 check pairs asked, the split has only 30"):
        select_check_poses([("p", "same_room")] * 30, 31, np.random.default_rng(0))


def test_measured_noise_recovers_known_noise_of_irs():
    """IRs scaled by 10^(e/20) with e ~ N(0, 0.8 dB): their labels carry exactly that noise."""
    rng = np.random.default_rng(3)
    t = np.arange(22050) / 44100
    sd, calls, n_pairs = 0.8, 4, 60
    groups, types = [], []
    for i in range(n_pairs):
        base = rng.standard_normal(t.size) * np.exp(-6.9 * t / 0.4) * 0.01
        e = rng.normal(0, sd, calls)
        groups.append(np.array([max_db(base * 10 ** (x / 20)) for x in e]))
        types.append(PATH_TYPES[i % 3])
    noise = measure_noise(groups, types, calls=2, fidelity="reference")
    assert noise.dof == n_pairs * (calls - 1) and noise.n_pairs == n_pairs and noise.n_calls_per_pair == calls
    lo, hi = noise.call_sd_ci_db
    assert lo < sd < hi  # the 95 % interval holds the truth (seeded draw)
    assert abs(noise.call_sd_db - sd) < 0.15
    assert noise.label_sd_db == pytest.approx(noise.call_sd_db / math.sqrt(2))
    assert noise.by_path_type["same_room"]["n_pairs"] == n_pairs // 3
    d = noise.to_dict()
    assert d["label_sd_ci_db"][0] == pytest.approx(lo / math.sqrt(2))


def test_noise_of_pairs_with_one_call_is_not_measured():
    noise = measure_noise([np.array([80.0]), np.array([70.0])], ["same_room", "other_room"], calls=1, fidelity="cheap")
    assert noise.dof == 0 and math.isnan(noise.call_sd_db)
    assert noise.to_dict()["call_sd_db"] is None  # JSON-able


def test_calibration_finds_a_per_path_type_bias_and_applies_it():
    rng = np.random.default_rng(5)
    n = 60
    types = [PATH_TYPES[i % 3] for i in range(n)]
    bias = {"line_of_sight": -0.3, "same_room": -1.0, "other_room": -2.0}  # cheap - reference
    ref = rng.uniform(55, 90, n)
    cheap = ref + np.array([bias[t] for t in types]) + rng.normal(0, 0.3, n)
    cal = calibrate(cheap, ref, types, np.random.default_rng(0))
    assert cal.applied and cal.mae_corrected_db < cal.mae_raw_db
    for t in PATH_TYPES:
        assert cal.correction_db(t) == pytest.approx(-bias[t], abs=0.25)
        assert cal.bias_db[t]["mean_db"] == pytest.approx(-bias[t], abs=0.2)
    assert cal.n_fit + cal.n_holdout == n and abs(cal.n_fit - cal.n_holdout) <= 3


def test_calibration_without_bias_is_not_applied():
    ref = np.linspace(60, 90, 30)
    types = [PATH_TYPES[i % 3] for i in range(30)]
    cal = calibrate(ref.copy(), ref, types, np.random.default_rng(0))
    assert not cal.applied and cal.correction_db("same_room") == 0.0 and "would not lower" in cal.reason


def test_calibration_off_measures_but_never_applies():
    ref = np.linspace(60, 90, 30)
    types = [PATH_TYPES[i % 3] for i in range(30)]
    cal = calibrate(ref - 2.0, ref, types, np.random.default_rng(0), mode="off")
    assert not cal.applied and cal.bias_db["all"]["mean_db"] == pytest.approx(2.0)
    assert cal.correction_db("line_of_sight") == 0.0
