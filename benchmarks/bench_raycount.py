"""Ray-count study of the RLR backend: label bias, label noise and cost per labelled sample.

Scene: :func:`anavi.scenes.analytic_boxes.three_rooms` (13 x 8.5 m flat, 4 rooms joined by
doorways, 5 furniture boxes; 240 triangles, database materials).  13 robot-listener pairs (robot
0.3 m, listener 1.5 m above the floor) from 2 robot positions (all listeners of a robot share one
engine context, as in the pipeline): 4 in the same room, 4 in another room with line of sight through
a doorway, 5 in another room without line of sight (behind a wall: sound arrives round the
doorway's edges and through the wall).

Reference: the mean label over calls 9-16 of one context at 20,000 rays.  Each ray count R gets 8
successive calls on a fresh context (at 20,000 rays: calls 1-8 of the reference context, so they do
not overlap the reference).  A K-call average is the mean label of a block of K successive calls
(blocks 1..8/K).  Per (R, K):

* bias: mean over pairs and blocks of (K-call mean - reference), dB, with its standard error over
  pairs;
* noise: pooled within-pair sd of the K-call means, dB (the random error of one labelled sample);
* cost: K x wall time per RIR at R rays, s, 1 thread.

Also: raw engine time of ``simulate()`` vs the backend's ``simulate()`` (overhead), and the
pyroomacoustics backend (default params) on the same pairs: time per RIR and label offset vs RLR.

Run from the repository root: ``.venv/bin/python benchmarks/bench_raycount.py`` (9.5 minutes on
a shared 2-core Xeon under load); ``--quick`` for a smoke run (printed only).  Prints a markdown report
and writes it as the ``raycount`` section of ``benchmarks/RESULTS.md``.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from _results import machine, update_section

from anavi.acoustics.backends.pra import PyroomacousticsBackend, wall_polygons
from anavi.acoustics.backends.rlr import RlrBackend
from anavi.acoustics.material_assignment import MaterialTable
from anavi.config import PyroomacousticsParams, RlrParams
from anavi.scenes.analytic_boxes import three_rooms

try:
    from anavi.acoustics.labels import max_db as _max_db
except ImportError:  # pragma: no cover
    def _max_db(ir):
        power = np.max(np.abs(np.fft.fft(np.asarray(ir, np.float64))) ** 2) / (1.225 * 343.0)
        return float(10 * np.log10(np.clip(power, 1e-12, 10**0.8)) + 120)


def label(ir: np.ndarray) -> float:
    """The paper's max-dB label; 0 dB (the clip floor) for an all-zero IR."""
    return float(_max_db(ir)) if np.any(ir) else 0.0


ROBOT_Z, LISTENER_Z = 0.3, 1.5
# (robot xy, [(listener xy, path type), ...])
GROUPS = [
    ((6.5, 2.5), [((5.0, 4.0), "same room"), ((8.0, 1.8), "same room"), ((7.5, 3.8), "same room"),
                  ((2.0, 1.2), "doorway"), ((11.0, 3.6), "doorway"), ((9.0, 7.0), "doorway"),
                  ((1.5, 4.0), "behind wall"), ((3.0, 6.8), "behind wall"), ((12.0, 7.5), "behind wall")]),
    ((2.0, 2.5), [((3.2, 0.8), "same room"), ((6.0, 0.6), "doorway"),
                  ((11.5, 2.0), "behind wall"), ((10.0, 7.5), "behind wall")]),
]
RAYS = (250, 500, 1000, 2000, 5000, 20000)
KS = (1, 2, 4)
KINDS = ("same room", "doorway", "behind wall")


def _log(msg: str) -> None:
    print(msg, file=sys.stderr, flush=True)


def run_rlr(mesh, table, rays: int, calls: int) -> tuple[np.ndarray, float]:
    """Labels (calls, pairs) and wall time per RIR (s) at ``rays`` indirect rays, 1 thread."""
    backend = RlrBackend(RlrParams(indirect_ray_count=rays, thread_count=1))
    cols, seconds, n_rirs = [], 0.0, 0
    for robot, listeners in GROUPS:
        src = np.array([*robot, ROBOT_Z])
        lis = np.array([[*xy, LISTENER_Z] for xy, _ in listeners])
        t0 = time.perf_counter()
        irs = backend.simulate(mesh, table, src, lis, calls=calls)
        seconds += time.perf_counter() - t0
        n_rirs += calls * len(lis)
        cols.append(np.array([[label(ir) for ir in call] for call in irs]))
    return np.concatenate(cols, axis=1), seconds / n_rirs


def block_means(labels: np.ndarray, k: int) -> np.ndarray:
    """(calls // k, pairs) means of successive blocks of ``k`` calls."""
    n = labels.shape[0] // k
    return labels[: n * k].reshape(n, k, -1).mean(axis=1)


