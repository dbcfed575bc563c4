"""The ``poses`` stage: navigability grid, sampled robot/listener pairs and a preview per scene."""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np
import pyarrow as pa

from anavi.config import (
    PosesParams,
    block_dict,
)
from anavi.io import atomic_write_bytes, write_partition, write_table
from anavi.scenes.layout import SceneLayout
from anavi.scenes.navigability import compute_navigability
from anavi.scenes.sampling import sample_poses
from anavi.schemas import NAVIGABILITY, POSES
from anavi.stages.common import (
    contact_sheet_png,
    load_scene_mesh,
    log,
    read_scenes,
    samples_dir,
    stable_seed,
)


def plan_poses(cfg: PosesParams, scenes_dir: str | Path) -> list[dict]:
    """One unit per scene of the ``scenes`` table of ``scenes_dir``: its row (scene_id, split, paths...); ``cfg``
    does not change the plan."""
    return read_scenes(scenes_dir).to_pylist()


def build_poses(scene: dict, cfg: PosesParams, scenes_dir: str | Path, out_dir: str | Path) -> dict:
    """Navigability grid, sampled robot/listener pairs and the preview picture of one scene.

    Writes ``grids/<scene_id>.npz``, ``previews/<scene_id>.png`` and the scene's partition
    ``samples/split=<split>/scene_id=<scene_id>/part-0.parquet`` into ``out_dir``; returns the scene's row of
    the ``navigability`` table.
    """
    from anavi.scenes.pose_preview import render_poses_png

    scenes_dir, out_dir = Path(scenes_dir), Path(out_dir)
    sid, split = scene["scene_id"], scene["split"]
    t0 = time.perf_counter()
    mesh = load_scene_mesh(scenes_dir / scene["mesh_path"], scene["mesh_sha256"], sid)
    layout = SceneLayout.load(scenes_dir / scene["layout_path"])
    grid = compute_navigability(mesh, layout, cfg, where=f"scene {sid}")
    n = cfg.samples_per_scene.of(split)
    rng = np.random.default_rng(stable_seed(cfg.seed, "poses", sid))
    poses = sample_poses(grid, mesh, cfg, n, rng, sid, split)
    write_partition(poses, samples_dir(out_dir), POSES, params=block_dict(cfg))
    grid_rel, preview_rel = f"grids/{sid}.npz", f"previews/{sid}.png"
    grid.save_npz(out_dir / grid_rel)

    png = render_poses_png(grid, poses, mesh, layout, cfg.preview_pairs, n_centres=cfg.n_centres,
                           title=f"{sid} ({split}): {poses.num_rows} samples")
    atomic_write_bytes(out_dir / preview_rel, png)

    log.info("poses %s: %d samples in %.2f s", sid, poses.num_rows, time.perf_counter() - t0)
    return {
        "scene_id": sid,
        "split": split,
        "grid_path": grid_rel,
        "preview_path": preview_rel,
        **grid.stats(),
        "n_samples": int(poses.num_rows),
    }


def finish_poses(rows: list[dict], cfg: PosesParams, out_dir: str | Path) -> Path:
    """Write ``navigability.parquet`` (one row per scene) and a contact sheet of the previews."""
    out_dir = Path(out_dir)
    rows = sorted(rows, key=lambda r: r["scene_id"])
    table = pa.Table.from_pylist(rows, schema=NAVIGABILITY)
    path = write_table(table, out_dir / "navigability.parquet", NAVIGABILITY, params=block_dict(cfg))
    contact_sheet_png(sorted(out_dir.glob("previews/*.png")), out_dir / "previews.png")
    return path
