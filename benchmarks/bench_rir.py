"""RIR and labels: throughput of the rir/labels stage code and bytes per sample of their shards.

Two multi-room scenes: :func:`anavi.scenes.analytic_boxes.three_rooms` (13 x 8.5 m flat, 4 rooms, 240
triangles) and a procedural home (``generate_scene(ScenesParams(), "home", "home_bench", 3)``).
Robot/listener pairs come from the ``poses`` library code (``compute_navigability`` +
``sample_poses``, default ``PosesParams``): 3 robot positions x 10 listeners per scene.  Each backend
runs with its default params (``rlr``: 5,000 indirect rays, 1 thread; ``pyroomacoustics``: image
sources to order 3 + 10,000 rays), ``RirParams`` defaults otherwise (1 call per sample).

Per (scene, backend):

* raw engine: the engine driven by hand, without anavi -- rlr: an ``rlr_audio_propagation.Context``
  built as ``anavi/acoustics/backends/rlr.py`` builds it (mesh groups per material, material JSON, one
  source, K mono listeners), then ``simulate()`` + ``get_ir_channel``; pyroomacoustics: the room the
  backend builds, then ``room.compute_rir()``.  Set-up and simulate are timed apart; "engine s/RIR" is
  the simulate part divided by the K listeners of the context.
* anavi: one ``RirChunk`` of all the robot positions, built by hand from the POSES rows, through
  ``stages.simulate_chunk`` (backend + ``encode_ir``), ``stages.write_rir_chunk`` (zstd Parquet via
  ``anavi.io.write_partition``) and ``stages.label_partition`` (``decode_ir`` +
  ``acoustic_parameters`` on every IR, the ``labels_schema(PARAMETER_KEYS)`` shard).  The engine's
  own calls inside that run are timed too (wrappers around ``Context.simulate`` / ``Room.compute_rir``).
* samples per core-second = 1 / (process CPU seconds per sample), 1 process, 1 thread
  (``OMP_NUM_THREADS=1``); overhead = (anavi s/sample - engine s/RIR) / engine s/RIR.
* bytes per sample: size of the ``rir`` and ``labels`` part files / their rows.

pyroomacoustics on the procedural home is slow (~110 CPU-s for one RIR: the image source model grows
as walls ** max_order and the home has ~590 polygon walls), so it runs with ``--pra-home-pairs``
(default 1) robot/listener pair and no separate raw run: its engine time is the ``compute_rir`` time
inside the anavi run.

Run from the repository root: ``.venv/bin/python benchmarks/bench_rir.py`` (about 5-6 minutes on the
shared 2-core Xeon); ``--quick`` for a smoke run (cheap engine settings, printed only).  Prints a
markdown table and writes the ``rir`` section of ``benchmarks/RESULTS.md``.
"""

from __future__ import annotations

import os

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS", "NUMEXPR_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import argparse
import json
import sys
import tempfile
import time
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from _results import machine, update_section

from anavi import stages
from anavi.acoustics import labels as labels_mod
from anavi.acoustics.backends.pra import PyroomacousticsBackend, wall_polygons
from anavi.acoustics.backends.rlr import RlrBackend, material_database
from anavi.acoustics.labels import PARAMETER_KEYS, parameter_keys
from anavi.acoustics.material_assignment import MaterialTable
from anavi.config import LabelsParams, PosesParams, PyroomacousticsParams, RirParams, RlrParams, ScenesParams
from anavi.scenes.analytic_boxes import three_rooms
from anavi.scenes.navigability import compute_navigability
from anavi.scenes.procedural import generate_scene
from anavi.scenes.sampling import sample_poses
from anavi.schemas import labels_schema
from anavi.semantics.mesh import SceneMesh

SPLIT = "train"


def _log(msg: str) -> None:
    print(msg, file=sys.stderr, flush=True)


@dataclass
class Clock:
    """Accumulated wall and process-CPU seconds."""

    wall: float = 0.0
    cpu: float = 0.0
    n: int = 0

    @contextmanager
    def time(self):
        w, c = time.perf_counter(), time.process_time()
        try:
            yield
        finally:
            self.wall += time.perf_counter() - w
            self.cpu += time.process_time() - c
            self.n += 1