def _noise(means: np.ndarray) -> float:
    return float(np.sqrt(means.var(axis=0, ddof=1).mean())) if len(means) > 1 else float("nan")


def stats(labels: np.ndarray, reference: np.ndarray, k: int, kinds: list[str]) -> dict:
    means = block_means(labels, k)
    diff = means - reference[None]
    per_pair = diff.mean(axis=0)
    by_kind = {kind: _noise(means[:, [i for i, kd in enumerate(kinds) if kd == kind]]) for kind in KINDS}
    return {
        "noise_by_kind": by_kind,
        "bias": float(diff.mean()),
        "bias_se": float(per_pair.std(ddof=1) / np.sqrt(len(per_pair))) if len(per_pair) > 1 else float("nan"),
        "noise": _noise(means),
        "rmse": float(np.sqrt((diff**2).mean())),
        "blocks": len(means),
    }


def engine_overhead(mesh, table, rays: int, repeats: int) -> dict:
    """Time in the engine's ``simulate()`` vs the backend's whole ``simulate`` (1 call)."""
    import rlr_audio_propagation

    spent = {"engine": 0.0}
    original = rlr_audio_propagation.Context

    class TimedContext(original):
        def simulate(self):
            t0 = time.perf_counter()
            super().simulate()
            spent["engine"] += time.perf_counter() - t0

    rlr_audio_propagation.Context = TimedContext
    try:
        backend = RlrBackend(RlrParams(indirect_ray_count=rays))
        robot, listeners = GROUPS[0]
        src = np.array([*robot, ROBOT_Z])
        lis = np.array([[*xy, LISTENER_Z] for xy, _ in listeners])
        t0 = time.perf_counter()
        for _ in range(repeats):
            backend.simulate(mesh, table, src, lis, calls=1)
        total = time.perf_counter() - t0
    finally:
        rlr_audio_propagation.Context = original
    return {"total_s": total / repeats, "engine_s": spent["engine"] / repeats, "listeners": len(lis),
            "overhead_pct": 100.0 * (total - spent["engine"]) / spent["engine"]}


