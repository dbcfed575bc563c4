"""The ``report`` stage: pipeline outputs -> ``data/report/{report.md, report.html, figures/*.png}``.

:func:`read_report_inputs` reads what the stages wrote (``data/evaluate`` is required; ``data/train``,
``data/recordings`` and ``data/plan`` are optional and their sections say "not run" when absent);
:func:`write_report` renders and writes.  The report names the params and the code version that produced it.
"""

from __future__ import annotations

import csv
import hashlib
import importlib
import json
import logging
import math
from pathlib import Path
from typing import Any

from anavi import __version__
from anavi.config import Params, ReportParams, block_dict
from anavi.environment import lock_digest
from anavi.evaluation.metrics import EVALUATION_FILE
from anavi.evaluation.plots import training_curves_png
from anavi.io import atomic_write_bytes, read_table, read_table_name
from anavi.report.blocks import Figure, Heading
from anavi.report.build import build_report
from anavi.report.inputs import ReportInputs
from anavi.report.render import render_html, render_markdown
from anavi.schemas import TABLES

log = logging.getLogger("anavi")

EVALUATE_FIGURES = ("eps_accuracy", "distance_vs_db", "ablations", "label_histogram", "listener", "action_spectra",
                    "listener_maps")
PLAN_EXAMPLES = 4  # example path pictures of data/plan shown in the report


#: The source files whose digest names the code in the report (the package's own files, no caches).
SOURCE_SUFFIXES = (".py", ".json", ".yaml", ".csv")


def source_digest(packages: tuple[str, ...] = ("anavi", "flows")) -> str:
    """SHA-256 (16 hex chars) of the source files of ``packages`` (paths relative to each package and contents).

    A function of the code alone: the same in every clone and at every commit with the same code, unlike a
    git commit id, which changes with each commit of ``dvc.lock`` itself.
    """
    h = hashlib.sha256()
    for name in packages:
        root = Path(importlib.import_module(name).__file__).parent
        for f in sorted(p for p in root.rglob("*") if p.suffix in SOURCE_SUFFIXES and "__pycache__" not in p.parts):
            h.update(f"{name}/{f.relative_to(root).as_posix()}\0".encode())
            h.update(hashlib.sha256(f.read_bytes()).digest())
    return h.hexdigest()[:16]


def code_version() -> dict[str, Any]:
    """``{"anavi", "source_sha256", "lock_sha256"}``: the package version, :func:`source_digest` and the
    digest of the project's ``requirements.lock`` (:func:`anavi.environment.lock_digest`; ``None`` without one)."""
    return {"anavi": __version__, "source_sha256": source_digest(), "lock_sha256": lock_digest()}


def _json(path: Path) -> Any:
    try:
        return json.loads(path.read_text())
    except OSError as err:
        raise FileNotFoundError(f"{path}: cannot read ({err.strerror})") from None
    except ValueError as err:
        raise ValueError(f"{path}: not valid JSON ({err})") from None


def _clean(v: Any) -> Any:
    if isinstance(v, float) and not math.isfinite(v):
        return None
    return v


def _rows(table) -> list[dict[str, Any]]:
    return [{k: _clean(v) for k, v in r.items()} for r in table.to_pylist()]


def _recordings(recordings_dir: Path) -> dict[str, list[dict[str, Any]]] | None:
    """Rows of every anavi table (by its ``anavi.table`` metadata) directly in ``recordings_dir``;
    None when ``recordings.parquet`` is absent (the stage has not run)."""
    if not (recordings_dir / "recordings.parquet").is_file():
        return None
    out: dict[str, list[dict[str, Any]]] = {}
    for f in sorted(recordings_dir.glob("*.parquet")):
        name = read_table_name(f)  # a corrupt file: SchemaError naming it
        if name in ("recordings", "recordings_comparison", "action_profiles"):
            out[name] = _rows(read_table(f, TABLES[name]))
    return out


def _reference_table() -> list[dict[str, Any]] | None:
    try:
        from anavi.recordings.reference import reproduce_apartment_table
    except ImportError:
        return None
    df = reproduce_apartment_table()
    return [{k: _clean(v) for k, v in r.items()} for r in df.to_dict("records")]


def _training_curves(train_dir: Path, runs: list[str]) -> bytes | None:
    curves = {}
    for run in runs:
        f = train_dir / run / "metrics.csv"
        if not f.is_file():
            continue
        with f.open() as fh:
            rows = [r for r in csv.DictReader(fh) if r.get("val_mae_db") not in (None, "", "nan")]
        curves[run] = ([int(r["epoch"]) for r in rows], [float(r["val_mae_db"]) for r in rows])
    return training_curves_png(curves)


