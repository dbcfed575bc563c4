"""The paper's max-dB label and the acoustic parameters of an IR, against closed forms."""

import math

import numpy as np
import pytest
from scipy import integrate, signal

from anavi.acoustics import decay, labels, levels, weighting
from anavi.acoustics.ir import IRError, validate_ir
from anavi.acoustics.transfer import band_energy, octave_gains_db
from anavi.config import LabelsParams

P = LabelsParams()
RHO_C = 1.225 * 343.0
UNIT_DB = 10 * math.log10(1 / RHO_C) + 120          # 93.7657 dB


def impulse(n=1000, at=0, amp=1.0):
    x = np.zeros(n)
    x[at] = amp
    return x


def paper_label(ir):
    """Eqs. 2-6 of the paper, literally: full complex FFT, max, clip, dB."""
    w = np.fft.fft(np.asarray(ir, dtype=np.float64))
    i_max = np.clip((np.abs(w) ** 2 / (1.225 * 343.0)).max(), 1e-12, 10**0.8)
    return 10 * np.log10(i_max) + 120


def decaying_noise(T, fs, dur, seed=0, delay=0):
    """White noise with an amplitude envelope exp(-6.91 t / T): energy falls 60 dB in T seconds."""
    t = np.arange(int(dur * fs)) / fs
    x = np.random.default_rng(seed).standard_normal(t.size) * np.exp(-6.91 * t / T)
    return np.concatenate([np.zeros(delay), x])


# ------------------------------------------------------------------------------------ the label
def test_unit_impulse_label_is_10log10_one_over_rho_c_plus_120():
    assert UNIT_DB == pytest.approx(93.7657, abs=1e-4)
    x = impulse()
    assert labels.max_db(x) == pytest.approx(UNIT_DB, abs=1e-12)
    assert labels.normalised_label(labels.max_db(x)) == pytest.approx(UNIT_DB / 128, abs=1e-12)
    # a flat spectrum: the energy level equals the label
    assert levels.energy_db(x) == pytest.approx(UNIT_DB, abs=1e-12)
    # the position of the impulse changes only the phase
    assert labels.max_db(impulse(1000, at=377)) == pytest.approx(UNIT_DB, abs=1e-9)


@pytest.mark.parametrize("n", [1, 2, 7, 1000, 4411])
def test_label_equals_the_literal_full_fft_definition(n):
    rng = np.random.default_rng(n)
    for scale in (1e-4, 0.05, 1.0):
        x = rng.standard_normal(n) * scale
        assert labels.max_db(x) == pytest.approx(paper_label(x), abs=1e-9)
        # float32 input is computed in float64
        x32 = x.astype(np.float32)
        assert labels.max_db(x32) == pytest.approx(paper_label(x32.astype(np.float64)), abs=1e-9)


def test_doubling_the_ir_adds_6_02_db():
    x = decaying_noise(0.3, 8000, 0.4, seed=1) * 1e-3
    assert labels.max_db(2 * x) - labels.max_db(x) == pytest.approx(20 * math.log10(2), abs=1e-9)
    assert levels.energy_db(2 * x) - levels.energy_db(x) == pytest.approx(20 * math.log10(2), abs=1e-9)


def test_clip_limits_and_normalised_label_range():
    assert labels.max_db(impulse(amp=1e3)) == pytest.approx(128.0)          # I = 1e6 / 420 > 10**0.8
    assert labels.max_db(impulse(amp=1e-9)) == pytest.approx(0.0, abs=1e-12)  # I = 1e-18 / 420 < 1e-12
    assert labels.normalised_label(128.0) == 1.0 and labels.normalised_label(0.0) == 0.0
    y = labels.normalised_label(np.array([-5.0, 0.0, 64.0, 128.0, 140.0]))
    np.testing.assert_allclose(y, [0.0, 0.0, 0.5, 1.0, 1.0])
    assert math.isnan(labels.normalised_label(math.nan))
    # just inside the clip: not clipped
    amp = math.sqrt(10**0.8 * RHO_C) * 0.999
    assert labels.max_db(impulse(amp=amp)) == pytest.approx(128 + 20 * math.log10(0.999), abs=1e-9)


