"""The recordings stage end to end through ``anavi recordings``: the demo session, bad input, empty input."""

from __future__ import annotations

import json
import re
import time

import numpy as np
import pandas as pd
import pytest
import soundfile as sf

from anavi.io import read_table
from anavi.schemas import ACTION_PROFILES, MANIFEST_REQUIRED_COLUMNS, RECORDINGS, RECORDINGS_COMPARISON
from tests.support.projects import run_cli, write_params

from . import synth


def test_demo_session(demo_project, prefect_server, capsys):
    t0 = time.perf_counter()
    assert run_cli(demo_project, "recordings") == 0
    seconds = time.perf_counter() - t0
    out = demo_project / "data" / "recordings"
    rec = read_table(out / "recordings.parquet", RECORDINGS).to_pandas()
    manifest = pd.read_csv(demo_project / "data/recordings_demo/manifest.csv", comment="#")
    assert list(rec.recording_id) == list(manifest.recording_id)
    assert (rec.status == "ok").all(), rec.error.dropna().tolist()
    assert rec.synthetic.all()  # the demo session says it is made up
    assert set(rec.trim_method) == {"markers", "manifest", "energy"}
    # trimmed bounds: the dry sound's true start (in the notes) within 50 ms; the end may add the room's tail
    for r in rec.itertuples():
        a, b = map(float, re.search(r"sound ([\d.]+)-([\d.]+) s", r.notes).groups())
        assert abs(r.trim_start_s - a) < 0.05, r.recording_id
        assert -0.05 < r.trim_end_s - b < 0.3, r.recording_id
        assert (out / r.trimmed_path).is_file() and (out / r.picture_path).stat().st_size > 20_000
    src = rec[(rec.role == "source") & (rec.robot == "stretch") & (rec.speed == "fast")]
    assert src.lafmax_db.mean() == pytest.approx(76.0, abs=1.5)  # the demo is set to the paper's source levels
    unc = rec[rec.calibration == "none"].iloc[0]
    assert unc.level_unit == "dBFS" and "uncalibrated" in unc["flags"] and unc.laeq_db < 0
    assert rec[rec.calibration != "none"].level_unit.eq("dB SPL").all()
    trimmed, fs = sf.read(out / src.iloc[0].trimmed_path)
    assert trimmed.size / fs == pytest.approx(src.iloc[0].trim_end_s - src.iloc[0].trim_start_s, abs=1e-3)
    prof = read_table(out / "action_profiles.parquet", ACTION_PROFILES).to_pandas()
    assert len(prof) == 5 and prof[prof.robot == "go2"].n.max() == 2
    assert (prof.mic_distance_m == 0.25).all() and np.allclose(prof.ref_1m_db, 20 * np.log10(0.25))
    one = prof[prof.n == 1]  # one take: its level at 0.25 m is 12.04 dB above 1 m (several: energy vs dB mean)
    np.testing.assert_allclose(one.laeq_db - one.laeq_1m_db, -20 * np.log10(0.25))
    assert set(prof.source_recording_id) <= set(rec.recording_id)
    src_rec = rec[rec.role == "source"]
    assert (src_rec.mic_distance_m == 0.25).all() and rec[rec.role == "listener"].mic_distance_m.isna().all()
    assert src_rec.band_laeq_db_2000.notna().all() and src_rec.band_lzeq_db_8000.notna().all()  # 16 kHz: cut
    assert (out / "action_profiles.csv").read_text().splitlines()[0] == ",".join(ACTION_PROFILES.names)
    comp = read_table(out / "comparison.parquet", RECORDINGS_COMPARISON).to_pandas()
    assert len(comp) == 7 and comp.error.notna().sum() == 1  # the uncalibrated one has no dBFS source
    ok = comp.dropna(subset=["paper_linear_db"])
    np.testing.assert_allclose(ok.paper_linear_db, ok.predicted_max_db / 128 * ok.source_db)
    np.testing.assert_allclose(ok.physical_db, ok.source_db + ok.predicted_max_db - 120)
    summary = json.loads((out / "summary.json").read_text())
    assert summary["n_ok"] == 15 and summary["n_errors"] == 0 and summary["comparison"]["n_predicted"] == 6
    assert (out / "paper_apartment_table.csv").is_file() and (out / "paper_house_table.csv").is_file()
    assert "anavi recordings: wrote 15 of 15 recordings" in capsys.readouterr().out
    print(f"recordings stage on the demo session: {seconds:.1f} s")


def _wav(path, x, fs=16000, subtype="PCM_16"):
    sf.write(path, x, fs, subtype=subtype)


