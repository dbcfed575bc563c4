"""The report: a document of headings, paragraphs, tables and figures built from pipeline outputs only,
rendered as markdown (``report.md``, figures as files beside it) and as one self-contained HTML page
(``report.html``: inline CSS, figures base64-embedded).

:func:`build_report` is pure: a :class:`ReportInputs` (what the stages wrote, already read) in, a list of
blocks out.  Every number comes from ``inputs`` and is formatted by :func:`anavi.evaluation.metrics.fmt`,
so the report's numbers equal ``evaluation.json`` (and the compact ``metrics.json``) rounded.  A section whose
stage has not run says "not run".  Nothing in it depends on when or where it was made (no dates, timings or
hosts), so the same outputs give the same bytes.
"""

from __future__ import annotations

import base64
import html
import math
import re
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import yaml

from anavi.evaluation.metrics import EPS_DB_KEYS, PAPER_MODES_DB, eps_key, fmt, label_noise_ceiling
from anavi.report.blocks import Block, Bullets, Code, Figure, Heading, Para, Table, table

__all__ = ["Bullets", "Code", "Figure", "Heading", "Para", "ReportInputs", "Table", "build_report",
           "render_html", "render_markdown"]

NOT_RUN = "not run"


# ------------------------------------------------------------------------------------------- inputs
@dataclass
class ReportInputs:
    """What the report is made of (every field read from a stage's outputs by ``anavi.stages.report``).

    Attributes
    ----------
    metrics : ``data/evaluate/evaluation.json`` (every metric; ``metrics.json`` is its compact part)
    figures : evaluate figures, name (``eps_accuracy``, ``distance_vs_db``, ``ablations``,
        ``label_histogram``, ...) -> PNG bytes
    train : run name -> ``data/train/<run>/summary.json``
    training_curves : PNG of the validation curves (or None)
    maps : the ``maps`` entry of ``evaluation.json`` (or None: not run)
    map_figures : file name -> PNG bytes of ``data/evaluate/maps/*.png``
    recordings : rows of ``data/recordings/recordings.parquet`` (None: not run)
    recordings_comparison : rows of the measured-vs-predicted table (None: absent)
    action_profiles : rows of the action-profiles table (None: absent)
    reference_table : rows of the paper's apartment table recomputed (None: unavailable)
    plan : ``data/plan/summary.json`` (None: not run)
    plan_figures : file name -> PNG bytes of ``data/plan/*.png``
    labels : ``data/labels/summary.json`` (fidelity per split, calibration, measured noise; None: absent)
    pretrain : ``data/pretrain/summary.json`` (None: absent); pretrain_picture: its ``predictions.png``
    specs : run name -> the model's spec as the evaluate stage read it from the checkpoint
        (``data/evaluate/summary.json``; the train summary's ``spec`` wins where both exist)
    params : block name -> the block as plain data (what produced the outputs)
    code : ``{"anavi", "source_sha256"}``: the version and a digest of the package's source files
    """

    metrics: dict[str, Any]
    figures: dict[str, bytes] = field(default_factory=dict)
    train: dict[str, dict[str, Any]] = field(default_factory=dict)
    training_curves: bytes | None = None
    maps: dict[str, Any] | None = None
    map_figures: dict[str, bytes] = field(default_factory=dict)
    recordings: list[dict[str, Any]] | None = None
    recordings_comparison: list[dict[str, Any]] | None = None
    action_profiles: list[dict[str, Any]] | None = None
    reference_table: list[dict[str, Any]] | None = None
    plan: dict[str, Any] | None = None
    plan_figures: dict[str, bytes] = field(default_factory=dict)
    labels: dict[str, Any] | None = None
    pretrain: dict[str, Any] | None = None
    pretrain_picture: bytes | None = None
    specs: dict[str, dict[str, Any]] = field(default_factory=dict)
    params: dict[str, Any] = field(default_factory=dict)
    code: dict[str, Any] = field(default_factory=dict)

    def spec(self, run: str) -> dict[str, Any] | None:
        """The spec of ``run``: its train summary's, else the evaluate stage's; None when neither has it."""
        return (self.train.get(run) or {}).get("spec") or self.specs.get(run)


# ------------------------------------------------------------------------------------------ content
MODEL_TABLE = ("model", "network", "n", "mae_db", "rmse_db", "bias_db", "r2", "acc_1db", "acc_3db", "acc_5db")
MODEL_HEADERS = ("model", "network", "N", "MAE (dB)", "RMSE (dB)", "bias (dB)", "R²", "acc ≤1 dB", "acc ≤3 dB",
                 "acc ≤5 dB")


def _pct(x: float | None) -> str:
    return "n/a" if x is None else f"{100 * x:.1f} %"


def _baseline_runs(metrics: Mapping[str, Any]) -> list[str]:
    return [b for b in metrics.get("baselines", []) if b in metrics["models"]]


def _strongest_baseline(metrics: Mapping[str, Any]) -> str | None:
    runs = _baseline_runs(metrics)
    return min(runs, key=lambda r: metrics["models"][r]["mae_db"]) if runs else None


def verdict_sentence(run: str, base: str, c: Mapping[str, Any]) -> str:
    """One plain sentence: how model ``run`` compares with baseline ``base`` (``vs_baselines`` entry ``c``)."""
    gain, (lo, hi) = c["mae_gain_db"], c["mae_gain_ci95_db"]
    how = {"better": "beats", "worse": "is worse than", "no_clear_difference": "is not clearly different from"}
    if c["verdict"] == "better":
        size = f" by {fmt(gain, '_db')} dB of MAE"
    elif c["verdict"] == "worse":
        size = f" by {fmt(-gain, '_db')} dB of MAE"
    else:
        size = f" (MAE gain {fmt(gain, '_db')} dB)"
    return (f"`{run}` {how[c['verdict']]} `{base}`{size}: 95 % interval of the MAE gain {fmt(lo, '_db')} to "
            f"{fmt(hi, '_db')} dB, lower MAE on {c['scenes_better']} of {c['n_scenes']} test scenes, accuracy "
            f"within 1 / 3 / 5 dB {_signed_pts(c['acc_1db_gain'])} / {_signed_pts(c['acc_3db_gain'])} / "
            f"{_signed_pts(c['acc_5db_gain'])} points.")