@dataclass
class Result:
    scene: str
    backend: str
    n_faces: int
    n_walls: int
    robots: int
    listeners: int
    raw_setup: Clock | None = None
    raw_sim: Clock | None = None
    raw_rirs: int = 0
    inner_engine: Clock = field(default_factory=Clock)
    sim_chunk: Clock = field(default_factory=Clock)
    write_rir: Clock = field(default_factory=Clock)
    labels: Clock = field(default_factory=Clock)
    params_only: Clock = field(default_factory=Clock)
    n_samples: int = 0
    n_labelled: int = 0
    rir_bytes: int = 0
    labels_bytes: int = 0
    rir_data_bytes: int = 0
    labels_data_bytes: int = 0
    ir_seconds: float = 0.0
    stored_seconds: float = 0.0


# ---------------------------------------------------------------------------------------- scenes
def scenes() -> list[tuple[str, SceneMesh, object]]:
    """(scene_id, mesh, layout or None) of the two benchmark scenes."""
    home, layout = generate_scene(ScenesParams(), "home", "home_bench", 3)
    return [("three_rooms", three_rooms(), None), ("home_bench", home, layout)]


def poses_rows(mesh: SceneMesh, layout, scene_id: str, robots: int, listeners: int) -> list[dict]:
    """POSES rows of ``robots`` robot positions with ``listeners`` listeners each (seeded)."""
    cfg = PosesParams(listeners_per_robot=listeners)
    grid = compute_navigability(mesh, layout, cfg, where=scene_id)
    table = sample_poses(grid, mesh, cfg, robots * listeners, np.random.default_rng(0), scene_id, SPLIT)
    return table.to_pylist()


def by_pose(rows: list[dict]) -> list[tuple[np.ndarray, np.ndarray]]:
    """(source (3,), listeners (K, 3)) in m for each robot position of ``rows``."""
    groups: dict[str, list[dict]] = {}
    for r in rows:
        groups.setdefault(r["pose_id"], []).append(r)
    return [(np.array([g[0]["source_x"], g[0]["source_y"], g[0]["source_z"]]),
             np.array([[p["listener_x"], p["listener_y"], p["listener_z"]] for p in g]))
            for _, g in sorted(groups.items())]


# ---------------------------------------------------------------------------------------- raw engines
def raw_rlr(mesh: SceneMesh, table: MaterialTable, params: RlrParams, groups, res: Result) -> None:
    """The engine context built and simulated by hand, as ``RlrBackend`` does internally."""

    backend = RlrBackend(params)
    setup, sim = Clock(), Clock()
    with tempfile.TemporaryDirectory(prefix="bench_rlr_") as tmp:
        db_path = Path(tmp) / "materials.json"
        for src, lis in groups:
            with setup.time():
                db_path.write_text(json.dumps(material_database(table)))
                ctx = backend.build_context(mesh, db_path, src, lis)
            with sim.time():
                ctx.simulate()
                irs = [np.asarray(ctx.get_ir_channel(k, 0, 0), dtype=np.float32) for k in range(len(lis))]
            assert all(len(ir) for ir in irs)
            res.raw_rirs += len(lis)
            del ctx
    res.raw_setup, res.raw_sim = setup, sim


def raw_pra(mesh: SceneMesh, table: MaterialTable, params: PyroomacousticsParams, groups, res: Result) -> None:
    """The backend's pyroomacoustics room, then ``room.compute_rir()`` by hand."""
    import pyroomacoustics as pra

    from anavi.acoustics.backends.pra import _pra_patched  # silence instead of a crash behind a sealed wall

    backend = PyroomacousticsBackend(params)
    setup, sim = Clock(), Clock()
    for i, (src, lis) in enumerate(groups):
        with setup.time():
            room = backend._build_room(mesh, table)
            room.add_source(src)
            room.add_microphone_array(np.ascontiguousarray(lis.T))
        pra.random.seed(numpy=i, libroom=i)
        with _pra_patched(), sim.time():
            room.compute_rir()
        assert len(room.rir) == len(lis)
        res.raw_rirs += len(lis)
    res.raw_setup, res.raw_sim = setup, sim


