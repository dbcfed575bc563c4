"""Octave-band transfer gains re the engine's free field at 1 m (:mod:`anavi.acoustics.transfer`).

Three kinds of check:

* analytic signals (deltas, a comb, a band-limited IR, white noise through a known filter): exact, to
  round-off;
* the free field of both engines (direct sound only, anechoic box): ``-20 log10 r`` per band.  The direct path
  has no random rays, so every call is the same IR and the tolerance is the engines' systematic error alone;
* reverberant shoeboxes against the diffuse field (:func:`diffuse_field_gain_db`, Eyring), claims at 3
  standard errors of K engine calls (``tests/engine_noise.py``) plus a named systematic allowance.

Measured (AMD EPYC, 2 cores; rlr-audio-propagation 0.0.1, pyroomacoustics 0.11.0).  Free field, ``G + 20 log10 r``
over 63 Hz-8 kHz: RLR -0.08..-0.14 dB at 2 m, -0.22..-0.38 dB at 4 m (the loss grows with frequency and
distance), pyroomacoustics (air absorption on) +0.004..-0.085 / +0.002..-0.27 dB; another machine measured the
same to 0.01 dB.  RLR ``global_volume`` 1.0 vs 0.25: reference amplitude 0.29977 vs 0.07494 (x 4.000), gains
equal to 1e-12 dB.

Reverberant, absorption 0.2 / 0.4, scattering 0.5, RLR at 2,000 rays, pyroomacoustics at 10,000 rays without air
absorption; excess of the gain over Eyring.  The survey (8 positions per room, RLR 8 calls (10 x 8 x 6: 6),
pyroomacoustics 3; mean of 500-4000 Hz unless a band is named):

* RLR, mean of the positions: 6 x 5 x 3 m +0.26 / +0.50 dB, 12 x 9 x 4 m +0.30 / +0.57, 10 x 8 x 6 m
  +0.59 / +0.89 (se 0.02-0.04); per position -1.49..+2.26 dB, falling with distance (+1.6..+2.3 dB at 2.5 m,
  -0.4..-1.5 dB at 7-8.6 m): a box's field is not diffuse, and the larger rooms fit no better than the small
  one.  Single bands: 500-8000 Hz within 3.1 dB, 63-250 Hz within 5.2 dB; per-band means of the positions
  -0.35..+1.18 dB (500-8000 Hz), -0.98..+1.43 dB (63-250 Hz);
* pyroomacoustics, mean of the positions: +0.27 / -1.52 dB, -0.06 / -1.67, +0.07 / -1.54: its hybrid
  image-source / ray-tracing level falls 1.5-1.7 dB short at absorption 0.4 (and moves with its own settings:
  ``receiver_radius_m`` 0.25 is 0.2-1.0 dB lower, ``max_order`` 0 0.5-2.4 dB higher); per position
  -3.25..+1.12 dB; single bands 500-8000 Hz within 3.8 dB, 63-250 Hz within 6.0 dB.

This file's configuration (4 positions per room, RLR 4 calls, pyroomacoustics 6): RLR mean of the positions
+0.20 +- 0.02 / +0.41 +- 0.04 dB (6 x 5 x 3), +0.63 +- 0.08 / +0.95 +- 0.10 (10 x 8 x 6); per position
-0.55..+1.90; per-band means of the positions -0.70..+1.35; single bands |excess| <= 2.24 dB (500-8000 Hz),
<= 3.89 dB (63-250 Hz).  pyroomacoustics +0.25 / -1.40, +0.04 / -1.72 dB; per position -2.63..+0.54; per-band
means -3.22..+0.54; single bands <= 3.32 / <= 4.57 dB.  Absorption 0.2 -> 0.4 lowers the bands by 1.9-4.9 dB
(RLR), 2.5-8.0 dB (pyroomacoustics).  As stand-ins for another CPU's draws, the claims below were rerun on
calls 5-8 and 9-12 (RLR) and 7-12 and 13-18 (pyroomacoustics): all held, the closest at 81 % of its allowance
(``|mean| - 3 se``, one RLR position).
"""

from __future__ import annotations

import math
from functools import cache

import numpy as np
import pytest