def _are(items: Sequence[Any]) -> str:
    return "is" if len(items) == 1 else "are"


def _signed_pts(x: float | None) -> str:
    return "n/a" if x is None else f"{100 * x:+.1f}"


def _summary_section(inp: ReportInputs) -> list[Block]:
    m = inp.metrics
    models = m["models"]
    out: list[Block] = [Heading(2, "Summary")]
    scenes = ", ".join(f"`{s}`" for s in m["scenes"])
    out.append(Para(f"{len(models)} models evaluated on **{m['n_samples']} held-out samples** of the "
                    f"`{m.get('split', 'test')}` split ({m['n_scenes']} scenes never seen in training: {scenes})."))
    best = min(models, key=lambda r: math.inf if models[r]["mae_db"] is None else models[r]["mae_db"])
    out.append(Para(f"Lowest MAE: `{best}` with {fmt(models[best]['mae_db'], '_db')} dB; accuracy within 1 dB "
                    f"{fmt(models[best]['acc_1db'])}, within 5 dB {fmt(models[best]['acc_5db'])}."))
    out += _reading_notes(inp)
    strongest = _strongest_baseline(m)
    if strongest is None:
        out.append(Para("Distance baselines (heuristic, dislinreg): not run, so no model is compared with them."))
        return out
    others = [r for r in models if r not in _baseline_runs(m)]
    verdicts = {r: models[r]["vs_baselines"][strongest]["verdict"] for r in others}
    better = [r for r in others if verdicts[r] == "better"]
    worse = [r for r in others if verdicts[r] == "worse"]
    tie = [r for r in others if verdicts[r] == "no_clear_difference"]

    def names(rs: list[str]) -> str:
        return ", ".join(f"`{r}`" for r in rs) or "none"

    out.append(Para(
        f"**Against the distance baselines.** The stronger distance baseline here is `{strongest}` (MAE "
        f"{fmt(models[strongest]['mae_db'], '_db')} dB). Of the {len(others)} other models, **{len(better)} beat it** "
        f"(95 % interval of the MAE gain above zero): {names(better)}; {len(tie)} {_are(tie)} not clearly "
        f"different: {names(tie)}; {len(worse)} {_are(worse)} worse: {names(worse)}."))
    out.append(Bullets(tuple(verdict_sentence(r, strongest, models[r]["vs_baselines"][strongest]) for r in others)))
    for b in _baseline_runs(m):
        if b == strongest:
            continue
        cmp = {r: models[r]["vs_baselines"][b] for r in others if b in models[r]["vs_baselines"]}
        won = [r for r, c in cmp.items() if c["verdict"] == "better"]
        gains = [cmp[r]["mae_gain_db"] for r in won]
        rng = f" by {fmt(min(gains), '_db')} to {fmt(max(gains), '_db')} dB of MAE" if gains else ""
        out.append(Para(f"Against the weaker baseline `{b}` (MAE {fmt(models[b]['mae_db'], '_db')} dB), "
                        f"{len(won)} of {len(cmp)} models are better{rng}; the section "
                        "'Against the distance baselines' gives every pair."))
    return out


def _reading_notes(inp: ReportInputs) -> list[Block]:
    """What a reader could misread in the numbers below, in plain sentences: each image model's encoder
    (weights, frozen or not), each distance baseline's bias and its cause, and the split difference."""
    from anavi.report import science

    specs = {r: inp.spec(r) for r in inp.metrics["models"]}
    notes = [science.encoders_paragraph(inp.metrics, specs), *science.bias_sentences(inp.metrics),
             science.split_sentence(inp.metrics)]
    notes = [n for n in notes if n]
    return [Heading(3, "How to read these numbers"), Bullets(tuple(notes))] if notes else []


def _noise_sentence(m: Mapping[str, Any]) -> tuple[str, dict[str, float]]:
    noise = m["label_noise"]
    if not noise.get("measured"):
        text = "**Label noise.** Not measured in this run (`rir.checks.noise_pairs` is 0): no ceiling is shown."
        return text, {k: float("nan") for k in EPS_DB_KEYS}
    sd = noise["sd_db"]
    lo, hi = noise["label_sd_ci_db"]
    acc = {}
    for k, e in EPS_DB_KEYS.items():
        key = eps_key(e)
        acc[k] = noise["perfect"][key] if key in noise["perfect"] else float(label_noise_ceiling([e], sd)["perfect"][0])
    res1 = noise["resimulation"].get(eps_key(1 / 128))
    text = (f"**Label noise (measured).** {noise['n_pairs']} test pairs were simulated with "
            f"{fmt(noise['n_calls_per_pair'], '_db')} engine calls each at the test fidelity "
            f"(`{noise['fidelity']}`): one call's label spreads by sd {fmt(noise['call_sd_db'], '_db')} dB, so these "
            f"labels (the mean of {noise['calls']} calls) carry a random error of sd {fmt(sd, '_db')} dB "
            f"(95 % interval {fmt(lo, '_db')}-{fmt(hi, '_db')} dB). A predictor that knew the noise-free label "
            f"exactly would still score only P(|N(0, {fmt(sd, '_db')})| ≤ ε): **{fmt(acc['acc_1db'])} within 1 dB**, "
            f"{fmt(acc['acc_3db'])} within 3 dB, {fmt(acc['acc_5db'])} within 5 dB (the dashed curve in the figures)"
            + (f"; two simulations of the same pair agree within 1 dB in {fmt(res1)} of cases "
               f"(sd √2 × {fmt(sd, '_db')} dB)." if res1 is not None else "."))
    return text, acc


