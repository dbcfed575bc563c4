"""The report: a document of headings, paragraphs, tables and figures built from pipeline outputs only,
rendered as markdown (``report.md``, figures as files beside it) and as one self-contained HTML page
(``report.html``: inline CSS, figures base64-embedded).

:func:`build_report` is pure: a :class:`ReportInputs` (what the stages wrote, already read) in, a list of
blocks out.  Every number comes from ``inputs`` and is formatted by :func:`anavi.evaluation.metrics.fmt`,
so the report's numbers equal ``evaluation.json`` (and the compact ``metrics.json``) rounded.  A section whose
stage has not run says "not run".  Nothing in it depends on when or where it was made (no dates, timings or
hosts), so the same outputs give the same bytes.

Where the parts live: :mod:`anavi.report.inputs` (:class:`~anavi.report.inputs.ReportInputs`),
:mod:`anavi.report.blocks` (headings, paragraphs, tables, figures), this module (the summary and the order of
the sections), :mod:`anavi.report.sections` (models, baselines, breakdowns, ablations, labels, maps, training,
provenance), :mod:`anavi.report.science` (vision against distance, label fidelity, the pretrained encoder, how
to read the numbers), :mod:`anavi.report.recordings_section`, :mod:`anavi.report.planning_section`, and
:mod:`anavi.report.render` (markdown and HTML).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any

from anavi.evaluation.metrics import fmt
from anavi.report import science
from anavi.report.blocks import Block, Bullets, Heading, Para
from anavi.report.inputs import ReportInputs
from anavi.report.planning_section import _plan_section
from anavi.report.recordings_section import _recordings_section
from anavi.report.sections import (
    _ablations_section,
    _baseline_runs,
    _baselines_section,
    _breakdown_section,
    _labels_section,
    _maps_section,
    _models_section,
    _provenance_section,
    _strongest_baseline,
    _training_section,
)

__all__ = ["build_report", "verdict_sentence"]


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
    specs = {r: inp.spec(r) for r in inp.metrics["models"]}
    notes = [science.encoders_paragraph(inp.metrics, specs), *science.bias_sentences(inp.metrics),
             science.split_sentence(inp.metrics)]
    notes = [n for n in notes if n]
    return [Heading(3, "How to read these numbers"), Bullets(tuple(notes))] if notes else []



def build_report(inp: ReportInputs, title: str) -> list[Block]:
    """The report's blocks, in order: summary, vision against distance, models, baselines, breakdowns,
    ablations, label fidelity and noise, label distribution, the pretrained encoder, maps, recordings,
    planning, training, provenance."""
    blocks: list[Block] = [Heading(1, title)]
    for section in (_summary_section, lambda i: science.vision_section(
                        i.metrics, {r: {**i.train.get(r, {}), "spec": i.spec(r)} for r in i.metrics["models"]}), _models_section,
                    _baselines_section, _breakdown_section, _ablations_section,
                    lambda i: science.labels_section(i.labels, i.params.get("rir")), _labels_section,
                    lambda i: science.pretrain_section(i.pretrain, i.pretrain_picture), _maps_section,
                    _recordings_section, _plan_section, _training_section, _provenance_section):
        blocks += section(inp)
    return blocks
