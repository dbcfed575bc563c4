"""The ``rir`` stage: chunks of robot positions, their simulation, IR encoding and cache keys."""

from __future__ import annotations

import hashlib
import json
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path
from typing import Any

import numpy as np
import pyarrow as pa

from anavi import __version__
from anavi.acoustics.storage import encode_ir
from anavi.config import (
    RirParams,
    block_dict,
)
from anavi.io import atomic_write_bytes, conform, write_partition
from anavi.schemas import POSES, RIR
from anavi.stages.common import (
    load_scene_mesh,
    read_scenes,
    samples_dir,
    stable_seed,
)


@dataclass(frozen=True)
class RirChunk:
    """A unit of the ``rir`` stage: a few robot positions of one scene with all their listeners."""

    scene_id: str
    split: str
    index: int  # part number within the scene's partition
    mesh_path: str  # absolute or relative to the working directory
    mesh_sha256: str
    poses: tuple[tuple[tuple[str, Any], ...], ...]  # POSES rows as sorted (key, value) tuples

    @property
    def rows(self) -> list[dict]:
        return [dict(r) for r in self.poses]

    @property
    def n_samples(self) -> int:
        return len(self.poses)


def rir_unit_key(chunk: RirChunk, cfg: RirParams) -> str:
    """Cache key of a chunk: mesh hash + its poses + engine config + materials + package version."""
    from anavi.acoustics.materials import database_hash

    payload = {
        "mesh": chunk.mesh_sha256,
        "poses": [sorted(r) for r in chunk.poses],
        "rir": block_dict(cfg.model_copy(update={"task_runner": cfg.task_runner.model_copy(
            update={"workers": 1, "address": None})})),  # how work is spread does not change results
        "materials": database_hash(),
        "anavi": __version__,
    }
    canon = json.dumps(payload, sort_keys=True, default=str, separators=(",", ":"))
    return f"rir-{chunk.scene_id}-{chunk.index}-" + hashlib.sha256(canon.encode()).hexdigest()[:24]


def plan_rir(cfg: RirParams, poses_dir: str | Path, scenes_dir: str | Path) -> list[RirChunk]:
    """Chunks of ``cfg.chunk_poses`` robot positions per scene, in scene and pose order."""
    from anavi.io import read_dataset

    scenes = {r["scene_id"]: r for r in read_scenes(scenes_dir).to_pylist()}
    poses = read_dataset(samples_dir(poses_dir), POSES).sort_by([("scene_id", "ascending"), ("sample_id", "ascending")])
    chunks: list[RirChunk] = []
    by_scene: dict[str, list[dict]] = {}
    for row in poses.to_pylist():
        by_scene.setdefault(row["scene_id"], []).append(row)
    for sid, rows in sorted(by_scene.items()):
        if sid not in scenes:
            raise ValueError(f"{poses_dir}: scene {sid!r} is not in {scenes_dir}/scenes.parquet")
        pose_ids = sorted({r["pose_id"] for r in rows})
        for k in range(0, len(pose_ids), cfg.chunk_poses):
            keep = set(pose_ids[k:k + cfg.chunk_poses])
            chunk_rows = tuple(tuple(sorted(r.items())) for r in rows if r["pose_id"] in keep)
            chunks.append(RirChunk(sid, rows[0]["split"], k // cfg.chunk_poses,
                                   str(Path(scenes_dir) / scenes[sid]["mesh_path"]),
                                   scenes[sid]["mesh_sha256"], chunk_rows))
    return chunks


@lru_cache(maxsize=4)
def scene_acoustics(mesh_path: str, mesh_sha256: str, materials_cfg_json: str, allow_default: bool, scene_id: str):
    """(SceneMesh, MaterialTable) of a scene, checked against its hash; cached per process (also used by maps)."""
    from anavi.acoustics.material_assignment import assign_materials
    from anavi.config import MaterialRandomisation

    mesh = load_scene_mesh(mesh_path, mesh_sha256, scene_id)
    cfg = MaterialRandomisation.model_validate_json(materials_cfg_json)
    return assign_materials(mesh, cfg, stable_seed("materials", scene_id), allow_default)