def _models_section(inp: ReportInputs) -> list[Block]:
    m = inp.metrics
    rows = [{"model": r, **e} for r, e in m["models"].items()]
    text, ceiling = _noise_sentence(m)
    out: list[Block] = [
        Heading(2, "Models on the held-out test scenes"),
        table(rows, MODEL_TABLE, MODEL_HEADERS, caption="models"),
        Para("MAE, RMSE and bias (prediction − label) in dB; R² = 1 − SS_res / SS_tot; acc ≤ x dB is the "
             "ε-accuracy |y − ŷ| ≤ x/128 (inclusive)."),
        Para(text),
        table([{"model": "label-noise ceiling (perfect predictor)", **ceiling}], ("model", *EPS_DB_KEYS),
              ("", "acc ≤1 dB", "acc ≤3 dB", "acc ≤5 dB"), caption="label_noise"),
    ]
    if "eps_accuracy" in inp.figures:
        out.append(Figure("eps_accuracy.png", "ε-accuracy of every model over the paper's ε grid plus 1, 3 and 5 dB "
                          "(log scale in dB); dashed: the label-noise ceiling.", inp.figures["eps_accuracy"]))
    grid_rows = [{"model": r, **e["eps_accuracy"]} for r, e in m["models"].items()]
    heads = ["model"] + [f"{e * 128:.3g} dB" for e in m["eps_grid"]]
    out.append(Heading(3, "ε-accuracy over the whole grid"))
    out.append(Para("Columns are ε in dB (the paper's normalised ε × 128): "
                    + ", ".join(f"{e:g}" for e in m["eps_grid"]) + " in normalised units."))
    out.append(table(grid_rows, ["model", *m["eps_keys"]], heads, caption="eps_accuracy"))
    if "distance_vs_db" in inp.figures:
        out.append(Figure("distance_vs_db.png", "Distance vs max dB: simulated labels (blue) and each model's "
                          "predictions (red), the paper's main figure.", inp.figures["distance_vs_db"]))
    return out


BASE_COLUMNS = ("model", "baseline", "mae_gain_db", "ci95_low_db", "ci95_high_db", "acc_1db_gain", "acc_3db_gain",
                "acc_5db_gain", "scenes", "verdict")
BASE_HEADERS = ("model", "baseline", "MAE gain (dB)", "95 % low", "95 % high", "Δacc ≤1 dB", "Δacc ≤3 dB",
                "Δacc ≤5 dB", "scenes better", "verdict")


def _baselines_section(inp: ReportInputs) -> list[Block]:
    m = inp.metrics
    out: list[Block] = [Heading(2, "Against the distance baselines")]
    if not _baseline_runs(m):
        return out + [Para(f"Distance baselines: {NOT_RUN}.")]
    rows = []
    for r, e in m["models"].items():
        for b, c in e["vs_baselines"].items():
            lo, hi = c["mae_gain_ci95_db"]
            rows.append({"model": r, "baseline": b, "mae_gain_db": c["mae_gain_db"], "ci95_low_db": lo,
                         "ci95_high_db": hi, "acc_1db_gain": c["acc_1db_gain"], "acc_3db_gain": c["acc_3db_gain"],
                         "acc_5db_gain": c["acc_5db_gain"], "scenes": f"{c['scenes_better']} / {c['n_scenes']}",
                         "verdict": c["verdict"].replace("_", " ")})
    out.append(Para(f"MAE gain = MAE(baseline) − MAE(model): positive means the model is better. The 95 % interval "
                    f"is a paired bootstrap over the {m['n_scenes']} test scenes (all samples of a drawn scene "
                    "together: samples of one scene are correlated); with few test scenes it is coarse. \"no clear "
                    "difference\" (not significant) when it holds 0. Δacc: accuracy(model) − accuracy(baseline)."))
    out.append(table(rows, BASE_COLUMNS, BASE_HEADERS, caption="vs_baselines"))
    return out


def _pivot(m: Mapping[str, Any], name: str, key: str = "mae_db") -> Table:
    groups = list(next(iter(m["models"].values()))[name])
    n = next(iter(m["models"].values()))[name]
    heads = ("model", *[f"{g} (N={n[g]['n']})" for g in groups])
    rows = tuple((r, *[fmt(e[name][g][key], key) for g in groups]) for r, e in m["models"].items())
    return Table(heads, rows, (False, *[True] * len(groups)), caption=name)


def _breakdown_section(inp: ReportInputs) -> list[Block]:
    m = inp.metrics
    out: list[Block] = [Heading(2, "Where the errors are"),
                        Para("MAE (dB) per group of test samples; N is the group's size.")]
    titles = {"by_distance": "By distance (m)", "by_line_of_sight": "Line of sight vs not",
              "by_same_room": "Same room vs not", "by_scene": "Per test scene"}
    for name, title in titles.items():
        out += [Heading(3, title), _pivot(m, name)]
    out.append(Heading(3, "Accuracy within 3 dB, line of sight vs not"))
    out.append(_pivot(m, "by_line_of_sight", "acc_3db"))
    return out


def _ablations_section(inp: ReportInputs) -> list[Block]:
    from anavi.evaluation.plots import ablation_groups

    m = inp.metrics
    groups = ablation_groups({r: e["network"] for r, e in m["models"].items()})
    out: list[Block] = [Heading(2, "Ablations")]
    if not groups:
        return out + [Para(f"Ablations: {NOT_RUN} (fewer than two models of any ablation group were evaluated).")]
    for title, runs in groups.items():
        rows = [{"model": r, **m["models"][r]} for r in runs]
        out += [Heading(3, title), table(rows, MODEL_TABLE, MODEL_HEADERS, caption=f"ablation: {title}")]
    if "ablations" in inp.figures:
        out.append(Figure("ablations.png", "ε-accuracy of the ablations: bins 16/64/128 vs regression, ego view vs "
                          "panorama, RGB vs depth vs RGB-D.", inp.figures["ablations"]))
    return out


