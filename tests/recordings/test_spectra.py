"""Octave-band spectra of recordings and of the actions at 1 m in free field (what a room's gains are added to)."""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
import pytest
import soundfile as sf

from anavi.acoustics.levels import octave_band_edges
from anavi.acoustics.transfer import GAIN_BANDS_HZ, band_tag, shortcut_level_db
from anavi.acoustics.weighting import a_weighting_db
from anavi.config import RecordingsParams
from anavi.recordings import (
    RecordingError,
    action_profiles,
    band_levels,
    format_actions,
    levels,
    read_manifest,
)
from anavi.recordings.levels import band_keys
from anavi.recordings.profiles import source_signal
from anavi.schemas import (
    ACTION_PROFILE_BAND_KEYS,
    ACTION_PROFILES,
    MANIFEST_REQUIRED_COLUMNS,
    RECORDING_BAND_KEYS,
    RECORDINGS,
    SPECTRUM_BAND_TAGS,
)
from anavi.stages.recordings import calibrate_recordings, calibration_for, plan_recordings, process_recording
from tests.support.projects import DEMO

from . import synth

FS = 16000
TAGS = tuple(band_tag(fc) for fc in GAIN_BANDS_HZ)
SPL_OFFSET_DB = 20 * math.log10(1 / 20e-6)  # 93.979...: full scale 1 = 1 Pa, so samples in Pa read dB SPL


def _energy_sum_db(values) -> float:
    v = np.asarray(list(values), dtype=float)
    v = v[np.isfinite(v)]
    return float(10 * np.log10(np.sum(10 ** (v / 10))))


def test_schema_bands_are_the_gain_bands():
    assert SPECTRUM_BAND_TAGS == TAGS
    assert RECORDING_BAND_KEYS == band_keys()
    assert set(RECORDING_BAND_KEYS) <= set(RECORDINGS.names) and "mic_distance_m" in RECORDINGS.names
    assert set(ACTION_PROFILE_BAND_KEYS) <= set(ACTION_PROFILES.names)
    assert ACTION_PROFILE_BAND_KEYS == tuple(k.replace("eq_db_", "eq_1m_db_") for k in RECORDING_BAND_KEYS)


@pytest.mark.parametrize("freq_hz, band", [(1000.0, "1000"), (125.0, "125"), (250.0, "250"), (2500.0, "2000"), (3000.0, "4000"),
                                           (70.0, "63")])
def test_band_levels_of_a_tone(freq_hz, band):
    x = synth.tone(freq_hz, 0.1, 2.0, FS)  # -20 dBFS, on an FFT bin
    b = band_levels(x, FS, 0.0, 2.0, offset_db=94.0)
    assert b[f"band_lzeq_db_{band}"] == pytest.approx(74.0, abs=1e-6)  # dB SPL
    assert b[f"band_laeq_db_{band}"] == pytest.approx(74.0 + float(a_weighting_db(freq_hz)), abs=1e-6)
    others = [v for k, v in b.items() if not k.endswith(f"_{band}")]
    assert max(others) < 74.0 - 150  # nothing leaks into the other bands
    assert set(b) == set(RECORDING_BAND_KEYS)


def test_band_levels_of_white_noise_and_nyquist():
    rng = np.random.default_rng(3)
    x = 0.05 * rng.standard_normal(10 * FS)  # -26.02 dBFS RMS, flat to Nyquist (8 kHz)
    b = band_levels(x, FS, 0.0, 10.0)
    for fc in GAIN_BANDS_HZ:
        lo, hi = fc / math.sqrt(2), min(fc * math.sqrt(2), FS / 2)
        expect = 10 * math.log10(0.05**2 * (hi - lo) / (FS / 2))  # dBFS: the band's share of the variance
        assert b[f"band_lzeq_db_{band_tag(fc)}"] == pytest.approx(expect, abs=0.6), fc  # 3 sigma at 63 Hz
        a = b[f"band_laeq_db_{band_tag(fc)}"] - b[f"band_lzeq_db_{band_tag(fc)}"]
        assert a == pytest.approx(float(a_weighting_db(fc)), abs=2.5), fc  # the curve across the band
    # at 16 kHz the 8 kHz band (5657-11314 Hz) is cut at Nyquist but present; at 8 kHz sampling it lies
    # above Nyquist (4 kHz): NaN
    b8 = band_levels(x[: 4 * FS], 8000, 0.0, 8.0)
    assert math.isnan(b8["band_lzeq_db_8000"]) and math.isnan(b8["band_laeq_db_8000"])
    assert all(math.isfinite(b8[f"band_lzeq_db_{t}"]) for t in TAGS[:-1])
    assert all(v == -math.inf or math.isnan(v) for v in band_levels(np.zeros(FS), FS, 0, 1).values())