def windowed_sine(fs=44100, n=4410, f0=1000.0, amp=0.001):
    t = np.arange(n) / fs
    return amp * signal.get_window("hann", n) * np.sin(2 * np.pi * f0 * t)


def test_windowed_sine_peak_frequency_and_audible_label():
    fs = 44100
    x = windowed_sine(fs)                                  # 10 Hz bins: 1 kHz is bin 100
    assert labels.max_db_frequency_hz(x, fs) == pytest.approx(1000.0)
    assert labels.audible_max_db(x, fs) == pytest.approx(labels.max_db(x), abs=1e-12)
    # the peak bin of a Hann-windowed on-bin sine: |W| = amp * N / 4
    assert labels.max_db(x) == pytest.approx(10 * math.log10((0.001 * 4410 / 4) ** 2 / RHO_C) + 120, abs=1e-9)


def test_dc_heavy_ir_labels_at_0_hz_and_audible_variant_is_lower():
    fs = 44100
    sine = windowed_sine(fs)
    x = sine + 0.005                                       # strong DC offset
    assert labels.max_db_frequency_hz(x, fs) == 0.0
    # at 0 Hz the paper's label is the squared sum of the IR
    assert labels.max_db(x) == pytest.approx(10 * math.log10(x.sum() ** 2 / RHO_C) + 120, abs=1e-9)
    aud = labels.audible_max_db(x, fs)
    assert aud < labels.max_db(x) - 10
    # a constant only touches the 0 Hz bin: the audible maximum is the sine's
    assert aud == pytest.approx(labels.max_db(sine), abs=1e-9)
    d = labels.acoustic_parameters(x, fs)
    assert d["max_db_freq_hz"] == 0.0 and d["audible_max_db_freq_hz"] == pytest.approx(1000.0)
    assert d["audible_y"] == pytest.approx(aud / 128)


def test_audible_band_edges_and_too_short_ir():
    fs = 1000.0                                            # 4-sample IR: bins at 0, 250, 500 Hz
    x = np.array([1.0, 0.0, 0.0, 0.0])
    narrow = LabelsParams(audible_band_hz=(300.0, 400.0))
    assert math.isnan(labels.audible_max_db(x, fs, narrow))
    edge = LabelsParams(audible_band_hz=(250.0, 250.0))   # band edges are inclusive
    assert labels.audible_max_db(x, fs, edge) == pytest.approx(UNIT_DB)


def test_max_db_batch_matches_single_calls():
    rng = np.random.default_rng(5)
    irs = [rng.standard_normal(n) * 0.1 for n in (100, 100, 57, 100, 1, 57)]
    out = labels.max_db_batch(irs, max_samples_per_fft=150)     # forces several chunks per length
    np.testing.assert_allclose(out, [labels.max_db(x) for x in irs], atol=1e-9)
    stack = rng.standard_normal((4, 64))
    np.testing.assert_allclose(labels.max_db_batch(stack), [labels.max_db(x) for x in stack], atol=1e-9)
    with pytest.raises(IRError, match=r"irs\[1\]"):
        labels.max_db_batch([np.ones(3), np.zeros(3)])


def test_energy_level_never_exceeds_unclipped_label():
    rng = np.random.default_rng(9)
    for _ in range(20):
        x = rng.standard_normal(rng.integers(2, 500)) * 0.01
        assert levels.energy_db(x) <= labels.max_db(x) + 1e-9


# ------------------------------------------------------------------------------------- weighting
# IEC 61672-1:2013 Table 3, A-weighting at the nominal one-third-octave frequencies 10 Hz .. 20 kHz
A_TABLE = [-70.4, -63.4, -56.7, -50.5, -44.7, -39.4, -34.6, -30.2, -26.2, -22.5, -19.1, -16.1, -13.4,
           -10.9, -8.6, -6.6, -4.8, -3.2, -1.9, -0.8, 0.0, 0.6, 1.0, 1.2, 1.3, 1.2, 1.0, 0.5, -0.1,
           -1.1, -2.5, -4.3, -6.6, -9.3]