LABEL_COLUMNS = ("series", "n", "mean_db", "sd_db", "p05_db", "p50_db", "p95_db", "min_db", "max_db", "modes",
                 "frac_ge_96db")
LABEL_HEADERS = ("labels", "N", "mean (dB)", "sd (dB)", "5 % (dB)", "median (dB)", "95 % (dB)", "min (dB)",
                 "max (dB)", "modes (dB)", "≥ 96 dB")


def _labels_section(inp: ReportInputs) -> list[Block]:
    labels = inp.metrics.get("labels") or {}
    out: list[Block] = [Heading(2, "Simulated labels vs the paper")]
    if not labels:
        return out + [Para(f"Label distribution: {NOT_RUN}.")]
    rows = []
    for s, d in labels.items():
        modes = " and ".join(fmt(x, "_db") for x in (d["mode1_db"], d["mode2_db"]) if x is not None) or "n/a"
        rows.append({"series": f"simulated, {s}", **d, "modes": modes})
    rows.append({"series": "paper (Matterport3D, 7,500 test samples)", "n": None, "mean_db": None, "sd_db": None,
                 "p05_db": None, "p50_db": None, "p95_db": None, "min_db": None, "max_db": None,
                 "modes": " and ".join(f"{x:g}" for x in PAPER_MODES_DB), "frac_ge_96db": None})
    out.append(table(rows, LABEL_COLUMNS, LABEL_HEADERS, caption="labels"))
    a = labels.get("all", next(iter(labels.values())))
    n_modes = sum(x is not None for x in (a["mode1_db"], a["mode2_db"]))
    out.append(Para(f"The paper's label histogram is bimodal, with modes near {PAPER_MODES_DB[0]:g} and "
                    f"{PAPER_MODES_DB[1]:g} dB (only the modes are published; n/a: not reported). The simulated labels "
                    f"here have {n_modes} mode(s) and {_pct(a['frac_ge_96db'])} of them reach 96 dB, the paper's "
                    f"loudness mark."))
    if "label_histogram" in inp.figures:
        out.append(Figure("label_histogram.png", "Simulated label distribution per split; dashed: the paper's modes.",
                          inp.figures["label_histogram"]))
    return out


def _maps_section(inp: ReportInputs) -> list[Block]:
    out: list[Block] = [Heading(2, "Acoustic maps")]
    if not inp.maps:
        return out + [Para(f"Acoustic maps: {NOT_RUN}.")]
    mark = fmt(inp.maps.get("mark_db", 96.0), "_db")
    out.append(Para("Each simulator map of the `maps` stage (fixed listener: the robot at every coarse cell, each "
                    "with its own panorama; fixed robot: one panorama, the listener at every cell) beside the maps "
                    f"of {', '.join(f'`{m}`' for m in inp.maps.get('models', [])) or 'no model'} on the same cells. "
                    f"Error = model − simulator (dB) over the cells where both have a value; loud cells: ≥ {mark} dB; "
                    "agreement: share of cells where model and simulator agree on being loud (n/a where neither "
                    "has a loud cell: there is nothing to agree on)."))
    rows = [_loud_na(r) for r in inp.maps.get("maps", [])]
    by_model = []
    for k, v in inp.maps.get("by_model", {}).items():
        mine = [r for r in rows if r.get("model") == k]
        loud = {c: v.get(c, sum(r.get(c) or 0 for r in mine)) for c in ("loud_cells_true", "loud_cells_pred")}
        by_model.append(_loud_na({"model": k, **v, **loud}))
    if by_model:
        out.append(table(by_model, ("model", "n_maps", "n_cells", "mae_db", "rmse_db", "bias_db", "loud_cells_true",
                                    "loud_cells_pred", "loud_agreement"),
                         ("model", "maps", "cells", "MAE (dB)", "RMSE (dB)", "bias (dB)", "loud cells (sim)", "loud cells (model)",
                          "loud agreement"), caption="maps_by_model"))
        none = [r["model"] for r in by_model if r["loud_agreement"] is None]
        if none:
            out.append(Para(f"Loud agreement of {', '.join(f'`{x}`' for x in none)}: n/a, because neither the "
                            f"simulator nor the model has any cell ≥ {mark} dB on these maps."))
    if rows:
        out.append(table(rows, ("map_id", "kind", "model", "n_cells", "mae_db", "rmse_db", "bias_db",
                                "loud_cells_true", "loud_cells_pred", "loud_agreement"),
                         ("map", "kind", "model", "cells", "MAE (dB)", "RMSE (dB)", "bias (dB)", "loud (sim)",
                          "loud (model)", "agreement"), caption="maps"))
    for name, png in sorted(inp.map_figures.items()):
        out.append(Figure(f"maps_{name}", f"Acoustic map `{name.removesuffix('.png')}`: simulator and models "
                          f"(cells ≥ {mark} dB outlined), error maps below.", png))
    return out


def _loud_na(row: Mapping[str, Any]) -> dict[str, Any]:
    """``row`` with its loud agreement None (n/a) when neither simulator nor model has a loud cell."""
    r = dict(row)
    if not (r.get("loud_cells_true") or r.get("loud_cells_pred")) or not _finite(r.get("loud_agreement")):
        r["loud_agreement"] = None
    return r


def _finite(v: Any) -> bool:
    return isinstance(v, (int, float)) and math.isfinite(v)


