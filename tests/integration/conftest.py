"""Run the real stages end to end, once per session, on tiny params (shared by the tests here)."""

from __future__ import annotations

import os
import shutil
from pathlib import Path

import pytest
import yaml

from tests.conftest import run_cli

ROOT = Path(__file__).resolve().parents[2]

TINY = {
    "scenes": {
        "seed": 7, "n_scenes": 3, "office_fraction": 0.0, "n_spaces": [2, 4], "home_area_m2": [30, 45],
        "imports": [{
            "path": "data/imports/pffdtd_living_room/pffdtd_living_room.obj", "scene_id": "pffdtd_living_room",
            "split": "test", "units": "m", "up_axis": "z",
            "mapping": "data/imports/pffdtd_living_room/mapping.yaml",
        }],
        "task_runner": {"kind": "threads", "workers": 2},
    },
    "poses": {"samples_per_scene": {"train": 24, "val": 12, "test": 12}, "listeners_per_robot": 4,
              "task_runner": {"kind": "threads", "workers": 2}},
    "rir": {"rlr": {"max_ir_length_s": 1.0}, "chunk_poses": 2,
            "fidelities": {"cheap": {"rays": 300, "ray_depth": 30}, "reference": {"rays": 500, "calls": 2}},
            "checks": {"calibration_pairs": 6, "calibration_extra_calls": 1, "noise_pairs": 6, "noise_extra_calls": 2},
            "task_runner": {"kind": "dask", "workers": 2, "retries": 2, "retry_delay_s": 0.2}},
    "views": {"width_px": 64, "height_px": 64, "task_runner": {"kind": "threads", "workers": 2}},
    "maps": {"n_scenes": 1, "max_cells_per_scene": 8, "listeners_per_scene": 1, "robots_per_scene": 1,
             "indirect_ray_count": 200, "reciprocity_checks": 1, "task_runner": {"kind": "threads", "workers": 2}},
    "evaluate": {"bootstrap": 50, "map_models": ["heuristic"]},
    "plan": {"n_triples": 2, "example_pictures": 1, "lambda_grid": [0.1, 10.0]},
    "pretrain": {"image_height": 32, "image_width": 128, "epochs": 1, "batch_size": 8, "max_panoramas": 16,
                 "val_panoramas": 4},
    "train": {"models": {
        "heuristic": {}, "dislinreg": {}, "oracle_geometry": {}, "dirdismlp": {"epochs": 5, "n_seeds": 2},
        **{m: {"frozen": True, "epochs": 3, "image_height": 32, "image_width": 128}
           for m in ("ego", "pano_depth", "pano_rgbd", "pano_ce16", "pano_ce64", "pano_ce128")},
        "pano": {"frozen": True, "epochs": 3, "image_height": 32, "image_width": 128, "weights": "sim"},
        **{m: {"frozen": True, "epochs": 3, "image_height": 32, "image_width": 128, "weights": "sim", "n_seeds": 2,
               "aux_weight": 0.3, "batch_size": 32} for m in ("look_rgb", "look_depth", "look_rgbd")},
    }},
}
TINY_MODELS = tuple(TINY["train"]["models"])


def write_params(folder: Path, data: dict) -> Path:
    path = folder / "params.yaml"
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    return path


@pytest.fixture(scope="session")
def workdir(tmp_path_factory) -> Path:
    """A project folder with the repository's data/imports and tiny params."""
    d = tmp_path_factory.mktemp("project")
    shutil.copytree(ROOT / "data" / "imports", d / "data" / "imports")
    write_params(d, TINY)
    return d


@pytest.fixture(scope="session")
def pipeline(workdir, prefect_server) -> Path:
    """scenes -> poses -> rir -> labels -> views on the tiny params; returns the project folder."""
    for stage in ("scenes", "poses", "rir", "labels", "views"):
        assert run_cli(workdir, stage) == 0, stage
    return workdir


@pytest.fixture(scope="session")
def trained(pipeline) -> Path:
    """The encoder pretrained (``anavi pretrain``) and every model of the tiny params trained by ``anavi train
    KEY`` into data/train/KEY; the project folder."""
    assert run_cli(pipeline, "pretrain", "--no-progress") == 0
    for key in TINY_MODELS:
        assert run_cli(pipeline, "train", key, "--no-progress") == 0, key
    return pipeline


@pytest.fixture(scope="session")
def e2e_project(request) -> Path:
    """A project through every stage (scenes -> report) on the tiny params; the project folder.

    ``ANAVI_E2E_PROJECT`` names an already built one instead (e.g. the output folder of a tiny-params
    ``dvc repro`` smoke test), so that tests reading a whole run need not build their own.
    """
    given = os.environ.get("ANAVI_E2E_PROJECT")
    if given:
        return Path(given)
    d = request.getfixturevalue("trained")
    shutil.copytree(ROOT / "data" / "recordings_demo", d / "data" / "recordings_demo", dirs_exist_ok=True)
    for stage in ("recordings", "maps", "evaluate", "plan", "report"):
        assert run_cli(d, stage) == 0, stage
    return d
