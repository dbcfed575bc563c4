"""The ``rir`` stage: chunks of robot positions, their simulation, IR encoding and cache keys."""

from __future__ import annotations

import hashlib
import json
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pyarrow as pa

from anavi import __version__
from anavi.acoustics.backends import make_backend
from anavi.acoustics.ir_codec import encode_ir
from anavi.acoustics.label_quality import path_type, select_check_poses
from anavi.acoustics.material_assignment import MaterialTable, scene_acoustics
from anavi.acoustics.transfer import FREE_FIELD_FILE, REFERENCE_DISTANCE_M, band_energy, reference_amplitude
from anavi.config import (
    RirParams,
    block_dict,
)
from anavi.io import atomic_write_bytes, conform, read_dataset, write_partition
from anavi.scenes.analytic_boxes import shoebox
from anavi.schemas import POSES, RIR
from anavi.semantics.materials import database_hash
from anavi.stages.common import (
    checks_dir,
    read_scenes,
    result_format,
    samples_dir,
    stable_seed,
)


@dataclass(frozen=True)
class RirChunk:
    """A unit of the ``rir`` stage: a few robot positions of one scene with all their listeners.

    ``purpose`` "label" chunks simulate a split's pairs at the split's fidelity; the positions in
    ``extra_poses`` get ``extra_calls`` further calls on the same context (the noise check).
    "calibration" chunks simulate train positions again at the test fidelity (the bias check).
    """

    scene_id: str
    split: str
    index: int  # part number within the scene's partition (samples/ for labels, checks/ for calibration)
    mesh_path: str  # absolute or relative to the working directory
    mesh_sha256: str
    poses: tuple[tuple[tuple[str, Any], ...], ...]  # POSES rows as sorted (key, value) tuples
    fidelity: str = "reference"  # name in rir.fidelities
    purpose: str = "label"  # label | calibration
    extra_poses: tuple[str, ...] = ()
    extra_calls: int = 0

    @property
    def rows(self) -> list[dict]:
        return [dict(r) for r in self.poses]

    @property
    def n_samples(self) -> int:
        return len(self.poses)

    def n_irs(self, cfg: RirParams) -> int:
        """IRs this chunk simulates: pairs x calls, plus the extra calls of its ``extra_poses``."""
        rows = self.rows
        extra = sum(r["pose_id"] in set(self.extra_poses) for r in rows) * self.extra_calls
        return len(rows) * cfg.fidelities[self.fidelity].calls + extra

    def cost(self, cfg: RirParams) -> float:
        """Relative engine work (IRs x rays x ray depth): the scheduling order, costliest first."""
        fid = cfg.fidelities[self.fidelity]
        return float(self.n_irs(cfg)) * fid.rays * (fid.ray_depth or cfg.rlr.indirect_ray_depth)


def rir_unit_key(chunk: RirChunk, cfg: RirParams) -> str:
    """Cache key of a chunk: what its IRs depend on (mesh hash, poses, the engine at the chunk's
    fidelity, calls, materials, codec), the package version and the cached result's format
    (:func:`anavi.stages.common.result_format` of :class:`SimulatedChunk` and ``RIR``); not how work
    is spread, nor the other splits' settings."""
    fid = cfg.fidelities[chunk.fidelity]
    payload = {
        "mesh": chunk.mesh_sha256,
        "poses": [sorted(r) for r in chunk.poses],
        "purpose": chunk.purpose, "calls": fid.calls, "extra": [list(chunk.extra_poses), chunk.extra_calls],
        "engine": make_backend(cfg.with_fidelity(fid)).settings_hash(),
        "materials": block_dict(cfg.materials), "allow_default_material": cfg.allow_default_material,
        "trim_floor_db": cfg.trim_floor_db, "material_database": database_hash(),
        "anavi": __version__, "result": result_format(SimulatedChunk, RIR),
    }
    canon = json.dumps(payload, sort_keys=True, default=str, separators=(",", ":"))
    return f"rir-{chunk.scene_id}-{chunk.purpose}-{chunk.index}-" + hashlib.sha256(canon.encode()).hexdigest()[:24]


