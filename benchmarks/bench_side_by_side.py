"""Side by side on the same pairs: a reference-style loop vs anavi's ``rir`` + ``labels``, judged against
a high-ray reference.

The pairs: ``--pairs-per-scene`` robot/listener pairs (``poses`` library code, the embedded default's
``poses`` block: 10 listeners per robot position) in two procedural scenes of the embedded default's
``scenes`` block (a home and an office), materials as the ``rir`` stage assigns them.

Three ways to label them, each timed in process CPU seconds (one process, one engine thread,
``OMP_NUM_THREADS=1``, so "per core-second" is per CPU-second of this process):

* **reference-style loop** -- what the reference generator does: for each pair in turn, one engine
  context with one source and one listener, one call at 5,000 indirect rays (SoundSpaces 2.0's
  setting), then the max-dB label (``anavi.acoustics.labels.max_db``).  One sample per pair.
* **anavi, training fidelity** -- the ``rir`` stage's own code on the pairs as train pairs:
  ``stages.simulate_chunk`` (one context per robot position with all its listeners, the ``cheap``
  fidelity of ``params.yaml``) + ``stages.write_rir_chunk`` (zstd Parquet) + ``stages.label_partition``
  (decode, acoustic parameters, reciprocity: two samples per pair).  No bias correction (the pipeline
  calibrates it per run on its own subset; the "bias" column shows what it has to remove).
* **anavi, test fidelity** -- the same code with the pairs as test pairs (the ``reference`` fidelity of
  ``params.yaml``: 5,000 rays, mean of its calls).

Ground truth: for each robot position, one context with all its listeners at ``--reference-rays``
(20,000) indirect rays, ``--reference-calls`` (8) successive calls (distinct draws), the label the mean
of the calls' max dB.  Its own noise (the standard error of that mean, from the calls' spread) is given,
and a method's noise sd is the sd of (label - ground truth) with the ground truth's noise removed in
quadrature.

Run from the repository root: ``.venv/bin/python benchmarks/bench_side_by_side.py`` (about 12 CPU-minutes
for the default 2 x 20 pairs, most of it the ground truth); ``--quick`` for a smoke run (cheap settings,
printed only).  Prints a markdown table and writes the ``side_by_side`` section of RESULTS.md.
"""

from __future__ import annotations

import os

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS", "NUMEXPR_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import argparse
import shutil
import sys
import tempfile
import time
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pyarrow as pa
from tqdm import tqdm

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from _results import machine, update_section

from anavi import stages
from anavi.acoustics.backends import make_backend
from anavi.acoustics.label_quality import path_type
from anavi.acoustics.labels import max_db, parameter_keys
from anavi.acoustics.material_assignment import scene_acoustics
from anavi.config import ConfigError, FidelityParams, Params, load_params
from anavi.io import read_dataset, write_partition
from anavi.scenes.navigability import compute_navigability
from anavi.scenes.procedural import generate_scene
from anavi.scenes.sampling import sample_poses
from anavi.schemas import POSES, labels_schema
from anavi.semantics.mesh import SceneMesh

SCENES = (("home", 11), ("office", 12))  # (kind, seed): procedural scenes outside the default's seeds
PATH_TYPES = ("line_of_sight", "same_room", "other_room")


@dataclass
class Method:
    """One way of labelling the pairs: its labels (dB, by sample id of the forward pair) and cost."""

    name: str
    cpu_s: float = 0.0
    n_samples: int = 0  # labelled samples it produced (forward + swapped)
    labels: dict[str, float] = field(default_factory=dict)


@contextmanager
def timed(method: Method):
    """Add the block's process CPU seconds to ``method``."""
    c = time.process_time()
    try:
        yield
    finally:
        method.cpu_s += time.process_time() - c


@dataclass
class Scene:
    scene_id: str
    mesh_path: Path
    sha: str
    rows: list[dict]  # POSES rows of its pairs


