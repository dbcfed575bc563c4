"""The glue of every DVC stage: read the config, call the library, write the outputs.

One section per stage.  Each stage is split into a *plan* (what units of work exist), a *unit*
function that does one unit (one scene, one chunk of robot positions) and writes its own files into
the stage's staging folder, and a *finish* function that writes the stage's tables.  The Prefect
flows in ``flows/`` fan the units out; nothing here imports Prefect.

Only this module and ``cli.py`` read or write files named by params.
"""

from __future__ import annotations

import hashlib
import io
import json
import logging
import re
import time
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path
from typing import Any

import numpy as np
import pyarrow as pa

from anavi import __version__
from anavi.config import (
    SPLITS,
    ImportSpec,
    LabelsParams,
    PosesParams,
    RirParams,
    ScenesParams,
    ViewsParams,
    block_dict,
)
from anavi.io import atomic_write_bytes, conform, read_table, write_partition, write_table
from anavi.schemas import NAVIGABILITY, POSES, RIR, SCENES, VIEWS

log = logging.getLogger("anavi")

SCENE_ID_RE = re.compile(r"^[A-Za-z0-9][A-Za-z0-9_.-]*$")

#: Subfolder of a stage folder holding its hive-partitioned per-sample dataset, kept apart from the
#: stage's pictures and side files so that any Parquet reader can open the folder as it is.
SAMPLES = "samples"


def samples_dir(stage_dir: str | Path) -> Path:
    """``<stage_dir>/samples``: the hive dataset of a stage (``split=*/scene_id=*/part-N.parquet``)."""
    return Path(stage_dir) / SAMPLES


def stable_seed(*parts: Any) -> int:
    """A 63-bit seed from any printable parts (independent of Python's hash randomisation)."""
    digest = hashlib.sha256("\x1f".join(str(p) for p in parts).encode()).digest()
    return int.from_bytes(digest[:8], "little") >> 1


def _png_bytes(fig) -> bytes:
    import matplotlib.pyplot as plt

    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=110, bbox_inches="tight", metadata={"Software": None})
    plt.close(fig)
    return buf.getvalue()


# =============================================================================================== scenes
@dataclass(frozen=True)
class SceneSpec:
    """One scene to build: procedural (``kind`` home/office, ``seed``) or imported (``imported``)."""

    scene_id: str
    split: str
    kind: str
    seed: int
    imported: ImportSpec | None = None


def split_counts(n: int, ratios: dict[str, int]) -> dict[str, int]:
    """Scenes per split from ratios by largest remainder; every split with a positive ratio gets
    at least one scene when ``n`` allows it."""
    total = sum(ratios.values())
    if n == 0 or total == 0:
        return {s: 0 for s in SPLITS}
    exact = {s: n * ratios[s] / total for s in SPLITS}
    counts = {s: int(np.floor(exact[s])) for s in SPLITS}
    for s in sorted(SPLITS, key=lambda s: (counts[s] - exact[s], SPLITS.index(s)))[: n - sum(counts.values())]:
        counts[s] += 1
    positive = [s for s in SPLITS if ratios[s] > 0]
    if n >= len(positive):
        for s in positive:
            if counts[s] == 0:
                donor = max(SPLITS, key=lambda d: counts[d])
                counts[donor] -= 1
                counts[s] += 1
    return counts


def import_scene_id(spec: ImportSpec) -> str:
    """The scene id of an imported mesh: ``spec.scene_id`` or the file stem made folder-safe."""
    sid = spec.scene_id or re.sub(r"[^A-Za-z0-9_.-]+", "_", Path(spec.path).stem)
    if not SCENE_ID_RE.match(sid):
        raise ValueError(f"scenes.imports: scene_id {sid!r} must match {SCENE_ID_RE.pattern}")
    return sid


def plan_scenes(cfg: ScenesParams) -> list[SceneSpec]:
    """Every scene of the ``scenes`` stage: procedural ones split by ratio, then the imports."""
    rng = np.random.default_rng(np.random.SeedSequence([cfg.seed, 0x5CE7E5]))
    counts = split_counts(cfg.n_scenes, cfg.split_ratios.model_dump())
    splits = [s for s in SPLITS for _ in range(counts[s])]
    splits = [splits[i] for i in rng.permutation(len(splits))]
    kinds = np.where(rng.random(cfg.n_scenes) < cfg.office_fraction, "office", "home")
    specs = [
        SceneSpec(f"{kind}_{i:04d}", split, str(kind), stable_seed(cfg.seed, "scene", i))
        for i, (kind, split) in enumerate(zip(kinds, splits))
    ]
    for imp in cfg.imports:
        specs.append(SceneSpec(import_scene_id(imp), imp.split, "imported", -1, imp))
    ids = [s.scene_id for s in specs]
    dup = sorted({i for i in ids if ids.count(i) > 1})
    if dup:
        raise ValueError(f"scenes: duplicate scene_id {dup[0]!r} (give imports a distinct scene_id)")
    return specs