def _check_poses(cfg: RirParams, rows_by_scene: dict[str, list[dict]], split: str, n_pairs: int,
                 key: str) -> set[str]:
    """The robot positions of one split's check subset (``rir.checks``), stratified by path type."""
    pairs = [(r["pose_id"], path_type(r["line_of_sight"], r["same_room"]))
             for sid in sorted(rows_by_scene) for r in rows_by_scene[sid] if r["split"] == split]
    if n_pairs > len(pairs):
        raise ValueError(f"rir.checks.{key}: {n_pairs} pairs asked, the {split} split has {len(pairs)}")
    rng = np.random.default_rng(stable_seed(cfg.checks.seed, "rir-checks", key))
    return set(select_check_poses(pairs, n_pairs, rng))


def plan_rir(cfg: RirParams, poses_dir: str | Path, scenes_dir: str | Path) -> list[RirChunk]:
    """Chunks of ``cfg.chunk_poses`` robot positions per scene at each split's fidelity, and the
    calibration chunks (train positions at the test fidelity), costliest first (so that the last
    chunks to finish are short ones and the workers stay busy to the end).

    Raises
    ------
    ValueError
        A poses scene missing from the scenes table, or a check subset larger than its split.
    """
    scenes = {r["scene_id"]: r for r in read_scenes(scenes_dir).to_pylist()}
    poses = read_dataset(samples_dir(poses_dir), POSES).sort_by([("scene_id", "ascending"), ("sample_id", "ascending")])
    by_scene: dict[str, list[dict]] = {}
    for row in poses.to_pylist():
        by_scene.setdefault(row["scene_id"], []).append(row)
    for sid in sorted(by_scene):
        if sid not in scenes:
            raise ValueError(f"{poses_dir}: scene {sid!r} is not in {scenes_dir}/scenes.parquet")
    noise_poses = _check_poses(cfg, by_scene, "test", cfg.checks.noise_pairs if cfg.checks.noise_extra_calls else 0,
                               "noise_pairs")
    calib_poses = _check_poses(cfg, by_scene, "train", cfg.checks.calibration_pairs, "calibration_pairs")
    extra_for = {"test": (noise_poses, cfg.checks.noise_extra_calls),
                 "train": (calib_poses, cfg.checks.calibration_extra_calls)}
    chunks: list[RirChunk] = []
    calibration: list[RirChunk] = []
    for sid, rows in sorted(by_scene.items()):
        split = rows[0]["split"]
        mesh_path = str(Path(scenes_dir) / scenes[sid]["mesh_path"])
        pose_ids = sorted({r["pose_id"] for r in rows})
        extra_set, extra_calls = extra_for.get(split, (set(), 0))
        n_label = 0
        for k in range(0, len(pose_ids), cfg.chunk_poses):
            keep = set(pose_ids[k:k + cfg.chunk_poses])
            chunk_rows = tuple(tuple(sorted(r.items())) for r in rows if r["pose_id"] in keep)
            extra = tuple(sorted(keep & extra_set)) if extra_calls else ()
            chunks.append(RirChunk(sid, split, k // cfg.chunk_poses, mesh_path, scenes[sid]["mesh_sha256"], chunk_rows,
                                   cfg.split_fidelity[split], "label", extra, extra_calls if extra else 0))
            n_label += 1
        calib = [p for p in pose_ids if p in calib_poses]
        for j, k in enumerate(range(0, len(calib), cfg.chunk_poses)):
            keep = set(calib[k:k + cfg.chunk_poses])
            calibration.append(RirChunk(sid, split, n_label + j, mesh_path, scenes[sid]["mesh_sha256"],
                                        tuple(tuple(sorted(r.items())) for r in rows if r["pose_id"] in keep),
                                        cfg.split_fidelity["test"], "calibration"))
    return sorted(chunks + calibration, key=lambda c: -c.cost(cfg))  # stable: ties keep scene and pose order


@dataclass(frozen=True)
class SimulatedChunk:
    """What :func:`simulate_chunk` returns: the chunk's ``RIR`` rows and where its time went.

    ``engine_s``: wall seconds inside the engine's own calls (``AcousticBackend.engine_seconds``);
    ``unit_s``: wall seconds of the whole unit (mesh and materials, checks, engine, IR encoding).
    Timings are facts of a run (the run record's), never written into the stage's outputs.
    """

    table: pa.Table
    engine_s: float
    unit_s: float


