"""Closed-form acoustics checks of the simulator backends on small box scenes.

Scenes are built from solid boxes (floor slab, ceiling slab, wall slabs, optionally an interior wall
with a doorway): outward box normals face the air, as anavi's SceneMesh wants.  The builders
(``solid_box``, ``boxes_mesh``, ``shoebox``, ``two_rooms``, ``three_rooms``) live in
:mod:`anavi.scenes.analytic_boxes`, shared with ``test_backends.py`` and the benchmarks.

Tests on RLR's stochastic output take K engine calls and state their claim at 3 standard errors of
the calls' spread (``tests/engine_noise.py``); an allowance is the engine's systematic error, named
where it is used.  Measured (rlr-audio-propagation 0.0.1; Intel Xeon and AMD EPYC, 2 cores):
inverse-square slope 6.10/6.16 dB per doubling (rlr direct only: deterministic, every call equal) and
6.09/5.98 (pra, max_order 0); T20 vs Eyring in the 6 x 5 x 3 m room, absorption 0.2/0.4, 2,000 rays:
rlr broadband -5.4 +- 0.2 % / +0.5 +- 0.5 %, rlr 1 kHz +8.8 +- 1.0 % / +7.3 +- 1.4 % (6 calls),
pra 1 kHz -2.1/+4.5 % (Sabine gives 12-22 % longer times); behind a closed wall 33 dB quieter than at
the same distance in the room (83.8 vs 50.9 dB, 4 calls; behind the wall one call's label spreads by
6 dB), 78.4 dB with a doorway; reciprocity forward - backward -1.55 +- 0.32, +0.12 +- 0.24,
-0.73 +- 0.30 dB (16 calls at 1,000 rays; the first pair -1.75 +- 0.26 dB at 5,000 rays: a real
asymmetry of the engine for a source 0.3 m above the floor near a corner, not noise).
"""

from __future__ import annotations

import numpy as np
import pytest
from pydantic import ValidationError

from anavi.acoustics.backends import AcousticInputError, make_backend
from anavi.acoustics.backends.pra import PyroomacousticsBackend
from anavi.acoustics.backends.rlr import RlrBackend
from anavi.acoustics.labels import max_db
from anavi.acoustics.material_assignment import MaterialTable
from anavi.config import PyroomacousticsParams, RirParams, RlrParams
from anavi.scenes.analytic_boxes import boxes_mesh, shell_boxes, shoebox, two_rooms
from tests.engine_noise import assert_consistent, assert_exceeds, diff_se, labels_per_call, mean_se
from tests.support.acoustics import eyring, sabine, schroeder_t20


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
    irs = rlr(indirect=False, diffraction=False, indirect_ray_count=1000).simulate(mesh, table, src, lis, calls=3)
    labels = labels_per_call(irs)
    np.testing.assert_allclose(labels, labels[:1].repeat(3, 0), atol=1e-6)  # direct sound only: no ray noise
    np.testing.assert_allclose(_slopes(labels[0]), 6.02, atol=0.5)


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
    """T20 of 4 calls within 12 % of Eyring (RLR's own error: up to +9 % at 1 kHz) at 3 standard errors."""
    mesh = shoebox(*_ROOM)
    table = MaterialTable.uniform(np.unique(mesh.material_id), absorption=absorption, scattering=0.5)
    backend = rlr(indirect_ray_count=2000)
    irs = backend.simulate(mesh, table, [1.5, 2.0, 1.2], [[4.3, 3.1, 1.6]], calls=4)
    expected = eyring(_VOLUME, _AREA, absorption)
    assert sabine(_VOLUME, _AREA, absorption) > expected
    for band in (None, 1000.0):  # broadband and the 1 kHz octave
        rel = np.array([schroeder_t20(call[0], backend.sample_rate, band) / expected - 1 for call in irs])
        assert_consistent(*mean_se(rel), 0.12, f"T20/Eyring - 1, band {band}")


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
    labels, t20 = {}, {}
    for a in (0.05, 0.6):
        irs = backend.simulate(mesh, MaterialTable.uniform(ids, a), [1.5, 2.0, 1.2], [[4.3, 3.1, 1.6]], calls=4)
        labels[a] = labels_per_call(irs)[:, 0]
        t20[a] = np.array([schroeder_t20(call[0], backend.sample_rate) for call in irs])
    assert_exceeds(*diff_se(labels[0.05], labels[0.6]), 3.0, "label drop (dB) from absorption 0.05 to 0.6")
    assert_exceeds(*diff_se(0.5 * t20[0.05], t20[0.6]), 0.0, "half the T20 at 0.05 minus the T20 at 0.6 (s)")