def _records_table(rows: Sequence[Mapping[str, Any]], prefer: Sequence[str], caption: str) -> Table:
    cols = [c for c in prefer if any(c in r for r in rows)]
    return table(rows, cols, caption=caption)


def recordings_kind(rows: Sequence[Mapping[str, Any]] | None) -> str:
    """``real``, ``synthetic`` or ``mixed``: what the manifest's rows are (its ``synthetic`` column)."""
    flags = {bool(r.get("synthetic")) for r in rows or ()}
    return "mixed" if len(flags) > 1 else "synthetic" if flags == {True} else "real"


#: Section title per :func:`recordings_kind`.
RECORDINGS_TITLES = {"real": "Real recordings", "synthetic": "Synthetic recordings (not measurements)",
                     "mixed": "Recordings: real and synthetic"}


def _recordings_section(inp: ReportInputs) -> list[Block]:
    if inp.recordings is None:
        return [Heading(2, "Recordings"), Para(f"Recordings (`recordings` stage): {NOT_RUN}.")]
    kind = recordings_kind(inp.recordings)
    out: list[Block] = [Heading(2, RECORDINGS_TITLES[kind])]
    ok = [r for r in inp.recordings if r.get("status") == "ok"]
    bad = [r for r in inp.recordings if r.get("status") != "ok"]
    n_syn = sum(bool(r.get("synthetic")) for r in inp.recordings)
    out.append(Para(f"{len(inp.recordings)} recordings in the manifest: {len(ok)} processed, {len(bad)} with errors."
                    + (f" **{n_syn} of them are synthetic** (the manifest's `synthetic` column: made up, e.g. the "
                       "demo session of `scripts/make_demo_recordings.py`, not measured): their levels, action "
                       "profiles and comparisons exercise the stage and say nothing about a real robot."
                       if n_syn else "")))
    tag = {"real": "", "synthetic": " (synthetic)", "mixed": " (real and synthetic)"}[kind]
    if ok:
        cols = ("recording_id", *(("synthetic",) if kind != "real" else ()), "session", "role", "robot", "action",
                "speed", "distance_m", "direction", "line_of_sight", "outside_room", "level_unit", "laeq_db",
                "lafmax_db", "lzfmax_db", "flags")
        out.append(_records_table(ok, cols, f"recordings{tag}"))
    if bad:
        out.append(Bullets(tuple(f"`{r.get('recording_id')}`: {r.get('error')}" for r in bad)))
    if inp.action_profiles:
        out += [Heading(3, f"Source level per robot action{tag}"),
                _records_table(inp.action_profiles, ("robot", "action", "speed", "velocity_m_s", "level_unit", "n",
                                                     "laeq_db", "lafmax_db", "lzfmax_db"), f"action_profiles{tag}")]
    if inp.recordings_comparison:
        out += [Heading(3, f"{'Recorded' if kind != 'real' else 'Measured'} vs predicted at the listener{tag}"),
                Para("Predicted level by the paper's linear approximation (normalised prediction × source level) and "
                     "by the physical one (source level + predicted max dB − 120 dB); errors are measured − predicted."),
                _records_table(inp.recordings_comparison,
                               ("recording_id", "robot", "direction", "distance_m", "model", "level", "measured_db",
                                "source_db", "predicted_max_db", "predicted_normalised", "paper_linear_db",
                                "error_linear_db", "physical_db", "error_physical_db", "error"),
                               f"recordings_comparison{tag}")]
        sentence = comparison_sentence(inp.recordings_comparison, inp.recordings)
        if sentence:
            out.append(Para(sentence))
    if inp.reference_table:
        out += [Heading(3, "The paper's real-world table, recomputed"),
                Para("The paper's apartment table (predicted dB = printed normalised value × the origin's real dB) "
                     "recomputed from its own numbers, beside the printed values."),
                _records_table(inp.reference_table,
                               ("position", "predicted_max_db_ir", "predicted_normalised", "normalised_untruncated",
                                "stretch_real_db", "stretch_pred_db_printed", "stretch_pred_db", "stretch_error_db",
                                "go2_real_db", "go2_pred_db_printed", "go2_pred_db", "go2_error_db",
                                "stretch_physical_db", "go2_physical_db"), "reference_table")]
    return out


def comparison_errors(rows: Sequence[Mapping[str, Any]], key: str) -> dict[str, Any] | None:
    """The finite measured − predicted errors ``key`` (dB) of the comparison rows: n, min, max, mean, mean |e|."""
    e = [float(r[key]) for r in rows if _finite(r.get(key))]
    if not e:
        return None
    return {"n": len(e), "min": min(e), "max": max(e), "mean": sum(e) / len(e), "mae": sum(map(abs, e)) / len(e)}


def comparison_sentence(rows: Sequence[Mapping[str, Any]], recordings: Sequence[Mapping[str, Any]] | None) -> str | None:
    """In words: how large the measured − predicted errors are, which way they go, and what they can mean
    (synthetic recordings: nothing about a real robot)."""
    lin, phy = comparison_errors(rows, "error_linear_db"), comparison_errors(rows, "error_physical_db")
    if lin is None and phy is None:
        return None
    parts = []
    for name, e in (("the paper's linear approximation", lin), ("the physical one", phy)):
        if e is not None:
            way = "louder" if e["mean"] > 0 else "quieter"
            parts.append(f"{name} errs by {e['min']:+.2f} to {e['max']:+.2f} dB (mean {e['mean']:+.2f} dB, mean |error| "
                         f"{fmt(e['mae'], '_db')} dB over {e['n']} recordings: measured {way} than predicted)")
    syn = {r.get("recording_id") for r in recordings or () if r.get("synthetic")}
    ids = {r.get("recording_id") for r in rows if _finite(r.get("error_linear_db")) or _finite(r.get("error_physical_db"))}
    n_syn = len(ids & syn)
    text = "**Measured − predicted.** " + "; ".join(parts) + ". "
    if n_syn == len(ids):
        text += ("All of these recordings are synthetic (the manifest's `synthetic` column: the demo session is made "
                 "up): the errors only show the stage's arithmetic at work and say nothing about how well the model "
                 "predicts a real robot.")
    else:
        text += ((f"{n_syn} of the {len(ids)} recordings are synthetic (the manifest's `synthetic` column). " if n_syn
                  else "") + "Errors of this size mean the predicted level at the listener misses the measured one by "
                 "that much; errors of one sign point to an offset (the source level or the room) more than to scatter.")
    return text


