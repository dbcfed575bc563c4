"""The views stage end to end: one panorama per robot position, agreeing with the poses."""

from __future__ import annotations

import json
import shutil

import numpy as np
import pyarrow as pa
import pytest

from anavi import stages
from anavi.config import load_params
from anavi.io import read_dataset, write_partition
from anavi.schemas import POSES, VIEWS
from anavi.vision import decode_panorama, ego_crop
from tests.support.projects import run_cli


def test_one_panorama_per_robot_position(pipeline):
    poses = read_dataset(pipeline / "data/poses/samples", POSES)
    views = read_dataset(pipeline / "data/views/samples", VIEWS)
    # a panorama at every robot position, and (labels.reciprocity) at every listener's place for the swapped sample
    want = set(poses.column("pose_id").to_pylist()) | {f"{s}-swap" for s in poses.column("sample_id").to_pylist()}
    assert load_params(pipeline / "params.yaml").labels.reciprocity
    assert sorted(views.column("pose_id").to_pylist()) == sorted(want)
    cfg = load_params(pipeline / "params.yaml").views
    row = next(r for r in views.to_pylist() if not r["pose_id"].endswith("-swap"))
    pano = decode_panorama(row)
    assert pano["rgb"].shape == (cfg.height_px, 4 * cfg.width_px, 3)
    depth = pano["depth_m"]
    assert np.isfinite(depth).mean() > 0.99 and np.nanmax(depth[np.isfinite(depth)]) < 60
    pair = poses.filter(pa.compute.equal(poses.column("pose_id"), row["pose_id"])).to_pylist()[0]
    assert row["camera_x"] == pytest.approx(pair["source_x"]) and row["camera_z"] == pytest.approx(pair["camera_z"])
    crop = ego_crop(pano["rgb"], pair["direction_deg"], cfg.width_px)
    assert crop.shape == (cfg.height_px, cfg.width_px, 3)
    summary = json.loads((pipeline / "data/views/summary.json").read_text())
    assert summary["n_views"] == views.num_rows
    assert (pipeline / "data/views/contact_sheet.png").stat().st_size > 10_000


def test_camera_outside_the_building_fails_without_partial_shards(pipeline, tmp_path, capsys):
    shutil.copytree(pipeline / "data/scenes", tmp_path / "data/scenes")
    shutil.copy(pipeline / "params.yaml", tmp_path / "params.yaml")
    poses = read_dataset(pipeline / "data/poses/samples", POSES)
    scene = poses.column("scene_id")[0].as_py()
    rows = [r for r in poses.to_pylist() if r["scene_id"] == scene]
    for r in rows[:1]:
        r["source_x"], r["source_y"] = -5.0, -5.0  # outside the building
    write_partition(pa.Table.from_pylist(rows, schema=POSES), stages.samples_dir(tmp_path / "data/poses"), POSES)
    assert run_cli(tmp_path, "views") == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("anavi views: error: ") and scene in err[0]
    assert not (tmp_path / "data/views").exists()
