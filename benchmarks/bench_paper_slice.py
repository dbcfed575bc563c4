"""What the paper-scale params cost: a small slice of `params-paper.yaml` run for real, projected to the whole.

Makes a scratch project whose `params.yaml` is `params-paper.yaml` with only its size cut: 2 procedural scenes
(one train, one test; no imported mesh) and ``--fraction`` of the paper's pairs per scene (default 0.1: 500
train and 50 test pairs); everything else as the paper's file says (5,000 rays, one call per label, sources
on the floor, 256 x 1024 panoramas, its checks).  Runs the stages whose cost grows with the pairs --
`scenes`, `poses`, `rir`, `labels`, `views` -- on this machine's local workers and measures each one's wall
and CPU seconds (the whole process tree).  The projection multiplies each stage's core-seconds per pair (per
scene for `scenes`) by the paper's counts (85 scenes; 59 x 5,000 + 26 x 500 pairs) and divides by N workers
for the wall time (the stages fan out over scenes and robot positions; fixed per-stage overhead ignored).
Training is not projected: the paper's models train end to end on a GPU (`benchmarks/RESULTS.md`,
"Training throughput").

Run from the repository root: ``.venv/bin/python benchmarks/bench_paper_slice.py [--fraction 0.1]`` (about
8 minutes on 2 cores at 0.1).  Writes the ``paper_slice`` section of RESULTS.md.
"""

from __future__ import annotations

import argparse
import json
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import yaml

from _results import machine, update_section

ROOT = Path(__file__).resolve().parents[1]
ANAVI = [sys.executable, "-m", "anavi.cli", "--params", "params.yaml"]
STAGES = ("scenes", "poses", "rir", "labels", "views")
WORKERS = (2, 16, 64)


def _log(msg: str) -> None:
    print(msg, file=sys.stderr, flush=True)


def run(cmd: list[str], cwd: Path) -> tuple[float, float]:
    """(wall s, core s) of a command's whole process tree."""
    r0 = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    proc = subprocess.run(cmd, cwd=cwd, capture_output=True, text=True, check=False)
    if proc.returncode:
        raise SystemExit(f"{' '.join(cmd)} failed:\n{proc.stdout[-3000:]}\n{proc.stderr[-3000:]}")
    r1 = resource.getrusage(resource.RUSAGE_CHILDREN)
    return time.perf_counter() - t0, (r1.ru_utime - r0.ru_utime) + (r1.ru_stime - r0.ru_stime)


def slice_params(fraction: float) -> tuple[dict, dict]:
    """(the slice's params, the paper's sizes: scenes, pairs per split)."""
    paper = yaml.safe_load((ROOT / "params-paper.yaml").read_text())
    per_scene = paper["poses"]["samples_per_scene"]
    ratios = paper["scenes"]["split_ratios"]
    sizes = {"scenes": paper["scenes"]["n_scenes"],
             "pairs": {s: ratios[s] * per_scene[s] for s in ("train", "val", "test")}}
    p = json.loads(json.dumps(paper))
    p["scenes"].update(n_scenes=2, split_ratios={"train": 1, "val": 0, "test": 1}, imports=[])
    p["poses"]["samples_per_scene"] = {s: max(1, round(per_scene[s] * fraction)) if s != "val" else 0
                                       for s in ("train", "val", "test")}
    p["views"]["preview_scenes"] = 1
    share = p["poses"]["samples_per_scene"]["test"] / sizes["pairs"]["test"]  # noise pairs in proportion
    checks = p["rir"]["checks"]
    checks["noise_pairs"] = max(1, round(checks["noise_pairs"] * share)) if checks["noise_pairs"] else 0
    return p, sizes


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--fraction", type=float, default=0.1, help="share of the paper's pairs per scene")
    ap.add_argument("--write", action=argparse.BooleanOptionalAction, default=True, help="update RESULTS.md")
    args = ap.parse_args()
    params, sizes = slice_params(args.fraction)
    rows, t_all = [], time.perf_counter()
    with tempfile.TemporaryDirectory() as d:
        folder = Path(d)
        (folder / "params.yaml").write_text(yaml.safe_dump(params, sort_keys=False))
        for stage in STAGES:
            _log(f"anavi {stage} ...")
            rows.append((stage, *run([*ANAVI, stage], folder)))
        labels = json.loads((folder / "data/labels/summary.json").read_text())
    pairs_slice = sum(params["poses"]["samples_per_scene"][s] for s in ("train", "test"))
    pairs_paper = sum(sizes["pairs"].values())
    total_core, lines = 0.0, []
    for stage, wall, core in rows:
        unit, per = ("scene", core / 2) if stage == "scenes" else ("pair", core / pairs_slice)
        proj = per * (sizes["scenes"] if stage == "scenes" else pairs_paper)
        total_core += proj
        lines.append(f"| `{stage}` | {wall:.1f} | {core:.1f} | {per:.3f} per {unit} | {proj / 3600:.1f} |")
    walls = " | ".join(f"{total_core / 3600 / n:.1f} h" for n in WORKERS)
    body = "\n".join([
        f"Written by `benchmarks/bench_paper_slice.py`.  Machine: {machine()}; total run "
        f"{time.perf_counter() - t_all:.0f} s.",
        f"Slice of `params-paper.yaml`: 2 procedural scenes (1 train with "
        f"{params['poses']['samples_per_scene']['train']} pairs, 1 test with "
        f"{params['poses']['samples_per_scene']['test']}: {args.fraction:g} of the paper's pairs per scene), "
        f"everything else as the file says; {labels.get('n_samples', '?')} labelled samples.  Paper scale: "
        f"{sizes['scenes']} scenes, {pairs_paper:,} pairs ({sizes['pairs']['train']:,} train, "
        f"{sizes['pairs']['val']:,} val, {sizes['pairs']['test']:,} test).",
        "",
        "| stage | slice wall s (2 workers) | slice core s | core s per unit | projected core-hours, paper scale |",
        "|---|---:|---:|---:|---:|",
        *lines,
        f"| **all five** | {sum(r[1] for r in rows):.1f} | {sum(r[2] for r in rows):.1f} | | "
        f"**{total_core / 3600:.1f}** |",
        "",
        f"Projected wall time at paper scale on {', '.join(map(str, WORKERS))} Dask workers (one core each, "
        f"perfect fan-out): {walls} for these stages; training comes on top (a GPU's job).  Each stage's fixed "
        f"cost (imports, worker start: ~10 s) is counted as cost per pair here, and views render per robot "
        f"position, of which the paper's density has fewer per pair: the projection is an upper bound.",
    ])
    print(body)
    if args.write:
        update_section("paper_slice", "Paper scale: a measured slice and its projection", body)


if __name__ == "__main__":
    main()
