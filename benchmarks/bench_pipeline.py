"""The embedded default end to end: `make repro` in a fresh clone, timed per stage.

Clones this repository into a temporary folder, runs `make install` there (the setup), then `make repro`
(`dvc repro` of every stage, scenes -> report), then a second `dvc repro` (which must do nothing), and
writes the ``pipeline`` section of RESULTS.md with the setup time, each DVC stage's time (from the
stages' own "finished in" log lines, named by DVC's "Running stage" lines), the pipeline's wall time
(`make repro` after the install, setup excluded), the dataset sizes, each stage's fixed overhead (its time
outside the fan-out of its units, see :func:`stage_times`) and the labelled samples per core-second of
``rir`` + ``labels`` and the ``rir`` stage's wall time against its engine time per worker (from its run
record, ``data/rir.run.json``).

Usage: ``python benchmarks/bench_pipeline.py`` (about 70 minutes on 2 cores at the embedded default), or
``python benchmarks/bench_pipeline.py --log LOG --total-s S --project DIR [--note TEXT]`` to summarise an
existing `dvc repro` log of the project in DIR.
"""

from __future__ import annotations

import argparse
import json
import re
import subprocess
import tempfile
import time
from pathlib import Path

from _results import machine, update_section

ROOT = Path(__file__).resolve().parents[1]
STAGE_LINE = re.compile(r"anavi (\w+) finished in ([0-9.]+) s")
DVC_STAGE = re.compile(r"Running stage '([^']+)'")
FAN_OUT_DONE = re.compile(r"\(100%\) after ([0-9.]+) s")


def stage_times(log: str) -> list[tuple[str, float, float | None]]:
    """(DVC stage name, seconds, seconds of its fan-out or None) per stage, in the order they ran.

    The fan-out time is the stage's progress line at 100 % ("N/N units (100%) after S s": from the first
    unit submitted to the last one done), summed over the stage's fan-outs (``evaluate`` has two: its
    models, then its map scenes); the rest of the command's time is its fixed overhead (interpreter and
    imports, params, the Prefect API and flow run, task runner start and stop, planning and the final
    writes).  Stages without a fan-out (one unit) have None."""
    out, current, fan_out = [], None, None
    for line in log.splitlines():
        if m := DVC_STAGE.search(line):
            current, fan_out = m.group(1), None
        elif m := FAN_OUT_DONE.search(line):
            fan_out = (fan_out or 0.0) + float(m.group(1))
        elif m := STAGE_LINE.search(line):
            out.append((current or m.group(1), float(m.group(2)), fan_out))
            fan_out = None
    return out


def labelled_per_core_second(stages: list[tuple[str, float, float | None]], n_samples: int, cores: int = 2) -> str:
    """Rows of data/labels / ((rir + labels stage seconds) x cores): the end-to-end label rate."""
    t = {name: s for name, s, _ in stages}
    if "rir" not in t or "labels" not in t or not n_samples:
        return ""
    rate = n_samples / ((t["rir"] + t["labels"]) * cores)
    return (f"Labelled samples per core-second over all splits: {n_samples:,} rows of `data/labels` / "
            f"(({t['rir']:.0f} s rir + {t['labels']:.0f} s labels) x {cores} cores) = **{rate:.2f}**.")


def rir_engine(clone: Path) -> dict:
    """The ``rir`` run record's engine facts (engine seconds of the computed chunks, workers, fan-out
    seconds), {} when absent or when chunks came from the cache (their engine time is another run's)."""
    f = clone / "data/rir.run.json"
    facts = json.loads(f.read_text()).get("facts", {}) if f.is_file() else {}
    return facts if facts.get("engine_s") and not facts.get("n_chunks_cached") else {}


def engine_line(stages: list[tuple[str, float, float | None]], engine: dict) -> str:
    """The ``rir`` stage's wall time against its engine time per worker (target 1.15)."""
    t = {name: s for name, s, _ in stages}
    if not engine or "rir" not in t:
        return ""
    per_worker = engine["engine_s"] / engine["workers"]
    return (f"`rir` against its engine: {engine['engine_s']:.0f} s inside the engine's own calls over "
            f"{engine['workers']} workers = {per_worker:.0f} s per worker; stage wall time {t['rir']:.0f} s = "
            f"**{t['rir'] / per_worker:.2f} x** engine time / workers, fan-out {engine['fan_out_s']:.0f} s = "
            f"{engine['fan_out_s'] / per_worker:.2f} x (target: 1.15; the units' own time, engine + mesh, checks "
            f"and IR encoding: {engine['unit_s'] / engine['workers']:.0f} s per worker).")