def test_a_weighting_matches_iec_61672_table():
    f_exact = 1000.0 * 10 ** (np.arange(-20, 14) / 10)     # the standard's exact base-10 frequencies
    np.testing.assert_allclose(weighting.a_weighting_db(f_exact), A_TABLE, atol=0.06)
    assert float(weighting.a_weighting_db(1000.0)) == pytest.approx(0.0, abs=0.001)
    for f, a in ((50.0, -30.2), (100.0, -19.1), (10000.0, -2.5)):     # nominal frequencies
        assert float(weighting.a_weighting_db(f)) == pytest.approx(a, abs=0.1)
    assert float(weighting.a_weighting_db(0.0)) == -math.inf


def test_a_weighted_level_of_unit_impulse_is_mean_of_a_curve():
    fs = 44100
    x = impulse(44100)                                      # flat |W| = 1, 1 Hz bins
    g, _ = integrate.quad(lambda f: 10 ** (float(weighting.a_weighting_db(f)) / 10), 0, fs / 2, limit=200,
                          points=[20, 100, 1000, 10000])
    mean_db = 10 * math.log10(g / (fs / 2))
    assert mean_db < -1.0                                    # the A curve is below 0 dB on average
    assert levels.a_weighted_db(x, fs) - levels.energy_db(x) == pytest.approx(mean_db, abs=0.01)
    # a 1 kHz tone: A(1 kHz) = 0, so A-weighted == flat energy; DC alone: nothing audible
    tone = np.sin(2 * np.pi * 1000 * np.arange(4410) / fs)
    assert levels.a_weighted_db(tone, fs) == pytest.approx(levels.energy_db(tone), abs=0.01)
    assert levels.a_weighted_db(np.ones(100), fs) == -math.inf


def test_band_energy_of_unit_impulse_counts_fft_bins():
    fs = 44100
    x = impulse(44100)                                      # 1 Hz bins, each of energy 1/N
    got = levels.band_energy_db(x, fs)
    for fc, db in zip(P.octave_bands_hz, got):
        lo, hi = levels.octave_band_edges(fc)
        count = 2 * (math.ceil(hi) - math.ceil(lo))          # positive and negative bins in [lo, hi)
        assert db == pytest.approx(UNIT_DB + 10 * math.log10(count / 44100), abs=1e-9)


def test_band_energy_puts_a_tone_in_its_band_and_tiles_the_spectrum():
    fs = 8000
    tone = np.sin(2 * np.pi * 1000 * np.arange(8000) / fs)
    got = dict(zip(P.octave_bands_hz, levels.band_energy_db(tone, fs)))
    assert got[1000.0] == pytest.approx(levels.energy_db(tone), abs=1e-9)
    assert all(v == -math.inf or v < got[1000.0] - 200 for fc, v in got.items() if fc != 1000.0)
    # bands that tile 0 .. Nyquist sum to the broadband energy
    tiles = LabelsParams(octave_bands_hz=[1 / 2 ** 0.5 * 2 ** k for k in range(-20, 14)])
    x = np.random.default_rng(2).standard_normal(999)
    x -= x.mean()                                           # no 0 Hz bin: the tiles start above 0 Hz
    e = 10 ** (np.asarray(levels.band_energy_db(x, fs, tiles)) / 10)
    e = e[np.isfinite(e)]
    assert 10 * math.log10(e.sum()) == pytest.approx(levels.energy_db(x), abs=1e-9)
    above = LabelsParams(octave_bands_hz=[16000.0])
    assert math.isnan(levels.band_energy_db(x, fs, above)[0])


# ------------------------------------------------------------------------------------ decay times
@pytest.mark.parametrize("T", [0.3, 0.8, 1.5])
def test_exponential_decay_gives_t30_t20_edt(T):
    fs = 16000
    x = decaying_noise(T, fs, 1.3 * T + 0.2, seed=int(T * 10), delay=160)   # 10 ms pre-delay
    for got in (decay.t30(x, fs), decay.t20(x, fs), decay.edt(x, fs)):
        assert got == pytest.approx(T, rel=0.05)
    d = labels.acoustic_parameters(x, fs)
    assert d["t30_s"] == decay.t30(x, fs) and d["t20_s"] == decay.t20(x, fs) and d["edt_s"] == decay.edt(x, fs)
    assert d["onset_s"] == pytest.approx(0.010, abs=1 / fs)


