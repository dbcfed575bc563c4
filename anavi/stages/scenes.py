"""The ``scenes`` stage: plan the scenes, build one (procedural or imported), write the table."""

from __future__ import annotations

import io
import re
import shutil
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pyarrow as pa
from ruamel.yaml import YAML
from ruamel.yaml.error import YAMLError

from anavi.config import (
    SPLITS,
    ImportSpec,
    ScenesParams,
    block_dict,
    load_params,
)
from anavi.io import atomic_write_bytes, write_table
from anavi.quantise import LENGTH_RESOLUTION_M
from anavi.scenes.importer import import_mesh, load_mapping
from anavi.schemas import SCENES
from anavi.semantics.categories import category_id
from anavi.semantics.materials import MATERIAL_NAMES
from anavi.stages.common import (
    SCENE_ID_RE,
    contact_sheet_png,
    log,
    stable_seed,
)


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
    """Generate or import one scene and write its mesh, layout and floor-plan picture into ``out_dir``.

    Returns the scene's row of the ``scenes`` table.
    """
    from anavi.scenes.floor_plan_preview import floor_plan_png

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
    mesh = mesh.quantised(LENGTH_RESOLUTION_M)  # the same bytes on every CPU (anavi/quantise.py)
    mesh.validate(spec.scene_id)
    mesh_rel = f"meshes/{spec.scene_id}.ply"
    layout_rel = f"layouts/{spec.scene_id}.json"
    sha = mesh.save(out_dir / mesh_rel)
    layout.save(out_dir / layout_rel)

    png = floor_plan_png(mesh, layout, title=f"{spec.scene_id} ({spec.split}, {spec.kind})")
    atomic_write_bytes(out_dir / "floor_plans" / f"{spec.scene_id}.png", png)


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
        "materials": ",".join([*(MATERIAL_NAMES[i] for i in np.unique(mesh.material_id[mesh.surface_id < 0])),
                               *(f"{s.name}={s.describe()}" for s in mesh.surfaces)]),
    }


def finish_scenes(rows: list[dict], cfg: ScenesParams, out_dir: str | Path) -> Path:
    """Write ``scenes.parquet`` (rows sorted by scene_id) and a contact sheet of all floor plans."""
    out_dir = Path(out_dir)
    rows = sorted(rows, key=lambda r: r["scene_id"])
    table = pa.Table.from_pylist(rows, schema=SCENES)
    path = write_table(table, out_dir / "scenes.parquet", SCENES, params=block_dict(cfg))
    contact_sheet_png(sorted(out_dir.glob("floor_plans/*.png")), out_dir / "floor_plans.png")
    return path


def _copy_mapping(mapping_path: Path, dest: Path) -> None:
    """Copy a mapping file to ``dest/mapping.yaml`` (comments kept) with its label file beside it."""
    yaml = YAML()
    data = yaml.load(mapping_path.read_text())
    labels = data.get("labels") if isinstance(data, dict) else None
    if isinstance(labels, str) and labels not in ("mpcat40", "raw"):
        src = mapping_path.parent / labels
        shutil.copy2(src, dest / src.name)
        data["labels"] = src.name
        buf = io.StringIO()
        yaml.dump(data, buf)
        (dest / "mapping.yaml").write_text(buf.getvalue())
    else:
        shutil.copy2(mapping_path, dest / "mapping.yaml")