def _flatten(d: Mapping[str, Any], prefix: str = "") -> list[tuple[str, Any]]:
    out = []
    for k, v in d.items():
        key = f"{prefix}{k}"
        if isinstance(v, Mapping):
            out += _flatten(v, key + ".")
        elif isinstance(v, (list, tuple)) and v and all(isinstance(x, Mapping) for x in v):
            continue  # tables are shown separately
        elif "ci95" in key and isinstance(v, (list, tuple)) and len(v) == 2:  # an interval: its two ends
            out += [(f"{key}.low", v[0]), (f"{key}.high", v[1])]
        else:
            out.append((key, v))
    return out


PLAN_SKIP = ("params",)  # shown under Provenance
PLAN_OWN_TABLES = ("budget_comparisons",)  # shown by _plan_budget_table


def _is_table(v: Any) -> bool:
    return isinstance(v, Mapping) and bool(v) and all(isinstance(x, Mapping) for x in v.values())


def _plan_verdict(plan: Mapping[str, Any]) -> list[Block]:
    """Plain sentences: what each cost source bought at the stage's lambda, and who is quieter at equal time."""
    src = plan.get("sources") or {}
    parts = [f"`{name}` cost: {v['d_exposure_db_mean']:+.2f} dB exposure and {v['d_peak_db_mean']:+.2f} dB peak "
             f"for {v['time_overhead_pct_mean']:+.0f} % time"
             for name, v in src.items() if {"d_exposure_db_mean", "d_peak_db_mean", "time_overhead_pct_mean"} <= set(v)]
    out: list[Block] = []
    if parts:
        out.append(Para(f"At lambda {plan.get('noise_lambda', float('nan')):g}, against the shortest path (judged by "
                        "the simulator): " + "; ".join(parts) + "."))
    budget = plan.get("at_time_budget") or {}
    comps = plan.get("budget_comparisons") or {}
    if budget and "distance" in budget:
        lines = []
        for level in next(iter(budget.values())):
            vals = {name: b.get(level) for name, b in budget.items() if b.get(level) is not None}
            if len(vals) < 2:
                continue
            best = min(vals, key=vals.get)
            runner = min((n for n in vals if n != best), key=vals.get)
            c = _pair(comps, best, runner, level)
            sig = ""
            if c is not None:
                lo, hi = c["ci95_db"]
                sig = (f"; `{best}` − `{runner}` {c['d_exposure_db']:+.2f} dB, 95 % interval {_signed(lo)} to "
                       f"{_signed(hi)} dB: " + ("not significant" if c["verdict"] == "not_significant" else "significant"))
            lines.append(f"within {level} extra time, the quietest is `{best}` ("
                         + ", ".join(f"`{n}` {v:+.2f} dB" for n, v in vals.items()) + sig + ")")
        anp = [k for k in budget if k not in ("distance", "simulator")]
        if lines:
            verdict = " " + beats_sentence(budget, comps, anp[0], "distance") if anp else ""
            out.append(Para("Best exposure change over lambda at a given time budget: " + "; ".join(lines) + "."
                            + verdict))
    return out


def _signed(x: float | None) -> str:
    return "n/a" if x is None else f"{x:+.2f}"


def _pair(comps: Mapping[str, Any], a: str, b: str, level: str) -> dict[str, Any] | None:
    """The ``budget_comparisons`` entry of ``a`` − ``b`` at ``level`` (negated when stored as ``b_vs_a``)."""
    if f"{a}_vs_{b}" in comps:
        return (comps[f"{a}_vs_{b}"] or {}).get(level)
    c = (comps.get(f"{b}_vs_{a}") or {}).get(level)
    if c is None:
        return None
    lo, hi = c["ci95_db"]
    flip = {f"{a}_quieter": f"{b}_quieter", f"{b}_quieter": f"{a}_quieter"}
    return {**c, "d_exposure_db": -c["d_exposure_db"],
            "ci95_db": [None if hi is None else -hi, None if lo is None else -lo],
            "verdict": flip.get(c["verdict"], c["verdict"])}


def beats_sentence(budget: Mapping[str, Any], comps: Mapping[str, Any], a: str, b: str) -> str:
    """"``a`` beats ``b`` at k of n time budgets", each budget's difference with its 95 % interval and
    whether it is significant (the interval excludes 0)."""
    levels = [lv for lv in budget[a] if budget[a].get(lv) is not None and budget[b].get(lv) is not None]
    wins = [lv for lv in levels if budget[a][lv] < budget[b][lv]]
    text = f"The vision-informed (`{a}`) cost beats the distance cost at {len(wins)} of {len(budget[a])} time budgets"
    per, n = [], None
    for lv in levels:
        c = _pair(comps, a, b, lv)
        if c is None:
            continue
        n = c.get("n_triples")
        lo, hi = c["ci95_db"]
        word = ("not significant" if c["verdict"] == "not_significant"
                else "significant" if c["verdict"] == f"{a}_quieter" else f"significant, `{b}` quieter")
        per.append(f"{lv}: {c['d_exposure_db']:+.2f} dB [{_signed(lo)}, {_signed(hi)}] {word}")
    if not per:
        return text + " (no interval: the plan stage wrote no per-budget comparisons)."
    n_sig = sum(1 for lv in wins if (_pair(comps, a, b, lv) or {}).get("verdict") == f"{a}_quieter")
    return (text + f", significantly (95 % interval below 0) at {n_sig}. Exposure difference `{a}` − `{b}` with its "
            f"95 % bootstrap interval over the {n} triples (best lambda chosen again in every resample): "
            + "; ".join(per) + ".")