def naive_t30(x, fs):
    """Plain Schroeder integral to the end, no noise handling."""
    e = x * x
    s = np.cumsum(e[::-1])[::-1]
    db = 10 * np.log10(s / s[0])
    i, j = np.searchsorted(-db, 5), np.searchsorted(-db, 35)
    return -60 / np.polyfit(np.arange(i, j + 1) / fs, db[i:j + 1], 1)[0]


@pytest.mark.parametrize("T", [0.3, 0.8, 1.5])
def test_noise_floor_is_truncated(T):
    fs = 16000
    rng = np.random.default_rng(12)
    x = np.concatenate([decaying_noise(T, fs, 1.3 * T + 0.2, seed=2), np.zeros(fs)])
    x = x + rng.standard_normal(x.size) * 10 ** (-50 / 20)          # floor 50 dB below the start
    assert abs(naive_t30(x, fs) / T - 1) > 0.05                     # the floor biases a plain EDC
    assert decay.t30(x, fs) == pytest.approx(T, rel=0.05)
    assert decay.t20(x, fs) == pytest.approx(T, rel=0.05)
    edc = decay.energy_decay_curve(x, fs)
    assert edc[0] == 0.0 and (np.diff(edc) <= 1e-12).all()
    assert edc.size < 0.8 * x.size                                  # stopped near the crosspoint


def test_ir_that_does_not_decay_enough_gives_nan():
    fs = 16000
    short = decaying_noise(2.0, fs, 0.8)                       # noise-free, but only 28 dB of decay
    assert math.isnan(decay.t30(short, fs)) and math.isnan(decay.t20(short, fs))
    # EDT needs only 20 dB: 2 s of reverberation, longer than the 0.8 s IR, is a decay the IR shows
    assert decay.edt(short, fs) == pytest.approx(2.0, rel=0.05)
    assert decay.decay_report(short, fs)["edt"][1] == "ok"
    floor = decaying_noise(0.5, fs, 2.0) + np.random.default_rng(1).standard_normal(2 * fs) * 10 ** (-30 / 20)
    assert math.isnan(decay.t30(floor, fs)) and math.isnan(decay.t20(floor, fs))
    stationary = np.random.default_rng(0).standard_normal(fs)
    assert all(math.isnan(f(stationary, fs)) for f in (decay.t30, decay.t20, decay.edt))
    cut = np.concatenate([decaying_noise(1.0, fs, 0.3), np.zeros(fs)])     # cut at -18 dB, then zero-padded
    assert math.isnan(decay.t30(cut, fs)) and math.isnan(decay.t20(cut, fs))
    one = impulse(1000)
    assert all(math.isnan(f(one, fs)) for f in (decay.t30, decay.t20, decay.edt))


def test_band_t30_of_band_limited_decays():
    fs = 44100
    t = np.arange(2 * fs) / fs
    x = (np.sin(2 * np.pi * 250 * t) * np.exp(-6.91 * t / 1.2)
         + np.sin(2 * np.pi * 2000 * t + 1.0) * np.exp(-6.91 * t / 0.4))
    got = dict(zip(P.octave_bands_hz, decay.band_t30(x, fs)))
    assert got[250.0] == pytest.approx(1.2, rel=0.05)
    assert got[2000.0] == pytest.approx(0.4, rel=0.05)
    d = labels.acoustic_parameters(x, fs)
    assert d["band_t30_s_250"] == got[250.0] and d["band_t30_s_2000"] == got[2000.0]
    # a band whose lower edge is above Nyquist is nan; one straddling Nyquist uses a high-pass
    odd = LabelsParams(octave_bands_hz=[2000.0, 8000.0])
    t8 = np.arange(8000) / 8000
    y = np.sin(2 * np.pi * 3000 * t8) * np.exp(-6.91 * t8 / 0.3)
    bt = decay.band_t30(y, 8000, odd)
    assert math.isnan(bt[1]) and bt[0] == pytest.approx(0.3, rel=0.05)