from anavi.acoustics.backends.pra import PyroomacousticsBackend
from anavi.acoustics.backends.rlr import RlrBackend
from anavi.acoustics.ir import IRError
from anavi.acoustics.levels import a_weighted_db, octave_band_edges
from anavi.acoustics.material_assignment import MaterialTable
from anavi.acoustics.transfer import (
    GAIN_BANDS_HZ,
    band_energy,
    diffuse_field_gain_db,
    octave_gains_db,
    reference_amplitude,
    shortcut_level_db,
)
from anavi.config import PyroomacousticsParams, RlrParams
from anavi.scenes.analytic_boxes import shoebox
from anavi.stages.rir import free_field_ir
from tests.engine_noise import assert_consistent, assert_exceeds, mean_se

FS = 44100
BANDS = np.asarray(GAIN_BANDS_HZ)
LOW, MID = BANDS < 400, BANDS >= 400  # 63-250 Hz (few bins, few ray paths) | 500-8000 Hz
SPEECH = (BANDS >= 400) & (BANDS <= 5000)  # 500-4000 Hz, the bands the headline claim averages


def _backends():
    return {
        "rlr": RlrBackend(RlrParams(indirect_ray_count=2000)),
        "pyroomacoustics": PyroomacousticsBackend(PyroomacousticsParams(n_rays=10000, air_absorption=False)),
    }


def _delta(n=1, at=0, scale=1.0):
    x = np.zeros(n)
    x[at] = scale
    return x


def _band_masks(n, fs, bands=GAIN_BANDS_HZ):
    """(B, n//2 + 1) bool: the rfft bins of each band, ``[fc / sqrt 2, fc sqrt 2)``."""
    f = np.fft.rfftfreq(n, 1.0 / fs)
    return np.array([(f >= lo) & (f < hi) for lo, hi in map(octave_band_edges, bands)])


# ----------------------------------------------------------------------------- band_energy
@pytest.mark.parametrize("n", [3000, 44100, 50001])  # padded to 1 s, exactly 1 s, longer and odd
def test_band_energy_tiles_the_spectrum(n):
    """Octave bands from 1 Hz to 16 kHz cover every bin but 0 Hz: they sum to ``sum x^2`` less the DC bin."""
    x = np.random.default_rng(n).normal(size=n) + 0.3
    bands = [1000.0 * 2.0**k for k in range(-10, 5)]  # 0.98 Hz .. 16 kHz; [0.69 Hz, 22.6 kHz) covers 1 Hz..Nyquist
    e = band_energy(x, FS, bands)
    dc = x.sum() ** 2 / max(n, FS)  # |X_0|^2 / N of the (padded) signal
    np.testing.assert_allclose(e.sum() + dc, np.sum(x * x), rtol=1e-11)


def test_band_energy_matches_both_sided_fft_masks():
    """The 63 Hz-8 kHz bands equal the energy of the full (two-sided) FFT's bins with ``lo <= |f| < hi``."""
    x = np.random.default_rng(1).normal(size=FS)
    spec = np.abs(np.fft.fft(x)) ** 2
    f = np.abs(np.fft.fftfreq(FS, 1.0 / FS))
    expected = [spec[(f >= lo) & (f < hi)].sum() / FS for lo, hi in map(octave_band_edges, GAIN_BANDS_HZ)]
    np.testing.assert_allclose(band_energy(x, FS), expected, rtol=1e-11)


def test_band_energy_nan_above_nyquist():
    e = band_energy(np.random.default_rng(2).normal(size=800), 8000.0)
    assert np.isnan(e[BANDS == 8000.0]).all()  # lower edge 5657 Hz >= Nyquist 4 kHz
    assert np.isfinite(e[BANDS <= 4000.0]).all()


# ----------------------------------------------------------------------------- octave_gains_db, analytic
def test_scaled_delta_gain_is_flat():
    ref = band_energy(_delta(), FS)
    for scale in (0.1, 0.5, 3.0):
        g = octave_gains_db(_delta(2205, at=400, scale=scale), FS, ref)  # the delay does not matter
        np.testing.assert_allclose(g, 20 * np.log10(scale), atol=1e-9)
    with pytest.raises(IRError, match="all zeros"):  # a silent IR is refused, not -inf
        octave_gains_db(np.zeros(100), FS, ref)
    with pytest.raises(ValueError, match="bands"):
        octave_gains_db(_delta(), FS, ref[:3])


