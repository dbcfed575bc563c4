"""The ``views`` stage: a panorama (RGB, metric depth, material and category ids) per robot position."""

from __future__ import annotations

import hashlib
import json
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pyarrow as pa
import pyarrow.dataset as ds
import pyarrow.dataset as pads

from anavi import __version__
from anavi.config import (
    PosesParams,
    ViewsParams,
    block_dict,
)
from anavi.io import atomic_write_bytes, read_dataset, write_partition
from anavi.scenes.layout import SceneLayout
from anavi.schemas import POSES, VIEWS
from anavi.stages.common import (
    load_scene_mesh,
    read_scenes,
    result_format,
    samples_dir,
    stable_seed,
)
from anavi.vision import Renderer, ceiling_lights, contact_sheet, decode_panorama, ego_crop, encode_panorama
from anavi.vision.export import view_files


def robot_positions(poses: pa.Table, camera_height_m: float, reciprocity: bool) -> list[dict]:
    """Every robot position that needs a panorama: one per ``pose_id`` of the poses table, plus,
    with ``reciprocity``, one per swapped sample (the listener's place, ``{sample_id}-swap``).

    Returns dicts with scene_id, split, pose_id, camera_x/y/z (m), sorted by pose_id.
    """
    out: dict[str, dict] = {}
    for r in poses.to_pylist():
        out.setdefault(r["pose_id"], {"scene_id": r["scene_id"], "split": r["split"], "pose_id": r["pose_id"],
                                      "camera_x": r["source_x"], "camera_y": r["source_y"], "camera_z": r["camera_z"]})
        if reciprocity:
            sid = f"{r['sample_id']}-swap"
            out[sid] = {"scene_id": r["scene_id"], "split": r["split"], "pose_id": sid,
                        "camera_x": r["listener_x"], "camera_y": r["listener_y"],
                        "camera_z": r["listener_floor_z"] + camera_height_m}
    return [out[k] for k in sorted(out)]


@dataclass(frozen=True)
class ViewsChunk:
    """A unit of the ``views`` stage: a few robot positions of one scene (one renderer)."""

    scene_id: str
    split: str
    index: int  # part number within the scene's partition
    mesh_path: str
    mesh_sha256: str
    layout_path: str
    cameras: tuple[tuple[tuple[str, Any], ...], ...]  # robot_positions() rows as sorted (key, value) tuples

    @property
    def rows(self) -> list[dict]:
        return [dict(c) for c in self.cameras]


def plan_views(cfg: ViewsParams, poses_cfg: PosesParams, reciprocity: bool, poses_dir: str | Path,
               scenes_dir: str | Path) -> list[ViewsChunk]:
    """Chunks of ``cfg.chunk_poses`` robot positions per scene, in scene and pose order."""


    chunks = []
    for scene in read_scenes(scenes_dir).to_pylist():
        sid = scene["scene_id"]
        poses = read_dataset(samples_dir(poses_dir), POSES, partition={"split": scene["split"], "scene_id": sid})
        cams = robot_positions(poses, poses_cfg.camera_height_m, reciprocity)
        for k in range(0, len(cams), cfg.chunk_poses):
            chunks.append(ViewsChunk(
                sid, scene["split"], k // cfg.chunk_poses, str(Path(scenes_dir) / scene["mesh_path"]),
                scene["mesh_sha256"], str(Path(scenes_dir) / scene["layout_path"]),
                tuple(tuple(sorted(c.items())) for c in cams[k:k + cfg.chunk_poses])))
    return chunks


def views_unit_key(chunk: ViewsChunk, cfg: ViewsParams) -> str:
    """Cache key of a chunk: mesh hash + cameras + render settings + package version + the cached
    result's format (a ``VIEWS`` table, :func:`anavi.stages.common.result_format`)."""
    settings = block_dict(cfg.model_copy(update={"preview_scenes": 0}))  # no task runner: block_dict
    payload = {"mesh": chunk.mesh_sha256, "cameras": [sorted(c) for c in chunk.cameras], "views": settings,
               "anavi": __version__, "result": result_format(None, VIEWS)}
    canon = json.dumps(payload, sort_keys=True, default=str, separators=(",", ":"))
    return f"views-{chunk.scene_id}-{chunk.index}-" + hashlib.sha256(canon.encode()).hexdigest()[:24]