def make_scenes(params: Params, pairs_per_scene: int, work: Path, split: str) -> list[Scene]:
    """The benchmark scenes with their ``split`` pairs, written as a poses dataset under ``work/poses``."""
    out = []
    work.mkdir(parents=True, exist_ok=True)
    for kind, seed in SCENES:
        scene_id = f"bench_{kind}_{seed:04d}"
        mesh, layout = generate_scene(params.scenes, kind, scene_id, seed)
        mesh_path = work / f"{scene_id}.ply"
        sha = mesh.save(mesh_path)
        mesh = SceneMesh.load(mesh_path)
        grid = compute_navigability(mesh, layout, params.poses, where=scene_id)
        table = sample_poses(grid, mesh, params.poses, pairs_per_scene, np.random.default_rng(seed), scene_id, split)
        write_partition(table, stages.samples_dir(work / "poses"), POSES)
        out.append(Scene(scene_id, mesh_path, sha, table.to_pylist()))
    return out


def as_split(scenes: list[Scene], work: Path, split: str) -> list[Scene]:
    """The same scenes and pairs (same sample ids) as ``split`` pairs: the meshes copied (so that the stage
    loads them cold, as for the first split) and the poses rewritten under ``work/poses``."""
    work.mkdir(parents=True, exist_ok=True)
    out = []
    for scene in scenes:
        mesh_path = work / scene.mesh_path.name
        shutil.copyfile(scene.mesh_path, mesh_path)
        rows = [{**r, "split": split} for r in scene.rows]
        write_partition(pa.Table.from_pylist(rows, schema=POSES), stages.samples_dir(work / "poses"), POSES)
        out.append(Scene(scene.scene_id, mesh_path, scene.sha, rows))
    return out


def by_pose(rows: list[dict]) -> dict[str, list[dict]]:
    groups: dict[str, list[dict]] = {}
    for r in rows:
        groups.setdefault(r["pose_id"], []).append(r)
    return dict(sorted(groups.items()))


def positions(pairs: list[dict]) -> tuple[np.ndarray, np.ndarray]:
    """(source (3,), listeners (K, 3)) in m of one robot position's pairs."""
    src = np.array([pairs[0]["source_x"], pairs[0]["source_y"], pairs[0]["source_z"]])
    return src, np.array([[p["listener_x"], p["listener_y"], p["listener_z"]] for p in pairs])


def acoustics(params: Params, scene: Scene):
    """(mesh, materials) as the rir stage loads them (cached per scene by the stage's own cache)."""
    cfg = params.rir
    return scene_acoustics(str(scene.mesh_path), scene.sha, cfg.materials.model_dump_json(),
                           cfg.allow_default_material, scene.scene_id)


def reference_loop(params: Params, scenes: list[Scene], rays: int) -> Method:
    """One context, one listener and one call at ``rays`` per pair, sequentially; label = max dB."""
    m = Method(f"reference-style loop ({rays:,} rays, 1 call, 1 context per pair)")
    backend = make_backend(params.rir.with_fidelity(FidelityParams(rays=rays)))
    for scene in scenes:
        with timed(m):
            mesh, materials = acoustics(params, scene)
        for row in tqdm(scene.rows, desc=f"reference loop {scene.scene_id}", leave=False):
            with timed(m):
                src, lst = positions([row])
                ir = backend.simulate(mesh, materials, src, lst, calls=1)[0][0]
                m.labels[row["sample_id"]] = float(max_db(ir, params.labels))
            m.n_samples += 1
    return m


def anavi_stage_path(params: Params, scenes: list[Scene], work: Path, split: str, fidelity: str) -> Method:
    """The ``rir`` + ``labels`` stages' code on the pairs as ``split`` pairs at ``fidelity``."""
    cfg = params.rir
    fid = cfg.fidelities[fidelity]
    m = Method(f"anavi rir + labels, {split} fidelity `{fidelity}` ({fid.rays:,} rays"
               f"{'' if fid.ray_depth is None else f', depth {fid.ray_depth}'}, {fid.calls} call"
               f"{'s' if fid.calls > 1 else ''})")
    rir_dir, labels_dir = work / f"rir_{fidelity}", work / f"labels_{fidelity}"
    for scene in scenes:
        poses = list(by_pose(scene.rows))
        for k in range(0, len(poses), cfg.chunk_poses):
            keep = set(poses[k:k + cfg.chunk_poses])
            chunk = stages.RirChunk(scene.scene_id, split, k // cfg.chunk_poses, str(scene.mesh_path), scene.sha,
                                    tuple(tuple(sorted(r.items())) for r in scene.rows if r["pose_id"] in keep),
                                    fidelity, "label")
            with timed(m):
                table = stages.simulate_chunk(chunk, cfg).table
                stages.write_rir_chunk(table, chunk, cfg, rir_dir)
        with timed(m):
            summary = stages.label_partition(split, scene.scene_id, params.labels, rir_dir, work / "poses", labels_dir)
        m.n_samples += summary["n_samples"]
    rows = read_dataset(stages.samples_dir(labels_dir), labels_schema(parameter_keys(params.labels))).to_pylist()
    m.labels = {r["sample_id"]: r["max_db_raw"] for r in rows if not r["swapped"]}
    return m