# -------------------------------------------------------------------------------- C50 and DRR
def test_c50_of_equal_energy_split_is_0_db():
    fs = 16000
    n50 = int(0.050 * fs)
    x = np.zeros(fs)
    x[0], x[n50 - 10], x[n50 + 10] = 1.0, 0.5, math.sqrt(1.25)      # early 1.25 = late 1.25
    assert decay.c50(x, fs) == pytest.approx(0.0, abs=1e-12)
    # the onset (not sample 0) starts the clock
    assert decay.c50(np.concatenate([np.zeros(333), x]), fs) == pytest.approx(0.0, abs=1e-12)
    assert decay.c50(impulse(fs), fs) == math.inf


def test_c50_of_exponential_envelope_matches_geometric_series():
    fs, T = 8000, 0.5
    n = np.arange(2 * fs)
    q = math.exp(-13.82 / T / fs)                     # energy ratio per sample
    x = np.sqrt(q ** n)
    k = int(0.05 * fs)
    expect = 10 * math.log10((1 - q**k) / (q**k - q ** (2 * fs)))
    assert decay.c50(x, fs) == pytest.approx(expect, abs=1e-9)
    assert decay.c50(x, fs) == pytest.approx(10 * math.log10(math.exp(13.82 * 0.05 / T) - 1), abs=0.01)


def test_drr_of_direct_impulse_plus_known_tail():
    fs = 16000
    x = np.zeros(fs)
    x[200] = 1.0
    x[190] = 0.05                                      # below -20 dB of the peak: not the onset
    tail = np.random.default_rng(4).standard_normal(4000) * 0.01
    start = 200 + int(0.010 * fs)
    x[start:start + tail.size] = tail
    assert decay.drr(x, fs) == pytest.approx(10 * math.log10((1 + 0.05**2) / np.sum(tail**2)), abs=1e-9)
    # onset at -20 dB, direct peak within 1 ms after it
    y = np.zeros(fs)
    y[100], y[108] = 0.5, 1.0                          # onset 100, peak 108 (0.5 ms later)
    y[108 + 60] = 0.1                                  # outside the +-2.5 ms (40 samples) window
    assert decay.onset_index(y) == 100
    assert decay.drr(y, fs) == pytest.approx(10 * math.log10(1.25 / 0.01), abs=1e-9)
    assert decay.drr(impulse(100), fs) == math.inf


# -------------------------------------------------------------------------------- all together
def test_acoustic_parameters_keys_and_consistency():
    fs = 16000
    x = decaying_noise(0.5, fs, 1.0, seed=3, delay=80) * 0.01
    d = labels.acoustic_parameters(x, fs)
    assert tuple(d) == (*labels.PARAMETER_KEYS, "decay_status") and labels.PARAMETER_KEYS == labels.parameter_keys(P)
    assert len(set(labels.PARAMETER_KEYS)) == len(labels.PARAMETER_KEYS)
    assert d.pop("decay_status") == "ok"
    assert all(isinstance(v, float) for v in d.values())
    assert d["max_db"] == labels.max_db(x) and d["y"] == pytest.approx(labels.max_db(x) / 128)
    assert d["max_db_freq_hz"] == labels.max_db_frequency_hz(x, fs)
    assert d["audible_max_db"] == labels.audible_max_db(x, fs)
    assert d["energy_db"] == pytest.approx(levels.energy_db(x), abs=1e-9)
    assert d["a_weighted_db"] == levels.a_weighted_db(x, fs)
    assert d["c50_db"] == decay.c50(x, fs) and d["drr_db"] == decay.drr(x, fs)
    np.testing.assert_array_equal([d[f"band_energy_db_{int(f)}"] for f in P.octave_bands_hz],
                                  levels.band_energy_db(x, fs))
    np.testing.assert_array_equal([d[f"band_t30_s_{int(f)}"] for f in P.octave_bands_hz], decay.band_t30(x, fs))
    gains = [k for k in labels.PARAMETER_KEYS if k.startswith("gain_db_")]
    assert len(gains) == len(P.gain_bands_hz) and all(math.isnan(d[k]) for k in gains)  # no free-field reference
    assert all(math.isfinite(d[k]) for k in labels.PARAMETER_KEYS if k not in gains)
    # with the reference (here a unit impulse: the IR's band energies in dB), the gains are finite and exact
    ref = band_energy(np.array([1.0]), fs, P.gain_bands_hz)
    g = labels.acoustic_parameters(x, fs, reference_energy=ref)
    np.testing.assert_allclose([g[k] for k in gains], octave_gains_db(x, fs, ref, P.gain_bands_hz))
    assert all(math.isfinite(g[k]) for k in gains)  # 8 kHz: the part below the 16 kHz rate's Nyquist
    assert d["band_t30_s_1000"] == pytest.approx(0.5, rel=0.1)
    keys = labels.parameter_keys(LabelsParams(octave_bands_hz=[31.5, 63.0]))
    assert keys[-len(P.gain_bands_hz) - 2:-len(P.gain_bands_hz)] == ("band_t30_s_31p5", "band_t30_s_63")


