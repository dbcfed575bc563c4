"""The embedded default end to end: `make repro` in a fresh clone, timed per stage.

Clones this repository into a temporary folder, runs `make repro` there (setup + `dvc repro`), then a
second `dvc repro` (which must do nothing), and writes the ``pipeline`` section of RESULTS.md with
the setup time, each stage's time (from the stages' own "finished in" log lines) and the total.

Usage: ``python benchmarks/bench_pipeline.py`` (about 12 minutes here), or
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


def run_fresh() -> tuple[str, float, float]:
    """(make repro log, its seconds, seconds of the second dvc repro) in a fresh clone."""
    with tempfile.TemporaryDirectory() as d:
        clone = Path(d) / "anavi"
        subprocess.run(["git", "clone", "-q", str(ROOT), str(clone)], check=True)
        t0 = time.perf_counter()
        res = subprocess.run(["make", "repro"], cwd=clone, capture_output=True, text=True)
        total = time.perf_counter() - t0
        if res.returncode:
            raise SystemExit(f"make repro failed:\n{res.stdout[-3000:]}\n{res.stderr[-3000:]}")
        t0 = time.perf_counter()
        again = subprocess.run([str(clone / ".venv/bin/dvc"), "repro"], cwd=clone, capture_output=True, text=True,
                               env={"PATH": f"{clone / '.venv/bin'}:/usr/bin:/bin", "DVC_NO_ANALYTICS": "1"})
        second = time.perf_counter() - t0
        if "Data and pipelines are up to date" not in again.stdout:
            raise SystemExit(f"second dvc repro was not a no-op:\n{again.stdout[-2000:]}")
        return res.stdout + res.stderr, total, second


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--log", type=Path, help="summarise this make repro log instead of running one")
    ap.add_argument("--total-s", type=float, help="wall time of that make repro, s")
    ap.add_argument("--second-s", type=float, help="wall time of the second dvc repro, s")
    args = ap.parse_args()
    if args.log:
        log, total, second = args.log.read_text(), args.total_s, args.second_s
    else:
        log, total, second = run_fresh()
    stages = [(m.group(1), float(m.group(2))) for m in STAGE_LINE.finditer(log)]
    pipeline_s = sum(s for _, s in stages)
    body = [f"Machine: {machine()}. `make repro` in a fresh clone of main (cold Prefect cache), embedded default "
            "params (12 procedural scenes + 1 imported, 1,260 samples, rlr at 5,000 rays, 126 panoramas).", "",
            "| step | seconds |", "|---|---|"]
    body += [f"| `anavi {name}` | {s:.1f} |" for name, s in stages]
    body += [f"| **pipeline (sum of stages)** | **{pipeline_s:.0f}** ({pipeline_s / 60:.1f} min) |"]
    if total:
        body += [f"| setup (venv + install) and DVC | {total - pipeline_s:.0f} |",
                 f"| `make repro` wall time | {total:.0f} ({total / 60:.1f} min) |"]
    if second is not None:
        body += [f"| second `dvc repro` (no-op: \"Data and pipelines are up to date\") | {second:.1f} |"]
    update_section("pipeline", "Embedded default end to end (`make repro`)", "\n".join(body))
    print("\n".join(body))


if __name__ == "__main__":
    main()
