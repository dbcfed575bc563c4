"""Fixed overhead of a stage run: start-up to the first unit and last unit to exit, on a small ``anavi rir``.

A small project (3 procedural homes + the imported living room, 24/12/12 samples per scene split, 4
listeners per robot, 500-ray 1 s IRs, 2 robot positions per chunk, 2 local Dask workers) is made once
with ``anavi scenes`` and ``anavi poses``.  Then ``anavi rir`` runs as a fresh process, ``--repeats``
times per variant, the variants interleaved, each with a cold Prefect result cache
(``PREFECT_TASKS_REFRESH_CACHE``) and its own ``PREFECT_HOME`` (its database warmed by one discarded run):

* ``before`` (with ``--before REV``, a commit that reads this ``rir`` block: ``fidelities``, ``checks``):
  the code of commit REV (a temporary clone), no Prefect API
  configured: the stage's temporary API server, and one per Dask worker.  Its temporary servers get
  120 s to start (``PREFECT_SERVER_EPHEMERAL_STARTUP_TIMEOUT_SECONDS``; Prefect's 20 s default fails
  on a busy 2-core machine).
* ``after``: this tree, no API configured: one temporary server per stage run (``flows/api.py``),
  booting while the command imports its flow and starts its Dask workers (``flows/cluster.py``).
* ``after, server``: this tree reporting to a running Prefect server (``PREFECT_API_URL``).
* ``after, server + cluster``: as ``after, server``, and a warm local Dask cluster shared by the stage
  runs (``ANAVI_DASK_CLUSTERS``, :func:`flows.cluster.share`): what ``make repro`` gives its stages
  (``python -m flows.api dvc repro`` starts both once).

Timeline of a run (wall clock): the process starts at t0 and exits at t1; chunk k's Parquet part is
written (in the stage's process) when its result arrives.  Each chunk's engine time is measured apart
in this process (``stages.simulate_chunk``, warm, one at a time).  Start-up to first unit = first part
written - t0 - that chunk's engine time (when the first unit started, had it run at that speed);
last unit to exit = t1 - last part written; fixed overhead = wall - sum of engine times / workers.

Usage: ``python benchmarks/bench_overhead.py [--before REV] [--repeats 3]``; writes the ``overhead``
section of ``benchmarks/RESULTS.md``.
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import yaml
from _results import machine, update_section

ROOT = Path(__file__).resolve().parents[1]
SMALL = {
    "scenes": {"seed": 7, "n_scenes": 3, "office_fraction": 0.0, "n_spaces": [2, 4], "home_area_m2": [30, 45],
               "imports": [{"path": "data/imports/pffdtd_living_room/pffdtd_living_room.obj",
                            "scene_id": "pffdtd_living_room", "split": "test", "units": "m", "up_axis": "z",
                            "mapping": "data/imports/pffdtd_living_room/mapping.yaml"}],
               "task_runner": {"kind": "threads", "workers": 2}},
    "poses": {"samples_per_scene": {"train": 24, "val": 12, "test": 12}, "listeners_per_robot": 4,
              "task_runner": {"kind": "threads", "workers": 2}},
    # one 500-ray call per pair, no label checks (only label chunks: one Parquet part per chunk)
    "rir": {"rlr": {"max_ir_length_s": 1.0}, "fidelities": {"cheap": {"rays": 500}, "reference": {"rays": 500}},
            "checks": {"calibration_pairs": 0, "noise_pairs": 0}, "chunk_poses": 2,
            "task_runner": {"kind": "dask", "workers": 2, "retries": 2, "retry_delay_s": 0.2}},
}
WORKERS = SMALL["rir"]["task_runner"]["workers"]


def env_for(tree: Path, home: Path, **extra: str) -> dict[str, str]:
    env = {k: v for k, v in os.environ.items() if not k.startswith(("PREFECT_", "ANAVI_"))}
    env.update(PYTHONPATH=str(tree), PREFECT_HOME=str(home), PREFECT_SERVER_ANALYTICS_ENABLED="false",
               DO_NOT_TRACK="1", DVC_NO_ANALYTICS="1", PREFECT_TASKS_REFRESH_CACHE="true")
    env["PATH"] = os.pathsep.join([str(Path(sys.executable).parent), env.get("PATH", "")])
    env.update(extra)
    return env


def run_stage(project: Path, env: dict[str, str], *args: str) -> tuple[float, float]:
    """(t0, t1): wall-clock start and exit of ``anavi ARGS`` in ``project``."""
    t0 = time.time()
    res = subprocess.run([sys.executable, "-m", "anavi.cli", *args], check=False, cwd=project, env=env,
                         capture_output=True, text=True, timeout=1800)
    t1 = time.time()
    if res.returncode:
        raise SystemExit(f"anavi {' '.join(args)} failed:\n{res.stderr[-3000:]}")
    return t0, t1


def engine_times(project: Path) -> dict[tuple[str, int], float]:
    """Engine seconds of every chunk of the project's rir plan, measured one at a time in this process."""
    from anavi import stages
    from anavi.config import load_params

    cfg = load_params(project / "params.yaml").rir
    chunks = stages.plan_rir(cfg, project / "data/poses", project / "data/scenes")
    stages.simulate_chunk(chunks[0], cfg)  # warm: imports, engine library
    out = {}
    for c in chunks:
        t = time.perf_counter()
        stages.simulate_chunk(c, cfg)
        out[(c.scene_id, c.index)] = time.perf_counter() - t
    return out


