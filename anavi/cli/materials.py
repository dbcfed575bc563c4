"""``anavi materials fit``: fit an imported scene's absorption to one measurement, write a mapping file.

Not a DVC stage: a tool that writes a mapping file (and a table) for the next import.  It re-imports
the scene from its ``scenes.imports`` entry (so it knows which group has which material), fits the
absorption per octave (:func:`anavi.acoustics.fit.fit_absorption`) with the engine of the ``rir``
params, and writes the scene's mapping with the fitted coefficients inline: ``names:`` / ``ids:``
entries for groups whose material the mapping or a name stated, ``categories:`` entries for the
rest.  Re-importing with that mapping simulates with the fitted coefficients.
"""

from __future__ import annotations

import csv
import io
import time
from pathlib import Path
from typing import Any

import numpy as np
from ruamel.yaml import YAML
from ruamel.yaml.comments import CommentedMap

from anavi.acoustics.backends import AcousticInputError, check_positions, make_backend
from anavi.acoustics.fit import fit_absorption, read_measurement
from anavi.acoustics.material_assignment import MaterialTable
from anavi.config import ImportSpec, RirParams
from anavi.io import atomic_write_bytes
from anavi.scenes.importer import import_mesh, load_mapping
from anavi.stages.common import log
from anavi.stages.scenes import import_scene_id

__all__ = ["find_import", "fit_scene_materials", "fit_table_csv", "fitted_mapping", "to_scene_frame"]


def find_import(imports: list[ImportSpec], scene_id: str) -> ImportSpec:
    """The ``scenes.imports`` entry of ``scene_id``; ``ValueError`` listing the imported scenes otherwise."""
    for spec in imports:
        if import_scene_id(spec) == scene_id:
            return spec
    known = ", ".join(import_scene_id(s) for s in imports) or "none"
    raise ValueError(f"scene {scene_id!r} is not in params scenes.imports (imported scenes: {known}); "
                     "import it first with `anavi scenes import`")


def to_scene_frame(point, report) -> np.ndarray:
    """A point of the mesh file's frame (file units) in the imported scene's frame (m):
    ``R @ (scale * p) + t`` with the import's rotation, scale and translation."""
    p = np.asarray(point, dtype=np.float64)
    return np.asarray(report.rotation) @ (report.scale * p) + np.asarray(report.translation)


def _rounded(values) -> list[float]:
    return [round(float(v), 4) for v in values]


def fitted_mapping(mapping_text: str | None, report, result, where: str) -> str:
    """The mapping file (YAML text) with the fit's coefficients inline.

    Parameters
    ----------
    mapping_text : the scene's mapping file as text (comments are kept), ``None`` for none
    report : the :class:`~anavi.scenes.import_report.ImportReport` of the import the fit used
    result : the :class:`~anavi.acoustics.fit.FitResult`
    where : names the scene in messages

    Returns
    -------
    str
        YAML: every rule of ``report.materials`` becomes (or updates) its entry with the fitted
        absorption and the material it had (``material:``), keeping an entry's own scattering,
        transmission and category.

    Raises
    ------
    ValueError
        Two groups share a mapping key but ended up with different materials (the key cannot hold both).
    """
    yaml = YAML()
    yaml.width = 4096  # one line per entry
    data = yaml.load(mapping_text) if mapping_text else None
    if data is None:
        data = CommentedMap()
    seen: dict[str, tuple[str, str]] = {}
    table = result.table
    for rule in report.materials:
        section, _, key = rule.key.partition(".")
        ident = (rule.category, rule.material)
        if seen.setdefault(rule.key, ident) != ident:
            raise ValueError(f"{where}: groups matching {rule.key} have different materials "
                             f"({seen[rule.key][1]}, {rule.material}): give them distinct mapping keys")
        absorption = _rounded(table.absorption[table.row(rule.acoustic_id)])
        if section not in data or data[section] is None:
            data[section] = CommentedMap()
        block = data[section]
        if hasattr(block, "fa"):
            block.fa.set_block_style()  # one entry per line
        if section == "ids":
            key = next((k for k in block if str(k) == key), int(key))
        old = block.get(key)
        entry = CommentedMap()
        if section != "categories":
            entry["category"] = rule.category
        entry["material"] = rule.material
        entry["absorption"] = absorption
        if isinstance(old, dict):
            for extra in ("scattering", "transmission"):
                if old.get(extra) is not None:
                    entry[extra] = old[extra]
        entry.fa.set_flow_style()
        block[key] = entry
    buf = io.StringIO()
    yaml.dump(data, buf)
    m = result.measurement
    lines = [(f"# fitted by `anavi materials fit` to {m.metric.upper()} of {m.source}: absorption x per-octave "
              "factors (alpha' = 1 - (1 - alpha)^k)"),
             "# band_hz  measured_s  before_s  after_s  factor"]
    lines += [(f"#  {r['band_hz']:6g}  {r['measured_s']:9.3f}  "
               + (f"{r['before_s']:8.3f}" if np.isfinite(r["before_s"]) else "    > IR")
               + f"  {r['after_s']:7.3f}  {r['factor']:.3f}") for r in result.rows()]
    return "\n".join(lines) + "\n" + buf.getvalue()


