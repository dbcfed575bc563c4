"""Closed-form acoustics checks of the simulator backends on small box scenes.

Scenes are built from solid boxes (floor slab, ceiling slab, wall slabs, optionally an interior wall
with a doorway): outward box normals face the air, as anavi's SceneMesh wants.  The builders
(``solid_box``, ``boxes_mesh``, ``shoebox``, ``two_rooms``, ``three_rooms``) live in
:mod:`anavi.scenes.boxes`, shared with ``test_backends.py`` and the benchmarks.

Measured on the 2-core machine (rlr-audio-propagation 0.0.1, pyroomacoustics 0.10.1), the values
the assertions are sized by: inverse-square slope 6.10/6.16 dB per doubling (rlr, direct only) and
6.09/5.98 (pra, max_order 0); T20 vs Eyring in the 6 x 5 x 3 m room, absorption 0.2/0.4: rlr
broadband -5.5/-0.6 %, rlr 1 kHz +9.1/+0.1 %, pra 1 kHz -2.1/+4.5 % (Sabine gives 12-22 % longer times);
behind a closed wall 33 dB quieter than at the same distance in the room (83.3 vs 50.0 dB), 78.6 dB
with a doorway; reciprocity |diff| 0.57-0.74 dB with 8-call means at 1000 rays.
"""

from __future__ import annotations

import numpy as np
import pytest
from pydantic import ValidationError
from scipy import signal

from anavi.acoustics.backends import AcousticInputError, make_backend
from anavi.acoustics.backends.pra import PyroomacousticsBackend
from anavi.acoustics.backends.rlr import RlrBackend
from anavi.acoustics.material_assignment import MaterialTable
from anavi.config import PyroomacousticsParams, RirParams, RlrParams
from anavi.scenes.boxes import boxes_mesh, shell_boxes, shoebox, two_rooms

try:
    from anavi.acoustics.labels import max_db
except ImportError:  # pragma: no cover - labels.py is written by another helper
    def max_db(ir, params=None):
        power = np.max(np.abs(np.fft.fft(np.asarray(ir, np.float64))) ** 2) / (1.225 * 343.0)
        return float(10 * np.log10(np.clip(power, 1e-12, 10**0.8)) + 120)


def sabine(volume, area, a):
    return 0.161 * volume / (area * a)


def eyring(volume, area, a):
    return 0.161 * volume / (-area * np.log(1 - a))


def schroeder_t20(ir, fs, band_hz=None):
    """T20 (s) from Schroeder backward integration, -5..-25 dB, optionally in one octave band."""
    x = np.asarray(ir, np.float64)
    if band_hz is not None:
        sos = signal.butter(3, [band_hz / np.sqrt(2), band_hz * np.sqrt(2)], "bandpass", fs=fs, output="sos")
        x = signal.sosfiltfilt(sos, x)
    edc = np.cumsum((x**2)[::-1])[::-1]
    edc_db = 10 * np.log10(edc / edc[0] + 1e-300)
    i, j = np.flatnonzero(edc_db <= -5)[0], np.flatnonzero(edc_db <= -25)[0]
    slope = np.polyfit(np.arange(i, j) / fs, edc_db[i:j], 1)[0]
    return -60.0 / slope


def mean_label(irs, k=0):
    """Mean label (dB) over the calls of listener ``k``."""
    return float(np.mean([max_db(call[k]) for call in irs]))


def rlr(**kw) -> RlrBackend:
    return RlrBackend(RlrParams(**kw))


# ----------------------------------------------------------------------------- inverse square
def _slopes(labels):
    return -np.diff(labels)


def test_inverse_square_rlr_direct_only():
    mesh = shoebox(14, 10, 6)
    table = MaterialTable.uniform(np.unique(mesh.material_id), absorption=1.0)
    src = np.array([3.0, 5.0, 3.0])
    lis = src + np.array([[1.0, 0, 0], [2.0, 0, 0], [4.0, 0, 0]])
    irs = rlr(indirect=False, diffraction=False, indirect_ray_count=1000).simulate(mesh, table, src, lis)
    labels = [max_db(ir) for ir in irs[0]]
    np.testing.assert_allclose(_slopes(labels), 6.02, atol=0.5)


def test_inverse_square_pyroomacoustics_direct_only():
    mesh = shoebox(14, 10, 6)
    table = MaterialTable.for_mesh(mesh)
    src = np.array([3.0, 5.0, 3.0])
    lis = src + np.array([[1.0, 0, 0], [2.0, 0, 0], [4.0, 0, 0]])
    backend = PyroomacousticsBackend(PyroomacousticsParams(max_order=0, ray_tracing=False, air_absorption=False))
    labels = [max_db(ir) for ir in backend.simulate(mesh, table, src, lis)[0]]
    np.testing.assert_allclose(_slopes(labels), 6.02, atol=0.5)