def render_chunk(chunk: ViewsChunk, cfg: ViewsParams) -> pa.Table:
    """Render the panorama (RGB, metric depth, material and category ids) at every robot position
    of a chunk: ``VIEWS`` rows.  Randomisation (when enabled) is seeded per ``pose_id``, so a
    panorama does not depend on how the positions were chunked."""
    mesh = load_scene_mesh(chunk.mesh_path, chunk.mesh_sha256, chunk.scene_id)
    renderer = Renderer(mesh, cfg, lights_xyz=ceiling_lights(mesh, SceneLayout.load(chunk.layout_path)))
    rows = []
    for cam in chunk.rows:
        rng = np.random.default_rng(stable_seed(cfg.randomisation.seed, "views", cam["pose_id"]))
        pano = renderer.render(np.array([cam["camera_x"], cam["camera_y"], cam["camera_z"]]), rng=rng,
                               where=f"scene {chunk.scene_id} pose {cam['pose_id']}")
        rows.append({**cam, "camera_z": float(pano.camera_xyz[2]), "pitch_deg": float(pano.pitch_deg),
                     **encode_panorama(pano, cfg.png_compress_level)})
    return pa.Table.from_pylist(rows, schema=VIEWS)


def write_views_chunk(table: pa.Table, chunk: ViewsChunk, cfg: ViewsParams, out_dir: str | Path) -> Path:
    """Write one chunk's rows as ``samples/split=S/scene_id=ID/part-<index>.parquet`` in ``out_dir``."""
    return write_partition(table, samples_dir(out_dir), VIEWS, part=chunk.index, params=block_dict(cfg))


def finish_views(summary: dict, cfg: ViewsParams, poses_dir: str | Path, out_dir: str | Path) -> Path:
    """Write ``summary.json`` and ``contact_sheet.png``: the first panorama of a few scenes with the
    ego view (the 90-degree crop towards the listener) of one of its pairs."""
    out_dir = Path(out_dir)
    views = read_dataset(samples_dir(out_dir), VIEWS, filter=ds.field("scene_id").isin(
        sorted(set(summary["scenes"]))[: cfg.preview_scenes]))
    panos, egos, seen = [], [], set()
    for row in views.to_pylist():
        if row["scene_id"] in seen:
            continue
        seen.add(row["scene_id"])
        rgb = decode_panorama(row)["rgb"]
        panos.append((f"{row['scene_id']} {row['pose_id']}", rgb))
        pairs = read_dataset(samples_dir(poses_dir), POSES, filter=ds.field("pose_id") == row["pose_id"],
                             partition={"split": row["split"], "scene_id": row["scene_id"]})
        if pairs.num_rows:
            pair = pairs.slice(0, 1).to_pylist()[0]
            caption = (f"{pair['sample_id']}: listener at bearing {pair['direction_deg']:.0f} deg, "
                       f"{pair['distance_m']:.1f} m")
            egos.append((caption, ego_crop(rgb, pair["direction_deg"], cfg.width_px), float(pair["direction_deg"])))
    if panos:
        atomic_write_bytes(out_dir / "contact_sheet.png", contact_sheet(panos, egos))
    return atomic_write_bytes(out_dir / "summary.json", json.dumps(summary, indent=1, sort_keys=True).encode())


def export_view(views_dir: str | Path, scene_id: str, pose_id: str, out_dir: str | Path) -> list[Path]:
    """Write one stored panorama of ``data/views`` as ordinary files (``anavi views export``).

    Parameters
    ----------
    views_dir : the ``views`` stage folder
    scene_id, pose_id : the robot position (``home_0003``, ``home_0003-p00012``)
    out_dir : folder the files go into (created; other files there are kept)

    Returns
    -------
    The written paths (see :func:`anavi.vision.export.view_files`).  Every file's bytes are made before
    the first is written, and each is written atomically, so bad input writes nothing.

    Raises
    ------
    ValueError
        When the scene has no panoramas or the pose is not one of them (names the known ones).
    """
    root = samples_dir(views_dir)
    table = read_dataset(root, VIEWS, partition={"scene_id": scene_id})
    if table.num_rows == 0:
        raise ValueError(f"{root}: no panoramas of scene {scene_id!r}")
    hit = table.filter(pads.field("pose_id") == pose_id)
    if hit.num_rows == 0:
        ids = sorted(table.column("pose_id").to_pylist())
        raise ValueError(f"{root}: scene {scene_id!r} has no pose_id {pose_id!r} ({len(ids)} poses: {ids[0]} .. {ids[-1]})")
    row = hit.slice(0, 1).to_pylist()[0]
    meta = {"scene_id": scene_id, "split": row["split"], "camera_xyz_m": [row["camera_x"], row["camera_y"],
                                                                        row["camera_z"]],
            "pitch_deg": row["pitch_deg"]}
    files = view_files(decode_panorama(row), pose_id, meta)
    out = Path(out_dir)
    return [atomic_write_bytes(out / name, payload) for name, payload in files.items()]
