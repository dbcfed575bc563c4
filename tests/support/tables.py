"""Synthetic tables and a tiny project on disk for the model, evaluate and report tests.

:func:`make_tables`: labels / views tables conforming to the schemas.  :func:`make_project`: labels, views and
poses of three splits (two test scenes) written with the real writers, and checkpoints of a few models
trained for a few epochs.  :func:`make_maps`: a maps stage output of one box scene.  :func:`md_tables`: the
markdown tables of a document.
"""

from __future__ import annotations

import json
import re
from pathlib import Path

import numpy as np
import pyarrow as pa

from anavi.acoustics.label_quality import path_type
from anavi.acoustics.labels import PARAMETER_KEYS
from anavi.io import conform, samples_dir, write_dataset
from anavi.schemas import POSES, VIEWS, labels_schema
from anavi.vision import Panorama, encode_panorama
from tests.support.params import maps_params

LABELS = labels_schema(PARAMETER_KEYS)
SCENES = {"train": ["home_0001"], "val": ["home_0002"], "test": ["home_0003", "office_0004"]}


def make_panorama(rng: np.random.Generator, h: int, w4: int) -> Panorama:
    depth = rng.uniform(0.3, 14.0, (h, w4)).astype(np.float32)
    depth[0, :3] = np.inf
    return Panorama(rgb=rng.integers(0, 256, (h, w4, 3), dtype=np.uint8), depth_m=depth,
                    material_id=np.zeros((h, w4), np.int16), category_id=np.zeros((h, w4), np.int16),
                    camera_xyz=np.array([1.0, 2.0, 1.5]))


def make_tables(n_poses: int = 16, per_pose: int = 4, h: int = 32, w4: int = 128, seed: int = 0,
                split: str = "train", scene_id: str = "home_0001", offset_db: float = 15.0) -> tuple[pa.Table, pa.Table]:
    """(labels, views) conforming to the schemas: ``n_poses`` random panoramas, ``per_pose`` listeners each."""
    rng = np.random.default_rng(seed)
    lab, views = [], []
    for p in range(n_poses):
        pose_id = f"{scene_id}-p{p:05d}"
        offset = rng.uniform(-offset_db, offset_db)
        views.append({"scene_id": scene_id, "split": split, "pose_id": pose_id,
                      **encode_panorama(make_panorama(rng, h, w4), 1)})
        for k in range(per_pose):
            r = float(rng.uniform(0.5, 9.5))
            db = float(np.clip(110 - 20 * np.log10(r) + offset, 0, 128))
            row = {"sample_id": f"{pose_id}-l{k:02d}", "scene_id": scene_id, "split": split, "pose_id": pose_id,
                   "swapped": False, "n_calls": 1, "source_x": 0.0, "source_y": 0.0, "source_z": 1.0,
                   "listener_x": r, "listener_y": 0.0, "listener_z": 1.0, "distance_m": r,
                   "direction_deg": float(rng.uniform(0, 360)), "max_db_call_sd": float("nan"),
                   "fidelity": "reference" if split == "test" else "cheap", "rays": 5000 if split == "test" else 2000,
                   "line_of_sight": k % 2 == 0, "same_room": k % 3 != 0, "geodesic_m": r * (1.0 + 0.1 * (k % 2)),
                   "bias_correction_db": 0.0}
            row["path_type"] = path_type(row["line_of_sight"], row["same_room"])
            row.update({key: 0.0 for key in PARAMETER_KEYS}, decay_status="ok")
            row["max_db"] = row["max_db_raw"] = db
            lab.append(row)
    return conform(pa.Table.from_pylist(lab), LABELS, "labels"), conform(pa.Table.from_pylist(views), VIEWS, "views")


RUNS = {"heuristic": {}, "dislinreg": {}, "dirdismlp": {"epochs": 3},
        "pano": {"frozen": True, "epochs": 3}, "ego": {"frozen": True, "epochs": 3}}


