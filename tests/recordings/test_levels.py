"""Levels against closed-form truth: calibration, IEC 61672-1 weightings, fast time weighting, Leq."""

from __future__ import annotations

import math

import numpy as np
import pytest

from anavi.acoustics.labels import max_db
from anavi.recordings import RecordingError, levels, tone_calibration, weight, weighting_db
from anavi.recordings.levels import energy_mean_db, time_weighted

from . import synth

# IEC 61672-1:2013 Table 3 (nominal frequency -> weighting, dB)
IEC_A = {100.0: -19.1, 1000.0: 0.0, 10000.0: -2.5}
IEC_C = {100.0: -0.3, 1000.0: 0.0, 10000.0: -4.4}


@pytest.mark.parametrize("fs", [16000, 44100, 48000])
def test_tone_at_known_level_reads_within_0_2_db_after_calibration(fs):
    rng = np.random.default_rng(1)
    # the calibrator: 94 dB SPL at 1 kHz read by a microphone at -30 dBFS RMS, with a little noise
    cal = synth.tone(1000.0, 10 ** (-30 / 20), 3.0, fs) + 1e-4 * rng.standard_normal(3 * fs)
    c = tone_calibration(cal, fs, 94.0, 1000.0)
    assert c.offset_db == pytest.approx(124.0, abs=0.05)
    # a 1 kHz tone of 71.5 dB SPL recorded by the same microphone
    x = synth.tone(1000.0, 10 ** ((71.5 - 124.0) / 20), 4.0, fs) + 1e-5 * rng.standard_normal(4 * fs)
    lv = levels(x, fs, 1.0, 3.5, c.offset_db)
    for key in ("lzeq_db", "laeq_db", "lceq_db", "lzfmax_db", "lafmax_db"):
        assert lv[key] == pytest.approx(71.5, abs=0.2), key
    assert lv["lzpeak_db"] == pytest.approx(71.5 + 20 * math.log10(math.sqrt(2)), abs=0.2)


@pytest.mark.parametrize("fc", sorted(IEC_A))
def test_pink_noise_through_the_a_and_c_filters_matches_the_standard(fc):
    """Pink noise, band-limited to a 1/6 octave around each frequency, loses the standard's attenuation."""
    fs = 48000
    rng = np.random.default_rng(int(fc))
    x = synth.band_limit(synth.pink_noise(fs * 4, rng), fs, fc * 2 ** (-1 / 12), fc * 2 ** (1 / 12))
    seg = slice(fs, 3 * fs)  # away from the filters' start-up
    z = np.mean(x[seg] ** 2)
    for kind, table in (("A", IEC_A), ("C", IEC_C)):
        y, rate = weight(x, fs, kind)
        k = int(rate / fs)
        att = 10 * np.log10(np.mean(y[seg.start * k: seg.stop * k] ** 2) / z)
        assert att == pytest.approx(table[fc], abs=0.5), (kind, fc, att)
        assert weighting_db(kind, fc) == pytest.approx(table[fc], abs=0.1)


def test_weighting_filter_magnitude_follows_the_analogue_formula_up_to_12_5_khz():
    from scipy import signal

    from anavi.acoustics.weighting import weighting_sos

    for fs in (16000, 22050, 44100, 48000):
        f = np.array([f for f in (31.5, 63, 125, 250, 500, 1000, 2000, 4000, 8000, 10000, 12500) if f < 0.45 * fs])
        for kind in ("A", "C"):
            sos, k = weighting_sos(kind, fs)
            _, h = signal.sosfreqz(sos, worN=f, fs=fs * k)
            err = 20 * np.log10(np.abs(h)) - weighting_db(kind, f)
            assert np.abs(err).max() < 0.2, (fs, kind, err.round(2))


