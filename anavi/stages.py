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
import logging
import re
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pyarrow as pa

from anavi import __version__
from anavi.config import (
    SPLITS,
    ImportSpec,
    PosesParams,
    ScenesParams,
    block_dict,
)
from anavi.io import atomic_write_bytes, read_table, write_partition, write_table
from anavi.schemas import NAVIGABILITY, POSES, SCENES

log = logging.getLogger("anavi")

SCENE_ID_RE = re.compile(r"^[A-Za-z0-9][A-Za-z0-9_.-]*$")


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
    from anavi.scenes.plan_preview import render_plan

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

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(8, 8))
    render_plan(mesh, layout, ax=ax)
    ax.set_title(f"{spec.scene_id} ({spec.split}, {spec.kind})")
    atomic_write_bytes(out_dir / "plans" / f"{spec.scene_id}.png", _png_bytes(fig))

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


def _contact_sheet(images: list[Path], out: Path, thumb: int = 360, cols: int = 4) -> None:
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
            f"{g} -> {c}" for g, c in sorted(report.categories_by_group().items())))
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
    ``split=<split>/scene_id=<scene_id>/part-0.parquet`` into ``out_dir``; returns the scene's row of
    the ``navigability`` table.
    """
    from anavi.scenes.layout import SceneLayout
    from anavi.scenes.mesh import MeshError, SceneMesh, sha256_file
    from anavi.scenes.navigability import compute_navigability
    from anavi.scenes.pose_preview import render_poses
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
    write_partition(poses, out_dir, POSES, params=block_dict(cfg))
    grid_rel, preview_rel = f"grids/{sid}.npz", f"previews/{sid}.png"
    grid.save_npz(out_dir / grid_rel)

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(9, 9))
    render_poses(grid, poses, mesh, layout, cfg.preview_pairs, ax=ax)
    atomic_write_bytes(out_dir / preview_rel, _png_bytes(fig))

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
    "split_counts",
    "stable_seed",
    "__version__",
]