def build_scene(spec: SceneSpec, cfg: ScenesParams, out_dir: str | Path, root: str | Path = ".") -> dict:
    """Generate or import one scene and write its mesh, layout and plan picture into ``out_dir``.

    Returns the scene's row of the ``scenes`` table.
    """
    from anavi.scenes.mesh import SceneMesh  # noqa: F401  (import cost only when building)
    from anavi.scenes.plan_preview import plan_png

    out_dir = Path(out_dir)
    t0 = time.perf_counter()
    if spec.imported is None:
        from anavi.scenes.procedural import GENERATOR_VERSION, generate_scene

        mesh, layout = generate_scene(cfg, spec.kind, spec.scene_id, spec.seed)
        origin, source_file, version = "procedural", None, f"procedural-{GENERATOR_VERSION}"
    else:
        from anavi.scenes.importer import IMPORTER_VERSION, import_mesh, load_mapping

        imp = spec.imported
        mapping = load_mapping(Path(root) / imp.mapping if imp.mapping else None)
        mesh, layout, _report = import_mesh(Path(root) / imp.path, imp, mapping, spec.scene_id)
        origin, source_file, version = "imported", imp.path, f"importer-{IMPORTER_VERSION}"
    mesh.validate(spec.scene_id)
    mesh_rel = f"meshes/{spec.scene_id}.ply"
    layout_rel = f"layouts/{spec.scene_id}.json"
    sha = mesh.save(out_dir / mesh_rel)
    layout.save(out_dir / layout_rel)

    png = plan_png(mesh, layout, title=f"{spec.scene_id} ({spec.split}, {spec.kind})")
    atomic_write_bytes(out_dir / "plans" / f"{spec.scene_id}.png", png)

    from anavi.acoustics.materials import MATERIAL_NAMES
    from anavi.scenes.categories import category_id

    lo, hi = mesh.bounds
    floor_mask = (mesh.category_id == category_id("floor")) & (mesh.face_normals()[:, 2] > 0.7)
    ceilings = [r.ceiling_z - r.floor_z for r in layout.rooms]
    log.info("scene %s: %d faces in %.2f s", spec.scene_id, len(mesh.faces), time.perf_counter() - t0)
    return {
        "scene_id": spec.scene_id,
        "split": spec.split,
        "origin": origin,
        "kind": spec.kind,
        "mesh_path": mesh_rel,
        "mesh_sha256": sha,
        "layout_path": layout_rel,
        "generator_version": version,
        "seed": spec.seed,
        "source_file": source_file,
        "n_vertices": len(mesh.vertices),
        "n_faces": len(mesh.faces),
        "floor_area_m2": float(mesh.face_areas()[floor_mask].sum()),
        "n_rooms": len(layout.rooms),
        "ceiling_height_m": float(np.mean(ceilings)) if ceilings else None,
        "bbox_min_x": float(lo[0]), "bbox_min_y": float(lo[1]), "bbox_min_z": float(lo[2]),
        "bbox_max_x": float(hi[0]), "bbox_max_y": float(hi[1]), "bbox_max_z": float(hi[2]),
        "materials": ",".join(MATERIAL_NAMES[i] for i in np.unique(mesh.material_id)),
    }


def finish_scenes(rows: list[dict], cfg: ScenesParams, out_dir: str | Path) -> Path:
    """Write ``scenes.parquet`` (rows sorted by scene_id) and a contact sheet of all plans."""
    out_dir = Path(out_dir)
    rows = sorted(rows, key=lambda r: r["scene_id"])
    table = pa.Table.from_pylist(rows, schema=SCENES)
    path = write_table(table, out_dir / "scenes.parquet", SCENES, params=block_dict(cfg))
    _contact_sheet(sorted(out_dir.glob("plans/*.png")), out_dir / "plans.png")
    return path