def n_labelled(clone: Path) -> int:
    """Rows of ``data/labels`` (its summary.json), 0 when absent."""
    f = clone / "data/labels/summary.json"
    return int(json.loads(f.read_text()).get("n_samples", 0)) if f.is_file() else 0


def sizes(clone: Path) -> str:
    """The dataset the run made: scenes, samples, panoramas, models, map cells."""
    def read(p):
        f = clone / p
        return json.loads(f.read_text()) if f.is_file() else {}

    views, maps = read("data/views/summary.json"), read("data/maps/summary.json")
    n_scenes = len(list((clone / "data/scenes/meshes").glob("*.ply")))
    n_models = len([d for d in (clone / "data/train").iterdir() if d.is_dir()]) if (clone / "data/train").is_dir() else 0
    return (f"{n_scenes} scenes, {n_labelled(clone) or '?'} labelled samples, {views.get('n_views', '?')} panoramas, "
            f"{n_models} models, {maps.get('n_cells', maps.get('cells', '?'))} map cells")


def run_fresh() -> tuple[str, float, float, float, str, int, dict]:
    """(make repro log, setup s, make repro s, second dvc repro s, dataset sizes, labelled rows, rir engine
    facts) in a fresh clone."""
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
        return res.stdout + res.stderr, setup, total, second, sizes(clone), n_labelled(clone), rir_engine(clone)


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--log", type=Path, help="summarise this make repro log instead of running one")
    ap.add_argument("--setup-s", type=float, help="wall time of the install, s")
    ap.add_argument("--total-s", type=float, help="wall time of that make repro (after the install), s")
    ap.add_argument("--second-s", type=float, help="wall time of the second dvc repro, s")
    ap.add_argument("--project", type=Path, help="with --log: the project the run wrote (dataset sizes, labelled rows)")
    ap.add_argument("--note", default="", help="with --log: how that run was made (printed above the table)")
    args = ap.parse_args()
    if args.log and not args.log.is_file():
        ap.error(f"--log {args.log}: no such file")
    if args.project and not (args.project / "dvc.yaml").is_file():
        ap.error(f"--project {args.project}: not a project folder (no dvc.yaml)")
    if args.log:
        log, setup, total, second = args.log.read_text(), args.setup_s, args.total_s, args.second_s
        made = sizes(args.project) if args.project else "?"
        rows = n_labelled(args.project) if args.project else 0
        engine = rir_engine(args.project) if args.project else {}
    else:
        log, setup, total, second, made, rows, engine = run_fresh()
    stages = stage_times(log)
    pipeline_s = sum(s for _, s, _ in stages)
    overhead = [s - f for _, s, f in stages if f is not None]
    how = args.note or "`make install` then `make repro` in a fresh clone of main (cold Prefect cache)"
    body = [f"Machine: {machine()}. {how}, embedded default params: {made}.", "",
            "| step | seconds | fan-out (first unit to last) s | outside the fan-out s |", "|---|---:|---:|---:|"]
    if setup:
        body += [f"| setup: `make install` (venv, pip install, excluded from the pipeline time) | {setup:.0f} | | |"]
    body += [f"| `{name}` | {s:.1f} | " + (f"{f:.0f} | {s - f:.0f} |" if f is not None else "- | - |")
             for name, s, f in stages]
    body += [f"| sum of the stages' own times | {pipeline_s:.0f} ({pipeline_s / 60:.1f} min) | | |"]
    if total:
        body += [(f"| **pipeline: `make repro` wall time after the install (scenes -> report, with DVC's own work)** | "
                 f"**{total:.0f} ({total / 60:.1f} min)** | | |")]
    if second is not None:
        body += [f"| second `dvc repro` (no-op: \"Data and pipelines are up to date\") | {second:.1f} | | |"]
    body += ["", ("fan-out: the stage's progress lines at 100 % (first unit submitted to last unit done; evaluate: its models, then its map scenes); outside the "
                  "fan-out: the command's other time, an upper bound on its fixed overhead (interpreter and imports, "
                  "params, the Prefect API and flow run, task runner start and stop, but also single-process work: "
                  "planning, reading inputs, final writes and summaries); '-': a stage of one unit.")]
    if overhead:
        body += [(f"Time outside the fan-out per stage (upper bound on the fixed overhead): median {sorted(overhead)[len(overhead) // 2]:.0f} s, "
                 f"max {max(overhead):.0f} s over {len(overhead)} stages (target: 10 s).")]
    if line := labelled_per_core_second(stages, rows):
        body += [line + "  (target: 6)"]
    if line := engine_line(stages, engine):
        body += [line]
    update_section("pipeline", "Embedded default end to end (`make repro`)", "\n".join(body))
    print("\n".join(body))


if __name__ == "__main__":
    main()
