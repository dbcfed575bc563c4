"""The listener's dB(A) (anavi.evaluation.listener): exact convolution, the octave shortcut, the statistics."""

import numpy as np
import pytest
from scipy import signal

from anavi.acoustics.transfer import GAIN_BANDS_HZ, band_energy, octave_gains_db
from anavi.acoustics.weighting import weight
from anavi.evaluation.listener import (
    SHORTCUT,
    exact_levels,
    listener_summary,
    prepare_source,
    resample_ir,
    shortcut_levels,
)
from anavi.recordings.levels import levels

FS = 16000


def broadband(seconds=1.5, seed=0, level_pa=0.2):
    x = signal.sosfilt(signal.butter(4, [300, 6000], "band", fs=FS, output="sos"),
                       np.random.default_rng(seed).standard_normal(int(seconds * FS)))
    return x / np.sqrt(np.mean(x**2)) * level_pa


def room_ir(fs=44100, t60=0.5, seed=1, seconds=1.0):
    """A diffuse-field IR: a direct sound then exponentially decaying noise (amplitude about 1 at the direct)."""
    rng = np.random.default_rng(seed)
    n = int(seconds * fs)
    t = np.arange(n) / fs
    h = rng.standard_normal(n) * 0.05 * np.exp(-6.91 * t / t60)
    h[:200] = 0.0
    h[100] = 1.0
    return h


def test_a_unit_free_field_gives_the_source_levels():
    src = prepare_source("noise", broadband(), FS, GAIN_BANDS_HZ)
    laeq, lafmax = exact_levels(np.array([1.0]), src)
    assert laeq == pytest.approx(src.laeq_db, abs=1e-9)
    assert lafmax == pytest.approx(src.lafmax_db, abs=0.05)
    ref = levels(broadband(), FS, 0.0, 1.5, offset_db=20 * np.log10(1 / 20e-6), preroll_s=0.0)
    assert src.laeq_db == pytest.approx(ref["laeq_db"], abs=0.05)  # the recordings' own IEC 61672 code
    half = exact_levels(np.array([0.5]), src)
    assert half[0] == pytest.approx(laeq - 6.0206, abs=1e-6)


def test_weighting_commutes_with_the_room():
    """A-weighting the source then convolving equals convolving then A-weighting (what the recordings do)."""
    x = broadband(seconds=1.0)
    h = resample_ir(room_ir(), 44100, FS)
    src = prepare_source("noise", x, FS, GAIN_BANDS_HZ)
    laeq, _ = exact_levels(h, src)
    y, rate = weight(signal.fftconvolve(x, h), FS, "A")
    direct = 10 * np.log10(np.sum(y * y) / rate / src.duration_s / 20e-6**2)
    assert laeq == pytest.approx(direct, abs=0.05)


def test_resampling_an_ir_keeps_its_transfer_function():
    h = room_ir()
    ref = band_energy(np.array([1.0]), 44100)
    g44 = octave_gains_db(h, 44100, ref)
    g16 = octave_gains_db(resample_ir(h, 44100, FS), FS, band_energy(np.array([1.0]), FS))
    np.testing.assert_allclose(g16[:6], g44[:6], atol=0.1)  # 63 Hz - 2 kHz, below the 16 kHz rate's band edge


def test_the_octave_shortcut_is_exact_for_flat_gains_and_close_for_a_broadband_source_in_a_room():
    src = prepare_source("noise", broadband(), FS, GAIN_BANDS_HZ)
    flat = np.full(len(GAIN_BANDS_HZ), -6.0206)
    la, lf = shortcut_levels(src, flat)
    assert la == pytest.approx(exact_levels(np.array([0.5]), src)[0], abs=0.02)  # the bands cover 44 Hz - 11 kHz
    assert lf - la == pytest.approx(src.lafmax_db - src.laeq_db)
    errs = []
    for seed in range(5):
        h44 = room_ir(seed=seed)
        g = octave_gains_db(h44, 44100, band_energy(np.array([1.0]), 44100))
        errs.append(shortcut_levels(src, g)[0] - exact_levels(resample_ir(h44, 44100, FS), src)[0])
    assert np.mean(np.abs(errs)) < 0.3, errs


def test_a_pure_tone_is_where_octaves_err():
    """A tone hears the room's response at one frequency, the shortcut the band's mean: errors of decibels
    (the reason the report gives the shortcut's error per action)."""
    t = np.arange(int(1.5 * FS)) / FS
    src = prepare_source("tone", 0.2 * np.sin(2 * np.pi * 440 * t), FS, GAIN_BANDS_HZ)
    errs = []
    for seed in range(8):
        h44 = room_ir(seed=seed)
        g = octave_gains_db(h44, 44100, band_energy(np.array([1.0]), 44100))
        errs.append(shortcut_levels(src, g)[0] - exact_levels(resample_ir(h44, 44100, FS), src)[0])
    assert np.mean(np.abs(errs)) > 0.5, errs


def _rows(n_scenes=6, per_scene=5, errors=None, seed=0):
    rng = np.random.default_rng(seed)
    rows = []
    for s in range(n_scenes):
        for p in range(per_scene):
            true = 50.0 + rng.normal(0, 5)
            for model, sd in (errors or {}).items():
                e = rng.normal(0, sd)
                rows.append({"sample_id": f"s{s}-p{p}", "scene_id": f"scene{s}", "action": "a/b/c", "model": model,
                             "true_laeq_db": true, "true_lafmax_db": true + 5, "pred_laeq_db": true + e,
                             "pred_lafmax_db": true + 5 + e})
    return rows


def test_the_summary_gives_scene_level_intervals_and_the_claim_family():
    rows = _rows(errors={SHORTCUT: 0.1, "look": 1.0, "dist": 3.0})
    out = listener_summary(rows, ["look"], "dist", min_boot=1000, mc_tol=0.05)["a/b/c"]
    m = out["models"]
    assert m["look"]["n_pairs"] == 30 and m["look"]["n_scenes"] == 6
    lo, hi = m["look"]["mae_laeq_ci95"]
    assert lo < m["look"]["mae_laeq_db"] < hi
    assert out["shortcut"]["met"] and out["shortcut"]["mae_db"] < 0.5
    c = out["comparisons"]["look"]
    assert c["reference"] == "dist" and c["ratio"] < 1 and c["verdict"] == "better"