def _poses(labels: pa.Table) -> pa.Table:
    rows = []
    for i, r in enumerate(labels.to_pylist()):
        rows.append({
            "sample_id": r["sample_id"], "scene_id": r["scene_id"], "split": r["split"], "pose_id": r["pose_id"],
            "centre_index": 0, "source_x": r["source_x"], "source_y": r["source_y"], "source_z": r["source_z"],
            "listener_x": r["listener_x"], "listener_y": r["listener_y"], "listener_z": r["listener_z"],
            "camera_z": 1.5, "source_floor_z": 0.0, "listener_floor_z": 0.0, "source_row": 0, "source_col": 0,
            "listener_row": 0, "listener_col": 1, "component_id": 0, "distance_m": r["distance_m"],
            "direction_deg": r["direction_deg"], "height_diff_m": 0.0, "geodesic_m": r["distance_m"],
            "line_of_sight": i % 2 == 0, "source_room_id": 0, "listener_room_id": 0 if i % 3 else 1,
            "same_room": i % 3 != 0,
        })
    return conform(pa.Table.from_pylist(rows), POSES, "poses")


#: the measured noise of the test labels, as the labels stage writes it (anavi.acoustics.label_quality)
TEST_NOISE = {"fidelity": "reference", "calls": 2, "n_pairs": 6, "n_calls_per_pair": 4.0, "dof": 18,
              "call_sd_db": 0.9, "call_sd_ci_db": [0.7, 1.3], "label_sd_db": 0.9 / 2**0.5,
              "label_sd_ci_db": [0.7 / 2**0.5, 1.3 / 2**0.5], "by_path_type": {}}


def write_labels_summary(labels_dir: Path, lab: pa.Table) -> None:
    """A ``summary.json`` beside the labels shards with the fields evaluate and report read."""
    import json

    splits = {s: {"fidelity": "reference" if s == "test" else "cheap", "n_samples": int(n), "max_db_mean": 0.0}
              for s, n in zip(*np.unique(lab.column("split").to_numpy(zero_copy_only=False), return_counts=True))}
    summary = {"n_samples": lab.num_rows, "splits": splits, "noise": {"reference": TEST_NOISE}, "calibration": None,
               "corrections": {}}
    (labels_dir / "summary.json").write_text(json.dumps(summary))


def make_project(root: Path, n_poses: int = 6, per_pose: int = 4, runs: tuple[str, ...] = tuple(RUNS)
                 ) -> dict[str, Path]:
    """Write ``root/data/{labels,views,poses,train}`` (checkpoints of ``runs``) and return the folders by stage name."""
    from anavi.config import ModelSpec
    from anavi.models.data import AnpDataset, load_split
    from anavi.models.nets import IMAGE_MODELS
    from anavi.models.train import train_model

    d = {name: root / "data" / name for name in ("labels", "views", "poses", "train", "evaluate", "report")}
    labels, views = [], []
    seed = 0
    for split, scenes in SCENES.items():
        for scene in scenes:
            lab, vw = make_tables(n_poses=n_poses, per_pose=per_pose, h=16, w4=64, seed=seed, split=split,
                                  scene_id=scene)
            labels.append(lab)
            views.append(vw)
            seed += 1
    lab, vw = pa.concat_tables(labels), pa.concat_tables(views)
    write_dataset(lab, samples_dir(d["labels"]), LABELS)
    write_dataset(conform(vw, VIEWS, "views"), samples_dir(d["views"]), VIEWS)
    write_dataset(_poses(lab), samples_dir(d["poses"]), POSES)
    write_labels_summary(d["labels"], lab)
    for run in runs:
        kw = RUNS[run]
        spec = ModelSpec(name=run, image_height=16, image_width=64, batch_size=16, **kw)
        vis = run in IMAGE_MODELS
        tr = AnpDataset(*load_split(d["labels"], d["views"] if vis else None, "train"), spec)
        va = AnpDataset(*load_split(d["labels"], d["views"] if vis else None, "val"), spec)
        result = train_model(spec, tr, va, d["train"] / run, device="cpu", progress=False)
        # the train stage's summary: what evaluate reads the validation MAE from (the claims' reference)
        (d["train"] / run / "summary.json").write_text(json.dumps({"key": run, "model": run,
                                                                    "best_val_mae_db": result["best_val_mae_db"]}))
    return d