def _plan_gap(plan: Mapping[str, Any]) -> list[Block]:
    """The in-sample vs out-of-sample exposure change of the ``simulator`` cost (when judged independently)."""
    sim = (plan.get("sources") or {}).get("simulator") or {}
    if not plan.get("judge_independent") or sim.get("insample_d_exposure_db_mean") is None:
        return []
    return [Para(f"In sample vs out of sample: paths planned on the simulator's maps change the exposure by "
                 f"{fmt(sim['insample_d_exposure_db_mean'], '_db')} dB judged on those very maps, and by "
                 f"{fmt(sim.get('d_exposure_db_mean'), '_db')} dB judged on the independent realisation (in sample "
                 f"minus out of sample: {fmt(sim.get('insample_gap_db_mean'), '_db')} dB; negative where a plan looks "
                 "quieter on the draw of rays it was planned on than it is).")]


def _plan_section(inp: ReportInputs) -> list[Block]:
    out: list[Block] = [Heading(2, "Noise-aware planning")]
    if inp.plan is None:
        return out + [Para(f"Planning (`plan` stage): {NOT_RUN}.")]
    plan = {k: v for k, v in inp.plan.items() if k not in PLAN_SKIP}
    if "n_triples" in plan and "sources" in plan:
        judge = ("the simulator on an independent realisation of its maps (other engine calls than the maps the "
                 "`simulator` cost plans on), so no cost source is judged on the draw it planned on"
                 if plan.get("judge_independent") else
                 "the simulator's maps themselves, in sample (the maps have no independent realisation)")
        out.append(Para(f"{plan['n_triples']} random (start, goal, listener) queries on the test scenes; every "
                        f"path planned with each cost source is judged by {judge}. d_exposure / d_peak: change of "
                        "the listener's sound exposure / peak level against the shortest path (negative: quieter), "
                        "dB; time overhead against the shortest path, %."))
        out += _plan_verdict(plan)
        out += _plan_gap(plan)
    scalars = [(k, v) for k, v in _flatten({k: v for k, v in plan.items() if not _is_table(v)})
               if not isinstance(v, (list, tuple))]
    if scalars:
        out.append(Table(("quantity", "value"), tuple((k, _cell(k, v)) for k, v in scalars), (False, True),
                         caption="plan"))
    out += _plan_budget_table(plan)
    for k, v in plan.items():
        rows = None
        if k in PLAN_OWN_TABLES:
            continue
        if _is_table(v):
            rows = [{k: name, **dict(_flatten(d))} for name, d in v.items()]
        elif isinstance(v, list) and v and all(isinstance(x, Mapping) for x in v):
            rows = [dict(_flatten(x)) for x in v]
        if rows:
            cols = list(dict.fromkeys(c for r in rows for c in r))
            out += [Heading(3, k.replace("_", " ")), table(rows, cols, caption=f"plan: {k}")]
    for name, png in inp.plan_figures.items():
        out.append(Figure(f"plan_{name.replace('/', '_')}", f"Planning: `{name.removesuffix('.png')}`.", png))
    return out


def _plan_budget_table(plan: Mapping[str, Any]) -> list[Block]:
    """Every pair of cost sources at every time budget: exposure difference with its 95 % interval."""
    comps = plan.get("budget_comparisons") or {}
    rows = [{"pair": pair.replace("_vs_", " − "), "budget": level, "d_exposure_db": c["d_exposure_db"],
             "lo_db": c["ci95_db"][0], "hi_db": c["ci95_db"][1], "n": c["n_triples"],
             "verdict": c["verdict"].replace("_", " ")}
            for pair, levels in comps.items() for level, c in levels.items()]
    if not rows:
        return []
    return [Heading(3, "cost sources compared at equal time"),
            Para("Difference of the best exposure change within each time budget (first source − second, dB; "
                 "negative: the first is quieter), with the 95 % bootstrap interval over the triples; \"not "
                 "significant\" when it holds 0."),
            table(rows, ("pair", "budget", "d_exposure_db", "lo_db", "hi_db", "n", "verdict"),
                  ("sources", "time budget", "difference (dB)", "95 % low (dB)", "95 % high (dB)", "triples",
                   "verdict"), caption="plan: budget_comparisons")]


def _cell(key: str, v: Any) -> str:
    return str(v) if isinstance(v, str) else fmt(v, key)


def _training_section(inp: ReportInputs) -> list[Block]:
    out: list[Block] = [Heading(2, "Training")]
    if not inp.train:
        return out + [Para(f"Training summaries: {NOT_RUN}.")]
    rows = []
    for run, s in inp.train.items():
        spec = s.get("spec", {})
        rows.append({"model": run, "network": s.get("model", spec.get("name")), "weights": spec.get("weights"),
                     "frozen": str(spec.get("frozen")), "image": f"{spec.get('image_height')}x{spec.get('image_width')}",
                     "n_train": s.get("n_train"), "last_epoch": s.get("last_epoch"), "best_epoch": s.get("best_epoch"),
                     "best_val_mae_db": s.get("best_val_mae_db"), "device": s.get("device")})
    out.append(table(rows, ("model", "network", "weights", "frozen", "image", "n_train", "last_epoch", "best_epoch",
                            "best_val_mae_db", "device"),
                     ("model", "network", "weights", "frozen", "image (px)", "N train", "last epoch", "best epoch",
                      "val MAE (dB)", "device"), caption="train"))
    if inp.training_curves is not None:
        out.append(Figure("training_curves.png", "Validation MAE per epoch (from data/train/*/metrics.csv).",
                          inp.training_curves))
    return out


