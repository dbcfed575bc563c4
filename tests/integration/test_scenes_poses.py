"""The scenes and poses stages end to end through the CLI and Prefect, on tiny params."""

from __future__ import annotations

import shutil

import duckdb
import numpy as np
import pandas as pd
import polars as pl
import pyarrow as pa
import pyarrow.dataset as ds
import pytest

from anavi import stages
from anavi.config import load_params
from anavi.io import read_dataset, read_table
from anavi.quantise import LENGTH_RESOLUTION_M
from anavi.scenes.navigability import NavGrid
from anavi.schemas import NAVIGABILITY, POSES, SCENES
from anavi.semantics.categories import MPCAT40
from anavi.semantics.mesh import SceneMesh, sha256_file
from tests.support.params import TINY
from tests.support.projects import run_cli, write_params


def test_scenes_outputs(pipeline):
    scenes = read_table(pipeline / "data/scenes/scenes.parquet", SCENES).to_pylist()
    assert [s["scene_id"] for s in scenes] == sorted(s["scene_id"] for s in scenes)
    assert len(scenes) == 4
    assert {s["split"] for s in scenes if s["origin"] == "procedural"} == {"train", "val", "test"}
    for s in scenes:
        mesh_path = pipeline / "data/scenes" / s["mesh_path"]
        assert sha256_file(mesh_path) == s["mesh_sha256"]
        mesh = SceneMesh.load(mesh_path)
        assert len(mesh.faces) == s["n_faces"]
        assert (pipeline / "data/scenes/floor_plans" / f"{s['scene_id']}.png").stat().st_size > 10_000
    assert (pipeline / "data/scenes/floor_plans.png").is_file()


def test_imported_mesh_keeps_its_categories(pipeline):
    mesh = SceneMesh.load(pipeline / "data/scenes/meshes/pffdtd_living_room.ply")
    names = {MPCAT40[i] for i in np.unique(mesh.category_id)}
    assert {"wall", "floor", "ceiling", "window", "door", "sofa", "shelving", "table", "tv_monitor"} <= names
    assert len(mesh.faces) == 3676


def test_poses_counts_and_cells(pipeline):
    params = load_params(pipeline / "params.yaml").poses
    poses = read_dataset(pipeline / "data/poses/samples", POSES).to_pandas()
    nav = read_table(pipeline / "data/poses/navigability.parquet", NAVIGABILITY).to_pandas()
    for _, row in nav.iterrows():
        want = params.samples_per_scene.of(row["split"])
        got = poses[poses.scene_id == row["scene_id"]]
        assert len(got) == want == row["n_samples"]
        grid = NavGrid.load_npz(pipeline / "data/poses" / row["grid_path"])
        assert grid.navigable[got.source_row, got.source_col].all()
        assert grid.navigable[got.listener_row, got.listener_col].all()
        comp_s = grid.component[got.source_row, got.source_col]
        comp_l = grid.component[got.listener_row, got.listener_col]
        assert (comp_s == comp_l).all()
        assert (pipeline / "data/poses" / row["preview_path"]).stat().st_size > 10_000
    assert poses.distance_m.max() <= params.listener_radius_m + 1e-9
    assert poses.distance_m.min() >= params.min_distance_m - 1e-9
    dx, dy = poses.listener_x - poses.source_x, poses.listener_y - poses.source_y
    np.testing.assert_allclose(np.hypot(dx, dy), poses.distance_m, atol=LENGTH_RESOLUTION_M / 2 + 1e-12)
    ang = np.degrees(np.arctan2(dy, dx)) % 360
    diff = np.abs((ang - poses.direction_deg + 180) % 360 - 180)
    assert diff.max() < 1e-6
    assert poses.sample_id.is_unique