def import_meshes(specs: list[ImportSpec], params_path: str | Path = "params.yaml",
                  copy_to: str | Path = "data/imports", register: bool = True,
                  root: str | Path = ".") -> list[ImportSpec]:
    """Check real meshes, copy them under ``copy_to`` and list them in ``params.yaml``.

    Every mesh is imported first (all-or-nothing: one bad file changes nothing) and its groups are
    printed with their category and material.  Then each file, its same-stem siblings (an OBJ's
    ``.mtl``, a stage config), its mapping and the mapping's label file (``labels:``, rewritten to the
    copy's name) are copied to ``copy_to/<scene_id>/`` and ``scenes.imports`` in ``params_path`` gets
    one entry per mesh (replacing an entry of the same scene_id in place), so that the next ``dvc repro``
    builds them: the file's other lines, comments and layout are kept as they are (:func:`_with_imports`),
    so its diff is the entry's lines.  Returns the registered specs (paths relative to ``root``).
    """
    root = Path(root)
    checked = []
    for spec in specs:
        sid = import_scene_id(spec)
        mapping = load_mapping(spec.mapping)
        mesh, _layout, report = import_mesh(spec.path, spec, mapping, sid)
        print(f"{spec.path}: scene {sid}: {len(mesh.faces)} faces; " + "; ".join(
            f"{g.name} -> {g.category}" for g in report.groups))
        print(f"{spec.path}: faces per category: " + ", ".join(
            f"{c} {n}" for c, n in sorted(report.category_faces.items(), key=lambda kv: -kv[1])))
        for g in report.groups:
            print(f"{spec.path}: material of {g.name}: " + "; ".join(f"{c} {m}" for c, m in g.materials.items()))
        if report.unmapped_names:
            print(f"{spec.path}: unmapped names (category {report.default_category}): "
                  + ", ".join(report.unmapped_names))
        if report.face_properties and mapping.semantic is None:
            print(f"{spec.path}: per-face properties {', '.join(report.face_properties)} (a mapping's "
                  "face_property can import one as categories)")
        checked.append((spec, sid, mapping))
    if not register:
        return [s for s, _, _ in checked]

    registered = []
    for spec, sid, mapping in checked:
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
                _copy_mapping(mp, dest)
            mapping_rel = str((dest / "mapping.yaml").relative_to(root) if dest.is_relative_to(root)
                              else dest / "mapping.yaml")
        registered.append(spec.model_copy(update={
            "path": str(dest / src.name), "scene_id": sid, "mapping": mapping_rel}))

    params_path = Path(params_path)
    if params_path.exists() and not params_path.is_file():  # never os.replace a device (/dev/null) or a folder
        raise ValueError(f"{params_path}: not a regular file: cannot register imports in it (give --params FILE)")
    text = params_path.read_text() if params_path.exists() else ""
    entries = [{k: v for k, v in spec.model_dump().items() if v is not None and
                v != ImportSpec.model_fields[k].default or k in ("path", "scene_id", "split")}
               for spec in registered]
    tmp = params_path.with_name(f".{params_path.name}.tmp")
    tmp.write_text(_with_imports(text, entries))
    if params_path.exists():
        shutil.copymode(params_path, tmp)
    try:
        load_params(tmp)  # never write a params file that does not validate
    except Exception:
        tmp.unlink()
        raise
    tmp.replace(params_path)
    for spec in registered:
        print(f"registered {spec.scene_id} ({spec.split}) in {params_path}: run `dvc repro` to build it")
    return registered


def _replaces(old: object, entry: dict) -> bool:
    """Whether a new ``scenes.imports`` entry takes the place of ``old`` (same scene_id or same path)."""
    return isinstance(old, dict) and (old.get("scene_id") == entry["scene_id"] or old.get("path") == entry["path"])


def _place(imports: list, entries: list[dict]) -> None:
    """Put each entry into the list ``imports`` (in place): over the item it replaces (:func:`_replaces`), else
    at the end."""
    for entry in entries:
        k = next((k for k, old in enumerate(imports) if _replaces(old, entry)), None)
        if k is None:
            imports.append(entry)
        else:
            imports[k] = entry


def _with_imports(text: str, entries: list[dict]) -> str:
    """``params.yaml`` text with ``entries`` in ``scenes.imports``, every other line kept as it was.

    Each entry replaces the item of its scene_id or path in place or is added after the last item (a new
    ``imports:`` key ends the ``scenes`` block when it has none).  The edit is checked by parsing: where the
    file's layout is one the text edit does not know (a flow-style list, say), the file is rewritten by a
    ruamel.yaml round trip instead, which keeps the comments but may re-wrap lines.
    """
    safe = YAML(typ="safe", pure=True)
    data = safe.load(text) if text.strip() else {}
    data = data if isinstance(data, dict) else {}
    scenes = data.setdefault("scenes", None) or {}
    data["scenes"] = scenes
    imports = list(scenes.get("imports") or [])
    _place(imports, entries)
    scenes["imports"] = imports
    try:
        edited = _insert_imports(text, entries)
        if safe.load(edited) == data:
            return edited
    except (_LayoutError, YAMLError):
        pass
    yaml = YAML()  # round trip: comments kept, long lines may be re-wrapped
    yaml.preserve_quotes = True
    yaml.width = 4096
    rt = (yaml.load(text) if text.strip() else None) or {}
    rt_scenes = rt.setdefault("scenes", {})
    if rt_scenes is None:
        rt["scenes"] = rt_scenes = {}
    rt_imports = rt_scenes.setdefault("imports", [])
    if rt_imports is None:
        rt_scenes["imports"] = rt_imports = []
    _place(rt_imports, entries)
    buf = io.StringIO()
    yaml.dump(rt, buf)
    return buf.getvalue()


class _LayoutError(ValueError):
    """A ``scenes.imports`` written in a layout the text edit of :func:`_insert_imports` does not handle."""