def test_bands_tile_the_segments_energy_parseval():
    """The bands' energies add up to LZeq of the part of the spectrum they cover (44.2 Hz to Nyquist: the edges of
    the exact base-2 centres, the nominal 63 Hz band being 44.2-88.4 Hz), to rounding."""
    rng = np.random.default_rng(5)
    x = synth.place(5.0, FS, [(1.0, synth.robot_sound(2.5, 0.05, FS, rng))], 1e-3, rng)
    start, end = 0.9, 3.7
    b = band_levels(x, FS, start, end, offset_db=100.0)
    seg = x[round(start * FS):round(end * FS)]
    lo = octave_band_edges(GAIN_BANDS_HZ[0])[0]
    covered = synth.band_limit(seg, FS, lo, FS / 2)  # brick wall: the bins the bands see
    lz_covered = levels(covered, FS, 0.0, covered.size / FS, 100.0)["lzeq_db"]
    assert _energy_sum_db(b[f"band_lzeq_db_{t}"] for t in TAGS) == pytest.approx(lz_covered, abs=1e-6)
    # the segment's LZeq (levels) is the covered part plus the part below 44.5 Hz (pink noise: 2 dB here)
    lz = levels(x, FS, start, end, 100.0)["lzeq_db"]
    below = synth.band_limit(seg, FS, 0.0, float(np.nextafter(lo, 0.0)))
    lz_below = levels(below, FS, 0.0, below.size / FS, 100.0)["lzeq_db"]
    assert _energy_sum_db([lz_covered, lz_below]) == pytest.approx(lz, abs=1e-9)
    # A-weighted bands: the analogue curve on the bins vs LAeq's digital filter (with its pre-roll)
    la = levels(x, FS, start, end, 100.0)["laeq_db"]
    assert _energy_sum_db(b[f"band_laeq_db_{t}"] for t in TAGS) == pytest.approx(la, abs=0.15)


# ------------------------------------------------------------------------------------------ profiles
def rec(rid, laeq=70.0, lafmax=73.0, mic=None, bands=None, unit="dB SPL", robot="vacuum", **kw):
    row = {k: None for k in RECORDINGS.names}
    row.update(recording_id=rid, role="source", robot=robot, action="clean", speed="normal", session="s",
               laeq_db=laeq, lafmax_db=lafmax, lzfmax_db=lafmax + 1, level_unit=unit, status="ok", flags="",
               mic_distance_m=mic, level_offset_db=120.0 if unit == "dB SPL" else 0.0)
    for w in ("z", "a"):
        for t, v in zip(TAGS, bands if bands is not None else [50.0 + i for i in range(len(TAGS))]):
            row[f"band_l{w}eq_db_{t}"] = v - (3.0 if w == "a" else 0.0)
    row.update(kw)
    return row