# ----------------------------------------------------------------------------- reverberation
_ROOM = (6.0, 5.0, 3.0)
_VOLUME = 90.0
_AREA = 2 * (6 * 5 + 6 * 3 + 5 * 3)


@pytest.mark.parametrize("absorption", [0.2, 0.4])
def test_rt60_rlr_matches_eyring(absorption):
    mesh = shoebox(*_ROOM)
    table = MaterialTable.uniform(np.unique(mesh.material_id), absorption=absorption, scattering=0.5)
    backend = rlr(indirect_ray_count=2000)
    ir = backend.simulate(mesh, table, [1.5, 2.0, 1.2], [[4.3, 3.1, 1.6]])[0][0]
    expected = eyring(_VOLUME, _AREA, absorption)
    assert sabine(_VOLUME, _AREA, absorption) > expected
    for band in (None, 1000.0):  # broadband and the 1 kHz octave
        t20 = schroeder_t20(ir, backend.sample_rate, band)
        assert abs(t20 / expected - 1) < 0.15, (band, t20, expected)


@pytest.mark.parametrize("absorption", [0.2, 0.4])
def test_rt60_pyroomacoustics_matches_eyring(absorption):
    mesh = shoebox(*_ROOM)
    table = MaterialTable.uniform(np.unique(mesh.material_id), absorption=absorption, scattering=0.5)
    backend = PyroomacousticsBackend(PyroomacousticsParams(n_rays=3000, air_absorption=False))
    ir = backend.simulate(mesh, table, [1.5, 2.0, 1.2], [[4.3, 3.1, 1.6]])[0][0]
    t20 = schroeder_t20(ir, backend.sample_rate, 1000.0)
    assert abs(t20 / eyring(_VOLUME, _AREA, absorption) - 1) < 0.15, t20


def test_more_absorption_decays_faster_and_is_quieter():
    mesh = shoebox(*_ROOM)
    ids = np.unique(mesh.material_id)
    backend = rlr(indirect_ray_count=1000)
    out = {}
    for a in (0.05, 0.6):
        ir = backend.simulate(mesh, MaterialTable.uniform(ids, a), [1.5, 2.0, 1.2], [[4.3, 3.1, 1.6]])[0][0]
        out[a] = (max_db(ir), schroeder_t20(ir, backend.sample_rate))
    assert out[0.6][0] < out[0.05][0] - 3.0
    assert out[0.6][1] < 0.5 * out[0.05][1]


# ----------------------------------------------------------------------------- walls
def test_listener_behind_wall_is_quieter_rlr():
    src, same, behind = [4.5, 3.0, 1.2], [1.5, 3.0, 1.5], [7.5, 3.0, 1.5]  # both 3 m away
    backend = rlr(indirect_ray_count=1000)
    closed = two_rooms()
    irs = backend.simulate(closed, MaterialTable.for_mesh(closed), src, [same, behind], calls=2)
    same_db, behind_db = mean_label(irs, 0), mean_label(irs, 1)
    assert behind_db < same_db - 15.0
    door = two_rooms(door=(2.5, 3.5))
    irs = backend.simulate(door, MaterialTable.for_mesh(door), src, [behind], calls=2)
    assert behind_db + 10.0 < mean_label(irs, 0) < same_db  # a doorway lets sound through


def test_pyroomacoustics_blocks_sound_behind_closed_wall():
    src, same, behind = [4.5, 3.0, 1.2], [1.5, 3.0, 1.5], [7.5, 3.0, 1.5]
    mesh = two_rooms()
    backend = PyroomacousticsBackend(PyroomacousticsParams(max_order=1, n_rays=1000))
    irs = backend.simulate(mesh, MaterialTable.for_mesh(mesh), src, [same, behind])
    energy = [float(np.sum(ir.astype(np.float64) ** 2)) for ir in irs[0]]
    assert energy[1] < 1e-3 * energy[0]  # no transmission: silence (an all-zero IR) behind a sealed wall


# ----------------------------------------------------------------------------- reciprocity, determinism
_PAIRS = [([1.2, 1.0, 0.3], [4.5, 3.8, 1.5]), ([3.0, 2.5, 1.0], [5.2, 1.1, 1.6]), ([0.8, 4.0, 0.5], [2.4, 1.2, 1.2])]