def _contact_sheet(images: list[Path], out: Path, thumb: int = 640, cols: int = 3) -> None:
    from PIL import Image

    if not images:
        return
    rows = -(-len(images) // cols)
    sheet = Image.new("RGB", (cols * thumb, rows * thumb), "white")
    for k, path in enumerate(images):
        with Image.open(path) as im:
            im = im.convert("RGB")
            im.thumbnail((thumb, thumb))
            sheet.paste(im, ((k % cols) * thumb, (k // cols) * thumb))
    buf = io.BytesIO()
    sheet.save(buf, format="PNG")
    atomic_write_bytes(out, buf.getvalue())


def import_meshes(specs: list[ImportSpec], params_path: str | Path = "params.yaml",
                  copy_to: str | Path = "data/imports", register: bool = True,
                  root: str | Path = ".") -> list[ImportSpec]:
    """Check real meshes, copy them under ``copy_to`` and list them in ``params.yaml``.

    Every mesh is imported first (all-or-nothing: one bad file changes nothing).  Then each file,
    its same-stem siblings (an OBJ's ``.mtl``, a stage config) and its mapping are copied to
    ``copy_to/<scene_id>/`` and ``scenes.imports`` in ``params_path`` gets one entry per mesh
    (replacing an entry of the same scene_id), keeping the file's comments, so that the next
    ``dvc repro`` builds them.  Returns the registered specs (paths relative to ``root``).
    """
    import shutil

    from ruamel.yaml import YAML

    from anavi.config import load_params
    from anavi.scenes.importer import import_mesh, load_mapping

    root = Path(root)
    checked = []
    for spec in specs:
        sid = import_scene_id(spec)
        mapping = load_mapping(spec.mapping)
        mesh, _layout, report = import_mesh(spec.path, spec, mapping, sid)
        print(f"{spec.path}: scene {sid}: {len(mesh.faces)} faces; " + "; ".join(
            f"{g.name} -> {g.category}" for g in report.groups))
        if report.unmapped_names:
            print(f"{spec.path}: unmapped names (category {spec.default_category}): "
                  + ", ".join(report.unmapped_names))
        checked.append((spec, sid))
    if not register:
        return [s for s, _ in checked]

    registered = []
    for spec, sid in checked:
        dest = Path(copy_to) / sid
        dest.mkdir(parents=True, exist_ok=True)
        src = Path(spec.path)
        for sib in sorted(src.parent.glob(src.stem + ".*")):
            if sib.resolve() != (dest / sib.name).resolve():
                shutil.copy2(sib, dest / sib.name)
        mapping_rel = None
        if spec.mapping:
            mp = Path(spec.mapping)
            if mp.resolve() != (dest / "mapping.yaml").resolve():
                shutil.copy2(mp, dest / "mapping.yaml")
            mapping_rel = str((dest / "mapping.yaml").relative_to(root) if dest.is_relative_to(root)
                              else dest / "mapping.yaml")
        registered.append(spec.model_copy(update={
            "path": str(dest / src.name), "scene_id": sid, "mapping": mapping_rel}))

    yaml = YAML()
    yaml.preserve_quotes = True
    params_path = Path(params_path)
    data = yaml.load(params_path.read_text()) if params_path.exists() else {}
    data = data if data is not None else {}
    scenes = data.setdefault("scenes", {})
    imports = scenes.setdefault("imports", [])
    for spec in registered:
        entry = {k: v for k, v in spec.model_dump().items() if v is not None and
                 v != ImportSpec.model_fields[k].default or k in ("path", "scene_id", "split")}
        for k, old in enumerate(list(imports)):
            if old.get("scene_id") == spec.scene_id or old.get("path") == spec.path:
                imports[k] = entry
                break
        else:
            imports.append(entry)
    buf = io.StringIO()
    yaml.dump(data, buf)
    tmp = params_path.with_name(f".{params_path.name}.tmp")
    tmp.write_text(buf.getvalue())
    try:
        load_params(tmp)  # never write a params file that does not validate
    except Exception:
        tmp.unlink()
        raise
    tmp.replace(params_path)
    for spec in registered:
        print(f"registered {spec.scene_id} ({spec.split}) in {params_path}: run `dvc repro` to build it")
    return registered


def read_scenes(scenes_dir: str | Path) -> pa.Table:
    """The ``scenes`` table of a scenes folder."""
    return read_table(Path(scenes_dir) / "scenes.parquet", SCENES)


# ================================================================================================ poses
def plan_poses(scenes_dir: str | Path) -> list[dict]:
    """One unit per scene of the ``scenes`` table: its row (scene_id, split, paths...)."""
    return read_scenes(scenes_dir).to_pylist()


def build_poses(scene: dict, cfg: PosesParams, scenes_dir: str | Path, out_dir: str | Path) -> dict:
    """Navigability grid, sampled robot/listener pairs and the preview picture of one scene.

    Writes ``grids/<scene_id>.npz``, ``previews/<scene_id>.png`` and the scene's partition
    ``samples/split=<split>/scene_id=<scene_id>/part-0.parquet`` into ``out_dir``; returns the scene's row of
    the ``navigability`` table.
    """
    from anavi.scenes.layout import SceneLayout
    from anavi.scenes.mesh import MeshError, SceneMesh, sha256_file
    from anavi.scenes.navigability import compute_navigability
    from anavi.scenes.pose_preview import render_poses_png
    from anavi.scenes.sampling import sample_poses

    scenes_dir, out_dir = Path(scenes_dir), Path(out_dir)
    sid, split = scene["scene_id"], scene["split"]
    t0 = time.perf_counter()
    mesh_path = scenes_dir / scene["mesh_path"]
    if not mesh_path.is_file():
        raise MeshError(f"{mesh_path}: mesh of scene {sid} not found")
    if sha256_file(mesh_path) != scene["mesh_sha256"]:
        raise MeshError(f"{mesh_path}: sha256 differs from scenes.parquet (re-run the scenes stage)")
    mesh = SceneMesh.load(mesh_path)
    layout = SceneLayout.load(scenes_dir / scene["layout_path"])
    grid = compute_navigability(mesh, layout, cfg, where=f"scene {sid}")
    n = cfg.samples_per_scene.of(split)
    rng = np.random.default_rng(stable_seed(cfg.seed, "poses", sid))
    poses = sample_poses(grid, mesh, cfg, n, rng, sid, split)
    write_partition(poses, samples_dir(out_dir), POSES, params=block_dict(cfg))
    grid_rel, preview_rel = f"grids/{sid}.npz", f"previews/{sid}.png"
    grid.save_npz(out_dir / grid_rel)

    png = render_poses_png(grid, poses, mesh, layout, cfg.preview_pairs, n_centres=cfg.n_centres,
                           title=f"{sid} ({split}): {poses.num_rows} samples")
    atomic_write_bytes(out_dir / preview_rel, png)

    comp = grid.component
    sizes = np.bincount(comp[comp >= 0].ravel()) if (comp >= 0).any() else np.zeros(1, int)
    cell_area = grid.cell_size_m**2
    log.info("poses %s: %d samples in %.2f s", sid, poses.num_rows, time.perf_counter() - t0)
    return {
        "scene_id": sid,
        "split": split,
        "grid_path": grid_rel,
        "preview_path": preview_rel,
        "cell_size_m": grid.cell_size_m,
        "origin_x": float(grid.origin_xy[0]),
        "origin_y": float(grid.origin_xy[1]),
        "n_rows": int(grid.navigable.shape[0]),
        "n_cols": int(grid.navigable.shape[1]),
        "n_floor_cells": int(np.isfinite(grid.floor_z).sum()),
        "n_navigable_cells": int(grid.navigable.sum()),
        "navigable_area_m2": float(grid.navigable.sum() * cell_area),
        "n_components": int(len(sizes)),
        "largest_component_m2": float(sizes.max() * cell_area),
        "n_samples": int(poses.num_rows),
    }


def finish_poses(rows: list[dict], cfg: PosesParams, out_dir: str | Path) -> Path:
    """Write ``navigability.parquet`` (one row per scene) and a contact sheet of the previews."""
    out_dir = Path(out_dir)
    rows = sorted(rows, key=lambda r: r["scene_id"])
    table = pa.Table.from_pylist(rows, schema=NAVIGABILITY)
    path = write_table(table, out_dir / "navigability.parquet", NAVIGABILITY, params=block_dict(cfg))
    _contact_sheet(sorted(out_dir.glob("previews/*.png")), out_dir / "previews.png")
    return path


# ================================================================================================== rir
@dataclass(frozen=True)
class RirChunk:
    """A unit of the ``rir`` stage: a few robot positions of one scene with all their listeners."""

    scene_id: str
    split: str
    index: int  # part number within the scene's partition
    mesh_path: str  # absolute or relative to the working directory
    mesh_sha256: str
    poses: tuple[tuple[tuple[str, Any], ...], ...]  # POSES rows as sorted (key, value) tuples

    @property
    def rows(self) -> list[dict]:
        return [dict(r) for r in self.poses]

    @property
    def n_samples(self) -> int:
        return len(self.poses)


def rir_unit_key(chunk: RirChunk, cfg: RirParams) -> str:
    """Cache key of a chunk: mesh hash + its poses + engine config + materials + package version."""
    from anavi.acoustics.materials import database_hash

    payload = {
        "mesh": chunk.mesh_sha256,
        "poses": [sorted(r) for r in chunk.poses],
        "rir": block_dict(cfg.model_copy(update={"task_runner": cfg.task_runner.model_copy(
            update={"workers": 1, "address": None})})),  # how work is spread does not change results
        "materials": database_hash(),
        "anavi": __version__,
    }
    canon = json.dumps(payload, sort_keys=True, default=str, separators=(",", ":"))
    return f"rir-{chunk.scene_id}-{chunk.index}-" + hashlib.sha256(canon.encode()).hexdigest()[:24]


def plan_rir(cfg: RirParams, poses_dir: str | Path, scenes_dir: str | Path) -> list[RirChunk]:
    """Chunks of ``cfg.chunk_poses`` robot positions per scene, in scene and pose order."""
    from anavi.io import read_dataset

    scenes = {r["scene_id"]: r for r in read_scenes(scenes_dir).to_pylist()}
    poses = read_dataset(samples_dir(poses_dir), POSES).sort_by([("scene_id", "ascending"), ("sample_id", "ascending")])
    chunks: list[RirChunk] = []
    by_scene: dict[str, list[dict]] = {}
    for row in poses.to_pylist():
        by_scene.setdefault(row["scene_id"], []).append(row)
    for sid, rows in sorted(by_scene.items()):
        if sid not in scenes:
            raise ValueError(f"{poses_dir}: scene {sid!r} is not in {scenes_dir}/scenes.parquet")
        pose_ids = sorted({r["pose_id"] for r in rows})
        for k in range(0, len(pose_ids), cfg.chunk_poses):
            keep = set(pose_ids[k:k + cfg.chunk_poses])
            chunk_rows = tuple(tuple(sorted(r.items())) for r in rows if r["pose_id"] in keep)
            chunks.append(RirChunk(sid, rows[0]["split"], k // cfg.chunk_poses,
                                   str(Path(scenes_dir) / scenes[sid]["mesh_path"]),
                                   scenes[sid]["mesh_sha256"], chunk_rows))
    return chunks


@lru_cache(maxsize=4)
def _scene_acoustics(mesh_path: str, mesh_sha256: str, materials_cfg_json: str, allow_default: bool, scene_id: str):
    from anavi.acoustics.material_assignment import assign_materials
    from anavi.config import MaterialRandomisation
    from anavi.scenes.mesh import MeshError, SceneMesh, sha256_file

    if sha256_file(mesh_path) != mesh_sha256:
        raise MeshError(f"{mesh_path}: sha256 differs from scenes.parquet (re-run the scenes stage)")
    mesh = SceneMesh.load(mesh_path)
    cfg = MaterialRandomisation.model_validate_json(materials_cfg_json)
    return assign_materials(mesh, cfg, stable_seed("materials", scene_id), allow_default)


def encode_ir(ir: np.ndarray, floor_db: float) -> tuple[np.ndarray, float]:
    """Trim an IR after its last sample above ``floor_db`` re its peak and quantise to int16 PCM.

    Returns ``(pcm (M,) int16, scale)`` with ``ir[:M] ~= pcm * scale / 32767``.
    """
    ir = np.asarray(ir, dtype=np.float64)
    peak = float(np.max(np.abs(ir))) if ir.size else 0.0
    if peak == 0.0 or not np.isfinite(peak):
        return np.zeros(0, np.int16), 0.0
    above = np.flatnonzero(np.abs(ir) >= peak * 10 ** (floor_db / 20))
    kept = ir[: int(above[-1]) + 1]
    return np.round(kept / peak * 32767).astype(np.int16), peak


def decode_ir(pcm: np.ndarray, scale: float, length: int | None = None) -> np.ndarray:
    """(M,) float64 IR from its stored int16 PCM and scale.

    A silent IR is stored with no samples and scale 0; given its simulated ``length`` it decodes to
    that many zeros (which the labels stage rejects as all zeros).
    """
    if float(scale) == 0.0 and length:
        return np.zeros(int(length))
    return np.asarray(pcm, dtype=np.float64) * (float(scale) / 32767.0)


def simulate_chunk(chunk: RirChunk, cfg: RirParams) -> pa.Table:
    """Simulate every (robot, listener) pair of a chunk: ``RIR`` rows (one per sample and call).

    With ``cfg.reciprocity`` each pair also yields the swapped sample (robot and listener exchanged,
    the same IRs by acoustic reciprocity for an omnidirectional source and receiver), with its own
    ``sample_id``/``pose_id`` ``{sample_id}-swap``: its panorama is rendered at the new robot position.
    """
    from anavi.acoustics.backends import make_backend

    mesh, materials = _scene_acoustics(chunk.mesh_path, chunk.mesh_sha256, cfg.materials.model_dump_json(),
                                       cfg.allow_default_material, chunk.scene_id)
    backend = make_backend(cfg)
    settings_hash = backend.settings_hash()
    rows: list[dict] = []
    by_pose: dict[str, list[dict]] = {}
    for r in chunk.rows:
        by_pose.setdefault(r["pose_id"], []).append(r)
    for pose_id, pairs in sorted(by_pose.items()):
        src = np.array([pairs[0]["source_x"], pairs[0]["source_y"], pairs[0]["source_z"]])
        lst = np.array([[p["listener_x"], p["listener_y"], p["listener_z"]] for p in pairs])
        irs = backend.simulate(mesh, materials, src, lst, calls=cfg.calls_per_sample)
        for c, per_listener in enumerate(irs):
            for p, ir in zip(pairs, per_listener):
                pcm, scale = encode_ir(ir, cfg.trim_floor_db)
                base = {
                    "scene_id": chunk.scene_id, "split": chunk.split, "call": c,
                    "sample_rate": backend.sample_rate, "ir_length": int(len(ir)), "ir_scale": scale,
                    "ir_pcm": pcm, "engine": backend.name, "engine_settings_hash": settings_hash,
                    "material_hash": materials.hash(), "mesh_sha256": chunk.mesh_sha256,
                }
                pos = {"source_x": p["source_x"], "source_y": p["source_y"], "source_z": p["source_z"],
                       "listener_x": p["listener_x"], "listener_y": p["listener_y"],
                       "listener_z": p["listener_z"]}
                rows.append({**base, **pos, "sample_id": p["sample_id"], "pose_id": pose_id, "swapped": False})
                if cfg.reciprocity:
                    swapped = {"source_x": pos["listener_x"], "source_y": pos["listener_y"],
                               "source_z": pos["listener_z"], "listener_x": pos["source_x"],
                               "listener_y": pos["source_y"], "listener_z": pos["source_z"]}
                    sid = f"{p['sample_id']}-swap"
                    rows.append({**base, **swapped, "sample_id": sid, "pose_id": sid, "swapped": True})
    columns = {f.name: [r[f.name] for r in rows] for f in RIR}
    columns["ir_pcm"] = pa.array(columns["ir_pcm"], type=pa.list_(pa.int16()))
    return conform(pa.table(columns), RIR, f"rir chunk {chunk.scene_id}/{chunk.index}")


def write_rir_chunk(table: pa.Table, chunk: RirChunk, cfg: RirParams, out_dir: str | Path) -> Path:
    """Write one chunk's rows as ``samples/split=S/scene_id=ID/part-<index>.parquet`` in ``out_dir``."""
    from anavi.acoustics.backends import make_backend
    from anavi.acoustics.materials import database_hash

    meta = {"rir": block_dict(cfg), "engine": make_backend(cfg).settings(), "material_database": database_hash()}
    return write_partition(table, samples_dir(out_dir), RIR, part=chunk.index, params=meta)


def finish_rir(summary: dict, out_dir: str | Path) -> Path:
    """Write ``summary.json``: counts of chunks, samples and IRs, cached vs computed, seconds."""
    return atomic_write_bytes(Path(out_dir) / "summary.json", json.dumps(summary, indent=1, sort_keys=True).encode())


# =============================================================================================== labels
def plan_labels(rir_dir: str | Path) -> list[tuple[str, str]]:
    """The (split, scene_id) partitions of the ``rir`` dataset."""
    rir_dir = samples_dir(rir_dir)
    if not rir_dir.is_dir():
        raise FileNotFoundError(f"{rir_dir}: no such dataset (run the rir stage)")
    parts = sorted({(p.parent.parent.name.split("=", 1)[1], p.parent.name.split("=", 1)[1])
                    for p in rir_dir.glob("split=*/scene_id=*/part-*.parquet")})
    return parts


def label_partition(split: str, scene_id: str, cfg: LabelsParams, rir_dir: str | Path,
                    out_dir: str | Path) -> dict:
    """Labels and acoustic parameters of every sample of one scene (mean over calls).

    IRs that cannot be analysed (empty, all zeros, non-finite) are rejected and reported in the
    returned summary (``rejected``: list of {sample_id, call, error}); they are not written as labels.
    """
    import pyarrow.dataset as ds

    from anavi.acoustics.labels import IRError, acoustic_parameters, parameter_keys
    from anavi.io import read_dataset
    from anavi.schemas import labels_schema

    keys = parameter_keys(cfg)
    schema = labels_schema(keys)
    rir = read_dataset(samples_dir(rir_dir), RIR, filter=(ds.field("split") == split) & (ds.field("scene_id") == scene_id))
    rir = rir.sort_by([("sample_id", "ascending"), ("call", "ascending")])
    per_sample: dict[str, list[dict]] = {}
    geometry: dict[str, dict] = {}
    rejected = []
    cols = rir.drop_columns(["ir_pcm"]).to_pylist()
    pcm_col = rir.column("ir_pcm")
    for i, row in enumerate(cols):
        pcm = pcm_col[i].values.to_numpy(zero_copy_only=False)
        ir = decode_ir(pcm, row["ir_scale"], row["ir_length"])
        where = f"{rir_dir}: scene {scene_id} sample {row['sample_id']} call {row['call']}"
        try:
            params = acoustic_parameters(ir, row["sample_rate"], cfg, where=where)
        except IRError as err:
            rejected.append({"sample_id": row["sample_id"], "call": row["call"], "error": str(err)})
            continue
        per_sample.setdefault(row["sample_id"], []).append(params)
        geometry[row["sample_id"]] = row
    out_rows = []
    for sid, calls in per_sample.items():
        g = geometry[sid]
        dx, dy = g["listener_x"] - g["source_x"], g["listener_y"] - g["source_y"]
        row = {
            "sample_id": sid, "scene_id": scene_id, "split": split, "pose_id": g["pose_id"],
            "swapped": g["swapped"], "n_calls": len(calls),
            **{k: g[k] for k in ("source_x", "source_y", "source_z", "listener_x", "listener_y", "listener_z")},
            "distance_m": float(np.hypot(dx, dy)),
            "direction_deg": float(np.degrees(np.arctan2(dy, dx)) % 360.0),
        }
        for k in keys:
            vals = np.array([c[k] for c in calls], dtype=float)
            row[k] = float(np.mean(vals))
        dbs = np.array([c["max_db"] for c in calls])
        row["y"] = float(np.clip(row["max_db"] / cfg.db_norm, 0, 1))
        row["audible_y"] = float(np.clip(row["audible_max_db"] / cfg.db_norm, 0, 1))
        row["max_db_call_sd"] = float(np.std(dbs, ddof=1)) if len(dbs) > 1 else float("nan")
        out_rows.append(row)
    if out_rows:
        write_partition(pa.Table.from_pylist(out_rows, schema=schema), samples_dir(out_dir), schema,
                        params=block_dict(cfg))
    return {"split": split, "scene_id": scene_id, "n_irs": len(cols), "n_samples": len(out_rows),
            "rejected": rejected}


def finish_labels(summaries: list[dict], cfg: LabelsParams, out_dir: str | Path) -> Path:
    """Write ``summary.json`` (counts, rejected IRs) and ``histogram.png`` (label distribution)."""
    from anavi.acoustics.labels import parameter_keys
    from anavi.io import read_dataset
    from anavi.schemas import labels_schema

    out_dir = Path(out_dir)
    rejected = [dict(r, scene_id=s["scene_id"]) for s in summaries for r in s["rejected"]]
    for r in rejected:
        log.warning("labels: rejected IR %s call %s: %s", r["sample_id"], r["call"], r["error"])
    n = sum(s["n_samples"] for s in summaries)
    stats: dict[str, Any] = {"n_samples": n, "n_irs": sum(s["n_irs"] for s in summaries),
                             "n_rejected": len(rejected), "rejected": rejected}
    if n:
        table = read_dataset(samples_dir(out_dir), labels_schema(parameter_keys(cfg)))
        db = table.column("max_db").to_numpy()
        aud = table.column("audible_max_db").to_numpy()
        stats.update({"max_db_mean": float(db.mean()), "max_db_sd": float(db.std()),
                      "max_db_min": float(db.min()), "max_db_max": float(db.max()),
                      "audible_max_db_mean": float(aud.mean())})
        atomic_write_bytes(out_dir / "histogram.png", _png_bytes(_label_histogram(table)))
    return atomic_write_bytes(out_dir / "summary.json", json.dumps(stats, indent=1, sort_keys=True).encode())


def _label_histogram(table: pa.Table):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7, 4))
    bins = np.arange(0, 129, 2)
    ax.hist(table.column("max_db").to_numpy(), bins=bins, alpha=0.75, label="max_db (paper's label)",
            color="tab:blue")
    ax.hist(table.column("audible_max_db").to_numpy(), bins=bins, alpha=0.5,
            label="audible_max_db (20 Hz-20 kHz)", color="tab:orange")
    for mode in (68, 110):
        ax.axvline(mode, color="k", ls="--", lw=1)
    ax.text(68, ax.get_ylim()[1] * 0.95, " paper mode 68 dB", fontsize=8, va="top")
    ax.text(110, ax.get_ylim()[1] * 0.95, " 110 dB", fontsize=8, va="top")
    ax.set_xlabel("dB (re 1e-12 W/m², impulse of 120 dB at the robot)")
    ax.set_ylabel("samples")
    ax.set_title(f"Label distribution, {table.num_rows} samples")
    ax.legend(fontsize=8)
    return fig


# ================================================================================================ views
def robot_positions(poses: pa.Table, camera_height_m: float, reciprocity: bool) -> list[dict]:
    """Every robot position that needs a panorama: one per ``pose_id`` of the poses table, plus,
    with ``reciprocity``, one per swapped sample (the listener's place, ``{sample_id}-swap``).

    Returns dicts with scene_id, split, pose_id, camera_x/y/z (m), sorted by pose_id.
    """
    out: dict[str, dict] = {}
    for r in poses.to_pylist():
        out.setdefault(r["pose_id"], {"scene_id": r["scene_id"], "split": r["split"], "pose_id": r["pose_id"],
                                      "camera_x": r["source_x"], "camera_y": r["source_y"], "camera_z": r["camera_z"]})
        if reciprocity:
            sid = f"{r['sample_id']}-swap"
            out[sid] = {"scene_id": r["scene_id"], "split": r["split"], "pose_id": sid,
                        "camera_x": r["listener_x"], "camera_y": r["listener_y"],
                        "camera_z": r["listener_floor_z"] + camera_height_m}
    return [out[k] for k in sorted(out)]


def plan_views(poses_dir: str | Path, scenes_dir: str | Path) -> list[dict]:
    """One unit per scene: its row of the scenes table (the views of a scene share one renderer)."""
    from anavi.io import read_dataset

    scenes = read_scenes(scenes_dir).to_pylist()
    present = set(read_dataset(samples_dir(poses_dir), POSES).column("scene_id").to_pylist())
    return [s for s in scenes if s["scene_id"] in present]


def build_views(scene: dict, cfg: ViewsParams, poses_cfg: PosesParams, reciprocity: bool,
                scenes_dir: str | Path, poses_dir: str | Path, out_dir: str | Path) -> dict:
    """Render the panorama (RGB, metric depth, material and category ids) at every robot position
    of one scene; writes ``samples/split=S/scene_id=ID/part-0.parquet``; returns counts and timing."""
    import pyarrow.dataset as ds

    from anavi.io import read_dataset
    from anavi.scenes.layout import SceneLayout
    from anavi.scenes.mesh import MeshError, SceneMesh, sha256_file
    from anavi.vision import Renderer, ceiling_lights, encode_panorama

    sid = scene["scene_id"]
    mesh_path = Path(scenes_dir) / scene["mesh_path"]
    if not mesh_path.is_file():
        raise MeshError(f"{mesh_path}: mesh of scene {sid} not found")
    if sha256_file(mesh_path) != scene["mesh_sha256"]:
        raise MeshError(f"{mesh_path}: sha256 differs from scenes.parquet (re-run the scenes stage)")
    t0 = time.perf_counter()
    mesh = SceneMesh.load(mesh_path)
    layout = SceneLayout.load(Path(scenes_dir) / scene["layout_path"])
    poses = read_dataset(samples_dir(poses_dir), POSES, filter=ds.field("scene_id") == sid)
    cams = robot_positions(poses, poses_cfg.camera_height_m, reciprocity)
    renderer = Renderer(mesh, cfg, lights_xyz=ceiling_lights(mesh, layout))
    rng = np.random.default_rng(stable_seed(cfg.randomisation.seed, "views", sid))
    rows = []
    xyz = np.array([[c["camera_x"], c["camera_y"], c["camera_z"]] for c in cams])
    for cam, pano in zip(cams, renderer.render_many(xyz, rng=rng, where=f"scene {sid}")):
        rows.append({**cam, "camera_z": float(pano.camera_xyz[2]), "pitch_deg": float(pano.pitch_deg),
                     **encode_panorama(pano, cfg.png_compress_level)})
    write_partition(pa.Table.from_pylist(rows, schema=VIEWS), samples_dir(out_dir), VIEWS, params=block_dict(cfg))
    seconds = time.perf_counter() - t0
    log.info("views %s: %d panoramas in %.2f s", sid, len(rows), seconds)
    return {"scene_id": sid, "split": scene["split"], "n_views": len(rows), "seconds": round(seconds, 3)}


def finish_views(summaries: list[dict], cfg: ViewsParams, poses_dir: str | Path, out_dir: str | Path) -> Path:
    """Write ``summary.json`` and ``contact_sheet.png``: panoramas of a few scenes with the ego views
    (90-degree crops towards the listener) of one pair each."""
    import pyarrow.dataset as ds

    from anavi.io import read_dataset
    from anavi.vision import contact_sheet, decode_panorama, ego_crop

    out_dir = Path(out_dir)
    panos, egos = [], []
    for summ in sorted(summaries, key=lambda s: s["scene_id"])[: cfg.preview_scenes]:
        sid = summ["scene_id"]
        views = read_dataset(samples_dir(out_dir), VIEWS, filter=ds.field("scene_id") == sid)
        if views.num_rows == 0:
            continue
        row = views.slice(0, 1).to_pylist()[0]
        rgb = decode_panorama(row)["rgb"]
        pairs = read_dataset(samples_dir(poses_dir), POSES, filter=ds.field("pose_id") == row["pose_id"])
        panos.append((f"{sid} {row['pose_id']}", rgb))
        if pairs.num_rows:
            pair = pairs.slice(0, 1).to_pylist()[0]
            egos.append((f"{pair['sample_id']}: listener at {pair['direction_deg']:.0f} deg, "
                         f"{pair['distance_m']:.1f} m", ego_crop(rgb, pair["direction_deg"], cfg.width_px)))
    if panos:
        atomic_write_bytes(out_dir / "contact_sheet.png", contact_sheet(panos, egos))
    total = {"n_views": sum(s["n_views"] for s in summaries), "scenes": summaries,
             "seconds": round(sum(s["seconds"] for s in summaries), 2)}
    return atomic_write_bytes(out_dir / "summary.json", json.dumps(total, indent=1, sort_keys=True).encode())


__all__ = [
    "SceneSpec",
    "build_poses",
    "build_scene",
    "finish_poses",
    "finish_scenes",
    "import_scene_id",
    "plan_poses",
    "plan_scenes",
    "read_scenes",
    "samples_dir",
    "split_counts",
    "stable_seed",
    "__version__",
]
