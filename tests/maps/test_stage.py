"""The maps stage on a tiny box project: its files, the loaders, model maps, pictures and bad input."""

from __future__ import annotations

import json

import numpy as np
import pyarrow as pa
import pytest

from anavi import stages
from anavi.config import ModelSpec
from anavi.io import read_table, write_table
from anavi.maps import (
    LevelMap,
    MapError,
    error_png,
    heuristic_map,
    load_cells,
    load_grid,
    load_maps,
    map_png,
    model_map,
)
from anavi.models.baselines import heuristic_db
from anavi.models.checkpoint import build_model
from anavi.models.predict import predict_one
from anavi.schemas import SCENES
from tests.support.params import maps_params


def test_stage_writes_maps_of_test_scenes_only(maps_dir, project):
    index = json.loads((maps_dir / "maps.json").read_text())
    assert [s["scene_id"] for s in index["scenes"]] == ["rooms_test"]  # box_train is a train scene
    kinds = [m["kind"] for m in index["maps"]]
    assert kinds == ["fixed_listener", "fixed_listener", "fixed_robot"]
    for m in index["maps"]:
        assert (maps_dir / m["file"]).is_file()
        assert m["map_id"] == f"rooms_test-{m['kind']}-{kinds[:index['maps'].index(m)].count(m['kind'])}"
    for name in ("maps.png", "pictures/rooms_test.png"):
        assert (maps_dir / name).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    summary = json.loads((maps_dir / "summary.json").read_text())
    scene = summary["scenes"]["rooms_test"]
    assert scene["n_cells"] == index["scenes"][0]["n_cells"] <= 14 and scene["n_maps"] == 3
    # the summary's bookkeeping only: 2 single-call pairs at 300 rays cannot test reciprocity (a label
    # behind a doorway spreads by up to 6 dB sd per call); test_simulate.py tests it at 3 standard errors
    assert summary["reciprocity"]["n_pairs"] == 2 and 0.0 <= summary["reciprocity"]["mean_abs_diff_db"] < 20.0


def test_map_rasters_have_the_navigability_grid_shape(maps_dir, project):
    grid = load_grid(project / "poses", "rooms_test")
    maps = load_maps(maps_dir)
    assert len(maps) == 3 and {m.source for m in maps} == {"simulator"}
    for m in maps:
        assert m.raster(grid).shape == grid.shape
        stored = LevelMap.load_raster(maps_dir / "levels" / f"{m.map_id}.npz")
        assert stored.shape == grid.shape and stored.dtype == np.float32
        np.testing.assert_array_equal(stored, m.raster(grid))
        assert np.isfinite(m.max_db).all()
    assert [m.kind for m in load_maps(maps_dir, kind="fixed_robot")] == ["fixed_robot"]
    assert load_maps(maps_dir, scene_id="box_train") == []


def test_load_cells_gives_the_maps_cells_with_panoramas(maps_dir):
    cells = load_cells(maps_dir, "rooms_test")
    maps = load_maps(maps_dir)
    np.testing.assert_array_equal(cells.cells_ij, maps[0].cells_ij)
    pano = cells.panorama(0)
    assert pano.rgb.shape == (16, 64, 3) and pano.depth_m.shape == (16, 64)
    np.testing.assert_allclose(pano.camera_xyz, [*cells.cells_xy[0], cells.floor_z[0] + 1.5])
    assert len(list(cells.iter_panoramas([0, 1]))) == 2
    for m in maps:  # every anchor is a coarse cell with a panorama
        cells.index_of(*m.anchor_ij)
    with pytest.raises(MapError, match="no cells of scene 'box_train'"):
        load_cells(maps_dir, "box_train")


def test_model_map_of_the_heuristic_equals_heuristic_db(maps_dir):
    spec = ModelSpec(name="heuristic")
    for lm in load_maps(maps_dir):
        out = model_map(build_model(spec), spec, None, lm)
        want = np.clip(heuristic_db(lm.distance_m), 0.0, 128.0)
        np.testing.assert_allclose(out.max_db, want, atol=1e-4)
        np.testing.assert_allclose(heuristic_map(lm).max_db, want)
        assert out.source == "heuristic" and out.kind == lm.kind
        np.testing.assert_array_equal(out.cells_ij, lm.cells_ij)