def test_reciprocity_within_1_db():
    # 8-call means at 1000 rays: measured |diff| 0.29-0.74 dB over 8 pairs (4-call means: up to 1.5 dB)
    mesh = shoebox(*_ROOM)
    table = MaterialTable.for_mesh(mesh)
    backend = rlr(indirect_ray_count=1000)
    diffs = []
    for a, b in _PAIRS:
        forward = mean_label(backend.simulate(mesh, table, a, [b], calls=8))
        backward = mean_label(backend.simulate(mesh, table, b, [a], calls=8))
        diffs.append(forward - backward)
    assert np.all(np.abs(diffs) < 1.0), diffs


def test_single_thread_is_bit_identical_and_calls_differ():
    mesh = shoebox(*_ROOM)
    table = MaterialTable.for_mesh(mesh)
    args = (mesh, table, [1.5, 2.0, 1.2], [[4.3, 3.1, 1.6], [2.0, 4.0, 1.5]])
    first = rlr(indirect_ray_count=500, thread_count=1).simulate(*args, calls=2)
    again = rlr(indirect_ray_count=500, thread_count=1).simulate(*args, calls=2)
    for c in range(2):
        for k in range(2):
            np.testing.assert_array_equal(first[c][k], again[c][k])
    n = min(len(first[0][0]), len(first[1][0]))
    assert not np.array_equal(first[0][0][:n], first[1][0][:n])  # successive calls are new realisations


def test_pyroomacoustics_is_reproducible():
    mesh = shoebox(*_ROOM)
    table = MaterialTable.for_mesh(mesh)
    args = (mesh, table, [1.5, 2.0, 1.2], [[4.3, 3.1, 1.6]])
    backend = PyroomacousticsBackend(PyroomacousticsParams(n_rays=500, max_order=1))
    first, again = backend.simulate(*args, calls=2), PyroomacousticsBackend(backend.params).simulate(*args, calls=2)
    np.testing.assert_array_equal(first[0][0], again[0][0])
    np.testing.assert_array_equal(first[1][0], again[1][0])
    n = min(len(first[0][0]), len(first[1][0]))
    assert not np.array_equal(first[0][0][:n], first[1][0][:n])


# ----------------------------------------------------------------------------- bad input
def test_coefficient_outside_unit_interval_is_rejected():
    with pytest.raises(AcousticInputError, match=r"absorption.*1\.2 outside \[0, 1\]"):
        MaterialTable.uniform([0, 5], absorption=1.2)
    with pytest.raises(AcousticInputError, match="scattering"):
        MaterialTable.uniform([0], absorption=0.5, scattering=-0.1)


def test_invalid_engine_settings_are_rejected():
    with pytest.raises(ValidationError, match="indirect_ray_count"):
        RlrParams(indirect_ray_count=-5)
    with pytest.raises(ValidationError, match="frequency_bands"):
        RlrParams(frequency_bands=0)
    with pytest.raises(AcousticInputError, match=r"rir\.rlr\.frequency_bands"):
        make_backend(RirParams(rlr=RlrParams(frequency_bands=6)))
    with pytest.raises(AcousticInputError, match="direct and indirect"):
        RlrBackend(RlrParams(direct=False, indirect=False))
    with pytest.raises(ValidationError, match="n_rays"):
        PyroomacousticsParams(n_rays=0)


@pytest.mark.parametrize("backend", [RlrBackend(RlrParams(indirect_ray_count=100)),
                                     PyroomacousticsBackend(PyroomacousticsParams(n_rays=100))],
                         ids=["rlr", "pyroomacoustics"])
def test_bad_positions_are_rejected(backend):
    mesh = boxes_mesh(shell_boxes(0, 0, 6, 5, 3) + [((2.0, 2.0, 0.0), (3.0, 3.0, 0.8), "table", "thick_wood")])
    table = MaterialTable.for_mesh(mesh)
    src = [1.0, 1.0, 1.0]
    with pytest.raises(AcousticInputError, match=r"listeners_xyz\[1\].*outside the mesh bounds"):
        backend.simulate(mesh, table, src, [[4.0, 4.0, 1.5], [4.0, 4.0, 9.0]])
    with pytest.raises(AcousticInputError, match=r"listeners_xyz\[0\].*inside a solid"):
        backend.simulate(mesh, table, src, [[2.5, 2.5, 0.4]])  # inside the table
    with pytest.raises(AcousticInputError, match=r"source_xyz.*inside a solid"):
        backend.simulate(mesh, table, [-0.1, 2.0, 1.0], [[4.0, 4.0, 1.5]])  # inside a wall slab