def run_pra(mesh, table, params: PyroomacousticsParams) -> tuple[np.ndarray, float]:
    backend = PyroomacousticsBackend(params)
    labels, seconds, n = [], 0.0, 0
    for robot, listeners in GROUPS:
        src = np.array([*robot, ROBOT_Z])
        lis = np.array([[*xy, LISTENER_Z] for xy, _ in listeners])
        t0 = time.perf_counter()
        irs = backend.simulate(mesh, table, src, lis, calls=1)
        seconds += time.perf_counter() - t0
        n += len(lis)
        labels += [label(ir) for ir in irs[0]]
    return np.array(labels), seconds / n


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="smoke run: few rays and calls (not written)")
    args = ap.parse_args(argv)
    rays = (250, 1000) if args.quick else RAYS
    ref_rays = 2000 if args.quick else 20000
    calls = 4 if args.quick else 8
    ks = (1, 2) if args.quick else KS

    mesh = three_rooms()
    table = MaterialTable.for_mesh(mesh)
    kinds = [kind for _, listeners in GROUPS for _, kind in listeners]
    t_start = time.perf_counter()

    _log(f"reference: {ref_rays} rays x {2 * calls} calls ...")
    ref_all, ref_cost = run_rlr(mesh, table, ref_rays, 2 * calls)
    reference = ref_all[calls:].mean(axis=0)
    results = {}
    for r in rays:
        if r == ref_rays:
            labels, cost = ref_all[:calls], ref_cost
        else:
            _log(f"{r} rays x {calls} calls ...")
            labels, cost = run_rlr(mesh, table, r, calls)
        results[r] = (labels, cost)

    _log("engine overhead ...")
    overhead = engine_overhead(mesh, table, 1000 if args.quick else 5000, 2 if args.quick else 3)
    _log("pyroomacoustics ...")
    pra_params = PyroomacousticsParams(n_rays=2000) if args.quick else PyroomacousticsParams()
    pra_labels, pra_cost = run_pra(mesh, table, pra_params)
    elapsed = time.perf_counter() - t_start

    # ------------------------------------------------------------------ report
    rows, table_rows = [], []
    for r in rays:
        labels, cost = results[r]
        for k in ks:
            s = stats(labels, reference, k, kinds)
            rows.append({"rays": r, "k": k, "cost": k * cost, **s})
    base = next(x for x in rows if x["rays"] == (5000 if 5000 in rays else max(rays)) and x["k"] == 1)
    ok = [x for x in rows if abs(x["bias"]) <= 0.3 and x["noise"] <= base["noise"] + 1e-9]
    best = min(ok, key=lambda x: x["cost"]) if ok else None
    for x in rows:
        mark = " **<- cheapest**" if best is x else ""
        per_kind = " | ".join(f"{x['noise_by_kind'][kind]:.2f}" for kind in KINDS)
        table_rows.append(f"| {x['rays']:,} | {x['k']} | {x['bias']:+.2f} ± {x['bias_se']:.2f} | {x['noise']:.2f} | "
                          f"{per_kind} | {x['rmse']:.2f} | {x['cost']:.3f}{mark} |")
    lines = [
        "Written by `benchmarks/bench_raycount.py` (RLR backend).",
        "",
        (f"Scene `three_rooms()` ({len(mesh.faces)} triangles), {len(kinds)} robot-listener pairs "
        f"({kinds.count('same room')} same room, {kinds.count('doorway')} through doorways, "
        f"{kinds.count('behind wall')} behind a wall, no line of sight); robot 0.3 m, listener 1.5 m; rlr-audio-propagation, "
        f"1 thread, global_volume 0.25.  Reference = mean label of calls {calls + 1}-{2 * calls} of one context at "
        f"{ref_rays:,} rays (labels {reference.min():.1f}-{reference.max():.1f} dB).  "
        f"Machine: {machine()}; total run {elapsed:.0f} s."),
        "",
        ("| rays | K calls | bias vs ref (dB, ± se) | noise sd, all (dB) | same room | doorway | behind wall | "
        "RMSE vs ref (dB) | cost per labelled sample (s) |"),
        "| ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: |",
        *table_rows,
        "",
        ("bias: mean over pairs and blocks of (K-call mean - reference), the same for every K by construction "
        "(averaging does not move the expected label); noise: pooled within-pair sd of K-call means "
        f"({calls} calls per ray count, blocks of K successive calls on one context), over all pairs and per path "
        "type; RMSE includes the reference's own noise; cost: K x seconds per RIR."),
        "",
    ]
    if best:
        lines.append(f"Cheapest setting with |bias| <= 0.3 dB and noise <= one call at 5,000 rays "
                     f"({base['noise']:.2f} dB): **{best['rays']:,} rays x {best['k']} call(s)**, "
                     f"{best['cost']:.3f} s per sample (one call at 5,000 rays: {base['cost']:.3f} s).")
    else:
        lines.append("No setting met |bias| <= 0.3 dB with noise <= one call at 5,000 rays.")
    by_kind = []
    for kind in KINDS:
        idx = [i for i, kd in enumerate(kinds) if kd == kind]
        cells = " | ".join(f"{(results[r][0][:, idx] - reference[idx]).mean():+.2f}" for r in rays)
        by_kind.append(f"| {kind} | {reference[idx].mean():.1f} | {cells} |")
    lines += [
        "",
        "Bias by path type (single calls, dB):",
        "",
        "| path | reference label (dB) | " + " | ".join(f"{r:,}" for r in rays) + " |",
        "| --- | ---: | " + " | ".join("---:" for _ in rays) + " |",
        *by_kind,
        "",
        (f"Backend overhead: one `simulate()` of {overhead['listeners']} listeners at "
        f"{1000 if args.quick else 5000:,} rays takes {overhead['total_s']:.3f} s in the backend, "
        f"{overhead['engine_s']:.3f} s in the engine's `simulate()`: overhead {overhead['overhead_pct']:.1f} % "
        "(position checks with Embree, material JSON, context and mesh set-up, IR copies)."),
        "",
    ]
    rlr_ref = reference
    valid = pra_labels > 0
    offsets = []
    for kind in KINDS:
        idx = [i for i, kd in enumerate(kinds) if kd == kind and valid[i]]
        silent = sum(1 for i, kd in enumerate(kinds) if kd == kind and not valid[i])
        off = f"{(pra_labels[idx] - rlr_ref[idx]).mean():+.1f}" if idx else "n/a"
        offsets.append(f"{kind} {off} dB" + (f" ({silent} silent)" if silent else ""))
    lines += [
        (f"pyroomacoustics backend (max_order {pra_params.max_order}, {pra_params.n_rays:,} rays, "
        f"{len(wall_polygons(mesh))} polygon walls): {pra_cost:.2f} s per RIR "
        f"({len(kinds)} RIRs from {len(GROUPS)} sources); label offset vs the RLR reference: {'; '.join(offsets)}.  "
        "pyroomacoustics has no transmission: a listener in a sealed room gets an all-zero IR (label 0 dB)."),
        "",
    ]
    report = "\n".join(lines)
    print(report)
    if not args.quick:
        update_section("raycount", "Ray-count study (label bias and noise vs rays and calls)", report)
        _log("wrote the raycount section of benchmarks/RESULTS.md")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