def timeline(out: Path, t0: float, t1: float, engine: dict[tuple[str, int], float]) -> dict[str, float]:
    parts = {}
    for p in (out / "samples").glob("split=*/scene_id=*/part-*.parquet"):
        scene = p.parent.name.split("=", 1)[1]
        parts[(scene, int(p.stem.split("-", 1)[1]))] = p.stat().st_mtime
    assert set(parts) == set(engine), "the run wrote other chunks than planned"
    first = min(parts, key=parts.__getitem__)
    wall = t1 - t0
    ideal = sum(engine.values()) / WORKERS
    return {"wall": wall, "first": parts[first] - t0 - engine[first], "last": t1 - max(parts.values()),
            "fixed": wall - ideal, "ideal": ideal}


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--before", default=None, help="git revision to compare with (its code runs the same stage)")
    ap.add_argument("--repeats", type=int, default=3)
    args = ap.parse_args()
    load = os.getloadavg()
    with tempfile.TemporaryDirectory(prefix="anavi-overhead-") as tmp:
        tmp = Path(tmp)
        project = tmp / "project"
        (project / "data").mkdir(parents=True)
        subprocess.run(["cp", "-r", str(ROOT / "data/imports"), str(project / "data/imports")], check=True)
        (project / "params.yaml").write_text(yaml.safe_dump(SMALL, sort_keys=False))
        variants: dict[str, dict[str, str]] = {}
        if args.before:
            clone = tmp / "before"
            subprocess.run(["git", "clone", "-q", str(ROOT), str(clone)], check=True)
            subprocess.run(["git", "-C", str(clone), "checkout", "-q", args.before], check=True)
            variants["before"] = env_for(clone, tmp / "home-before",
                                         PREFECT_SERVER_EPHEMERAL_STARTUP_TIMEOUT_SECONDS="120")
        variants["after"] = env_for(ROOT, tmp / "home-after")
        sys.path.insert(0, str(ROOT))
        from flows import cluster
        from flows.api import LocalApi  # a running Prefect server (Prefect's server app on a free port)

        server_env = env_for(ROOT, tmp / "home-server")
        saved_home = os.environ.get("PREFECT_HOME")
        os.environ["PREFECT_HOME"] = server_env["PREFECT_HOME"]
        api = LocalApi()
        try:
            variants["after, server"] = {**server_env, "PREFECT_API_URL": api.wait()}
            here = os.getcwd()
            os.chdir(project)  # the stage runs there: a shared cluster serves its working directory only
            try:
                cluster.share([WORKERS], [m for st in cluster.DASK_STAGES for m in cluster.stage_modules(st)])
            finally:
                os.chdir(here)
            variants["after, server + cluster"] = {**variants["after, server"],
                                                   cluster.SHARED_ENV: os.environ[cluster.SHARED_ENV]}
            run_stage(project, variants["after"], "scenes")
            run_stage(project, variants["after"], "poses")
            engine = engine_times(project)
            for env in variants.values():  # warm each variant's database (migrations) and imports
                run_stage(project, env, "rir", "--out", str(tmp / "warm"))
            runs: dict[str, list[dict[str, float]]] = {k: [] for k in variants}
            labels: dict[str, list[float]] = {k: [] for k in variants}
            for r in range(args.repeats):
                for name, env in variants.items():
                    out = tmp / f"rir-{r}-{len(runs[name])}-{name.replace(', ', '-')}"
                    t0, t1 = run_stage(project, env, "rir", "--out", str(out))
                    runs[name].append(timeline(out, t0, t1, engine))
                    t0, t1 = run_stage(project, env, "labels", "--rir", str(out), "--out", str(out) + "-labels")
                    labels[name].append(t1 - t0)
                    print(name, {k: round(v, 1) for k, v in runs[name][-1].items()}, f"labels {labels[name][-1]:.1f} s",
                          flush=True)
        finally:
            cluster.shutdown()
            os.environ.pop(cluster.SHARED_ENV, None)
            api.close()
            if saved_home is None:
                os.environ.pop("PREFECT_HOME", None)
            else:
                os.environ["PREFECT_HOME"] = saved_home
    med = {k: {m: statistics.median(r[m] for r in v) for m in v[0]} for k, v in runs.items()}
    n_chunks, engine_s = len(engine), sum(engine.values())
    head = (f"Machine: {machine()}; load average at the start {load[0]:.1f} / {load[1]:.1f} / {load[2]:.1f} "
            f"(1 / 5 / 15 min: the machine is shared).  A small `anavi rir`: {n_chunks} chunks, "
            f"{engine_s:.1f} s of engine time in all ({engine_s / WORKERS:.1f} s on {WORKERS} workers); medians of "
            f"{args.repeats} fresh processes per variant, interleaved, cold result cache.")
    columns = ("| variant | wall s | start-up to first unit s | last unit to exit s "
               "| fixed overhead s (wall - engine/workers) | `anavi labels` wall s |")
    body = [head, "", columns, "|---|---|---|---|---|---|"]
    what = {"before": f"before ({args.before}): a temporary API in the stage and in each Dask worker",
            "after": "after: one temporary API per stage run, booting while the imports run and the Dask workers start",
            "after, server": "after, with a running server (`PREFECT_API_URL`)",
            "after, server + cluster": ("after, with a running server and a warm shared Dask cluster "
                                        "(`python -m flows.api`, what `make repro` runs)")}
    for k, m in med.items():
        body.append(f"| {what[k]} | {m['wall']:.1f} | {m['first']:.1f} | {m['last']:.1f} | {m['fixed']:.1f} | "
                    f"{statistics.median(labels[k]):.1f} |")
    body += ["", ("Start-up to first unit = first chunk written - process start - that chunk's engine time; last unit "
                  "to exit = process exit - last chunk written.  Method: the docstring of `benchmarks/bench_overhead.py`.")]
    update_section("overhead", "Fixed overhead per stage run (Prefect API, workers)", "\n".join(body))
    print("\n".join(body))


if __name__ == "__main__":
    main()