@pytest.mark.parametrize("stage", ["poses", "rir", "labels", "views"])
def test_outside_readers_agree(pipeline, stage):
    """pandas, pyarrow.dataset, DuckDB and Polars read each stage's shards with our row count and types."""
    from anavi.acoustics.labels import PARAMETER_KEYS
    from anavi.schemas import RIR, VIEWS, labels_schema

    schema = {"poses": POSES, "rir": RIR, "labels": labels_schema(PARAMETER_KEYS), "views": VIEWS}[stage]
    root = pipeline / "data" / stage / "samples"
    ours = read_dataset(root, schema)
    n = ours.num_rows
    pdf = pd.read_parquet(root)
    arrow = ds.dataset(root, format="parquet", partitioning="hive").to_table()
    duck = duckdb.sql(f"select * from read_parquet('{root}/*/*/*.parquet', hive_partitioning=true)")
    polar = pl.read_parquet(f"{root}/**/*.parquet", hive_partitioning=True)
    assert n > 0 and len(pdf) == arrow.num_rows == duck.shape[0] == polar.height == n
    assert set(schema.names) <= set(pdf.columns) and set(schema.names) <= set(polar.columns)
    duck_types = dict(zip(duck.columns, (str(t) for t in duck.types)))
    for field in schema:
        if pa.types.is_float64(field.type):
            assert pdf[field.name].dtype == np.float64 and polar.schema[field.name] == pl.Float64
            assert duck_types[field.name] == "DOUBLE"
        elif pa.types.is_boolean(field.type):
            assert polar.schema[field.name] == pl.Boolean and duck_types[field.name] == "BOOLEAN"
        elif pa.types.is_list(field.type):
            assert polar.schema[field.name] == pl.List(pl.Int16) and duck_types[field.name] == "SMALLINT[]"
    assert sorted(pdf["scene_id"].astype(str).unique()) == sorted(set(ours.column("scene_id").to_pylist()))


def test_same_seed_same_bytes_other_seed_other_scene(tmp_path):
    cfg = load_params("params.yaml").scenes.model_copy(update={"home_area_m2": (30.0, 40.0)})
    spec = stages.plan_scenes(cfg.model_copy(update={"imports": []}))[0]
    a = stages.build_scene(spec, cfg, tmp_path / "a")
    b = stages.build_scene(spec, cfg, tmp_path / "b")
    assert a["mesh_sha256"] == b["mesh_sha256"]
    assert (tmp_path / "a" / a["mesh_path"]).read_bytes() == (tmp_path / "b" / b["mesh_path"]).read_bytes()
    other = stages.plan_scenes(cfg.model_copy(update={"imports": [], "seed": cfg.seed + 1}))[0]
    c = stages.build_scene(other, cfg, tmp_path / "c")
    assert c["mesh_sha256"] != a["mesh_sha256"]


def test_split_counts_follow_ratios():
    assert stages.split_counts(85, {"train": 59, "val": 11, "test": 15}) == {"train": 59, "val": 11, "test": 15}
    assert stages.split_counts(12, {"train": 59, "val": 11, "test": 15}) == {"train": 8, "val": 2, "test": 2}
    assert stages.split_counts(3, {"train": 59, "val": 11, "test": 15}) == {"train": 1, "val": 1, "test": 1}


@pytest.mark.parametrize(
    "change, message",
    [
        ({"scenes": {"imports": [{"path": "data/imports/missing.obj"}]}}, "missing.obj"),
        ({"scenes": {"n_scenes": "three"}}, "scenes.n_scenes"),
        ({"poses": {"robot_radius_m": -1}}, "poses.robot_radius_m"),
        ({"poses": {"unknown_key": 1}}, "poses.unknown_key: unknown key"),
    ],
)
def test_bad_input_is_one_line_and_leaves_nothing(tmp_path, capsys, change, message, prefect_server):
    shutil.copytree(stages_root() / "data" / "imports", tmp_path / "data" / "imports")
    data = {k: dict(v) for k, v in TINY.items() if k in ("scenes", "poses")}
    for block, values in change.items():
        data[block] = {**data[block], **values}
    write_params(tmp_path, data)
    assert run_cli(tmp_path, "scenes") == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("anavi scenes: error: ") and message in err[0]
    assert not (tmp_path / "data" / "scenes").exists()
    # no staging folder left (the folder's lock, an empty .scenes.lock, stays: anavi.io.staged_dir)
    assert not [p for p in (tmp_path / "data").iterdir() if p.name.startswith(".scenes") and p.name != ".scenes.lock"]


def test_corrupt_mesh_fails_poses_without_partial_output(pipeline, tmp_path, capsys):
    shutil.copytree(pipeline / "data" / "scenes", tmp_path / "data" / "scenes")
    shutil.copy(pipeline / "params.yaml", tmp_path / "params.yaml")
    victim = sorted((tmp_path / "data/scenes/meshes").glob("*.ply"))[0]
    victim.write_bytes(victim.read_bytes()[:200])
    assert run_cli(tmp_path, "poses") == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("anavi poses: error: ") and victim.name in err[0]
    assert not (tmp_path / "data" / "poses").exists()


def stages_root():
    from pathlib import Path

    return Path(__file__).resolve().parents[2]