def test_mic_distance_brings_a_take_to_1m_free_field():
    p = action_profiles(pd.DataFrame([rec("v1", mic=0.25)])).iloc[0]
    assert p.ref_1m_db == pytest.approx(-12.0412, abs=1e-4)
    assert p.laeq_db - p.laeq_1m_db == pytest.approx(12.0412, abs=1e-4)  # 0.25 m is 12.04 dB above 1 m
    assert p.lafmax_db - p.lafmax_1m_db == pytest.approx(12.0412, abs=1e-4)
    assert p.band_lzeq_1m_db_1000 == pytest.approx(54.0 - 12.0412, abs=1e-4)
    assert p.band_laeq_1m_db_1000 == pytest.approx(51.0 - 12.0412, abs=1e-4)
    assert (p.mic_distance_m, p.source_mic_distance_m, p.source_recording_id) == (0.25, 0.25, "v1")
    # two takes at 0.25 m and 1 m (null reads as the manifest default, 1 m): each brought to 1 m, energy mean
    nan_band = [50.0, 51.0, 52.0, 53.0, 54.0, 55.0, 56.0, math.nan]
    two = pd.DataFrame([rec("v2", laeq=82.0, lafmax=85.0), rec("v1", laeq=76.0, mic=0.25, bands=nan_band)])
    q = action_profiles(two).iloc[0]
    assert q.mic_distance_m == pytest.approx(0.625) and q.ref_1m_db == pytest.approx(-6.0206, abs=1e-4)
    assert q.laeq_1m_db == pytest.approx(10 * math.log10((10 ** 8.2 + 10 ** ((76 - 12.0412) / 10)) / 2), abs=1e-4)
    assert q.laeq_db == 79.0  # at the microphone: the arithmetic mean, as before
    assert q.band_lzeq_1m_db_8000 == pytest.approx(57.0)  # only the take that has the band
    assert q.source_recording_id == "v1" and q.source_mic_distance_m == 0.25  # first by recording_id
    assert q.source_level_offset_db == 120.0 and q.recording_ids == "v2,v1"
    # the bands of an action add up to about its LAeq at 1 m when they do for its takes
    assert list(action_profiles(two).columns) == ACTION_PROFILES.names


HEADER = ",".join(MANIFEST_REQUIRED_COLUMNS)


@pytest.mark.parametrize("value, message", [
    ("0", "mic_distance_m 0 must be > 0"),
    ("-0.5", "mic_distance_m -0.5 must be > 0"),
    ("inf", "mic_distance_m 'inf' is not finite"),
    ("nan", "mic_distance_m 'nan' is not finite"),
    ("close", "mic_distance_m 'close' is not a number"),
])
def test_bad_mic_distance_is_a_one_line_row_error(tmp_path, value, message):
    path = tmp_path / "manifest.csv"
    path.write_text(HEADER + ",mic_distance_m\n"
                    f"a.wav,s,source,vacuum,clean,normal,0,origin,,,phone,none,{value}\n"
                    "b.wav,s,source,vacuum,clean,normal,0,origin,,,phone,none,0.25\n")
    a, b = read_manifest(path).rows
    assert a.error == f"line 2 (a): {message}" and "\n" not in a.error
    assert b.error is None and b.mic_distance_m == 0.25


def test_mic_distance_defaults_to_1m_on_source_rows(tmp_path):
    path = tmp_path / "manifest.csv"  # no mic_distance_m column: an older manifest still reads
    path.write_text(HEADER + "\n"
                    "a.wav,s,source,vacuum,clean,normal,0,origin,,,phone,none\n"
                    "b.wav,s,listener,vacuum,clean,normal,,2m W,yes,no,phone,none\n")
    a, b = read_manifest(path).rows
    assert (a.error, b.error) == (None, None)
    assert a.mic_distance_m == 1.0 and b.mic_distance_m is None


