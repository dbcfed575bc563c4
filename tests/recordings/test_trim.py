"""Trimming: explicit bounds, the robot sound between spoken markers, energy detection."""

from __future__ import annotations

import numpy as np
import pytest

from anavi.config import RecordingsTrimParams
from anavi.recordings import RecordingError, trim
from anavi.recordings.trim import detect_bursts

from . import synth

P = RecordingsTrimParams()


def protocol(fs: int, seed: int, robot=(1.5, 3.3), robot_rms=0.1, speech_rms=0.05, floor_rms=5e-4):
    """A recording as the paper's protocol: "Action", the robot sound, "Cut" (true bounds ``robot``, s)."""
    rng = np.random.default_rng(seed)
    a, b = robot
    parts = [(a - 0.95, synth.speech_burst(0.45, speech_rms, fs, rng)),
             (a, synth.robot_sound(b - a, robot_rms, fs, rng)),
             (b + 0.5, synth.speech_burst(0.3, speech_rms, fs, rng))]
    return synth.place(b + 1.3, fs, parts, floor_rms, rng)


@pytest.mark.parametrize("fs", [16000, 22050, 44100, 48000])
@pytest.mark.parametrize("seed", [0, 1])
def test_robot_segment_between_two_speech_like_bursts_within_50_ms(fs, seed):
    robot = (1.5 + 0.2 * seed, 3.3 + 0.5 * seed)
    x = protocol(fs, seed, robot)
    seg = trim(x, fs, P)
    assert seg.method == "markers"
    assert abs(seg.start_s - robot[0]) < 0.05 and abs(seg.end_s - robot[1]) < 0.05, (seg.start_s, seg.end_s)
    (_, a1), (c0, _) = seg.markers
    assert a1 <= seg.start_s and seg.end_s <= c0


def test_markers_quieter_than_the_robot_and_other_noises_outside_them():
    fs = 16000
    rng = np.random.default_rng(5)
    # footsteps (low thumps) before "Action" and after "Cut", a loud robot, soft speech
    thump = synth.band_limit(rng.standard_normal(int(0.08 * fs)), fs, 30, 200) * 0.3
    parts = [(0.1, thump), (0.6, synth.speech_burst(0.5, 0.01, fs, rng)),
             (1.6, synth.robot_sound(2.0, 0.2, fs, rng)),
             (4.0, synth.speech_burst(0.3, 0.01, fs, rng)), (4.6, thump)]
    seg = trim(synth.place(5.0, fs, parts, 3e-4, rng), fs, P)
    assert seg.method == "markers"
    assert abs(seg.start_s - 1.6) < 0.05 and abs(seg.end_s - 3.6) < 0.05


def test_speech_bursts_are_markers_and_the_robot_sound_is_not():
    fs = 16000
    bursts, quiet = detect_bursts(protocol(fs, 2), fs, P)
    assert quiet
    assert [b.is_marker for b in bursts] == [True, False, True]
    assert bursts[0].band_fraction > 0.9 and bursts[1].band_fraction < P.marker_band_fraction + 0.1


def test_energy_detection_without_markers():
    fs = 16000
    rng = np.random.default_rng(6)
    x = synth.place(4.0, fs, [(1.2, synth.robot_sound(1.6, 0.05, fs, rng))], 5e-4, rng)
    seg = trim(x, fs, P)
    assert seg.method == "energy"
    assert abs(seg.start_s - 1.2) < 0.05 and abs(seg.end_s - 2.8) < 0.05


def test_hysteresis_keeps_a_sound_with_short_dips_in_one_piece():
    fs = 16000
    rng = np.random.default_rng(7)
    s = synth.robot_sound(2.0, 0.05, fs, rng)
    s[int(0.8 * fs): int(0.95 * fs)] *= 0.05  # a 150 ms dip (26 dB down): joined by energy_merge_gap_s
    seg = trim(synth.place(4.0, fs, [(1.0, s)], 5e-4, rng), fs, P)
    assert seg.method == "energy" and abs(seg.start_s - 1.0) < 0.05 and abs(seg.end_s - 3.0) < 0.05


def test_explicit_bounds_win_and_are_checked():
    fs = 16000
    x = protocol(fs, 0)
    seg = trim(x, fs, P, 1.0, 2.0)
    assert (seg.start_s, seg.end_s, seg.method) == (1.0, 2.0, "manifest")
    assert trim(x, fs, P, None, 2.0).start_s == 0.0
    assert trim(x, fs, P, 1.0, None).end_s == pytest.approx(len(x) / fs)
    with pytest.raises(RecordingError, match=r"line 3: trim_end_s 99 s is past the end of the file"):
        trim(x, fs, P, 1.0, 99.0, where="line 3")
    with pytest.raises(RecordingError, match="must be larger than trim_start_s"):
        trim(x, fs, P, 2.0, 1.0)
    with pytest.raises(RecordingError, match="negative"):
        trim(x, fs, P, -1.0, 1.0)


def test_steady_recording_without_quiet_part_is_used_whole():
    fs = 16000
    rng = np.random.default_rng(8)
    seg = trim(synth.robot_sound(3.0, 0.1, fs, rng)[int(0.05 * fs):-int(0.05 * fs)], fs, P)
    assert seg.method == "whole" and seg.start_s == 0.0


def test_only_short_clicks_is_an_error_naming_the_row():
    fs = 16000
    rng = np.random.default_rng(9)
    clicks = [(t, 0.2 * rng.standard_normal(int(0.02 * fs))) for t in (0.5, 1.5, 2.5)]
    with pytest.raises(RecordingError, match=r"line 7 \(x\): no sound of at least 0.5 s"):
        trim(synth.place(3.0, fs, clicks, 1e-4, rng), fs, P, where="line 7 (x)")