def fit_table_csv(result) -> bytes:
    """The measured-vs-simulated table (CSV): one row per band, before and after."""
    buf = io.StringIO()
    rows = result.rows()
    writer = csv.DictWriter(buf, fieldnames=list(rows[0]), lineterminator="\n")
    writer.writeheader()
    for r in rows:
        writer.writerow({k: (f"{v:.4f}" if isinstance(v, float) else v) for k, v in r.items()})
    return buf.getvalue().encode()


def _position(text: str, option: str) -> np.ndarray:
    try:
        vals = [float(t) for t in str(text).split(",")]
    except ValueError:
        vals = []
    if len(vals) != 3 or not all(np.isfinite(vals)):
        raise ValueError(f"{option} must be x,y,z (numbers, m), got {text!r}")
    return np.asarray(vals)


def fit_scene_materials(scene_id: str, source: str, receiver: str, measured: str | Path, out: str | Path,
                        imports: list[ImportSpec], rir: RirParams, *, metric: str | None = None,
                        table_out: str | Path | None = None, calls: int = 4, rays: int | None = None,
                        max_iter: int = 4, tolerance: float = 0.03, frame: str = "scene",
                        root: str | Path = ".") -> dict[str, Any]:
    """Fit scene ``scene_id``'s absorption to a measurement and write the fitted mapping and table.

    Parameters
    ----------
    scene_id : a scene of ``imports`` (params ``scenes.imports``)
    source, receiver : ``"x,y,z"`` positions of the measurement, m (``frame`` ``file``: in the mesh
        file's units and axes)
    measured : a YAML/CSV of octave T30/T20 values or a measured RIR (WAV), see
        :func:`anavi.acoustics.fit.read_measurement`
    out : the mapping file to write (may be the scene's own mapping: it is read first)
    imports, rir : the params blocks
    metric : ``t30`` or ``t20`` (a WAV's; a table's must agree)
    table_out : the CSV table (default: ``out`` with suffix ``.fit.csv``)
    calls : engine calls per check; rays : the engine's ray count (default: ``rir``'s)
    max_iter, tolerance : see :func:`~anavi.acoustics.fit.fit_absorption`
    frame : ``scene`` (the imported scene's frame: m, floor at z = 0) or ``file``
    root : the repository root the params' paths are relative to

    Returns
    -------
    dict
        ``out``, ``table``, ``rows`` (:meth:`FitResult.rows`), ``converged``, ``unreachable``, ``seconds``.

    Raises
    ------
    ValueError
        One line naming the option, file or entry (nothing is written): an unknown scene, bad
        positions (not x,y,z, outside the mesh, inside a solid, outside a closed room), an unusable
        measurement, a bad mapping.
    """
    t0 = time.perf_counter()
    if frame not in ("scene", "file"):
        raise ValueError(f"--frame must be scene or file, got {frame!r}")
    if calls < 2:
        raise ValueError(f"--calls must be at least 2 (their spread gives the standard errors), got {calls}")
    root = Path(root)
    spec = find_import(imports, scene_id)
    src, rcv = _position(source, "--source"), _position(receiver, "--receiver")
    measurement = read_measurement(measured, metric)
    mapping_path = root / spec.mapping if spec.mapping else None
    mapping = load_mapping(mapping_path)
    mesh, _layout, report = import_mesh(root / spec.path, spec, mapping, scene_id)
    if frame == "file":
        src, rcv = to_scene_frame(src, report), to_scene_frame(rcv, report)
    try:
        check_positions(mesh, src, [rcv])
    except AcousticInputError as err:
        raise ValueError(str(err).replace("source_xyz", "--source").replace("listeners_xyz[0]", "--receiver")) \
            from None
    if rays is not None:
        if rays < 1:
            raise ValueError(f"--rays must be positive, got {rays}")
        rir = rir.model_copy(update={"rlr": rir.rlr.model_copy(update={"indirect_ray_count": rays}),
                                     "pyroomacoustics": rir.pyroomacoustics.model_copy(update={"n_rays": rays})})
    backend = make_backend(rir)
    table = MaterialTable.for_mesh(mesh)
    log.info("materials fit: %s, %d faces, %d materials, %s from %s", scene_id, len(mesh.faces),
             len(table.material_ids), measurement.metric.upper(), measurement.source)
    result = fit_absorption(mesh, table, backend, src, rcv, measurement, calls=calls, max_iter=max_iter,
                            tolerance=tolerance, progress=lambda msg: log.info("materials fit: %s", msg))
    out = Path(out)
    table_out = Path(table_out) if table_out else out.with_suffix(".fit.csv")
    text = fitted_mapping(mapping_path.read_text() if mapping_path else None, report, result, scene_id)
    csv_bytes = fit_table_csv(result)
    atomic_write_bytes(table_out, csv_bytes)
    atomic_write_bytes(out, text.encode())
    return {"out": str(out), "table": str(table_out), "rows": result.rows(), "converged": result.converged,
            "unreachable": list(result.unreachable), "volume_m3": result.geometry.volume_m3,
            "area_m2": result.geometry.area_m2, "checks": len(result.history),
            "seconds": time.perf_counter() - t0}
