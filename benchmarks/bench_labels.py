"""Labelled data per core-second, side by side on the same pairs: a reference-style loop vs anavi.

A small project (procedural scenes of the embedded default's generator, the paper's pose sampling) is
built in a temporary folder with ``anavi scenes`` and ``anavi poses``; every pair is in the train split.
Then, on the same pairs:

* **reference-style loop** -- what the paper's reference generator does: one fresh engine context and one
  5,000-ray ``simulate()`` per pair, sequentially, in one process, then the label; each pair stored twice
  (robot and listener swapped), as the reference did;
* **anavi** -- ``anavi rir`` + ``anavi labels`` as subprocesses (the stages as ``dvc repro`` runs them:
  Prefect flows, 2 Dask workers, the train split's cheap fidelity of ``params.yaml``, reciprocity,
  the calibration check); ``anavi labels --no-correction`` style figures come from ``max_db_raw``.

Core-seconds are CPU seconds (user + system) of the whole process tree (``getrusage`` of the reaped
children), so that 2 workers count twice.  Label error is measured on a subset of pairs against a
20,000-ray x 8-call reference (the mean of 8 successive calls on one context, each robot position's
listeners together): bias (mean error), sd and RMSE per method, for the reference-style label
(5,000 x 1), anavi's cheap training label (raw and with its bias correction) and anavi's test fidelity
(``rir.fidelities`` of the test split, simulated here on the same subset).

Run from the repository root: ``.venv/bin/python benchmarks/bench_labels.py`` (about 25 minutes on 2 cores);
``--quick`` for a smoke run (printed only).  Writes the ``labels-at-scale`` section of RESULTS.md.
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import yaml

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from _results import machine, update_section  # noqa: E402

from anavi.acoustics.backends import make_backend  # noqa: E402
from anavi.acoustics.label_quality import path_type  # noqa: E402
from anavi.acoustics.labels import PARAMETER_KEYS, max_db  # noqa: E402
from anavi.acoustics.material_assignment import scene_acoustics  # noqa: E402
from anavi.config import load_params  # noqa: E402
from anavi.io import read_dataset  # noqa: E402
from anavi.schemas import POSES, labels_schema  # noqa: E402
from anavi.stages.common import read_scenes  # noqa: E402

ANAVI = [sys.executable, "-m", "anavi.cli", "--params", "params.yaml"]


def _log(msg: str) -> None:
    print(msg, file=sys.stderr, flush=True)


def children_cpu_s() -> float:
    r = resource.getrusage(resource.RUSAGE_CHILDREN)
    return r.ru_utime + r.ru_stime


def run(cmd: list[str], cwd: Path) -> tuple[float, float]:
    """(wall s, core s) of a command's whole process tree."""
    c0, t0 = children_cpu_s(), time.perf_counter()
    proc = subprocess.run(cmd, cwd=cwd, capture_output=True, text=True, check=False)
    if proc.returncode:
        raise SystemExit(f"{' '.join(cmd)} failed:\n{proc.stdout[-3000:]}\n{proc.stderr[-3000:]}")
    return time.perf_counter() - t0, children_cpu_s() - c0


def make_project(folder: Path, n_scenes: int, pairs_per_scene: int, calib_pairs: int) -> None:
    params = yaml.safe_load((ROOT / "params.yaml").read_text())
    params["scenes"].update(n_scenes=n_scenes, split_ratios={"train": 1, "val": 0, "test": 0}, imports=[])
    params["poses"]["samples_per_scene"] = {"train": pairs_per_scene, "val": 0, "test": 0}
    params["rir"]["checks"].update(calibration_pairs=calib_pairs, noise_pairs=0)
    (folder / "params.yaml").write_text(yaml.safe_dump(params, sort_keys=False))
    for stage in ("scenes", "poses"):
        run([*ANAVI, stage], folder)


def pose_groups(folder: Path) -> list[tuple[dict, list[dict]]]:
    poses = read_dataset(folder / "data/poses/samples", POSES).sort_by("sample_id").to_pylist()
    groups: dict[str, list[dict]] = {}
    for r in poses:
        groups.setdefault(r["pose_id"], []).append(r)
    return [(rows[0], rows) for _, rows in sorted(groups.items())]