def simulate_chunk(chunk: RirChunk, cfg: RirParams) -> SimulatedChunk:
    """Simulate every (robot, listener) pair of a chunk at its fidelity: ``RIR`` rows, one per sample
    and call.  Calls below the fidelity's ``calls`` are the chunk's ``purpose``; the further calls of
    ``extra_poses`` (same context, so distinct draws) are "noise" rows."""
    t0 = time.perf_counter()
    fid = cfg.fidelities[chunk.fidelity]
    mesh, materials = scene_acoustics(chunk.mesh_path, chunk.mesh_sha256, cfg.materials.model_dump_json(),
                                       cfg.allow_default_material, chunk.scene_id)
    backend = make_backend(cfg.with_fidelity(fid))
    settings_hash = backend.settings_hash()
    ray_depth = (fid.ray_depth or cfg.rlr.indirect_ray_depth) if backend.name == "rlr" else 0
    rows: list[dict] = []
    by_pose: dict[str, list[dict]] = {}
    for r in chunk.rows:
        by_pose.setdefault(r["pose_id"], []).append(r)
    extra = set(chunk.extra_poses)
    for pose_id, pairs in sorted(by_pose.items()):
        src = np.array([pairs[0]["source_x"], pairs[0]["source_y"], pairs[0]["source_z"]])
        lst = np.array([[p["listener_x"], p["listener_y"], p["listener_z"]] for p in pairs])
        calls = fid.calls + (chunk.extra_calls if pose_id in extra else 0)
        irs = backend.simulate(mesh, materials, src, lst, calls=calls)
        for c, per_listener in enumerate(irs):
            purpose = chunk.purpose if c < fid.calls else "noise"
            for p, ir in zip(pairs, per_listener):
                pcm, scale = encode_ir(ir, cfg.trim_floor_db)
                rows.append({
                    "sample_id": p["sample_id"], "scene_id": chunk.scene_id, "split": chunk.split,
                    "pose_id": pose_id, "call": c, "purpose": purpose, "fidelity": chunk.fidelity,
                    "rays": fid.rays, "ray_depth": ray_depth,
                    **{k: p[k] for k in ("source_x", "source_y", "source_z", "listener_x", "listener_y", "listener_z")},
                    "sample_rate": backend.sample_rate, "ir_length": len(ir), "ir_scale": scale,
                    "ir_pcm": pcm, "engine": backend.name, "engine_settings_hash": settings_hash,
                    "material_hash": materials.hash(), "mesh_sha256": chunk.mesh_sha256,
                })
    columns = {f.name: [r[f.name] for r in rows] for f in RIR}
    columns["ir_pcm"] = pa.array(columns["ir_pcm"], type=pa.list_(pa.int16()))
    table = conform(pa.table(columns), RIR, f"rir chunk {chunk.scene_id}/{chunk.purpose}/{chunk.index}")
    return SimulatedChunk(table, backend.engine_seconds, time.perf_counter() - t0)


def write_rir_chunk(table: pa.Table, chunk: RirChunk, cfg: RirParams, out_dir: str | Path) -> Path:
    """Write one chunk's rows: label rows as ``samples/split=S/scene_id=ID/part-<index>.parquet``, noise
    and calibration rows as ``checks/...`` (same schema) in ``out_dir``.  Returns the first path written."""
    fid = cfg.fidelities[chunk.fidelity]
    meta = {"rir": block_dict(cfg), "fidelity": chunk.fidelity,
            "engine": make_backend(cfg.with_fidelity(fid)).settings(), "material_database": database_hash()}
    purpose = table.column("purpose")
    label = table.filter(pa.compute.equal(purpose, "label"))
    checks = table.filter(pa.compute.not_equal(purpose, "label"))
    paths = []
    if label.num_rows:
        paths.append(write_partition(label, samples_dir(out_dir), RIR, part=chunk.index, params=meta))
    if checks.num_rows:
        paths.append(write_partition(checks, checks_dir(out_dir), RIR, part=chunk.index, params=meta))
    return paths[0]


def rir_summary(chunks: list[RirChunk], cfg: RirParams) -> dict:
    """What the stage simulates: pairs and IRs per split and purpose, and each split's fidelity."""
    out: dict[str, Any] = {"backend": cfg.backend, "fidelities": {k: block_dict(v) for k, v in cfg.fidelities.items()},
                           "split_fidelity": dict(cfg.split_fidelity), "splits": {}}
    for c in chunks:
        s = out["splits"].setdefault(c.split, {"fidelity": cfg.split_fidelity[c.split], "pairs": 0, "irs": 0,
                                               "noise_pairs": 0, "calibration_pairs": 0, "calibration_irs": 0})
        if c.purpose == "label":
            s["pairs"] += c.n_samples
            s["irs"] += c.n_irs(cfg)
            s["noise_pairs"] += sum(r["pose_id"] in set(c.extra_poses) for r in c.rows)
        else:
            s["calibration_pairs"] += c.n_samples
            s["calibration_irs"] += c.n_irs(cfg)
    return out


