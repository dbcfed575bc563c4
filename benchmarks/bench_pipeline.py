"""The embedded default end to end: `make repro` in a fresh clone, timed per stage.

Clones this repository into a temporary folder, runs `make install` there (the setup), then `make repro`
(`dvc repro` of every stage, scenes -> report), then a second `dvc repro` (which must do nothing), and
writes the ``pipeline`` section of RESULTS.md with the setup time, each DVC stage's time (from the
stages' own "finished in" log lines, named by DVC's "Running stage" lines), the pipeline's wall time
(`make repro` after the install, setup excluded) and the dataset sizes.

Usage: ``python benchmarks/bench_pipeline.py`` (about 15 minutes here), or
``python benchmarks/bench_pipeline.py --log LOG --total-s S`` to summarise an existing `make repro` log.
"""

from __future__ import annotations

import argparse
import re
import subprocess
import tempfile
import time
from pathlib import Path

from _results import machine, update_section

ROOT = Path(__file__).resolve().parents[1]
STAGE_LINE = re.compile(r"anavi (\w+) finished in ([0-9.]+) s")
DVC_STAGE = re.compile(r"Running stage '([^']+)'")


def stage_times(log: str) -> list[tuple[str, float]]:
    """(DVC stage name, seconds) per stage, in the order they ran."""
    out, current = [], None
    for line in log.splitlines():
        if m := DVC_STAGE.search(line):
            current = m.group(1)
        elif m := STAGE_LINE.search(line):
            out.append((current or m.group(1), float(m.group(2))))
    return out


def sizes(clone: Path) -> str:
    """The dataset the run made: scenes, samples, panoramas, models, map cells."""
    import json

    def read(p):
        f = clone / p
        return json.loads(f.read_text()) if f.is_file() else {}

    labels, views, maps = read("data/labels/summary.json"), read("data/views/summary.json"), read("data/maps/summary.json")
    n_scenes = len(list((clone / "data/scenes/meshes").glob("*.ply")))
    n_models = len([d for d in (clone / "data/train").iterdir() if d.is_dir()]) if (clone / "data/train").is_dir() else 0
    return (f"{n_scenes} scenes, {labels.get('n_samples', '?')} labelled samples, {views.get('n_views', '?')} panoramas, "
            f"{n_models} models, {maps.get('n_cells', maps.get('cells', '?'))} map cells")


def run_fresh() -> tuple[str, float, float, float, str]:
    """(make repro log, setup s, make repro s, second dvc repro s, dataset sizes) in a fresh clone."""
    with tempfile.TemporaryDirectory() as d:
        clone = Path(d) / "anavi"
        subprocess.run(["git", "clone", "-q", str(ROOT), str(clone)], check=True)
        t0 = time.perf_counter()
        subprocess.run(["make", "install"], cwd=clone, capture_output=True, text=True, check=True)
        setup = time.perf_counter() - t0
        t0 = time.perf_counter()
        res = subprocess.run(["make", "repro"], check=False, cwd=clone, capture_output=True, text=True)
        total = time.perf_counter() - t0
        if res.returncode:
            raise SystemExit(f"make repro failed:\n{res.stdout[-3000:]}\n{res.stderr[-3000:]}")
        t0 = time.perf_counter()
        again = subprocess.run([str(clone / ".venv/bin/dvc"), "repro"], check=False, cwd=clone, capture_output=True, text=True,
                               env={"PATH": f"{clone / '.venv/bin'}:/usr/bin:/bin", "DVC_NO_ANALYTICS": "1"})
        second = time.perf_counter() - t0
        if "Data and pipelines are up to date" not in again.stdout:
            raise SystemExit(f"second dvc repro was not a no-op:\n{again.stdout[-2000:]}")
        return res.stdout + res.stderr, setup, total, second, sizes(clone)


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--log", type=Path, help="summarise this make repro log instead of running one")
    ap.add_argument("--setup-s", type=float, help="wall time of the install, s")
    ap.add_argument("--total-s", type=float, help="wall time of that make repro (after the install), s")
    ap.add_argument("--second-s", type=float, help="wall time of the second dvc repro, s")
    ap.add_argument("--sizes", default="", help="dataset sizes text")
    args = ap.parse_args()
    if args.log:
        log, setup, total, second, made = args.log.read_text(), args.setup_s, args.total_s, args.second_s, args.sizes
    else:
        log, setup, total, second, made = run_fresh()
    stages = stage_times(log)
    pipeline_s = sum(s for _, s in stages)
    body = [(f"Machine: {machine()}. `make install` then `make repro` in a fresh clone of main (cold Prefect "
            f"cache), embedded default params: {made}."), "",
            "| step | seconds |", "|---|---|"]
    if setup:
        body += [f"| setup: `make install` (venv, pip install, excluded from the pipeline time) | {setup:.0f} |"]
    body += [f"| `{name}` | {s:.1f} |" for name, s in stages]
    body += [f"| sum of the stages' own times | {pipeline_s:.0f} ({pipeline_s / 60:.1f} min) |"]
    if total:
        body += [(f"| **pipeline: `make repro` wall time after the install (scenes -> report, with DVC's own work)** | "
                 f"**{total:.0f} ({total / 60:.1f} min)** |")]
    if second is not None:
        body += [f"| second `dvc repro` (no-op: \"Data and pipelines are up to date\") | {second:.1f} |"]
    update_section("pipeline", "Embedded default end to end (`make repro`)", "\n".join(body))
    print("\n".join(body))


if __name__ == "__main__":
    main()