@pytest.mark.parametrize("bad, match", [
    (np.array([]), "empty"),
    (np.zeros(10), "all zeros"),
    (np.array([0.0, np.nan, 1.0]), "1 non-finite sample.*index 1"),
    (np.array([1.0, np.inf]), "non-finite"),
    (np.ones((2, 3)), r"1-D.*\(2, 3\)"),
    (np.array([1 + 1j, 0]), "real numbers"),
    (np.array([True, False]), "real numbers"),
    (np.array(["a"]), "real numbers"),
])
def test_bad_irs_raise_irerror_naming_where(bad, match):
    with pytest.raises(IRError, match=match) as err:
        validate_ir(bad, "rir/s1/000012.wav")
    assert str(err.value).startswith("rir/s1/000012.wav: ") and "\n" not in str(err.value)
    with pytest.raises(IRError, match=match):
        labels.acoustic_parameters(bad, 16000, where="row 3")
    assert issubclass(IRError, ValueError)


@pytest.mark.parametrize("fs", [0, -1.0, math.nan, math.inf])
def test_bad_sample_rate_raises(fs):
    with pytest.raises(IRError, match="sample_rate"):
        labels.acoustic_parameters(impulse(), fs)


def test_integer_irs_are_accepted():
    assert labels.max_db(np.array([1, 0, 0], dtype=np.int16)) == pytest.approx(UNIT_DB)
    validate_ir([0.0, 1.0])


@pytest.mark.filterwarnings("error")
def test_decay_measures_are_scale_invariant_and_odd_irs_do_not_warn():
    fs = 16000
    x = decaying_noise(0.4, fs, 0.8, seed=7, delay=50)
    ref = labels.acoustic_parameters(x, fs)
    tiny = labels.acoustic_parameters(x * 1e-200, fs)             # x**2 would underflow to 0
    for k in ("t30_s", "t20_s", "edt_s", "c50_db", "drr_db", "onset_s", "band_t30_s_1000"):
        assert tiny[k] == pytest.approx(ref[k], rel=1e-9)
    assert tiny["max_db"] == 0.0 and tiny["y"] == 0.0         # clipped at the bottom
    rng = np.random.default_rng(0)
    odd = [np.array([1.0]), np.ones(5), np.r_[np.zeros(999), 1.0], np.r_[1e-300, np.zeros(10)]]
    for _ in range(10):
        n = int(rng.integers(2, 5000))
        y = rng.standard_normal(n) * np.exp(-rng.uniform(0, 50) * np.arange(n) / n)
        y[rng.random(n) < rng.uniform(0, 0.99)] = 0.0
        y[0] = 1.0
        odd.append(y)
    for y in odd:
        d = labels.acoustic_parameters(y, fs)
        assert 0.0 <= d["max_db"] <= 128.0 and 0.0 <= d["y"] <= 1.0
        assert all(math.isnan(d[k]) or d[k] > 0 for k in ("t30_s", "t20_s", "edt_s"))
        assert not math.isnan(d["c50_db"]) and not math.isnan(d["drr_db"])
