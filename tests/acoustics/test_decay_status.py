"""Decay times only where the IR shows them: EDT, T20, T30 and band T30 on analytic decays, and the reason
(``decay_status``) of every NaN."""

import math

import numpy as np
import pytest

from anavi.acoustics import decay, labels
from anavi.acoustics.labels import DECAY_KEYS, combine_decay_status
from anavi.config import LabelsParams

FS = 16000


def exponential(T: float, dur: float, fs: int = FS) -> np.ndarray:
    """(N,) amplitude envelope exp(-6.91 t / T): the energy falls 60 dB in T seconds, no noise."""
    t = np.arange(int(dur * fs)) / fs
    return np.exp(-6.91 * t / T)


def cut_at(T: float, level_db: float, fs: int = FS) -> np.ndarray:
    """The exponential of ``T`` cut where its energy is ``level_db`` (< 0) below the start, then 1 s of zeros."""
    n = int(-level_db / 60.0 * T * fs)
    return np.concatenate([exponential(T, 2 * T, fs)[:n], np.zeros(fs)])


def reasons(status: str) -> dict[str, str]:
    return dict(item.split(":") for item in status.split(";")) if status != "ok" else {}


@pytest.mark.parametrize("T", [0.25, 0.5, 1.0])
def test_exponential_decay_gives_its_rt_in_every_measure(T):
    x = exponential(T, 2.0)
    rep = decay.decay_report(x, FS)
    for key in ("t30", "t20", "edt"):
        value, why = rep[key]
        assert why == "ok" and value == pytest.approx(T, rel=0.005), key
    d = labels.acoustic_parameters(x, FS)
    assert [d[k] for k in DECAY_KEYS] == [rep["t30"][0], rep["t20"][0], rep["edt"][0]]
    assert d["decay_status"] == "ok"


def test_a_decay_cut_before_t30s_range_keeps_t20_and_says_why():
    """Cut at -40 dB: T30 (-5 .. -35 dB, and 10 dB below that as ISO 3382-1 asks) is NaN, T20 and EDT are not."""
    T = 0.5
    x = cut_at(T, -40.0)
    rep = decay.decay_report(x, FS)
    assert math.isnan(rep["t30"][0]) and rep["t30"][1] == "too_short_decay_range"
    assert rep["t20"] == (pytest.approx(T, rel=0.005), "ok") and rep["edt"] == (pytest.approx(T, rel=0.005), "ok")
    d = labels.acoustic_parameters(x, FS)
    assert math.isnan(d["t30_s"]) and d["t20_s"] == pytest.approx(T, rel=0.005)
    assert reasons(d["decay_status"])["t30_s"] == "too_short_decay_range" and "t20_s" not in reasons(d["decay_status"])
    # a decay that never reaches -35 dB shows neither T30 nor T20, only the EDT
    rep = decay.decay_report(cut_at(T, -30.0), FS)
    assert [rep[k][1] for k in ("t30", "t20", "edt")] == ["too_short_decay_range", "too_short_decay_range", "ok"]


@pytest.mark.parametrize("name", ["delta", "flat noise", "constant"])
def test_no_decay_is_nan_with_a_reason(name):
    x = {"delta": np.r_[1.0, np.zeros(FS - 1)],
         "flat noise": np.random.default_rng(0).standard_normal(FS),
         "constant": np.ones(FS)}[name]
    rep = decay.decay_report(x, FS)
    assert all(math.isnan(v) and why == "no_decay" for v, why in rep.values()), rep
    status = reasons(labels.acoustic_parameters(x, FS)["decay_status"])
    assert {status[k] for k in DECAY_KEYS} == {"no_decay"}