def read_report_inputs(params: Params, evaluate_dir: str | Path, train_dir: str | Path | None = None,
                       recordings_dir: str | Path | None = None, plan_dir: str | Path | None = None,
                       labels_dir: str | Path | None = None, pretrain_dir: str | Path | None = None,
                       ablations_dir: str | Path | None = None):
    """Everything the report shows, read from the stage folders.

    Raises
    ------
    FileNotFoundError
        ``evaluate_dir/evaluation.json`` is missing (run the evaluate stage).
    """
    ev = Path(evaluate_dir)
    metrics_path = ev / EVALUATION_FILE
    if not metrics_path.is_file():
        raise FileNotFoundError(f"{metrics_path}: no metrics (run the evaluate stage)")
    metrics = _json(metrics_path)
    figures = {n: (ev / "plots" / f"{n}.png").read_bytes() for n in EVALUATE_FIGURES
               if (ev / "plots" / f"{n}.png").is_file()}
    inp = ReportInputs(metrics=metrics, figures=figures, maps=metrics.get("maps"),
                       params={name: block_dict(getattr(params, name)) for name in type(params).model_fields},
                       code=code_version())
    if (ev / "summary.json").is_file():
        inp.specs = _json(ev / "summary.json").get("specs") or {}
    if inp.maps:
        inp.map_figures = {p.name: p.read_bytes() for p in sorted((ev / "maps").glob("*.png"))}
    if train_dir is not None:
        td = Path(train_dir)
        runs = [r for r in metrics["models"] if (td / r / "summary.json").is_file()]
        inp.train = {r: _json(td / r / "summary.json") for r in runs}
        inp.training_curves = _training_curves(td, [r for r in metrics["models"] if (td / r / "metrics.csv").is_file()])
    if recordings_dir is not None:
        rec = _recordings(Path(recordings_dir))
        if rec is not None:
            inp.recordings = rec.get("recordings", [])
            inp.recordings_comparison = rec.get("recordings_comparison")
            inp.action_profiles = rec.get("action_profiles")
            inp.reference_table = _reference_table()
    if labels_dir is not None and (Path(labels_dir) / "summary.json").is_file():
        inp.labels = _json(Path(labels_dir) / "summary.json")
    if ablations_dir is not None and (Path(ablations_dir) / EVALUATION_FILE).is_file():
        inp.ablations = _json(Path(ablations_dir) / EVALUATION_FILE)  # make ablations (not a DVC dep: optional)
    if pretrain_dir is not None and (Path(pretrain_dir) / "summary.json").is_file():
        inp.pretrain = _json(Path(pretrain_dir) / "summary.json")
        pic = Path(pretrain_dir) / "predictions.png"
        inp.pretrain_picture = pic.read_bytes() if pic.is_file() else None
    if plan_dir is not None and (Path(plan_dir) / "summary.json").is_file():
        inp.plan = _json(Path(plan_dir) / "summary.json")
        pd_ = Path(plan_dir)
        pictures = [p.name for p in sorted(pd_.glob("*.png"))]
        pictures += [str(p) for p in (inp.plan.get("pictures") or [])[:PLAN_EXAMPLES]
                     if isinstance(p, str) and (pd_ / p).is_file()]
        inp.plan_figures = {p: (pd_ / p).read_bytes() for p in dict.fromkeys(pictures)}
    return inp


def write_report(inp, cfg: ReportParams, out_dir: str | Path) -> dict[str, Any]:
    """Render ``inp`` into ``out_dir``: ``report.md``, ``figures/*.png`` (the figures it links) and ``report.html``.

    Returns
    -------
    ``{"report_md", "report_html", "figures", "sections"}`` (paths relative to ``out_dir``).
    """
    out = Path(out_dir)
    blocks = build_report(inp, cfg.title)
    figures = [b for b in blocks if isinstance(b, Figure)]
    for f in figures:
        atomic_write_bytes(out / "figures" / f.name, f.png)
    atomic_write_bytes(out / "report.md", render_markdown(blocks, "figures").encode())
    atomic_write_bytes(out / "report.html", render_html(blocks, cfg.title, inp.code.get("anavi", "")).encode())
    sections = [b.text for b in blocks if isinstance(b, Heading) and b.level == 2]
    log.info("report: %d sections, %d figures -> %s", len(sections), len(figures), out / "report.html")
    return {"report_md": "report.md", "report_html": "report.html",
            "figures": [f"figures/{f.name}" for f in figures], "sections": sections}