def ground_truth(params: Params, scenes: list[Scene], rays: int, calls: int) -> tuple[dict[str, float], dict[str, float]]:
    """(mean label, standard error of that mean) in dB per sample id: ``calls`` calls at ``rays``."""
    backend = make_backend(params.rir.with_fidelity(FidelityParams(rays=rays)))
    mean, se = {}, {}
    for scene in scenes:
        mesh, materials = acoustics(params, scene)
        for pairs in tqdm(by_pose(scene.rows).values(), desc=f"ground truth {scene.scene_id}", leave=False):
            src, lst = positions(pairs)
            irs = backend.simulate(mesh, materials, src, lst, calls=calls)
            for j, p in enumerate(pairs):
                dbs = np.array([max_db(irs[c][j], params.labels) for c in range(calls)])
                mean[p["sample_id"]] = float(dbs.mean())
                se[p["sample_id"]] = float(dbs.std(ddof=1) / np.sqrt(calls)) if calls > 1 else float("nan")
    return mean, se


@dataclass
class Errors:
    bias: float
    mae: float
    rmse: float
    noise_sd: float  # sd with the ground truth's own noise removed
    by_type: dict[str, float]


def errors(m: Method, truth: dict[str, float], truth_se: dict[str, float], types: dict[str, str]) -> Errors:
    ids = sorted(truth)
    d = np.array([m.labels[i] - truth[i] for i in ids])
    se2 = float(np.nanmean(np.square([truth_se[i] for i in ids])))
    sd = float(d.std(ddof=1))
    by_type = {t: float(np.mean([m.labels[i] - truth[i] for i in ids if types[i] == t]))
               for t in PATH_TYPES if any(types[i] == t for i in ids)}
    return Errors(float(d.mean()), float(np.abs(d).mean()), float(np.sqrt(np.mean(d ** 2))),
                  float(np.sqrt(max(sd ** 2 - se2, 0.0))), by_type)