def test_a_sparse_ir_cannot_give_an_edt_longer_than_itself():
    """The stepwise EDC of a weak onset and a loud late reflection gave EDTs of 4-19 s on 0.4-0.6 s IRs."""
    x = np.zeros(int(0.56 * FS))
    x[100], x[int(0.33 * FS)] = 0.45, 1.0
    tail = slice(int(0.331 * FS), int(0.34 * FS))
    x[tail] = 0.05 * np.random.default_rng(2).standard_normal(tail.stop - tail.start)
    assert decay.decay_report(x, FS)["edt"] == (pytest.approx(math.nan, nan_ok=True), "exceeds_ir_length")
    assert reasons(labels.acoustic_parameters(x, FS)["decay_status"])["edt_s"] == "exceeds_ir_length"


def test_no_decay_time_exceeds_what_the_ir_shows_and_every_nan_has_a_reason():
    rng = np.random.default_rng(7)
    irs = [cut_at(0.5, -40.0), exponential(3.0, 0.5), np.r_[np.zeros(50), exponential(0.3, 0.4)]]
    for _ in range(30):
        n = int(rng.integers(50, 8000))
        y = rng.standard_normal(n) * np.exp(-rng.uniform(0, 40) * np.arange(n) / n)
        y[rng.random(n) < rng.uniform(0, 0.99)] = 0.0
        y[int(rng.integers(0, n))] = 1.0
        irs.append(y)
    keys = (*DECAY_KEYS, *(k for k in labels.PARAMETER_KEYS if k.startswith("band_t30_s_")))
    for y in irs:
        d = labels.acoustic_parameters(y, FS)
        why = reasons(d["decay_status"])
        for k in keys:
            lo = -10.0 if k == "edt_s" else -25.0 if k == "t20_s" else -35.0  # the bottom of each range, dB
            assert math.isnan(d[k]) or 0 < d[k] <= y.size / FS * 60.0 / -lo, (k, d[k], y.size)
            assert math.isnan(d[k]) == (k in why), (k, d[k], d["decay_status"])
        assert set(why.values()) <= set(decay.DECAY_REASONS) - {"ok"}
    # 3 s of reverberation in a 0.5 s IR (10 dB of decay): the IR cannot show it
    assert all(math.isnan(v) and why != "ok" for v, why in decay.decay_report(exponential(3.0, 0.5), FS).values())


def test_band_t30_follows_the_same_rules():
    odd = LabelsParams(octave_bands_hz=[1000.0, 16000.0])
    t = np.arange(2 * FS) / FS
    tone = np.sin(2 * np.pi * 1000 * t)
    d = labels.acoustic_parameters(tone * np.exp(-6.91 * t / 0.5), FS, odd)
    assert d["band_t30_s_1000"] == pytest.approx(0.5, rel=0.02)
    assert reasons(d["decay_status"]) == {"band_t30_s_16000": "above_nyquist"}
    short = tone[:FS // 4] * np.exp(-6.91 * t[:FS // 4] / 2.0)     # 2 s of decay in a 0.25 s IR
    d = labels.acoustic_parameters(short, FS, odd)
    assert math.isnan(d["band_t30_s_1000"]) and reasons(d["decay_status"])["band_t30_s_1000"] != "ok"
    assert math.isnan(decay.band_t30(short, FS, odd)[0])


def test_the_status_of_a_mean_over_calls_names_every_nan_of_the_mean():
    assert combine_decay_status(["ok", "ok"]) == "ok"
    assert combine_decay_status(["ok", "t30_s:too_short_decay_range"]) == "t30_s:too_short_decay_range"
    got = combine_decay_status(["t30_s:too_short_decay_range", "t30_s:no_decay;edt_s:exceeds_ir_length"])
    assert got == "t30_s:too_short_decay_range;edt_s:exceeds_ir_length"
    calls = ["band_t30_s_500:too_short_decay_range", "band_t30_s_250:no_decay;edt_s:too_few_samples"]
    assert combine_decay_status(calls, labels.PARAMETER_KEYS) == (
        "edt_s:too_few_samples;band_t30_s_250:no_decay;band_t30_s_500:too_short_decay_range")