@contextmanager
def engine_timer(clock: Clock):
    """Time the engine's own simulate calls made inside anavi (rlr ``Context.simulate``, pra ``Room.compute_rir``)."""
    import pyroomacoustics.room as pra_room
    import rlr_audio_propagation

    original_ctx, original_rir = rlr_audio_propagation.Context, pra_room.Room.compute_rir

    class TimedContext(original_ctx):
        def simulate(self):
            with clock.time():
                super().simulate()

    def timed_compute_rir(self, *args, **kwargs):
        with clock.time():
            return original_rir(self, *args, **kwargs)

    rlr_audio_propagation.Context = TimedContext
    pra_room.Room.compute_rir = timed_compute_rir
    try:
        yield
    finally:
        rlr_audio_propagation.Context = original_ctx
        pra_room.Room.compute_rir = original_rir


@contextmanager
def params_timer(clock: Clock):
    """Time ``acoustic_parameters`` calls (``label_partition`` imports it from the module at call time)."""
    original = labels_mod.acoustic_parameters

    def timed(*args, **kwargs):
        with clock.time():
            return original(*args, **kwargs)

    labels_mod.acoustic_parameters = timed
    try:
        yield
    finally:
        labels_mod.acoustic_parameters = original


# ---------------------------------------------------------------------------------------- anavi path
def anavi_chunk(scene_id: str, mesh_path: Path, sha: str, rows: list[dict], cfg: RirParams, work: Path,
                res: Result) -> None:
    """simulate_chunk + write_rir_chunk + label_partition of one hand-built chunk."""
    chunk = stages.RirChunk(scene_id, SPLIT, 0, str(mesh_path), sha, tuple(tuple(sorted(r.items())) for r in rows))
    rir_dir, labels_dir = work / "rir", work / "labels"
    lcfg = LabelsParams()
    assert parameter_keys(lcfg) == PARAMETER_KEYS
    stages._scene_acoustics.cache_clear()  # cold: the chunk loads and hashes its mesh
    with engine_timer(res.inner_engine), res.sim_chunk.time():
        table = stages.simulate_chunk(chunk, cfg).table
    with res.write_rir.time():
        rir_path = stages.write_rir_chunk(table, chunk, cfg, rir_dir)
    with params_timer(res.params_only), res.labels.time():
        summary = stages.label_partition(SPLIT, scene_id, lcfg, rir_dir, labels_dir)
    res.n_samples = table.num_rows
    res.n_labelled = summary["n_samples"]
    res.rir_bytes, res.rir_data_bytes = rir_path.stat().st_size, _data_bytes(rir_path)
    parts = list(stages.samples_dir(labels_dir).glob(f"split={SPLIT}/scene_id={scene_id}/part-*.parquet"))
    res.labels_bytes = sum(p.stat().st_size for p in parts)
    res.labels_data_bytes = sum(_data_bytes(p) for p in parts)
    if parts:
        import pyarrow.parquet as pq

        schema = labels_schema(PARAMETER_KEYS)
        assert set(pq.read_schema(parts[0]).names) <= set(schema.names)
    sr = table.column("sample_rate").to_numpy()
    res.ir_seconds = float(np.mean(table.column("ir_length").to_numpy() / sr))
    res.stored_seconds = float(np.mean([len(x) for x in table.column("ir_pcm").to_pylist()] / sr))


def _data_bytes(path: Path) -> int:
    """Compressed column-chunk bytes of a Parquet file (the file without its footer and metadata)."""
    import pyarrow.parquet as pq

    meta = pq.ParquetFile(path).metadata
    return sum(meta.row_group(i).column(j).total_compressed_size
               for i in range(meta.num_row_groups) for j in range(meta.num_columns))


# ---------------------------------------------------------------------------------------- report
def _per(clock: Clock | None, n: int, cpu: bool = True) -> float:
    if clock is None or n == 0:
        return float("nan")
    return (clock.cpu if cpu else clock.wall) / n


def _ratio(a: float, n: int) -> str:
    return f"{a / n:,.0f}" if n else "n/a"