def simulate_chunk(chunk: RirChunk, cfg: RirParams) -> pa.Table:
    """Simulate every (robot, listener) pair of a chunk: ``RIR`` rows (one per sample and call).

    With ``cfg.reciprocity`` each pair also yields the swapped sample (robot and listener exchanged,
    the same IRs by acoustic reciprocity for an omnidirectional source and receiver), with its own
    ``sample_id``/``pose_id`` ``{sample_id}-swap``: its panorama is rendered at the new robot position.
    """
    from anavi.acoustics.backends import make_backend

    mesh, materials = scene_acoustics(chunk.mesh_path, chunk.mesh_sha256, cfg.materials.model_dump_json(),
                                       cfg.allow_default_material, chunk.scene_id)
    backend = make_backend(cfg)
    settings_hash = backend.settings_hash()
    rows: list[dict] = []
    by_pose: dict[str, list[dict]] = {}
    for r in chunk.rows:
        by_pose.setdefault(r["pose_id"], []).append(r)
    for pose_id, pairs in sorted(by_pose.items()):
        src = np.array([pairs[0]["source_x"], pairs[0]["source_y"], pairs[0]["source_z"]])
        lst = np.array([[p["listener_x"], p["listener_y"], p["listener_z"]] for p in pairs])
        irs = backend.simulate(mesh, materials, src, lst, calls=cfg.calls_per_sample)
        for c, per_listener in enumerate(irs):
            for p, ir in zip(pairs, per_listener):
                pcm, scale = encode_ir(ir, cfg.trim_floor_db)
                base = {
                    "scene_id": chunk.scene_id, "split": chunk.split, "call": c,
                    "sample_rate": backend.sample_rate, "ir_length": len(ir), "ir_scale": scale,
                    "ir_pcm": pcm, "engine": backend.name, "engine_settings_hash": settings_hash,
                    "material_hash": materials.hash(), "mesh_sha256": chunk.mesh_sha256,
                }
                pos = {"source_x": p["source_x"], "source_y": p["source_y"], "source_z": p["source_z"],
                       "listener_x": p["listener_x"], "listener_y": p["listener_y"],
                       "listener_z": p["listener_z"]}
                rows.append({**base, **pos, "sample_id": p["sample_id"], "pose_id": pose_id, "swapped": False})
                if cfg.reciprocity:
                    swapped = {"source_x": pos["listener_x"], "source_y": pos["listener_y"],
                               "source_z": pos["listener_z"], "listener_x": pos["source_x"],
                               "listener_y": pos["source_y"], "listener_z": pos["source_z"]}
                    sid = f"{p['sample_id']}-swap"
                    rows.append({**base, **swapped, "sample_id": sid, "pose_id": sid, "swapped": True})
    columns = {f.name: [r[f.name] for r in rows] for f in RIR}
    columns["ir_pcm"] = pa.array(columns["ir_pcm"], type=pa.list_(pa.int16()))
    return conform(pa.table(columns), RIR, f"rir chunk {chunk.scene_id}/{chunk.index}")


def write_rir_chunk(table: pa.Table, chunk: RirChunk, cfg: RirParams, out_dir: str | Path) -> Path:
    """Write one chunk's rows as ``samples/split=S/scene_id=ID/part-<index>.parquet`` in ``out_dir``."""
    from anavi.acoustics.backends import make_backend
    from anavi.acoustics.materials import database_hash

    meta = {"rir": block_dict(cfg), "engine": make_backend(cfg).settings(), "material_database": database_hash()}
    return write_partition(table, samples_dir(out_dir), RIR, part=chunk.index, params=meta)


def finish_rir(summary: dict, out_dir: str | Path) -> Path:
    """Write ``summary.json``: counts of chunks, samples and IRs, the backend (cache hits and seconds are the run
    record's: they depend on the run, not on the data)."""
    return atomic_write_bytes(Path(out_dir) / "summary.json", json.dumps(summary, indent=1, sort_keys=True).encode())
