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
provenance), :mod:`anavi.report.quality_section` (vision against distance, label fidelity, the pretrained encoder, how
to read the numbers), :mod:`anavi.report.recordings_section`, :mod:`anavi.report.listener_section`, :mod:`anavi.report.planning_section`, and
:mod:`anavi.report.render` (markdown and HTML).
"""

from __future__ import annotations

from anavi.report import quality_section
from anavi.report.blocks import Appendix, Block, Bullets, Heading, Para
from anavi.report.claims_section import claim_summary, claims_section, lead_summary
from anavi.report.inputs import ReportInputs
from anavi.report.listener_section import listener_section
from anavi.report.planning_section import _plan_section
from anavi.report.recordings_section import _recordings_section
from anavi.report.sections import (
    _ablations_section,
    _baselines_section,
    _breakdown_section,
    _labels_section,
    _maps_section,
    _models_section,
    _provenance_section,
    _training_section,
)

__all__ = ["build_report"]


def _summary_section(inp: ReportInputs) -> list[Block]:
    m = inp.metrics
    models = m["models"]
    out: list[Block] = [Heading(2, "Summary"), *lead_summary(m)]
    scenes = ", ".join(f"`{s}`" for s in m["scenes"])
    out.append(Para(f"{len(models)} models evaluated on **{m.get('n_pairs', 'n/a')} independent held-out pairs** "
                    f"({m['n_samples']} samples with their reciprocal copies) of the `{m.get('split', 'test')}` split, "
                    f"in {m['n_scenes']} scenes never seen in training: {scenes}."))
    out += claim_summary(m)
    out += _reading_notes(inp)
    return out


def _reading_notes(inp: ReportInputs) -> list[Block]:
    """What a reader could misread in the numbers below, in plain sentences: each image model's encoder
    (weights, frozen or not), each distance baseline's bias and its cause, and the split difference."""
    specs = {r: inp.spec(r) for r in inp.metrics["models"]}
    notes = [quality_section.encoders_paragraph(inp.metrics, specs), *quality_section.bias_sentences(inp.metrics),
             quality_section.split_sentence(inp.metrics)]
    notes = [n for n in notes if n]
    return [Heading(3, "How to read these numbers"), Bullets(tuple(notes))] if notes else []



def build_report(inp: ReportInputs, title: str) -> list[Block]:
    """The report's blocks, in order: summary, the claim (vision against distance), models, baselines, breakdowns,
    ablations, label fidelity and noise, label distribution, the pretrained encoder, maps, recordings, what the
    listener hears (dB(A)), planning, training, provenance, and the appendix: the long tables whose first rows
    the sections keep (every :class:`~anavi.report.blocks.Appendix` of a section, in order)."""
    blocks: list[Block] = [Heading(1, title)]
    for section in (_summary_section, lambda i: claims_section(
                        i.metrics, {r: {**i.train.get(r, {}), "spec": i.spec(r)} for r in i.metrics["models"]},
                        quality_section.encoder_sentence), _models_section,
                    _baselines_section, _breakdown_section, _ablations_section,
                    lambda i: quality_section.labels_section(i.labels, i.params.get("rir")), _labels_section,
                    lambda i: quality_section.pretrain_section(i.pretrain, i.pretrain_picture), _maps_section,
                    _recordings_section, listener_section, _plan_section, _training_section, _provenance_section):
        blocks += section(inp)
    return _with_appendix(blocks)


def _with_appendix(blocks: list[Block]) -> list[Block]:
    """``blocks`` with every :class:`Appendix` taken out and its blocks put at the end, under "Appendix"."""
    body = [b for b in blocks if not isinstance(b, Appendix)]
    extra = [b for b in blocks if isinstance(b, Appendix)]
    if not extra:
        return body
    body += [Heading(2, "Appendix: long tables"),
             Para("The tables the sections above show only in part, in the order of the sections.")]
    for k, a in enumerate(extra, 1):
        body += [Heading(3, f"A{k}. {a.title}"), *a.blocks]
    return body