def _pct(total: float, engine: float) -> str:
    return f"{100.0 * (total - engine) / engine:+.1f} %" if np.isfinite(engine) and engine > 0 else "n/a"


def table_md(results: list[Result]) -> list[str]:
    head = ("| scene | backend | tris / walls | robots x listeners | engine set-up s/RIR | engine simulate s/RIR | "
            "engine in anavi run s/sample | anavi rir s/sample | labels s/sample | anavi total s/sample (wall) | "
            "samples per core-second | overhead vs raw run | overhead vs engine in same run | rir B/sample | "
            "labels B/sample | IR s (stored) |")
    lines = [head, "|" + "---|" * 2 + "---:|" * 14]
    for r in results:
        n = r.n_samples
        raw_sim = _per(r.raw_sim, r.raw_rirs)
        raw_setup = _per(r.raw_setup, r.raw_rirs)
        inner = _per(r.inner_engine, n)
        rir_cpu = (r.sim_chunk.cpu + r.write_rir.cpu) / n
        lab_cpu = r.labels.cpu / n
        total_cpu = rir_cpu + lab_cpu
        total_wall = (r.sim_chunk.wall + r.write_rir.wall + r.labels.wall) / n
        setup = f"{raw_setup:.4f}" if np.isfinite(raw_setup) else "n/a"
        sim = f"{raw_sim:.3f}" if np.isfinite(raw_sim) else "n/a (not run)"
        lines.append(
            f"| {r.scene} | {r.backend} | {r.n_faces} / {r.n_walls} | {r.robots} x {r.listeners} | {setup} | "
            f"{sim} | {inner:.3f} | {rir_cpu:.3f} | {lab_cpu:.3f} | {total_cpu:.3f} ({total_wall:.3f}) | "
            f"{1.0 / total_cpu:.3g} | {_pct(total_cpu, raw_sim)} | {_pct(total_cpu, inner)} | "
            f"{r.rir_bytes / n:,.0f} ({r.rir_data_bytes / n:,.0f}) | "
            f"{_ratio(r.labels_bytes, r.n_labelled)} ({_ratio(r.labels_data_bytes, r.n_labelled)}) | "
            f"{r.ir_seconds:.2f} ({r.stored_seconds:.2f}) |")
    return lines


