"""Simulator maps: the robot's cell is the loudest, one reciprocal context agrees with forward pairs, and
the values are the labels stage's ``max_db`` (tiny RLR settings: 300 rays, 0.3 s IRs).

Claims on engine output are stated at 3 standard errors of several calls (``tests/engine_noise.py``)."""

from __future__ import annotations

import numpy as np
import pytest

from anavi.acoustics.backends import make_backend
from anavi.acoustics.ir_codec import decode_ir, encode_ir
from anavi.acoustics.labels import max_db
from anavi.acoustics.material_assignment import MaterialTable, assign_materials
from anavi.config import LabelsParams, MaterialRandomisation, PosesParams, RirParams, RlrParams
from anavi.maps import MapError, cell_points, coarse_cells, map_rir_params, simulate_map, simulate_pairs
from anavi.maps.simulate import ir_label_db
from anavi.scenes.analytic_boxes import shoebox
from anavi.scenes.navigability import compute_navigability
from tests.engine_noise import assert_consistent, assert_exceeds, diff_se, labels_per_call, mean_se

RIR = RirParams(rlr=RlrParams(indirect_ray_count=300, max_ir_length_s=0.3))


@pytest.fixture(scope="module")
def scene():
    mesh = shoebox(6.0, 4.0, 2.8)  # carpet, gypsum board, acoustic tiles
    grid = compute_navigability(mesh, None, PosesParams(), "shoebox")
    mesh, materials = assign_materials(mesh, MaterialRandomisation(), 0)
    cells, _ = coarse_cells(grid, 1.0)
    return mesh, materials, grid, cells, make_backend(RIR)


@pytest.mark.parametrize("k", [0, 12, 20])
def test_fixed_robot_map_is_loudest_at_the_robot(k):
    """Near-anechoic box (absorption 0.99): the map follows the inverse-square law, loudest at the robot.

    (With real materials the paper's label is set by the reverberant field and barely changes with
    distance in one room, docs/acoustics-facts.md "What the label measures": there the robot's cell is only among the loudest.)"""
    mesh = shoebox(6.0, 4.0, 2.8)
    grid = compute_navigability(mesh, None, PosesParams(), "box")
    cells, _ = coarse_cells(grid, 1.0)
    materials = MaterialTable.uniform(mesh.material_id, absorption=0.99)
    robot = cell_points(grid, cells[k:k + 1], 0.3)[0]
    listeners = cell_points(grid, cells, 1.5)
    backend = make_backend(RIR)
    lm = simulate_map(backend, mesh, materials, "box", "fixed_robot", robot, cells, listeners,
                      anchor_ij=tuple(cells[k]))
    assert lm.source == "simulator" and len(lm) == len(cells) and np.isfinite(lm.max_db).all()
    per_call = labels_per_call(backend.simulate(mesh, materials, robot, listeners, calls=6), ir_label_db)  # (6, cells)
    np.testing.assert_allclose(lm.max_db, per_call[0], atol=1e-9)  # a fresh context's first call is the map
    assert int(np.argmax(per_call.mean(axis=0))) == k
    runner_up = int(np.argmax(np.where(np.arange(len(cells)) == k, -np.inf, per_call.mean(axis=0))))
    # measured 1.6-1.8 dB louder than the next loudest cell, one call's label spreading by ~0.6-0.9 dB
    assert_exceeds(*diff_se(per_call[:, k], per_call[:, runner_up]), 0.0, "robot's cell - the next loudest (dB)")
    free_field = -20.0 * np.log10(np.linalg.norm(listeners - robot, axis=1))  # dB re 1 m
    slopes = np.array([np.polyfit(free_field, call, 1)[0] for call in per_call])
    assert_consistent(mean_se(slopes)[0] - 0.9, mean_se(slopes)[1], 0.3, "slope vs free field - 0.9")


def test_one_reciprocal_context_agrees_with_forward_pairs(scene):
    """One context with the source at the listener and receivers at 8 robot cells gives the forward
    pairs' labels: per cell within the engine's asymmetry (up to 2 dB, tests/acoustics/test_physics.py),
    0.5 dB on average over cells (measured on AMD EPYC at 500 rays: mean -0.08 +- 0.16 dB, cells -0.62
    to +0.69 dB), each at 3 standard errors of 6-call means."""
    mesh, materials, grid, cells, _ = scene
    backend = make_backend(map_rir_params(RIR, 500))
    listener = cell_points(grid, cells[:1], 1.5)[0]
    pick = np.arange(1, len(cells), max(1, len(cells) // 8))[:8]
    robots = cell_points(grid, cells[pick], 0.3)
    lm = simulate_map(backend, mesh, materials, "shoebox", "fixed_listener", listener, cells[pick], robots, calls=6)
    reciprocal = labels_per_call(backend.simulate(mesh, materials, listener, robots, calls=6), ir_label_db)  # (6, 8)
    np.testing.assert_allclose(lm.max_db, reciprocal.mean(axis=0), atol=1e-9)
    forward = np.stack([labels_per_call(backend.simulate(mesh, materials, r, listener[None], calls=6), ir_label_db)[:, 0]
                        for r in robots], axis=1)
    np.testing.assert_allclose(simulate_pairs(backend, mesh, materials, robots, np.tile(listener, (len(pick), 1)),
                                              calls=6), forward.mean(axis=0), atol=1e-9)
    d, se = diff_se(reciprocal, forward)
    assert_consistent(d, se, 2.0, "reciprocal - forward label (dB) per cell")
    assert_consistent(d.mean(), np.sqrt(np.sum(se**2)) / len(se), 0.5, "reciprocal - forward (dB), mean over cells")


def test_values_are_the_labels_stage_max_db(scene):
    mesh, materials, grid, cells, backend = scene
    src = cell_points(grid, cells[:1], 0.3)[0]
    lis = cell_points(grid, cells[:4], 1.5)
    labels = LabelsParams()
    lm = simulate_map(backend, mesh, materials, "shoebox", "fixed_robot", src, cells[:4], lis, labels=labels,
                      trim_floor_db=-90.0)
    irs = backend.simulate(mesh, materials, src, lis)[0]  # a fresh context reproduces the IRs bit for bit
    want = [max_db(decode_ir(*encode_ir(ir, -90.0), len(ir)), labels) for ir in irs]
    np.testing.assert_allclose(lm.max_db, want, atol=1e-9)
    assert lm.meta["n_receivers"] == 4 and lm.meta["engine"] == "rlr"


def test_map_rir_params_changes_only_the_ray_count():
    rir = RirParams()
    out = map_rir_params(rir, 1000)
    assert out.rlr.indirect_ray_count == 1000
    assert out.model_copy(update={"rlr": rir.rlr}) == rir
    assert map_rir_params(rir, None) is rir


def test_bad_kind_is_a_clear_error(scene):
    mesh, materials, _, cells, backend = scene
    with pytest.raises(MapError, match="kind must be one of"):
        simulate_map(backend, mesh, materials, "shoebox", "fixed_sofa", np.zeros(3), cells, np.zeros((len(cells), 3)))