@pytest.mark.parametrize("name", ["pano", "ego", "pano_rgbd", "look_rgbd", "look_rgb"])
def test_model_map_equals_predict_one_cell_by_cell(maps_dir, name):
    import torch

    torch.manual_seed(0)
    spec = ModelSpec(name=name, image_height=16, image_width=64, frozen=name.startswith("look"))
    model = build_model(spec).eval()
    cells = load_cells(maps_dir, "rooms_test")
    for lm in load_maps(maps_dir):
        out = model_map(model, spec, maps_dir, lm, batch_size=5)
        direction, distance = lm.polar()
        for k in range(0, len(lm), 4):
            at = cells.index_of(*(lm.cells_ij[k] if lm.kind == "fixed_listener" else lm.anchor_ij))
            pano = cells.panorama(at)
            want = predict_one((model, spec), pano.rgb, direction[k], distance[k], depth_m=pano.depth_m)
            assert out.max_db[k] == pytest.approx(want, abs=1e-3)
    with pytest.raises(MapError, match="needs the panoramas"):
        model_map(model, spec, None, lm)


def test_map_pictures(maps_dir, project):
    grid = load_grid(project / "poses", "rooms_test")
    truth = load_maps(maps_dir, kind="fixed_robot")[0]
    model = heuristic_map(truth)
    png = map_png(grid, [truth, model], ["simulator", "heuristic"], reference=truth, mark_db=80.0)
    assert png[:8] == b"\x89PNG\r\n\x1a\n"
    assert error_png(grid, [model], truth)[:8] == b"\x89PNG\r\n\x1a\n"
    other = LevelMap("elsewhere", "fixed_robot", truth.anchor_xyz, truth.cells_ij, truth.cells_xyz, truth.max_db, "x")
    with pytest.raises(MapError, match="several scenes"):
        map_png(grid, [truth, other])
    with pytest.raises(MapError, match="2 titles for 1 maps"):
        map_png(grid, [truth], ["a", "b"])


def test_given_anchors_are_used(project):
    params = maps_params(anchors=[{"scene_id": "rooms_test", "kind": "fixed_robot", "x": 6.0, "y": 3.0}])
    (scene,) = stages.plan_maps(params, project / "scenes", project / "poses")
    grid = load_grid(project / "poses", "rooms_test")
    robots = [scene.cells_ij[k] for kind, k in scene.anchors if kind == "fixed_robot"]
    assert robots == [tuple(int(v) for v in grid.world_to_cell(6.0, 3.0))]
    assert sum(kind == "fixed_listener" for kind, _ in scene.anchors) == 2  # still drawn


def test_bad_input_is_a_clear_error(project, tmp_path):
    scenes, poses = project / "scenes", project / "poses"
    with pytest.raises(ValueError, match=r"maps\.scenes: scene 'box_train' is in split 'train'"):
        stages.plan_maps(maps_params(scenes=["box_train"]), scenes, poses)
    with pytest.raises(ValueError, match=r"maps\.scenes: unknown scene 'nowhere'"):
        stages.plan_maps(maps_params(scenes=["nowhere"]), scenes, poses)
    outside = maps_params(anchors=[{"scene_id": "rooms_test", "kind": "fixed_listener", "x": 50.0, "y": 1.0}])
    with pytest.raises(ValueError, match=r"maps\.anchors\[0\] \(rooms_test, fixed_listener\): .* outside the map"):
        stages.plan_maps(outside, scenes, poses)
    other = maps_params(anchors=[{"scene_id": "box_train", "kind": "fixed_robot", "x": 1.0, "y": 1.0}])
    with pytest.raises(ValueError, match=r"maps\.anchors\[0\]: scene 'box_train' is not among the maps' scenes"):
        stages.plan_maps(other, scenes, poses)
    only_train = tmp_path / "scenes"
    only_train.mkdir()
    table = read_table(scenes / "scenes.parquet", SCENES)
    rows = [r for r in table.to_pylist() if r["split"] == "train"]
    write_table(pa.Table.from_pylist(rows, schema=SCENES), only_train / "scenes.parquet", SCENES)
    with pytest.raises(ValueError, match="no test scene"):
        stages.plan_maps(maps_params(), only_train, poses)


def test_simulate_level_map_for_any_anchor(project):
    params = maps_params()
    cells = np.array([[20, 20], [20, 40], [20, 60]])
    lm = stages.simulate_level_map(params, project / "scenes", project / "poses", "rooms_test", "fixed_listener",
                                   (2.0, 2.0), cells_ij=cells)
    assert lm.kind == "fixed_listener" and lm.source == "simulator" and len(lm) == 3
    np.testing.assert_allclose(lm.anchor_xyz, [2.05, 2.05, 1.5])  # the cell centre at listener height
    assert np.isfinite(lm.max_db).all()
    with pytest.raises(MapError, match="outside the map"):
        stages.simulate_level_map(params, project / "scenes", project / "poses", "rooms_test", "fixed_robot",
                                  (-5.0, 2.0))