def test_bad_input_rows_are_reported_and_the_others_processed(tmp_path, prefect_server, capsys):
    fs = 16000
    rng = np.random.default_rng(0)
    d = tmp_path / "data" / "rec"
    d.mkdir(parents=True)
    good = synth.place(4.5, fs, [(0.5, synth.speech_burst(0.4, 0.02, fs, rng)),
                                 (1.4, synth.robot_sound(2.0, 0.05, fs, rng)),
                                 (3.8, synth.speech_burst(0.3, 0.02, fs, rng))], 3e-4, rng)
    _wav(d / "good.wav", good)
    _wav(d / "clipped.wav", np.clip(good * 40, -1, 1))
    _wav(d / "silent.wav", np.zeros(2 * fs))
    (d / "corrupt.wav").write_bytes(b"RIFF\x24\x00\x00\x00WAVEfmt " + bytes(40))
    _wav(tmp_path / "data" / "outside.wav", good)
    _wav(d / "cal.wav", synth.tone(1000.0, 10 ** (-30 / 20), 2.0, fs))
    _wav(d / "cal_silent.wav", np.zeros(2 * fs))
    _wav(d / "cal_noise.wav", 0.05 * rng.standard_normal(2 * fs))
    cols = [*MANIFEST_REQUIRED_COLUMNS, "recording_id", "calibration_file", "calibration_level_db"]
    common = "s,listener,stretch,move_forward,fast,1,1m N,yes,no,phone"
    lines = [
        f"good.wav,{common},tone,good,cal.wav,94",                   # line 2
        f"missing.wav,{common},tone,missing,cal.wav,94",             # 3
        f"corrupt.wav,{common},tone,corrupt,cal.wav,94",             # 4
        f"silent.wav,{common},tone,silent,cal.wav,94",               # 5
        f"clipped.wav,{common},none,clipped,,",                      # 6: flagged, still processed
        f"../outside.wav,{common},none,outside,,",                   # 7
        "good.wav,s,listener,stretch,move_forward,fast,,sideways,yes,no,phone,none,baddir,,",  # 8
        f"good.wav,{common},tone,calabsent,cal_silent.wav,94",       # 9
        f"good.wav,{common},tone,notatone,cal_noise.wav,94",         # 10
        f"good.wav,{common},tone,calmissing,cal_gone.wav,94",        # 11
    ]
    (d / "manifest.csv").write_text(",".join(cols) + "\n" + "\n".join(lines) + "\n")
    write_params(tmp_path, {"recordings": {"manifest": "data/rec/manifest.csv", "compare": {"model": "none"},
                                           "task_runner": {"kind": "threads", "workers": 2}}})
    assert run_cli(tmp_path, "recordings") == 0
    out = tmp_path / "data" / "recordings"
    rec = read_table(out / "recordings.parquet", RECORDINGS).to_pandas().set_index("recording_id")
    expect = {
        "missing": r"line 3 \(missing\): audio file .*missing\.wav not found",
        "corrupt": r"line 4 \(corrupt\): cannot decode audio file .*corrupt\.wav",
        "silent": r"line 5 \(silent\): audio file silent\.wav is silent",
        "outside": r"line 7 \(outside\): file '\.\./outside\.wav' lies outside the data folder",
        "baddir": r"line 8 \(baddir\): unparsable direction 'sideways'",
        "calabsent": r"line 9 \(calabsent\): calibration_file cal_silent\.wav: calibration tone absent",
        "notatone": r"line 10 \(notatone\): calibration_file cal_noise\.wav: not a tone",
        "calmissing": r"line 11 \(calmissing\): calibration_file cal_gone\.wav: audio file .*cal_gone\.wav not found",
    }
    for rid, pattern in expect.items():
        assert rec.loc[rid, "status"] == "error" and re.match(pattern, rec.loc[rid, "error"]), rec.loc[rid, "error"]
    assert rec.loc["good", "status"] == "ok" and rec.loc["good", "trim_method"] == "markers"
    assert rec.loc["good", "lzeq_db"] == pytest.approx(20 * np.log10(0.05) + 124, abs=0.3)  # cal: -30 dBFS = 94
    assert rec.loc["clipped", "status"] == "ok" and rec.loc["clipped", "flags"] == "clipped;uncalibrated"
    assert rec.loc["clipped", "clipped_fraction"] > 0.01
    assert rec.loc["notatone", "trimmed_path"]  # its audio is fine: trimmed and pictured for a check
    summary = json.loads((out / "summary.json").read_text())
    assert summary["n_rows"] == 10 and summary["n_ok"] == 2 and summary["n_errors"] == 8
    assert {e["recording_id"] for e in summary["errors"]} == set(expect)
    assert [f["recording_id"] for f in summary["flagged"]] == ["clipped"]
    assert not (out / "comparison.parquet").exists()
    assert "8 errors, 1 flagged" in capsys.readouterr().out


def test_empty_manifest_gives_empty_valid_outputs(tmp_path, prefect_server):
    d = tmp_path / "data" / "rec"
    d.mkdir(parents=True)
    (d / "manifest.csv").write_text(",".join(MANIFEST_REQUIRED_COLUMNS) + "\n")
    write_params(tmp_path, {"recordings": {"manifest": "data/rec/manifest.csv", "task_runner": {"kind": "sequential"}}})
    assert run_cli(tmp_path, "recordings") == 0
    out = tmp_path / "data" / "recordings"
    assert read_table(out / "recordings.parquet", RECORDINGS).num_rows == 0
    assert read_table(out / "action_profiles.parquet", ACTION_PROFILES).num_rows == 0
    assert read_table(out / "comparison.parquet", RECORDINGS_COMPARISON).num_rows == 0
    assert json.loads((out / "summary.json").read_text())["n_rows"] == 0


def test_missing_column_is_a_stage_error_naming_it(tmp_path, capsys):
    d = tmp_path / "data" / "rec"
    d.mkdir(parents=True)
    (d / "manifest.csv").write_text(",".join(c for c in MANIFEST_REQUIRED_COLUMNS if c != "direction") + "\n")
    write_params(tmp_path, {"recordings": {"manifest": "data/rec/manifest.csv"}})
    assert run_cli(tmp_path, "recordings") == 2
    err = capsys.readouterr().err
    assert "anavi recordings: error:" in err and "missing column 'direction'" in err and "manifest.csv" in err
    assert not (tmp_path / "data" / "recordings").exists()
    write_params(tmp_path, {"recordings": {"manifest": "data/rec/manifest.csv",
                                           "compare": {"model": "checkpoint", "checkpoint": "data/train/x/best.pt"}}})
    (d / "manifest.csv").write_text(",".join(MANIFEST_REQUIRED_COLUMNS) + "\n")
    assert run_cli(tmp_path, "recordings") == 2
    assert "data/train/x/best.pt not found" in capsys.readouterr().err
