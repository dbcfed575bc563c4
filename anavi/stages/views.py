"""The ``views`` stage: a panorama (RGB, metric depth, material and category ids) per robot position."""

from __future__ import annotations

import json
import time
from pathlib import Path

import numpy as np
import pyarrow as pa

from anavi.config import (
    PosesParams,
    ViewsParams,
    block_dict,
)
from anavi.io import atomic_write_bytes, write_partition
from anavi.schemas import POSES, VIEWS
from anavi.stages.common import (
    log,
    read_scenes,
    samples_dir,
    stable_seed,
)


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


def plan_views(poses_dir: str | Path, scenes_dir: str | Path) -> list[dict]:
    """One unit per scene: its row of the scenes table (the views of a scene share one renderer)."""
    from anavi.io import read_dataset

    scenes = read_scenes(scenes_dir).to_pylist()
    present = set(read_dataset(samples_dir(poses_dir), POSES).column("scene_id").to_pylist())
    return [s for s in scenes if s["scene_id"] in present]


def build_views(scene: dict, cfg: ViewsParams, poses_cfg: PosesParams, reciprocity: bool,
                scenes_dir: str | Path, poses_dir: str | Path, out_dir: str | Path) -> dict:
    """Render the panorama (RGB, metric depth, material and category ids) at every robot position
    of one scene; writes ``samples/split=S/scene_id=ID/part-0.parquet``; returns counts and timing."""
    import pyarrow.dataset as ds

    from anavi.io import read_dataset
    from anavi.scenes.layout import SceneLayout
    from anavi.scenes.mesh import MeshError, SceneMesh, sha256_file
    from anavi.vision import Renderer, ceiling_lights, encode_panorama

    sid = scene["scene_id"]
    mesh_path = Path(scenes_dir) / scene["mesh_path"]
    if not mesh_path.is_file():
        raise MeshError(f"{mesh_path}: mesh of scene {sid} not found")
    if sha256_file(mesh_path) != scene["mesh_sha256"]:
        raise MeshError(f"{mesh_path}: sha256 differs from scenes.parquet (re-run the scenes stage)")
    t0 = time.perf_counter()
    mesh = SceneMesh.load(mesh_path)
    layout = SceneLayout.load(Path(scenes_dir) / scene["layout_path"])
    poses = read_dataset(samples_dir(poses_dir), POSES, filter=ds.field("scene_id") == sid)
    cams = robot_positions(poses, poses_cfg.camera_height_m, reciprocity)
    renderer = Renderer(mesh, cfg, lights_xyz=ceiling_lights(mesh, layout))
    rng = np.random.default_rng(stable_seed(cfg.randomisation.seed, "views", sid))
    rows = []
    xyz = np.array([[c["camera_x"], c["camera_y"], c["camera_z"]] for c in cams])
    for cam, pano in zip(cams, renderer.iter_render(xyz, rng=rng, where=f"scene {sid}")):  # one in memory
        rows.append({**cam, "camera_z": float(pano.camera_xyz[2]), "pitch_deg": float(pano.pitch_deg),
                     **encode_panorama(pano, cfg.png_compress_level)})
    write_partition(pa.Table.from_pylist(rows, schema=VIEWS), samples_dir(out_dir), VIEWS, params=block_dict(cfg))
    seconds = time.perf_counter() - t0
    log.info("views %s: %d panoramas in %.2f s", sid, len(rows), seconds)
    return {"scene_id": sid, "split": scene["split"], "n_views": len(rows), "seconds": round(seconds, 3)}


def finish_views(summaries: list[dict], cfg: ViewsParams, poses_dir: str | Path, out_dir: str | Path) -> Path:
    """Write ``summary.json`` and ``contact_sheet.png``: panoramas of a few scenes with the ego views
    (90-degree crops towards the listener) of one pair each."""
    import pyarrow.dataset as ds

    from anavi.io import read_dataset
    from anavi.vision import contact_sheet, decode_panorama, ego_crop

    out_dir = Path(out_dir)
    panos, egos = [], []
    for summ in sorted(summaries, key=lambda s: s["scene_id"])[: cfg.preview_scenes]:
        sid = summ["scene_id"]
        views = read_dataset(samples_dir(out_dir), VIEWS, filter=ds.field("scene_id") == sid)
        if views.num_rows == 0:
            continue
        row = views.slice(0, 1).to_pylist()[0]
        rgb = decode_panorama(row)["rgb"]
        pairs = read_dataset(samples_dir(poses_dir), POSES, filter=ds.field("pose_id") == row["pose_id"])
        panos.append((f"{sid} {row['pose_id']}", rgb))
        if pairs.num_rows:
            pair = pairs.slice(0, 1).to_pylist()[0]
            egos.append((f"{pair['sample_id']}: listener at {pair['direction_deg']:.0f} deg, "
                         f"{pair['distance_m']:.1f} m", ego_crop(rgb, pair["direction_deg"], cfg.width_px)))
    if panos:
        atomic_write_bytes(out_dir / "contact_sheet.png", contact_sheet(panos, egos))
    total = {"n_views": sum(s["n_views"] for s in summaries), "scenes": summaries,
             "seconds": round(sum(s["seconds"] for s in summaries), 2)}
    return atomic_write_bytes(out_dir / "summary.json", json.dumps(total, indent=1, sort_keys=True).encode())