def test_laeq_of_two_segments_is_their_energy_mean():
    fs = 32000
    l1, t1, l2, t2 = 80.0, 1.5, 65.0, 2.5
    x = np.concatenate([synth.tone(1000.0, 10 ** ((l1 - 100) / 20), t1, fs),
                        synth.tone(1000.0, 10 ** ((l2 - 100) / 20), t2, fs, phase=1.0)])
    lv = levels(x, fs, 0.0, t1 + t2, offset_db=100.0)
    expected = 10 * np.log10((t1 * 10 ** (l1 / 10) + t2 * 10 ** (l2 / 10)) / (t1 + t2))
    assert lv["laeq_db"] == pytest.approx(expected, abs=0.1)
    assert lv["lzeq_db"] == pytest.approx(expected, abs=0.05)
    assert energy_mean_db(np.array([l1, l2]), np.array([t1, t2])) == pytest.approx(expected, abs=1e-9)
    assert lv["lafmax_db"] == pytest.approx(l1, abs=0.1)


def test_fast_time_weighting_tone_burst_response():
    """IEC 61672-1 Table 4: a 200 ms 1 kHz burst reads LAFmax 1.0 dB (tolerance 0.5) below the steady tone."""
    fs = 48000
    x = np.zeros(2 * fs)
    burst = synth.tone(1000.0, 0.1, 0.2, fs)
    x[fs // 2: fs // 2 + burst.size] = burst
    lv = levels(x, fs, 0.0, 2.0, 0.0)
    assert lv["lafmax_db"] - 20 * np.log10(0.1) == pytest.approx(-1.0, abs=0.1)
    ms = time_weighted(np.ones(fs), fs)
    assert ms[int(0.125 * fs)] == pytest.approx(1 - math.exp(-1), abs=1e-3)  # one time constant


def test_paper_fft_max_db_and_lufs_of_the_trimmed_samples():
    fs = 16000
    rng = np.random.default_rng(3)
    x = 0.01 * rng.standard_normal(3 * fs)
    lv = levels(x, fs, 0.5, 2.5, offset_db=90.0)
    seg = x[int(0.5 * fs): int(2.5 * fs)]
    assert lv["fft_max_db"] == max_db(seg)  # the paper's formula, uncalibrated
    lv2 = levels(2 * x, fs, 0.5, 2.5, offset_db=90.0)
    assert lv2["loudness_lufs"] - lv["loudness_lufs"] == pytest.approx(20 * math.log10(2), abs=0.05)
    assert lv2["laeq_db"] - lv["laeq_db"] == pytest.approx(20 * math.log10(2), abs=1e-6)
    assert math.isnan(levels(x, fs, 0.5, 0.7)["loudness_lufs"])  # shorter than one 400 ms block


def test_calibration_refuses_what_is_not_a_tone():
    fs = 16000
    rng = np.random.default_rng(4)
    with pytest.raises(RecordingError, match=r"cal\.wav: calibration tone absent \(the recording is silent\)"):
        tone_calibration(np.zeros(2 * fs), fs, 94.0, where="cal.wav")
    with pytest.raises(RecordingError, match=r"cal\.wav: not a tone"):
        tone_calibration(0.1 * rng.standard_normal(2 * fs), fs, 94.0, where="cal.wav")
    with pytest.raises(RecordingError, match=r"not a tone at 1000 Hz \(spectral peak at 250 Hz\)"):
        tone_calibration(synth.tone(250.0, 0.1, 2.0, fs), fs, 94.0, 1000.0)
    noisy = synth.tone(1000.0, 0.1, 2.0, fs) + 0.1 * rng.standard_normal(2 * fs)
    with pytest.raises(RecordingError, match=r"not a tone \(only \d+% of its power"):
        tone_calibration(noisy, fs, 94.0, 1000.0)
    with pytest.raises(RecordingError, match="calibration tone absent"):
        tone_calibration(synth.tone(1000.0, 0.1, 0.15, fs), fs, 94.0)  # too short to be a calibrator
    c = tone_calibration(synth.tone(1000.0, 0.1, 2.0, fs) + 0.003 * rng.standard_normal(2 * fs), fs, 94.0)
    assert c.peak_hz == pytest.approx(1000.0, abs=10) and c.purity > 0.99
