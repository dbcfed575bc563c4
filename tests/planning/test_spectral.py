"""The planner in dB(A): actions with recorded octave spectra, noise fields with octave gains."""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
import pytest

from anavi.acoustics.transfer import GAIN_BANDS_HZ, band_tag
from anavi.planning import (
    Action,
    Listener,
    PlanningError,
    build_graph,
    distance_field,
    field_from_rasters,
    plan_path,
)
from anavi.planning.actions import with_spectra
from tests.support.planning import ACTIONS, make_grid

BANDS = len(GAIN_BANDS_HZ)


def spectrum(level, tilt=0.0):
    """A-weighted band levels whose energy sum is ``level`` dB(A), tilted by ``tilt`` dB per band."""
    b = tilt * (np.arange(BANDS) - BANDS / 2)
    return b + level - 10 * np.log10(np.sum(10 ** (b / 10)))


def profiles(tmp_path):
    rows = []
    for robot, action, speed, level, tilt in (("stretch", "move_forward", "fast", 62.0, -2.0),
                                              ("stretch", "move_forward", "slow", 54.0, -2.0),
                                              ("vacuum", "clean", "normal", 61.0, 3.0),
                                              ("phone", "beep", "x", 30.0, 0.0)):
        band = spectrum(level, tilt)
        rows.append({"robot": robot, "action": action, "speed": speed, "level_unit": "dBFS" if robot == "phone"
                     else "dB SPL", "laeq_1m_db": level,
                     **{f"band_laeq_1m_db_{band_tag(fc)}": v for fc, v in zip(GAIN_BANDS_HZ, band)}})
    path = tmp_path / "action_profiles.parquet"
    pd.DataFrame(rows).to_parquet(path)
    return path


def test_actions_take_their_own_spectrum_or_the_named_one_at_their_level(tmp_path):
    acts, origin = with_spectra(ACTIONS, profiles(tmp_path), "stretch/move_forward/fast", GAIN_BANDS_HZ)
    by = {a.name: a for a in acts}
    assert by["fast"].source_db == 62.0 and by["slow"].source_db == 54.0
    assert origin["slow"] == "recordings (stretch/move_forward/slow)"
    normal = by["normal"]  # no profile of its own: the named spectrum at its params level
    assert normal.source_db == 70.0 and normal.spectrum_of == "stretch/move_forward/fast"
    assert 10 * np.log10(np.sum(10 ** (np.array(normal.band_db) / 10))) == pytest.approx(70.0)
    np.testing.assert_allclose(np.array(normal.band_db) - np.array(by["fast"].band_db), 8.0)
    with pytest.raises(PlanningError, match=r"unknown action profile 'vacuum/brush/fast' \(known: .*vacuum/clean/normal"):
        with_spectra(ACTIONS, profiles(tmp_path), "vacuum/brush/fast", GAIN_BANDS_HZ)
    with pytest.raises(PlanningError, match="unknown action profile 'phone/beep/x'"):  # uncalibrated: never used
        with_spectra(ACTIONS, profiles(tmp_path), "phone/beep/x", GAIN_BANDS_HZ)


def test_levels_are_the_octave_sum_and_differ_by_spectrum(tmp_path):
    """Gains that fall with frequency (a room that damps the highs): the low-frequency motor keeps more of
    its level at the listener than the vacuum of nearly the same LAeq at 1 m -- what one max dB cannot say."""
    nav = np.zeros((5, 12), dtype=bool)
    nav[2, 1:-1] = True
    grid = make_grid(nav)
    g = build_graph(grid, 0.1)
    gains = np.linspace(-3.0, -25.0, BANDS)
    field = field_from_rasters(g, [Listener((0.6, 0.25))], [np.full(grid.shape, 80.0)], "const",
                               [np.broadcast_to(gains, (*grid.shape, BANDS))])
    motor, _ = with_spectra(ACTIONS, profiles(tmp_path), "stretch/move_forward/fast", GAIN_BANDS_HZ)
    vacuum, _ = with_spectra(ACTIONS, profiles(tmp_path), "vacuum/clean/normal", GAIN_BANDS_HZ)
    fast_m, fast_v = motor[2], vacuum[1]  # 62 and 61 dB(A) at 1 m: their own profiles
    assert field.spectral(motor) and field.level_unit(motor) == "dB(A)"
    lm, lv = field.levels([fast_m])[0, 0, 0], field.levels([fast_v])[0, 0, 0]
    assert lm == pytest.approx(10 * np.log10(np.sum(10 ** ((np.array(fast_m.band_db) + gains) / 10))))
    assert lm - lv > 5.0
    # paths and their exposure in dB(A): a constant level of the one action driven
    p = plan_path(g, field, (fast_m,), (0.15, 0.25), (1.05, 0.25), 0.0)
    assert p.judge(field).peak_db[0] == pytest.approx(lm)
    assert p.judge(field).exposure_db[0] == pytest.approx(lm + 10 * math.log10(p.time_s))
    # without spectra (or without gains) the paper's linear arithmetic stays
    assert field.levels([Action("fast", 1.0, 76.0)])[0, 0, 0] == pytest.approx(76.0 + 80.0 - 120.0)


def test_the_distance_field_has_free_field_gains():
    nav = np.ones((20, 30), dtype=bool)
    g = build_graph(make_grid(nav), 0.2)
    f = distance_field(g, [Listener((1.0, 1.0))], BANDS)
    r = np.maximum(np.hypot(*(g.xy - (1.0, 1.0)).T), 0.1)
    np.testing.assert_allclose(f.gains_db[0], np.repeat(-20 * np.log10(r)[:, None], BANDS, 1))
    assert distance_field(g, [Listener((1.0, 1.0))]).gains_db is None