# the anechoic box of free_field_ir: 14 x 10 x 6 m, source and listener 1 m apart, 3 m from the nearest surface
_BOX_M = (14.0, 10.0, 6.0)
_SOURCE_M = (3.0, 5.0, 3.0)


def free_field_ir(backend, distance_m: float = REFERENCE_DISTANCE_M) -> np.ndarray:
    """The engine's free-field IR at ``distance_m``: its direct sound alone, in an anechoic box.

    Parameters
    ----------
    backend : an :class:`~anavi.acoustics.backends.base.AcousticBackend` (its settings are kept; only the
        direct path is simulated: :meth:`~anavi.acoustics.backends.base.AcousticBackend.direct_only`)
    distance_m : m, source -> listener

    Returns
    -------
    (N,) float64 IR at ``backend.sample_rate``.  Deterministic (the direct path has no random rays).
    """
    mesh = shoebox(*_BOX_M)
    table = MaterialTable.uniform(np.unique(mesh.material_id), absorption=1.0, scattering=0.0)
    src = np.array(_SOURCE_M)
    lis = src + np.array([[float(distance_m), 0.0, 0.0]])
    irs = backend.direct_only().simulate(mesh, table, src, lis, calls=1)
    return np.asarray(irs[0][0], dtype=np.float64)


_FREE_FIELD_ENERGY: dict[tuple, np.ndarray] = {}


def free_field_energy(backend, bands_hz) -> np.ndarray:
    """(B,) band energies of the backend's :func:`free_field_ir` in ``bands_hz`` (memoised per engine settings)."""
    key = (backend.settings_hash(), tuple(float(b) for b in bands_hz))
    if key not in _FREE_FIELD_ENERGY:
        _FREE_FIELD_ENERGY[key] = band_energy(free_field_ir(backend), backend.sample_rate, bands_hz)
    return _FREE_FIELD_ENERGY[key]


def free_field_references(cfg: RirParams) -> dict[str, dict]:
    """The engine's free-field IR at 1 m for each fidelity's settings (:func:`free_field_ir`),
    keyed by the ``engine_settings_hash`` the IR rows of that fidelity carry: ``{hash: {"backend", "fidelities",
    "sample_rate" (Hz), "distance_m" (1.0), "amplitude" (sqrt of the IR's energy), "ir" (samples, trailing zeros
    cut)}}``.  What the ``labels`` stage measures the transfer gains against."""
    out: dict[str, dict] = {}
    for name in sorted(cfg.fidelities):
        backend = make_backend(cfg.with_fidelity(cfg.fidelities[name]))
        key = backend.settings_hash()
        if key in out:
            out[key]["fidelities"].append(name)
            continue
        ir = free_field_ir(backend, REFERENCE_DISTANCE_M)
        nz = np.flatnonzero(ir)
        ir = ir[: int(nz[-1]) + 1] if nz.size else ir[:1]
        out[key] = {"backend": backend.name, "fidelities": [name], "sample_rate": int(backend.sample_rate),
                    "distance_m": REFERENCE_DISTANCE_M, "amplitude": reference_amplitude(ir),
                    "ir": [float(v) for v in ir]}
    return out


def finish_rir(summary: dict, out_dir: str | Path, cfg: RirParams | None = None) -> Path:
    """Write ``summary.json``: :func:`rir_summary` plus the flow's counts of chunks and rows (cache hits and
    seconds are the run record's: they depend on the run, not on the data); with ``cfg`` also
    ``free_field.json`` (:func:`free_field_references`)."""
    if cfg is not None:
        atomic_write_bytes(Path(out_dir) / FREE_FIELD_FILE,
                           json.dumps(free_field_references(cfg), indent=1, sort_keys=True).encode())
    return atomic_write_bytes(Path(out_dir) / "summary.json", json.dumps(summary, indent=1, sort_keys=True).encode())