def scene_of(folder: Path, cfg, scene_id: str):
    s = {r["scene_id"]: r for r in read_scenes(folder / "data/scenes").to_pylist()}[scene_id]
    return scene_acoustics(str(folder / "data/scenes" / s["mesh_path"]), s["mesh_sha256"],
                           cfg.materials.model_dump_json(), cfg.allow_default_material, scene_id)


def reference_loop(folder: Path, cfg) -> tuple[dict[str, float], float]:
    """Labels (sample_id -> dB) and process CPU seconds of one context and one 5,000-ray call per pair."""
    from anavi.config import FidelityParams

    backend = make_backend(cfg.with_fidelity(FidelityParams(rays=5000)))
    labels, t0 = {}, time.process_time()
    for _, rows in pose_groups(folder):
        mesh, mats = scene_of(folder, cfg, rows[0]["scene_id"])
        for r in rows:
            ir = backend.simulate(mesh, mats, [r["source_x"], r["source_y"], r["source_z"]],
                                  [[r["listener_x"], r["listener_y"], r["listener_z"]]])[0][0]
            labels[r["sample_id"]] = max_db(ir)
    return labels, time.process_time() - t0


def context_labels(folder: Path, cfg, groups, rays: int, calls: int, depth: int | None = None) -> dict[str, np.ndarray]:
    """sample_id -> (calls,) labels, all listeners of a robot position in one context (as anavi simulates)."""
    from anavi.config import FidelityParams

    backend = make_backend(cfg.with_fidelity(FidelityParams(rays=rays, ray_depth=depth, calls=calls)))
    out = {}
    for first, rows in groups:
        mesh, mats = scene_of(folder, cfg, first["scene_id"])
        irs = backend.simulate(mesh, mats, [first["source_x"], first["source_y"], first["source_z"]],
                               [[r["listener_x"], r["listener_y"], r["listener_z"]] for r in rows], calls=calls)
        for k, r in enumerate(rows):
            out[r["sample_id"]] = np.array([max_db(call[k]) for call in irs])
    return out