def _one_take(tmp_path, offset_db=110.0, calibration="offset"):
    """A source take at 0.25 m through the stage's process_recording; returns (recordings, out folder)."""
    rng = np.random.default_rng(11)
    d = tmp_path / "data"
    d.mkdir()
    x = synth.place(4.0, FS, [(1.0, synth.robot_sound(2.0, 0.03, FS, rng))], 1e-3, rng)
    sf.write(d / "take.wav", x, FS, subtype="PCM_16")
    cols = [*MANIFEST_REQUIRED_COLUMNS, "calibration_offset_db", "mic_distance_m", "trim_start_s", "trim_end_s"]
    (d / "manifest.csv").write_text(",".join(cols) + "\n" + f"take.wav,s,source,vacuum,clean,normal,0,origin,,,p,"
                                    f"{calibration},{offset_db if calibration == 'offset' else ''},0.25,1.0,3.0\n")
    cfg = RecordingsParams(pictures=False)
    plan = plan_recordings(d / "manifest.csv")
    out = tmp_path / "out"
    rows = [process_recording(r, cfg, plan.root, out, calibration_for(r, cfg, {})) for r in plan.rows]
    assert rows[0]["status"] == "ok", rows[0]["error"]
    return pd.DataFrame(rows), out


def test_source_signal_is_the_take_at_1m_in_pascal(tmp_path):
    rec_df, out = _one_take(tmp_path)
    r = rec_df.iloc[0]
    assert r.mic_distance_m == 0.25 and r.trimmed_path == "trimmed/take.flac"
    assert _energy_sum_db(r[k] for k in RECORDING_BAND_KEYS if "laeq" in k) == pytest.approx(r.laeq_db, abs=0.15)
    prof = action_profiles(rec_df).iloc[0].to_dict()
    p, fs = source_signal(prof, out)
    assert fs == FS and p.shape == (2 * FS,)
    lv = levels(p, fs, 0.0, p.size / fs, offset_db=SPL_OFFSET_DB)  # samples in Pa
    assert lv["laeq_db"] == pytest.approx(prof["laeq_1m_db"], abs=0.01)
    assert lv["lzeq_db"] == pytest.approx(r.lzeq_db - 12.0412, abs=0.01)
    bands = band_levels(p, fs, 0.0, p.size / fs, offset_db=SPL_OFFSET_DB)
    for t in TAGS:
        assert bands[f"band_laeq_db_{t}"] == pytest.approx(prof[f"band_laeq_1m_db_{t}"], abs=0.01)
    # the listener's level by the shortcut with 0 dB gains is the action's LAeq at 1 m
    a_bands = np.array([prof[f"band_laeq_1m_db_{t}"] for t in TAGS])
    assert float(shortcut_level_db(a_bands, np.zeros(len(TAGS)))) == pytest.approx(prof["laeq_1m_db"], abs=0.15)


def test_source_signal_refuses_uncalibrated_or_missing_takes(tmp_path):
    rec_df, out = _one_take(tmp_path, calibration="none")
    prof = action_profiles(rec_df).iloc[0].to_dict()
    assert prof["level_unit"] == "dBFS"
    with pytest.raises(RecordingError, match=r"^action vacuum/clean/normal: its takes are uncalibrated") as e:
        source_signal(prof, out)
    assert "\n" not in str(e.value)
    prof.update(level_unit="dB SPL", source_level_offset_db=110.0)
    with pytest.raises(RecordingError, match=r"trimmed audio of take take not found: .*take\.flac") as e:
        source_signal(prof, tmp_path / "elsewhere")
    assert "\n" not in str(e.value)


def test_format_actions_table():
    df = pd.DataFrame([rec("v1", mic=0.25), rec("s1", robot="stretch", laeq=60.0, bands=[math.nan] * len(TAGS)),
                       rec("u1", robot="go2", unit="dBFS", laeq=-30.0, lafmax=-27.0)])
    text = format_actions(action_profiles(df))
    lines = text.splitlines()
    assert "1 m in free field" in lines[0] and "dB(A)" in lines[0]
    assert "LAeq" in lines[1] and "LAFmax" in lines[1] and "takes" in lines[1] and "(Hz)" in lines[1]
    assert lines[2].split("|")[1].split() == ["63", "125", "250", "500", "1k", "2k", "4k", "8k"]
    body = {ln.split()[0]: ln for ln in lines[3:]}
    assert set(body) == {"go2/clean/normal", "stretch/clean/normal", "vacuum/clean/normal"}
    v = body["vacuum/clean/normal"].split()
    assert v[1:4] == ["1", "dB", "SPL"] and v[4:6] == [f"{70 - 12.0412:.1f}", f"{73 - 12.0412:.1f}"]
    assert v[7:] == [f"{47 + i - 12.0412:.1f}" for i in range(len(TAGS))]  # A bands: 50 + i - 3, at 1 m
    assert body["stretch/clean/normal"].split("|")[1].split() == ["-"] * len(TAGS)
    assert "dBFS" in body["go2/clean/normal"]
    widths = {len(ln) for ln in lines[2:]}
    assert len(widths) == 1  # fixed width
    assert "no action profiles" in format_actions(action_profiles(df.iloc[:0]))