def report(methods: list[Method], errs: list[Errors], n_pairs: int, types: dict[str, str], truth_se: dict[str, float],
           rays: int, calls: int, elapsed: float, quick: bool) -> str:
    loop = methods[0]
    loop_rate = loop.n_samples / loop.cpu_s
    counts = {t: sum(v == t for v in types.values()) for t in PATH_TYPES}
    lines = [
        "Written by `benchmarks/bench_side_by_side.py`.",
        "",
        (f"Machine: {machine()}; total run {elapsed:.0f} s.  {n_pairs} robot/listener pairs in 2 procedural "
         f"scenes (a home and an office, the embedded default's `scenes` and `poses` blocks; "
         + ", ".join(f"{counts[t]} {t.replace('_', ' ')}" for t in PATH_TYPES)
         + f"), the same pairs for every method.  Ground truth: mean of {calls} calls at {rays:,} indirect rays per "
         f"pair (its own noise, the standard error of that mean: {np.sqrt(np.nanmean(np.square(list(truth_se.values())))):.2f} dB "
         "rms).  Costs are process CPU seconds of one process with one engine thread, so samples per core-second "
         "need no division by cores."
         + ("  **Quick smoke run: cheap settings, not the defaults.**" if quick else "")),
        "",
        ("| method | labelled samples | CPU s | samples per core-second | vs reference-style loop | bias vs truth (dB) | "
        "noise sd (dB) | MAE (dB) | RMSE (dB) | bias: line of sight / same room / other room (dB) |"),
        "|---|---:|---:|---:|---:|---:|---:|---:|---:|---|",
    ]
    for m, e in zip(methods, errs):
        rate = m.n_samples / m.cpu_s
        by_type = " / ".join(f"{e.by_type[t]:+.2f}" if t in e.by_type else "-" for t in PATH_TYPES)
        lines.append(f"| {m.name} | {m.n_samples} | {m.cpu_s:.1f} | {rate:.2f} | {rate / loop_rate:.1f}x | "
                     f"{e.bias:+.2f} | {e.noise_sd:.2f} | {e.mae:.2f} | {e.rmse:.2f} | {by_type} |")
    train, test = (methods[1], errs[1]), (methods[2], errs[2])
    train_rate = train[0].n_samples / train[0].cpu_s
    lines += [
        "",
        ("labelled samples: the rows each method writes (anavi: a forward and a swapped sample per pair, "
         "reciprocity); the errors are over the forward pairs (a swapped sample carries its pair's label).  "
         "noise sd: sd of (label - truth) over pairs, the truth's own noise removed in quadrature; bias: mean of "
         "(label - truth), per path type in the last column (the pipeline's calibration removes it from training "
         "labels per path type when that helps on held-out pairs)."),
        "",
        "Targets (issue \"Labelled data at scale\"):",
        f"- training samples per core-second >= 10: **{train_rate:.1f}** ({'met' if train_rate >= 10 else 'missed'})",
        (f"- >= 5x the reference-style loop: **{train_rate / loop_rate:.1f}x** "
        f"({'met' if train_rate / loop_rate >= 5 else 'missed'})"),
        (f"- test labels' noise sd <= 0.6 dB: **{test[1].noise_sd:.2f} dB** "
        f"({'met' if test[1].noise_sd <= 0.6 else 'missed'}; {len(truth_se)} pairs, so the sd itself has a "
        f"sampling error of about {test[1].noise_sd / np.sqrt(2 * (len(truth_se) - 1)):.2f} dB)"),
    ]
    return "\n".join(lines) + "\n"


def positive_int(text: str) -> int:
    """argparse type: an integer >= 1 (else a one-line usage error)."""
    if not text.isdigit() or int(text) < 1:
        raise argparse.ArgumentTypeError(f"must be an integer >= 1, got {text!r}")
    return int(text)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--params", default=str(ROOT / "params.yaml"))
    ap.add_argument("--pairs-per-scene", type=positive_int, default=20)
    ap.add_argument("--reference-rays", type=positive_int, default=20000)
    ap.add_argument("--reference-calls", type=positive_int, default=8)
    ap.add_argument("--quick", action="store_true", help="smoke run: 4 pairs, 2,000-ray x 2-call truth, not written")
    args = ap.parse_args(argv)
    try:
        params = load_params(args.params)
    except ConfigError as err:
        ap.error(str(err))  # one line, exit 2
    pairs, rays, calls = (4, 2000, 2) if args.quick else (args.pairs_per_scene, args.reference_rays, args.reference_calls)

    start = time.perf_counter()
    with tempfile.TemporaryDirectory(prefix="bench_sbs_") as tmp:
        work = Path(tmp)
        scenes_train = make_scenes(params, pairs, work / "train", "train")
        scenes_test = as_split(scenes_train, work / "test", "test")
        types = {r["sample_id"]: path_type(r["line_of_sight"], r["same_room"]) for s in scenes_train for r in s.rows}
        truth, truth_se = ground_truth(params, scenes_train, rays, calls)
        loop = reference_loop(params, scenes_train, 5000)
        train = anavi_stage_path(params, scenes_train, work / "train", "train", params.rir.split_fidelity["train"])
        test = anavi_stage_path(params, scenes_test, work / "test", "test", params.rir.split_fidelity["test"])
    methods = [loop, train, test]
    errs = [errors(m, truth, truth_se, types) for m in methods]
    text = report(methods, errs, len(truth), types, truth_se, rays, calls, time.perf_counter() - start, args.quick)
    print(text)
    if not args.quick:
        update_section("side_by_side", "Side by side: reference-style loop vs anavi rir + labels", text)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
