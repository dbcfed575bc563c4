"""A tiny project for the maps tests: box scenes (scenes table, meshes, layouts) and their grids, on the
``maps`` variant of the tiny params (tests/support/params.py)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pyarrow as pa
import pytest

from anavi.io import write_table
from anavi.scenes.analytic_boxes import shoebox, two_rooms
from anavi.scenes.layout import SceneLayout
from anavi.scenes.navigability import compute_navigability
from anavi.schemas import SCENES
from tests.support.params import maps_params


def _scene_row(sid: str, split: str, mesh, out: Path) -> dict:
    from anavi.semantics.materials import MATERIAL_NAMES

    sha = mesh.save(out / "meshes" / f"{sid}.ply")
    SceneLayout(scene_id=sid, kind="imported").save(out / "layouts" / f"{sid}.json")
    lo, hi = mesh.bounds
    return {"scene_id": sid, "split": split, "origin": "imported", "kind": "imported",
            "mesh_path": f"meshes/{sid}.ply", "mesh_sha256": sha, "layout_path": f"layouts/{sid}.json",
            "generator_version": "test", "seed": -1, "source_file": None, "n_vertices": len(mesh.vertices),
            "n_faces": len(mesh.faces), "floor_area_m2": 0.0, "n_rooms": 0, "ceiling_height_m": None,
            "bbox_min_x": float(lo[0]), "bbox_min_y": float(lo[1]), "bbox_min_z": float(lo[2]),
            "bbox_max_x": float(hi[0]), "bbox_max_y": float(hi[1]), "bbox_max_z": float(hi[2]),
            "materials": ",".join(MATERIAL_NAMES[i] for i in np.unique(mesh.material_id))}


@pytest.fixture(scope="session")
def project(tmp_path_factory) -> Path:
    """``scenes/`` (two_rooms with a doorway: test; a shoebox: train) and ``poses/grids/``."""
    root = tmp_path_factory.mktemp("maps-project")
    scenes, poses = root / "scenes", root / "poses"
    params = maps_params()
    meshes = {"rooms_test": ("test", two_rooms(8.0, 4.0, 2.8, door=(1.0, 2.0))), "box_train": ("train", shoebox())}
    rows = []
    for sid, (split, mesh) in meshes.items():
        rows.append(_scene_row(sid, split, mesh, scenes))
        compute_navigability(mesh, None, params.poses, sid).save_npz(poses / "grids" / f"{sid}.npz")
    write_table(pa.Table.from_pylist(rows, schema=SCENES), scenes / "scenes.parquet", SCENES)
    return root


@pytest.fixture(scope="session")
def maps_dir(project) -> Path:
    """The maps stage run unit by unit (no Prefect) on the tiny project; returns its output folder."""
    from anavi import stages

    params = maps_params()
    settings = stages.MapsSettings.from_params(params)
    out = project / "maps"
    scenes = stages.plan_maps(params, project / "scenes", project / "poses")
    results = {}
    for unit in stages.maps_units(scenes, params.maps):
        results[unit.name] = stages.write_maps_unit(stages.run_maps_unit(unit, settings), unit, settings, out)
    stages.finish_maps(scenes, results, settings, out, {"n_units": len(results)}, 0.0, 0.0)
    return out