# ----------------------------------------------------------------------------- walls
def test_listener_behind_wall_is_quieter_rlr():
    src, same, behind = [4.5, 3.0, 1.2], [1.5, 3.0, 1.5], [7.5, 3.0, 1.5]  # both 3 m away
    backend = rlr(indirect_ray_count=1000)
    closed = two_rooms()
    both = labels_per_call(backend.simulate(closed, MaterialTable.for_mesh(closed), src, [same, behind], calls=4))
    same_db, behind_db = both[:, 0], both[:, 1]
    assert_exceeds(*diff_se(same_db, behind_db), 15.0, "same room - behind a closed wall (dB)")
    door = two_rooms(door=(2.5, 3.5))
    door_db = labels_per_call(backend.simulate(door, MaterialTable.for_mesh(door), src, [behind], calls=4))[:, 0]
    assert_exceeds(*diff_se(door_db, behind_db), 10.0, "behind a doorway - behind a closed wall (dB)")
    assert_exceeds(*diff_se(same_db, door_db), 0.0, "same room - behind a doorway (dB)")


def test_pyroomacoustics_blocks_sound_behind_closed_wall():
    src, same, behind = [4.5, 3.0, 1.2], [1.5, 3.0, 1.5], [7.5, 3.0, 1.5]
    mesh = two_rooms()
    backend = PyroomacousticsBackend(PyroomacousticsParams(max_order=1, n_rays=1000))
    irs = backend.simulate(mesh, MaterialTable.for_mesh(mesh), src, [same, behind])
    energy = [float(np.sum(ir.astype(np.float64) ** 2)) for ir in irs[0]]
    assert energy[1] < 1e-3 * energy[0]  # no transmission: silence (an all-zero IR) behind a sealed wall


# ----------------------------------------------------------------------------- reciprocity, determinism
_PAIRS = [([1.2, 1.0, 0.3], [4.5, 3.8, 1.5]), ([3.0, 2.5, 1.0], [5.2, 1.1, 1.6]), ([0.8, 4.0, 0.5], [2.4, 1.2, 1.2])]


def test_reciprocity_within_engine_asymmetry():
    """Forward (robot -> listener) and backward labels agree within the engine's asymmetry: up to 2 dB
    for one pair (measured -1.55 +- 0.32 dB at 1,000 rays and -1.75 +- 0.26 at 5,000 for the first pair),
    1 dB on average over pairs; both at 3 standard errors of 16-call means."""
    mesh = shoebox(*_ROOM)
    table = MaterialTable.for_mesh(mesh)
    backend = rlr(indirect_ray_count=1000)
    diffs, ses = [], []
    for a, b in _PAIRS:
        forward = labels_per_call(backend.simulate(mesh, table, a, [b], calls=16))[:, 0]
        backward = labels_per_call(backend.simulate(mesh, table, b, [a], calls=16))[:, 0]
        d, se = diff_se(forward, backward)
        diffs.append(float(d))
        ses.append(float(se))
    assert_consistent(diffs, ses, 2.0, "forward - backward label (dB) per pair")
    assert_consistent(np.mean(diffs), np.sqrt(np.sum(np.square(ses))) / len(ses), 1.0,
                      "forward - backward label (dB), mean over pairs")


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