def _entry_lines(entry: dict, dash: int) -> list[str]:
    """One ``scenes.imports`` item in block style, its ``-`` at column ``dash``, keys in ``entry``'s order."""
    dumper = YAML(typ="safe", pure=True)
    dumper.default_flow_style = False
    dumper.width = 4096
    body = []
    for key, value in entry.items():  # one key at a time: the safe dumper sorts a mapping's keys
        buf = io.StringIO()
        dumper.dump({key: value}, buf)
        body += buf.getvalue().splitlines()
    return [" " * dash + ("- " if i == 0 else "  ") + line + "\n" for i, line in enumerate(body)]


def _indent(line: str) -> int:
    return len(line) - len(line.lstrip(" "))


def _insert_imports(text: str, entries: list[dict]) -> str:
    """The text edit of :func:`_with_imports`: only the replaced items' lines and the new lines change."""
    lines = text.splitlines(keepends=True)
    if lines and not lines[-1].endswith("\n"):
        lines[-1] += "\n"
    start = next((i for i, line in enumerate(lines) if re.fullmatch(r"scenes\s*:\s*(#.*)?", line.rstrip("\n"))), None)
    if start is None:
        if any(re.match(r"scenes\s*:", line) for line in lines):
            raise _LayoutError("scenes: is not a block mapping")
        lines.append("scenes:\n")
        start = len(lines) - 1
    end = next((i for i in range(start + 1, len(lines)) if re.match(r"[^\s#]", lines[i])), len(lines))
    content = [i for i in range(start + 1, end) if lines[i].strip() and lines[i][0] == " "]
    keys = [i for i in content if not lines[i].lstrip().startswith("#")]
    child = _indent(lines[keys[0]]) if keys else 2
    key = next((i for i in keys if _indent(lines[i]) == child
                and re.match(r"imports\s*:", lines[i][child:])), None)
    if key is None:  # no imports yet: a new key after the block's last line
        at = content[-1] + 1 if content else start + 1
        new = [" " * child + "imports:\n"] + [line for e in entries for line in _entry_lines(e, child + 2)]
        return "".join(lines[:at] + new + lines[at:])
    value = lines[key][child:].split(":", 1)[1]
    flow = value.split("#", 1)[0].strip()
    if flow == "[]":  # an empty flow list becomes a block list
        lines[key] = lines[key].replace("[]", "  ", 1)
    elif flow not in ("", "null", "~"):
        raise _LayoutError(f"scenes.imports: {flow[:20]!r} is not a block list")
    elif flow:
        lines[key] = lines[key].replace(flow, " " * len(flow), 1)
    if "#" not in lines[key]:  # the comment keeps its column; nothing else trails the key
        lines[key] = lines[key].rstrip() + "\n"
    # the block list: lines indented deeper than the key, or dashes at its indent, up to its last content line
    seq_end = key + 1
    for i in range(key + 1, end):
        line = lines[i]
        if not line.strip() or line.lstrip().startswith("#"):
            continue
        if _indent(line) > child or (_indent(line) == child and line.lstrip().startswith("-")):
            seq_end = i + 1
        else:
            break
    dashes = [i for i in range(key + 1, seq_end) if lines[i].lstrip().startswith("-")]
    dash = min((_indent(lines[i]) for i in dashes), default=child + 2)  # the list's own items, not nested ones
    items = [i for i in dashes if _indent(lines[i]) == dash]
    spans = []
    for n, i in enumerate(items):  # an item: its dash line to the next one, less trailing comments and blanks
        stop = items[n + 1] if n + 1 < len(items) else seq_end
        while stop > i + 1 and (not lines[stop - 1].strip() or lines[stop - 1].lstrip().startswith("#")):
            stop -= 1
        spans.append([i, stop])
    safe = YAML(typ="safe", pure=True)
    old = (safe.load(text) or {}).get("scenes", {}).get("imports") or []
    if len(old) != len(spans):
        raise _LayoutError("scenes.imports: items not one per dash line")
    replaced: dict[int, list[str]] = {}
    appended: list[str] = []
    for entry in entries:
        k = next((k for k, o in enumerate(old) if _replaces(o, entry)), None)
        if k is None:
            old.append(entry)
            appended += _entry_lines(entry, dash)
        elif k < len(spans):
            replaced[k] = _entry_lines(entry, dash)
        else:  # an entry of this call replaced by a later one of the same scene_id
            old[k] = entry
            appended = [line for e in old[len(spans):] for line in _entry_lines(e, dash)]
    out = lines[:key + 1]
    pos = key + 1
    for k, (i, stop) in enumerate(spans):
        out += lines[pos:i] + (replaced[k] if k in replaced else lines[i:stop])
        pos = stop
    out += lines[pos:seq_end] + appended + lines[seq_end:]
    return "".join(out)
