"""Action profiles over takes, and the comparison with a model (the paper's real-world table)."""

from __future__ import annotations

import functools

import numpy as np
import pandas as pd
import pytest
from PIL import Image

from anavi.recordings import action_profiles, compare, paper_linear_db, physical_db
from anavi.recordings.compare import heuristic_predictor
from anavi.schemas import ACTION_PROFILES, RECORDINGS, RECORDINGS_COMPARISON


def rec(rid, role, robot="stretch", action="move_forward", speed="fast", session="s1", lafmax=76.0, laeq=72.0,
        unit="dB SPL", status="ok", **kw):
    row = {k: None for k in RECORDINGS.names}
    row.update(recording_id=rid, role=role, robot=robot, action=action, speed=speed, session=session,
               lafmax_db=lafmax, laeq_db=laeq, lzfmax_db=lafmax + 2, level_unit=unit, status=status, flags="",
               direction="", distance_m=0.0, panorama=None, panorama_rotation_deg=None)
    row.update(kw)
    return row


def test_profiles_mean_sd_n_per_robot_action_speed():
    df = pd.DataFrame([
        rec("a1", "source", lafmax=75.0, laeq=71.0, velocity_m_s=0.3),
        rec("a2", "source", lafmax=77.0, laeq=73.0, session="s2"),
        rec("a3", "source", lafmax=99.0, status="error"),  # not used
        rec("b1", "source", robot="go2", action="run", lafmax=98.0),
        rec("c1", "listener", lafmax=52.0),  # not a source
        rec("d1", "source", unit="dBFS", lafmax=-20.0),  # uncalibrated: its own profile
    ])
    p = action_profiles(df)
    assert list(p.columns) == ACTION_PROFILES.names
    s = p[(p.robot == "stretch") & (p.level_unit == "dB SPL")].iloc[0]
    assert (s.n, s.lafmax_db, s.laeq_db, s.velocity_m_s, s.sessions) == (2, 76.0, 72.0, 0.3, "s1,s2")
    assert s.lafmax_sd_db == pytest.approx(np.std([75.0, 77.0], ddof=1))
    g = p[p.robot == "go2"].iloc[0]
    assert g.n == 1 and np.isnan(g.lafmax_sd_db) and pd.isna(g.velocity_m_s)
    assert len(p) == 3 and set(p.level_unit) == {"dB SPL", "dBFS"}
    assert list(action_profiles(df.iloc[:0]).columns) == ACTION_PROFILES.names


def test_paper_formulas():
    assert paper_linear_db(0.68, 76.0) == pytest.approx(51.68, abs=1e-12)
    assert paper_linear_db(0.68, 98.0) == pytest.approx(66.64, abs=1e-12)
    assert physical_db(87.9, 76.0) == pytest.approx(43.9, abs=1e-12)
    assert physical_db(120.0, 76.0) == 76.0  # a 0 dB path gain keeps the source level


def test_heuristic_predictor_is_the_models_heuristic():
    from anavi.config import ModelSpec
    from anavi.models.checkpoint import build_model
    from anavi.models.predict import predict_one

    spec = ModelSpec(name="heuristic")
    net = build_model(spec)
    for r in (0.0, 0.05, 0.5, 1.0, 3.7, 10.0):
        assert heuristic_predictor(None, 90.0, r) == pytest.approx(predict_one((net, spec), None, 90.0, r), abs=1e-4)
    with pytest.raises(ValueError, match="distance_m"):
        heuristic_predictor(None, 0.0, -1.0)