@pytest.mark.parametrize("a, delay", [(0.5, 4410), (0.9, 441), (0.3, 4410)])
def test_two_deltas_comb(a, delay):
    """``h = d[0] + a d[delay]``: ``|H|^2 = 1 + a^2 + 2a cos(2 pi f delay / fs)``.  The band gain is its mean over
    the band's bins (exactly), and ``1 + a^2`` within the bound of the cosine's band mean, ``1 / (bins |sin(pi
    delay / N)|)`` (well-resolved bands: many ripples per band)."""
    h = _delta(delay + 1)
    h[delay] = a
    g = octave_gains_db(h, FS, band_energy(_delta(), FS))
    n = FS  # h is padded to 1 s
    k = np.arange(n // 2 + 1)
    ripple = 1 + a * a + 2 * a * np.cos(2 * np.pi * k * delay / n)
    exact = [10 * np.log10(ripple[m].mean()) for m in _band_masks(n, FS)]
    np.testing.assert_allclose(g, exact, atol=1e-9)
    bins = _band_masks(n, FS).sum(axis=1)
    cos_bound = 1.0 / (bins * abs(np.sin(np.pi * delay / n)))
    bound_db = 10 * np.log10(1 + 2 * a * cos_bound / (1 + a * a))
    resolved = bins * delay / n >= 4  # >= 4 ripples in the band
    assert resolved[BANDS >= 1000].all()
    dev = np.abs(g - 10 * np.log10(1 + a * a))
    assert np.all(dev[resolved] <= bound_db[resolved] + 1e-9), (dev, bound_db)


def test_band_limited_ir_has_energy_in_its_band_only():
    """An IR whose spectrum lives in 800-1300 Hz (inside the 1 kHz band, [707, 1414) Hz) has its energy there:
    the other bands are 250 dB or more below (FFT round-off) or -inf."""
    rng = np.random.default_rng(3)
    spec = np.zeros(FS // 2 + 1, complex)
    spec[800:1301] = np.exp(2j * np.pi * rng.random(501))
    h = np.fft.irfft(spec, FS)
    ref = band_energy(_delta(), FS)
    g = octave_gains_db(h, FS, ref)
    i = int(np.flatnonzero(BANDS == 1000.0)[0])
    np.testing.assert_allclose(g[i], 10 * np.log10(np.sum(h * h) / ref[i]), atol=1e-9)
    others = np.delete(g, i)
    assert np.all((others < g[i] - 250) | np.isneginf(others)), g


# ----------------------------------------------------------------------------- shortcut_level_db
def _a_band_levels(x, fs, bands):
    """The A-weighted level of each band of ``x`` (dB, the reference of :func:`a_weighted_db`): the band-passed
    (brick-wall) signal's :func:`a_weighted_db`."""
    spec = np.fft.rfft(x)
    return np.array([a_weighted_db(np.fft.irfft(spec * m, x.size), fs) for m in _band_masks(x.size, fs, bands)])


#: exact base-2 octaves 62.5 Hz-8 kHz: they tile [44.2 Hz, 11.3 kHz) without overlap (GAIN_BANDS_HZ's nominal
#: 63 Hz band overlaps the 125 Hz band on [88.39, 89.10) Hz: test_gain_bands_do_not_overlap)
EXACT_OCTAVES = tuple(62.5 * 2.0**k for k in range(8))


def test_shortcut_level_is_exact_for_a_band_wise_flat_filter():
    """White noise through a filter flat within each band (gain ``G_b``, zero outside 44 Hz-11.3 kHz): the
    listener's exact A-weighted level is the shortcut of the noise's A-weighted band levels and the filter's
    gains measured by :func:`octave_gains_db` on its IR."""
    rng = np.random.default_rng(4)
    x = rng.normal(size=FS)
    g_true = rng.uniform(-25.0, 6.0, len(EXACT_OCTAVES))
    masks = _band_masks(FS, FS, EXACT_OCTAVES)
    assert masks.sum(axis=0).max() == 1  # disjoint
    filt = (10 ** (g_true[:, None] / 20) * masks).sum(axis=0)  # piecewise-flat frequency response
    h = np.fft.irfft(filt, FS)  # its (zero-phase, 1 s) IR
    gains = octave_gains_db(h, FS, band_energy(_delta(), FS, EXACT_OCTAVES), EXACT_OCTAVES)
    np.testing.assert_allclose(gains, g_true, atol=1e-9)
    y = np.fft.irfft(np.fft.rfft(x) * filt, FS)  # x through h (circular convolution)
    src = _a_band_levels(x, FS, EXACT_OCTAVES)
    np.testing.assert_allclose(shortcut_level_db(src, gains), a_weighted_db(y, FS), atol=1e-9)
    # a flat gain: the level moves by the gain, and equals the filtered noise's exact A-weighted level
    flat = np.fft.irfft(np.fft.rfft(x) * masks.any(axis=0), FS)  # x restricted to the bands
    for gain in (-12.0, 0.0, 4.5):
        np.testing.assert_allclose(shortcut_level_db(src, np.full(len(EXACT_OCTAVES), gain)),
                                   a_weighted_db(10 ** (gain / 20) * flat, FS), atol=1e-9)


def test_gain_bands_do_not_overlap():
    """The gain bands are disjoint, so their energies add up (and :func:`shortcut_level_db` counts each bin
    once).  With 1 Hz bins the 89 Hz bin is in both bands: 1 of the 45 bins of the 63 Hz band."""
    masks = _band_masks(FS, FS, GAIN_BANDS_HZ)
    assert masks.sum(axis=0).max() == 1, np.fft.rfftfreq(FS, 1 / FS)[masks.sum(axis=0) > 1]


def test_shortcut_level_skips_nan_and_silent_bands():
    rng = np.random.default_rng(5)
    src = rng.uniform(40.0, 80.0, BANDS.size)
    gains = rng.uniform(-20.0, 0.0, BANDS.size)
    keep = np.ones(BANDS.size, bool)
    keep[[1, 5]] = False
    expected = 10 * np.log10(np.sum(10 ** ((src + gains)[keep] / 10)))
    s_nan, g_nan, g_inf = src.copy(), gains.copy(), gains.copy()
    s_nan[1], g_nan[5] = np.nan, np.nan
    g_inf[[1, 5]] = -np.inf
    assert shortcut_level_db(s_nan, g_nan) == pytest.approx(expected, abs=1e-12)
    assert shortcut_level_db(src, g_inf) == pytest.approx(expected, abs=1e-12)
    assert np.isnan(shortcut_level_db(np.full(BANDS.size, np.nan), gains))
    assert np.isnan(shortcut_level_db(src, np.full(BANDS.size, np.nan)))
    both = shortcut_level_db(src, np.stack([gains, gains + 10.0]))  # (P, B) gains against (B,) levels: (P,)
    assert both.shape == (2,)
    np.testing.assert_allclose(both[1] - both[0], 10.0, atol=1e-9)


# ----------------------------------------------------------------------------- free field
#: the engines' systematic error of ``G + 20 log10 r`` in free field, dB per m of distance: RLR's direct sound
#: falls faster than 1/r (0.08 dB at 2 m, 0.22 dB at 4 m at 63 Hz, 0.14 / 0.38 dB at 8 kHz), pyroomacoustics'
#: air absorption (0.09 / 0.27 dB at 8 kHz); deterministic (the same to 0.01 dB on two machines)
FREE_FIELD_DB_PER_M = 0.125


@pytest.mark.parametrize("name", ["rlr", "pyroomacoustics"])
def test_free_field_inverse_square_per_band(name):
    backend = {"rlr": RlrBackend(RlrParams()),
               "pyroomacoustics": PyroomacousticsBackend(PyroomacousticsParams())}[name]  # pipeline defaults
    ref_ir = free_field_ir(backend)
    np.testing.assert_array_equal(ref_ir, free_field_ir(backend))  # direct path: no ray noise, se 0
    ref = band_energy(ref_ir, backend.sample_rate)
    assert np.all(ref > 0)
    np.testing.assert_allclose(octave_gains_db(ref_ir, backend.sample_rate, ref), 0.0, atol=1e-12)  # by construction
    for r in (2.0, 4.0):
        g = octave_gains_db(free_field_ir(backend, r), backend.sample_rate, ref)
        assert_consistent(g + 20 * np.log10(r), np.zeros_like(g), FREE_FIELD_DB_PER_M * r,
                          f"{name}: free-field gain + 20 log10 r (dB) at {r} m, per band")


def test_free_field_gain_does_not_depend_on_global_volume():
    """The engine's level convention cancels: RLR at ``global_volume`` 1.0 gives 4x the amplitude of 0.25
    (0.2998 vs 0.0749 at 1 m), and the same gains."""
    quiet, loud = RlrBackend(RlrParams(global_volume=0.25)), RlrBackend(RlrParams(global_volume=1.0))
    ref_q, ref_l = free_field_ir(quiet), free_field_ir(loud)
    assert reference_amplitude(ref_l) / reference_amplitude(ref_q) == pytest.approx(4.0, rel=1e-3)
    assert reference_amplitude(ref_q) == pytest.approx(0.3 * 0.25, rel=0.01)
    e_q, e_l = band_energy(ref_q, FS), band_energy(ref_l, FS)
    for r in (2.0, 4.0):
        np.testing.assert_allclose(octave_gains_db(free_field_ir(loud, r), FS, e_l),
                                   octave_gains_db(free_field_ir(quiet, r), FS, e_q), atol=1e-6)
    # the other engine's reference: ~1 / r in amplitude (pyroomacoustics 0.11 has no 1 / (4 pi))
    assert reference_amplitude(free_field_ir(PyroomacousticsBackend(PyroomacousticsParams(air_absorption=False)))) \
        == pytest.approx(1.0, abs=0.03)


# ----------------------------------------------------------------------------- reverberant rooms
#: room dims (m), source, 4 listeners from near (2.5 m) to far (7.2 m)
_ROOMS = {
    "6x5x3": ((6.0, 5.0, 3.0), (1.5, 2.0, 1.2), ((4.3, 3.1, 1.6), (3.0, 2.5, 1.2), (5.0, 4.0, 1.5), (1.0, 4.2, 2.0))),
    "10x8x6": ((10.0, 8.0, 6.0), (2.5, 3.0, 1.5), ((7.5, 5.5, 1.6), (5.0, 4.0, 3.0), (4.5, 1.5, 1.0), (8.5, 7.0, 2.0))),
}
_ALPHAS = (0.2, 0.4)
#: engine calls per room (RLR ~1.1 s per call of 4 listeners at 2,000 rays; pyroomacoustics ~0.1 s)
_CALLS = {"rlr": 4, "pyroomacoustics": 6}

#: Systematic allowances re the Eyring diffuse field, dB (measured: module docstring).  The diffuse theory
#: ignores where the listener is: a box's steady-state field is 1.5-2.3 dB above it near the source (strong early
#: reflections) and up to 1.5 dB below it far away, in every room measured; RLR adds a reverberant excess
#: (its T20 is ~9 % above Eyring at 1 kHz, test_physics: +0.4 dB); pyroomacoustics' ray tracer falls short at
#: high absorption (-1.5..-1.7 dB at 0.4).  Keys: mean of the 4 positions over 500-4000 Hz; mean of the positions
#: per band (63-250 Hz, 500-8000 Hz); one position over 500-4000 Hz; one position and band (63-250, 500-8000).
_ALLOW = {
    "rlr": {"spatial": {0.2: 1.25, 0.4: 1.25}, "spatial_band": (2.0, 1.75), "position": 2.5, "band": (5.5, 3.5)},
    "pyroomacoustics": {"spatial": {0.2: 0.75, 0.4: 2.25}, "spatial_band": (3.75, 2.5), "position": 3.75,
                        "band": (6.5, 4.5)},
}


def _surface(dims):
    lx, ly, h = dims
    return 2 * (lx * ly + lx * h + ly * h)


@cache
def _room_gains(name: str, room: str, alpha: float):
    """(K, L, B) gains of K calls at the room's L listeners, and the (L,) Eyring gains, dB."""
    dims, src, lis = _ROOMS[room]
    backend = _backends()[name]
    mesh = shoebox(*dims)
    table = MaterialTable.uniform(np.unique(mesh.material_id), absorption=alpha, scattering=0.5)
    ref = band_energy(free_field_ir(backend), backend.sample_rate)
    irs = backend.simulate(mesh, table, np.array(src), np.array(lis), calls=_CALLS[name])
    gains = np.array([[octave_gains_db(ir, backend.sample_rate, ref) for ir in call] for call in irs])
    r = np.linalg.norm(np.array(lis) - np.array(src), axis=1)
    return gains, diffuse_field_gain_db(r, _surface(dims), alpha)


@pytest.mark.parametrize("alpha", _ALPHAS)
@pytest.mark.parametrize("room", list(_ROOMS))
@pytest.mark.parametrize("name", ["rlr", "pyroomacoustics"])
def test_reverberant_gain_matches_eyring_diffuse_field(name, room, alpha):
    gains, eyring = _room_gains(name, room, alpha)
    excess = gains - eyring[None, :, None]  # (K, L, B), dB
    allow = _ALLOW[name]
    what = f"{name} {room} alpha {alpha}: gain - Eyring (dB)"
    assert_consistent(*mean_se(excess[:, :, SPEECH].mean(axis=(1, 2))), allow["spatial"][alpha],
                      f"{what}, mean of positions and 500-4000 Hz")
    spatial = excess.mean(axis=1)  # (K, B)
    for sel, a in zip((LOW, MID), allow["spatial_band"]):
        assert_consistent(*mean_se(spatial[:, sel]), a, f"{what}, mean of positions, bands {BANDS[sel]}")
    assert_consistent(*mean_se(excess[:, :, SPEECH].mean(axis=2)), allow["position"],
                      f"{what}, per position, mean of 500-4000 Hz")
    for sel, a in zip((LOW, MID), allow["band"]):
        assert_consistent(*mean_se(excess[:, :, sel]), a, f"{what}, per position and band {BANDS[sel]}")


@pytest.mark.parametrize("room", list(_ROOMS))
@pytest.mark.parametrize("name", ["rlr", "pyroomacoustics"])
def test_more_absorption_lowers_every_band(name, room):
    """Absorption 0.2 -> 0.4 lowers every band at every position: Eyring says by 2.6-3.4 dB; the data show more
    than 1 dB in every band (RLR) or in every band of 500-8000 Hz and the mean of 63-250 Hz (pyroomacoustics:
    one call's 63-250 Hz energy of its short IRs swings by up to +-5 dB, and its calls are not paired across
    materials), at 3 standard errors of the calls' differences."""
    (g2, e2), (g4, e4) = _room_gains(name, room, 0.2), _room_gains(name, room, 0.4)
    assert np.all(e2 - e4 > 2.5)
    drop = g2 - g4  # (K, L, B), call k of each: RLR's ray draws are shared, so its differences are tight
    what = f"{name} {room}: gain drop 0.2 -> 0.4 (dB)"
    assert_exceeds(*mean_se(drop[:, :, MID]), 1.0, f"{what}, 500-8000 Hz")
    if name == "rlr":
        assert_exceeds(*mean_se(drop[:, :, LOW]), 1.0, f"{what}, 63-250 Hz")
    else:
        assert_exceeds(*mean_se(drop[:, :, LOW].mean(axis=2)), 1.0, f"{what}, mean of 63-250 Hz")


def test_diffuse_field_closed_form():
    """``10 log10(1 / r^2 + 16 pi / A)``: the direct + diffuse level re the free field's ``1 / (4 pi)``; Sabine's
    area ``S alpha`` is smaller than Eyring's ``-S ln(1 - alpha)``, so its gain is higher; near the source the
    direct sound dominates."""
    s = _surface((6.0, 5.0, 3.0))
    r = np.array([0.5, 1.0, 2.0, 4.0, 8.0])
    for alpha in (0.05, 0.2, 0.4, 0.8):
        eyring = diffuse_field_gain_db(r, s, alpha)
        sabine = diffuse_field_gain_db(r, s, alpha, "sabine")
        assert np.all(sabine > eyring)
        a_ey = -s * math.log(1 - alpha)
        np.testing.assert_allclose(10 ** (eyring / 10), (1 / (4 * np.pi * r**2) + 4 / a_ey) * 4 * np.pi, rtol=1e-12)
        assert np.all(np.diff(eyring) < 0)
        assert eyring[-1] > 10 * np.log10(16 * np.pi / a_ey)
    assert diffuse_field_gain_db(0.01, s, 0.2) == pytest.approx(40.0, abs=0.01)
    with pytest.raises(ValueError, match="alpha"):
        diffuse_field_gain_db(r, s, 1.0)
    with pytest.raises(ValueError, match="formula"):
        diffuse_field_gain_db(r, s, 0.2, "hopkins")