# ---------------------------------------------------------------------------------------- the demo
@pytest.fixture(scope="module")
def demo_profiles(tmp_path_factory):
    cfg = RecordingsParams(pictures=False)
    plan = plan_recordings(DEMO / "manifest.csv")
    cals = calibrate_recordings(plan, cfg)
    out = tmp_path_factory.mktemp("demo_out")
    rows = [process_recording(r, cfg, plan.root, out, calibration_for(r, cfg, cals)) for r in plan.rows
            if r.role == "source" and r.robot in ("vacuum", "stretch")]
    assert all(r["status"] == "ok" for r in rows), [r["error"] for r in rows]
    prof = action_profiles(pd.DataFrame(rows))
    return prof.set_index(["robot", "action", "speed"]), out


def test_demo_actions_have_different_spectra(demo_profiles):
    prof, _ = demo_profiles
    vac, stretch = prof.loc[("vacuum", "clean", "normal")], prof.loc[("stretch", "move_forward", "fast")]
    assert vac.n == 2 and vac.mic_distance_m == 0.25 and vac.ref_1m_db == pytest.approx(-12.0412, abs=1e-4)
    assert vac.laeq_db - vac.laeq_1m_db == pytest.approx(12.04, abs=0.01)
    # measured (seed 0): vacuum 2 kHz - 125 Hz = +36.8 dB(A), +20.2 dB (Z); Stretch fast +20.2 dB(A), +2.8 dB (Z)
    assert vac.band_laeq_1m_db_2000 - vac.band_laeq_1m_db_125 > 30.0
    assert vac.band_lzeq_1m_db_2000 - vac.band_lzeq_1m_db_125 > 15.0
    z = {a: np.array([p[f"band_lzeq_1m_db_{t}"] for t in TAGS]) for a, p in (("vac", vac), ("stretch", stretch))}
    assert TAGS[int(np.argmax(z["vac"]))] == "2000"  # the fan and brushes
    assert TAGS[int(np.argmax(z["stretch"]))] == "500"  # the motor whine (620 Hz)
    # the Stretch is 16 dB above the vacuum at 125 Hz although its LAeq is only ~1.4 dB higher (measured)
    assert stretch.band_lzeq_1m_db_125 - vac.band_lzeq_1m_db_125 > 12.0
    assert abs(stretch.laeq_1m_db - vac.laeq_1m_db) < 3.0
    # the spectral tilt 2 kHz vs 125 Hz differs by 17.4 dB (measured)
    tilt = {a: p.band_lzeq_1m_db_2000 - p.band_lzeq_1m_db_125 for a, p in (("vac", vac), ("stretch", stretch))}
    assert tilt["vac"] - tilt["stretch"] > 12.0
    # below 1 kHz (63-500 Hz bands) the vacuum has 20 dB less energy than between 1 and 4 kHz; the Stretch more
    low = {a: _energy_sum_db(z[a][:4]) - _energy_sum_db(z[a][4:7]) for a in z}
    assert low["vac"] < -15.0 and low["stretch"] > 0.0
    for p in (vac, stretch):  # the bands at 1 m add up to the action's LAeq at 1 m
        a = [p[f"band_laeq_1m_db_{t}"] for t in TAGS]
        assert _energy_sum_db(a) == pytest.approx(p.laeq_1m_db, abs=0.3)