def _provenance_section(inp: ReportInputs) -> list[Block]:
    c = inp.code
    out: list[Block] = [Heading(2, "Provenance")]
    out.append(Para(f"Code: anavi {c.get('anavi', 'unknown')}, source files `{c.get('source_sha256', 'unknown')}` "
                    "(SHA-256 of the package's files; `dvc.lock` names the code of every stage). Generated by "
                    "`anavi report` from the outputs of the pipeline's stages only (data/evaluate, data/train, "
                    "data/labels, data/recordings, data/plan); the time and host of each stage's run are in its "
                    "run record (`data/<stage>.run.json`), not here."))
    if inp.params:
        out.append(Para("The params that produced them (`params.yaml`, validated):"))
        out.append(Code(yaml.safe_dump(inp.params, sort_keys=False, default_flow_style=None, width=100), "yaml"))
    return out


def build_report(inp: ReportInputs, title: str) -> list[Block]:
    """The report's blocks, in order: summary, vision against distance, models, baselines, breakdowns,
    ablations, label fidelity and noise, label distribution, the pretrained encoder, maps, recordings,
    planning, training, provenance."""
    from anavi.report import science

    blocks: list[Block] = [Heading(1, title)]
    for section in (_summary_section, lambda i: science.vision_section(
                        i.metrics, {r: {**i.train.get(r, {}), "spec": i.spec(r)} for r in i.metrics["models"]}), _models_section,
                    _baselines_section, _breakdown_section, _ablations_section,
                    lambda i: science.labels_section(i.labels, i.params.get("rir")), _labels_section,
                    lambda i: science.pretrain_section(i.pretrain, i.pretrain_picture), _maps_section,
                    _recordings_section, _plan_section, _training_section, _provenance_section):
        blocks += section(inp)
    return blocks


# ---------------------------------------------------------------------------------------- rendering
def _md_cell(s: str) -> str:
    return s.replace("|", "\\|").replace("\n", " ")


def render_markdown(blocks: Sequence[Block], figures_dir: str = "figures") -> str:
    """Markdown of the blocks; figures are linked as ``<figures_dir>/<name>``."""
    out: list[str] = []
    for b in blocks:
        if isinstance(b, Heading):
            out.append("#" * b.level + " " + b.text)
        elif isinstance(b, Para):
            out.append(b.text)
        elif isinstance(b, Bullets):
            out.append("\n".join(f"- {x}" for x in b.items))
        elif isinstance(b, Table):
            lines = ["| " + " | ".join(_md_cell(h) for h in b.headers) + " |",
                     "| " + " | ".join("---:" if n else "---" for n in b.numeric) + " |"]
            lines += ["| " + " | ".join(_md_cell(c) for c in row) + " |" for row in b.rows]
            out.append("\n".join(lines))
        elif isinstance(b, Figure):
            out.append(f"![{b.caption}]({figures_dir}/{b.name})\n\n*{b.caption}*")
        elif isinstance(b, Code):
            out.append(f"```{b.lang}\n{b.text.rstrip()}\n```")
    return "\n\n".join(out) + "\n"


_INLINE = re.compile(r"\*\*(.+?)\*\*|`([^`]+)`")


def _inline(text: str) -> str:
    parts, pos = [], 0
    for m in _INLINE.finditer(text):
        parts.append(html.escape(text[pos:m.start()]))
        parts.append(f"<strong>{_inline(m.group(1))}</strong>" if m.group(1) is not None
                     else f"<code>{html.escape(m.group(2))}</code>")
        pos = m.end()
    parts.append(html.escape(text[pos:]))
    return "".join(parts)


_NUM = ' class="num"'


def _slug(text: str) -> str:
    return re.sub(r"[^a-z0-9]+", "-", text.lower()).strip("-")


def render_html(blocks: Sequence[Block], title: str, version: str = "") -> str:
    """One self-contained HTML page of the blocks (inline CSS, figures as base64 ``data:`` URLs)."""
    from anavi.report.templates import CSS, PAGE

    body: list[str] = []
    toc = [b.text for b in blocks if isinstance(b, Heading) and b.level == 2]
    for b in blocks:
        if isinstance(b, Heading):
            body.append(f'<h{b.level} id="{_slug(b.text)}">{_inline(b.text)}</h{b.level}>')
            if b.level == 1 and toc:
                body.append('<nav class="toc">' + " · ".join(f'<a href="#{_slug(t)}">{html.escape(t)}</a>'
                                                             for t in toc) + "</nav>")
        elif isinstance(b, Para):
            body.append(f"<p>{_inline(b.text)}</p>")
        elif isinstance(b, Bullets):
            body.append("<ul>" + "".join(f"<li>{_inline(x)}</li>" for x in b.items) + "</ul>")
        elif isinstance(b, Table):
            head = "".join(f"<th>{html.escape(h)}</th>" for h in b.headers)
            rows = "".join("<tr>" + "".join(f"<td{_NUM if n else ''}>{_inline(c)}</td>"
                                            for c, n in zip(row, b.numeric)) + "</tr>" for row in b.rows)
            body.append(f'<div class="table-wrap"><table><thead><tr>{head}</tr></thead><tbody>{rows}</tbody>'
                        f"</table></div>")
        elif isinstance(b, Figure):
            data = base64.b64encode(b.png).decode()
            body.append(f'<figure><img src="data:image/png;base64,{data}" alt="{html.escape(b.caption)}">'
                        f"<figcaption>{_inline(b.caption)}</figcaption></figure>")
        elif isinstance(b, Code):
            body.append(f"<pre><code>{html.escape(b.text)}</code></pre>")
    return PAGE.substitute(title=html.escape(title), css=CSS, body="\n".join(body), version=html.escape(version))