def report(results: list[Result], elapsed: float, quick: bool) -> str:
    lines = [
        "Written by `benchmarks/bench_rir.py`.",
        "",
        (f"Machine: {machine()}; total run {elapsed:.0f} s.  One process, one thread (rlr `thread_count` 1, "
         "`OMP_NUM_THREADS=1`); times are process CPU seconds (wall in brackets for the total) on a shared, "
         "loaded machine.  Default `RlrParams` (5,000 indirect rays) and `PyroomacousticsParams` (max_order 3, "
         "10,000 rays), 1 call per sample, default `LabelsParams`."
         + ("  **Quick smoke run: cheap engine settings, not the defaults.**" if quick else "")),
        "",
        *table_md(results),
        "",
        ("engine set-up / simulate: the engine driven by hand without anavi, a separate run (rlr: `Context` built "
         "as `RlrBackend` builds it, then `simulate()` + `get_ir_channel`; pyroomacoustics: the backend's room, then "
         "`room.compute_rir()`), per RIR with all listeners of a robot in one context.  engine in anavi run: the "
         "engine's own `Context.simulate` / `Room.compute_rir` time inside the anavi run.  anavi rir: "
         "`stages.simulate_chunk` (backend checks + set-up + engine + `encode_ir`, mesh loaded cold) + "
         "`stages.write_rir_chunk` for one chunk of all robots; labels: `stages.label_partition` (read, "
         "`decode_ir`, `acoustic_parameters`, write).  samples per core-second = 1 / total.  overhead = (total - "
         "engine) / engine, so it includes engine set-up and labels: against the separate raw run it also carries "
         "the run-to-run noise of the engine's time on this shared machine (another realisation, another load), "
         "against the engine time of the same run it is what anavi adds.  B/sample: zstd Parquet part file / rows, "
         "in brackets the column data alone (without the footer: schema and the params/engine metadata, a fixed "
         "few kB per file that larger partitions amortise); rir: int16 PCM trimmed at -90 dB re peak; labels: "
         f"{len(labels_schema(PARAMETER_KEYS))} columns.  IR s: mean simulated IR length (stored after trimming)."),
        "",
    ]
    details = []
    for r in results:
        acoustic = r.params_only.cpu / max(r.params_only.n, 1)
        note = (f"- {r.scene} / {r.backend}: `acoustic_parameters` {acoustic:.3f} s per IR; "
                f"{r.n_labelled}/{r.n_samples} samples labelled")
        if r.n_labelled < r.n_samples:
            note += " (the rest: all-zero IRs rejected by the labels stage)"
        if r.raw_sim is None:
            note += (f"; capped at {r.n_samples} pair(s) and no separate raw run: one RIR costs "
                     f"{_per(r.inner_engine, r.n_samples):.0f} CPU-s here ({r.n_walls} polygon walls; the image "
                     "source model grows as walls ** max_order)")
        details.append(note + ".")
    lines += details
    return "\n".join(lines) + "\n"


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--robots", type=int, default=3)
    ap.add_argument("--listeners", type=int, default=10)
    ap.add_argument("--pra-home-pairs", type=int, default=1,
                    help="robot/listener pairs of pyroomacoustics on the procedural home (one robot)")
    ap.add_argument("--quick", action="store_true", help="smoke run: cheap engine settings, not written")
    args = ap.parse_args(argv)
    rlr_params = RlrParams(indirect_ray_count=200) if args.quick else RlrParams()
    pra_params = PyroomacousticsParams(max_order=1, n_rays=500) if args.quick else PyroomacousticsParams()
    robots, listeners = (1, 2) if args.quick else (args.robots, args.listeners)

    t_start = time.perf_counter()
    results: list[Result] = []
    with tempfile.TemporaryDirectory(prefix="bench_rir_") as tmp:
        tmp = Path(tmp)
        for scene_id, mesh, layout in scenes():
            mesh_path = tmp / f"{scene_id}.ply"
            sha = mesh.save(mesh_path)
            mesh = SceneMesh.load(mesh_path)  # what the stage reads
            rows = poses_rows(mesh, layout, scene_id, robots, listeners)
            table = MaterialTable.for_mesh(mesh)  # = assign_materials with randomisation off
            n_walls = len(wall_polygons(mesh))
            for backend in ("rlr", "pyroomacoustics"):
                capped = backend == "pyroomacoustics" and scene_id == "home_bench"
                use = rows
                if capped:
                    first = rows[0]["pose_id"]
                    use = [r for r in rows if r["pose_id"] == first][: args.pra_home_pairs]
                groups = by_pose(use)
                res = Result(scene_id, backend, len(mesh.faces), n_walls, len(groups),
                             max(len(lis) for _, lis in groups))
                if not capped:
                    _log(f"{scene_id} / {backend}: raw engine, {len(use)} RIRs ...")
                    if backend == "rlr":
                        raw_rlr(mesh, table, rlr_params, groups, res)
                    else:
                        raw_pra(mesh, table, pra_params, groups, res)
                    _log(f"  {res.raw_sim.cpu / res.raw_rirs:.3f} CPU-s per RIR")
                _log(f"{scene_id} / {backend}: anavi chunk, {len(use)} samples ...")
                cfg = RirParams(backend=backend, rlr=rlr_params, pyroomacoustics=pra_params)
                anavi_chunk(scene_id, mesh_path, sha, use, cfg, tmp / f"{scene_id}_{backend}", res)
                _log(f"  {(res.sim_chunk.cpu + res.labels.cpu) / res.n_samples:.3f} CPU-s per sample "
                     f"({time.perf_counter() - t_start:.0f} s so far)")
                results.append(res)
    elapsed = time.perf_counter() - t_start
    body = report(results, elapsed, args.quick)
    print(body)
    if not args.quick:
        update_section("rir", "RIR and labels: throughput and storage", body)
        _log("wrote the rir section of benchmarks/RESULTS.md")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