def make_maps(root: Path) -> dict[str, Path]:
    """A ``maps`` stage output for one box scene with a doorway (test split), run unit by unit on tiny
    settings (300 rays, 16 x 64 px panoramas, ~12 cells); returns its ``map_scenes``, ``map_poses`` (the grid)
    and ``maps`` folders."""
    import numpy as np

    from anavi import stages
    from anavi.io import write_table
    from anavi.scenes.analytic_boxes import two_rooms
    from anavi.scenes.layout import SceneLayout
    from anavi.scenes.navigability import compute_navigability
    from anavi.schemas import SCENES
    from anavi.semantics.materials import MATERIAL_NAMES

    params = maps_params(max_cells_per_scene=12, listeners_per_scene=1, reciprocity_checks=0, chunk_cells=12)
    d = {"map_scenes": root / "maps_scenes", "map_poses": root / "maps_poses", "maps": root / "maps"}
    sid, mesh = "rooms_test", two_rooms(8.0, 4.0, 2.8, door=(1.0, 2.0))
    sha = mesh.save(d["map_scenes"] / "meshes" / f"{sid}.ply")
    SceneLayout(scene_id=sid, kind="imported").save(d["map_scenes"] / "layouts" / f"{sid}.json")
    lo, hi = mesh.bounds
    row = {"scene_id": sid, "split": "test", "origin": "imported", "kind": "imported", "mesh_path": f"meshes/{sid}.ply",
           "mesh_sha256": sha, "layout_path": f"layouts/{sid}.json", "generator_version": "test", "seed": -1,
           "source_file": None, "n_vertices": len(mesh.vertices), "n_faces": len(mesh.faces), "floor_area_m2": 0.0,
           "n_rooms": 0, "ceiling_height_m": None, "bbox_min_x": float(lo[0]), "bbox_min_y": float(lo[1]),
           "bbox_min_z": float(lo[2]), "bbox_max_x": float(hi[0]), "bbox_max_y": float(hi[1]),
           "bbox_max_z": float(hi[2]), "materials": ",".join(MATERIAL_NAMES[i] for i in np.unique(mesh.material_id))}
    write_table(pa.Table.from_pylist([row], schema=SCENES), d["map_scenes"] / "scenes.parquet", SCENES)
    compute_navigability(mesh, None, params.poses, sid).save_npz(d["map_poses"] / "grids" / f"{sid}.npz")
    settings = stages.MapsSettings.from_params(params)
    scenes = stages.plan_maps(params, d["map_scenes"], d["map_poses"])
    results = {}
    for unit in stages.maps_units(scenes, params.maps):
        results[unit.name] = stages.write_maps_unit(stages.run_maps_unit(unit, settings), unit, settings, d["maps"])
    stages.finish_maps(scenes, results, settings, d["maps"], {"n_units": len(results)}, 0.0, 0.0)
    return d


def md_tables(md: str) -> list[list[dict[str, str]]]:
    """Every markdown table of a document as rows of {header: cell}."""
    tables, lines = [], md.splitlines()
    i = 0
    while i < len(lines) - 1:
        if lines[i].startswith("| ") and re.fullmatch(r"\|( ?-{3,}:? \|)+", lines[i + 1].replace("---:", "---")):
            head = [c.strip() for c in lines[i].strip("|").split(" | ")]
            rows, i = [], i + 2
            while i < len(lines) and lines[i].startswith("| "):
                rows.append(dict(zip(head, (c.strip() for c in lines[i].strip("|").split(" | ")))))
                i += 1
            tables.append(rows)
        else:
            i += 1
    return tables