def test_compare_with_the_heuristic_model(tmp_path):
    from anavi.config import ModelSpec
    from anavi.models.checkpoint import build_model
    from anavi.models.predict import predict_one

    Image.fromarray(np.full((32, 128, 3), 128, np.uint8)).save(tmp_path / "pano.png")
    df = pd.DataFrame([
        rec("src", "source", lafmax=76.0),
        rec("l1", "listener", lafmax=52.0, distance_m=1.0, direction_deg=90.0, direction="1m N", panorama="pano.png"),
        rec("l2", "listener", lafmax=47.0, distance_m=5.0, direction_deg=180.0, direction="5m W", panorama="pano.png",
            panorama_rotation_deg=30.0),
        rec("l3", "listener", lafmax=50.0, distance_m=2.0, direction_deg=0.0, direction="2m E"),  # no panorama
        rec("l4", "listener", robot="go2", action="run", lafmax=60.0, distance_m=2.0, direction_deg=0.0,
            direction="2m E", panorama="pano.png", session="s9"),  # no go2 source anywhere
        rec("l5", "listener", lafmax=50.0, distance_m=2.0, direction_deg=0.0, direction="2m E",
            panorama="missing.png"),
        rec("l6", "listener", lafmax=55.0, distance_m=2.0, direction_deg=0.0, direction="2m E", panorama="pano.png",
            session="s2"),  # stretch source only in session s1: from the profile
    ])
    spec = ModelSpec(name="heuristic")
    calls = []

    def predictor(img, d, r):
        calls.append((img.shape, d, r))
        return predict_one((build_model(spec), spec), img, d, r)

    out = compare(df, predictor, root=tmp_path, model="heuristic")
    assert list(out.columns) == RECORDINGS_COMPARISON.names
    assert list(out.recording_id) == ["l1", "l2", "l4", "l5", "l6"]
    l1 = out.iloc[0]
    assert l1.predicted_max_db == pytest.approx(120.0, abs=1e-4)
    assert l1.paper_linear_db == pytest.approx(120.0 / 128 * 76.0, abs=1e-3)
    assert l1.physical_db == pytest.approx(76.0, abs=1e-3)
    assert l1.error_linear_db == pytest.approx(52.0 - 120.0 / 128 * 76.0, abs=1e-3)
    assert l1.error_physical_db == pytest.approx(52.0 - 76.0, abs=1e-3) and l1.source_from == "session"
    l2 = out.iloc[1]
    assert l2.predicted_max_db == pytest.approx(120 - 20 * np.log10(5.0), abs=1e-4)
    assert (32, 128, 3) == calls[0][0] and calls[1][1] == pytest.approx(150.0)  # direction in the panorama frame
    assert "no source recording of go2 run fast" in out.iloc[2].error and np.isnan(out.iloc[2].paper_linear_db)
    assert "panorama missing.png does not load" in out.iloc[3].error
    assert out.iloc[4].source_from == "profile" and out.iloc[4].source_db == 76.0


def test_compare_with_a_pure_function_predictor_and_empty_input():
    df = pd.DataFrame([rec("src", "source", lafmax=80.0),
                       rec("l", "listener", lafmax=60.0, distance_m=2.0, direction_deg=45.0, panorama="x.png")])
    out = compare(df, lambda img, d, r: 100.0, root=".", level="lafmax_db",
                  model="const")  # x.png does not exist: an error row, no exception
    assert len(out) == 1 and "does not load" in out.iloc[0].error
    assert compare(df.iloc[:0], functools.partial(heuristic_predictor)).empty
    with pytest.raises(KeyError, match="level 'lmax' is not a column"):
        compare(df, heuristic_predictor, level="lmax")


def test_compare_the_spectral_way_with_free_field_gains(tmp_path):
    """``spectral_db``: the profile's octave spectrum at 1 m plus the predicted gains (here the free field at
    2 m: -6.02 dB in every band), LAFmax moved by the same change as LAeq; no spectrum, no spectral column."""
    from anavi.acoustics.transfer import GAIN_BANDS_HZ, band_tag
    from anavi.recordings.compare import free_field_gains

    Image.fromarray(np.full((32, 128, 3), 128, np.uint8)).save(tmp_path / "pano.png")
    df = pd.DataFrame([rec("src", "source", lafmax=76.0),
                       rec("l1", "listener", lafmax=52.0, distance_m=2.0, direction_deg=90.0, direction="2m N",
                           panorama="pano.png")])
    band = np.linspace(40.0, 60.0, len(GAIN_BANDS_HZ))
    laeq = 10 * np.log10(np.sum(10 ** (band / 10)))
    prof = action_profiles(df)
    prof["laeq_1m_db"], prof["lafmax_1m_db"] = laeq, laeq + 2.0
    for fc, v in zip(GAIN_BANDS_HZ, band):
        prof[f"band_laeq_1m_db_{band_tag(fc)}"] = v
    out = compare(df, heuristic_predictor, root=tmp_path, profiles=prof, gain_predictor=free_field_gains)
    row = out.iloc[0]
    assert row.spectral_db == pytest.approx(laeq + 2.0 - 20 * np.log10(2.0), abs=1e-9)
    assert row.error_spectral_db == pytest.approx(52.0 - row.spectral_db)
    z = compare(df, heuristic_predictor, root=tmp_path, level="lzfmax_db", profiles=prof,
                gain_predictor=free_field_gains)
    assert pd.isna(z.iloc[0].spectral_db)  # Z-weighted levels have no A-weighted spectrum to sum
