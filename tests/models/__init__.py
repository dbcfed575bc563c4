"""Synthetic labels / views tables for the model tests."""

from __future__ import annotations

import numpy as np
import pyarrow as pa

from anavi.acoustics.label_quality import path_type
from anavi.acoustics.labels import PARAMETER_KEYS
from anavi.io import conform
from anavi.schemas import VIEWS, labels_schema
from anavi.vision import Panorama, encode_panorama

LABELS = labels_schema(PARAMETER_KEYS)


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
            row.update({key: 0.0 for key in PARAMETER_KEYS})
            row["max_db"] = row["max_db_raw"] = db
            lab.append(row)
    return conform(pa.Table.from_pylist(lab), LABELS, "labels"), conform(pa.Table.from_pylist(views), VIEWS, "views")