def error_row(name: str, est: dict[str, float], ref: dict[str, float]) -> str:
    ids = sorted(set(est) & set(ref))
    e = np.array([est[i] - ref[i] for i in ids])
    return (f"| {name} | {len(ids)} | {e.mean():+.2f} ± {e.std(ddof=1) / np.sqrt(len(e)):.2f} | {e.std(ddof=1):.2f} | "
            f"{np.sqrt((e ** 2).mean()):.2f} |")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="tiny smoke run, printed only")
    args = ap.parse_args()
    n_scenes, per_scene, calib, n_ref_poses = (2, 20, 10, 2) if args.quick else (8, 60, 30, 4)
    ref_rays, ref_calls = (2000, 2) if args.quick else (20000, 8)
    t_all = time.perf_counter()
    with tempfile.TemporaryDirectory(prefix="anavi-bench-labels-") as d:
        folder = Path(d)
        shutil.copytree(ROOT / "data" / "imports", folder / "data" / "imports")
        env_home = folder / ".prefect"
        os.environ.update(PREFECT_HOME=str(env_home), PREFECT_SERVER_ANALYTICS_ENABLED="false", DO_NOT_TRACK="1",
                          PREFECT_LOGGING_LEVEL="CRITICAL")
        _log("building scenes and poses ...")
        make_project(folder, n_scenes, per_scene, calib)
        cfg = load_params(folder / "params.yaml").rir
        groups = pose_groups(folder)
        n_pairs = sum(len(rows) for _, rows in groups)
        _log(f"{n_pairs} pairs; reference-style loop ...")
        ref_style, ref_style_s = reference_loop(folder, cfg)
        _log(f"  {ref_style_s:.0f} CPU s; anavi rir + labels ...")
        rir_wall, rir_cpu = run([*ANAVI, "rir"], folder)
        lab_wall, lab_cpu = run([*ANAVI, "labels"], folder)
        labels = read_dataset(folder / "data/labels/samples", labels_schema(PARAMETER_KEYS)).to_pandas()
        summary = json.loads((folder / "data/labels/summary.json").read_text())
        forward = labels[~labels.swapped].set_index("sample_id")
        # error against the long reference on a subset of robot positions (all their listeners)
        rng = np.random.default_rng(0)
        sub = [groups[i] for i in sorted(rng.choice(len(groups), min(n_ref_poses, len(groups)), replace=False))]
        _log(f"reference {ref_rays} rays x {ref_calls} calls on {sum(len(r) for _, r in sub)} pairs ...")
        t0 = time.process_time()
        truth = {k: float(v.mean()) for k, v in context_labels(folder, cfg, sub, ref_rays, ref_calls).items()}
        truth_s = time.process_time() - t0
        test_fid = cfg.fidelity("test")
        t0 = time.process_time()
        test_lab = context_labels(folder, cfg, sub, test_fid.rays, test_fid.calls, test_fid.ray_depth)
        test_s = (time.process_time() - t0) / max(1, sum(len(r) for _, r in sub))
        kinds = {r["sample_id"]: path_type(r["line_of_sight"], r["same_room"]) for _, rows in sub for r in rows}

    n_ref_samples = 2 * len(ref_style)  # the reference stored every pair twice (swapped), as anavi does
    ref_rate = n_ref_samples / ref_style_s
    anavi_rate = len(labels) / (rir_cpu + lab_cpu)
    cheap = cfg.fidelity("train")
    cal = summary.get("calibration") or {}
    lines = [
        f"Machine: {machine()}; total run {time.perf_counter() - t_all:.0f} s.  {n_scenes} procedural scenes of the "
        f"embedded default's generator, {n_pairs} robot/listener pairs of the paper's sampling (all in the train split).",
        "",
        "| method | setting | labelled samples | core-s | wall s | **samples per core-second** |",
        "|---|---|---:|---:|---:|---:|",
        f"| reference-style loop | 1 context + one 5,000-ray call per pair, sequential, stored twice | {n_ref_samples:,} | "
        f"{ref_style_s:.0f} | {ref_style_s:.0f} | {ref_rate:.2f} |",
        f"| `anavi rir` + `anavi labels` | train fidelity {cheap.rays} rays, depth {cheap.ray_depth or cfg.rlr.indirect_ray_depth}, "
        f"{cheap.calls} call, reciprocity, + {cal.get('n_pairs', 0)} calibration pairs at the test fidelity | "
        f"{len(labels):,} | {rir_cpu + lab_cpu:.0f} | {rir_wall + lab_wall:.0f} | **{anavi_rate:.2f}** "
        f"({anavi_rate / ref_rate:.1f}x) |",
        "",
        f"anavi's stages in detail: `rir` {rir_wall:.0f} s wall / {rir_cpu:.0f} core-s, `labels` {lab_wall:.0f} s wall / "
        f"{lab_cpu:.0f} core-s (each includes its process start, imports and Prefect's start-up).  "
        f"The test fidelity ({test_fid.rays} rays x {test_fid.calls} calls) costs {test_s:.2f} core-s per pair here.",
        "",
        f"Label error against {ref_rays:,} rays x {ref_calls} calls ({len(truth)} pairs of {len(sub)} robot positions, "
        f"{truth_s:.0f} CPU s), dB:",
        "",
        "| label | pairs | bias ± se | sd | RMSE |",
        "|---|---:|---:|---:|---:|",
        error_row("reference-style (5,000 rays x 1 call, own context per pair)", ref_style, truth),
        error_row(f"anavi train label, raw ({cheap.rays} rays, depth {cheap.ray_depth}, x {cheap.calls})",
                  forward.max_db_raw.to_dict(), truth),
        error_row("anavi train label, bias-corrected" + ("" if cal.get("applied") else " (correction not applied)"),
                  forward.max_db.to_dict(), truth),
        error_row(f"anavi test fidelity ({test_fid.rays} rays x {test_fid.calls} calls)",
                  {k: float(v.mean()) for k, v in test_lab.items()}, truth),
        "",
        "Per path type (anavi train label, raw - reference, dB): " + "; ".join(
            f"{t} {np.mean([forward.max_db_raw[i] - truth[i] for i in truth if kinds[i] == t]):+.2f} "
            f"(n={sum(kinds[i] == t for i in truth)})" for t in ("line_of_sight", "same_room", "other_room")
            if any(kinds[i] == t for i in truth)) + ".",
        "",
        f"Calibration in the run: {cal.get('reason', 'none')}; bias per path type (reference - cheap, dB): "
        + ", ".join(f"{t} {v['mean_db']:+.2f}" for t, v in (cal.get("bias_db") or {}).items() if v.get("mean_db") is not None)
        + ".",
    ]
    body = "\n".join(lines)
    print(body)
    if not args.quick:
        update_section("labels-at-scale", "Labelled data at scale: samples per core-second and label error", body)


if __name__ == "__main__":
    main()
