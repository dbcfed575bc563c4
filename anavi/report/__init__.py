"""The reproducible report: ``data/report/report.md`` and a self-contained ``report.html``.

* :mod:`anavi.report.inputs` -- :class:`ReportInputs` (pipeline outputs, already read).
* :mod:`anavi.report.build` -- :class:`ReportInputs` -> blocks (:func:`build_report`): the summary and the
  order of the sections; the sections themselves in :mod:`anavi.report.sections` (models, baselines,
  breakdowns, ablations, labels, maps, training, provenance), :mod:`anavi.report.quality_section`,
  :mod:`anavi.report.recordings_section` and :mod:`anavi.report.planning_section`; the block types in
  :mod:`anavi.report.blocks`.
* :mod:`anavi.report.render` -- blocks -> markdown (:func:`render_markdown`) and HTML (:func:`render_html`).
* :mod:`anavi.report.templates` -- the page skeleton and style sheet of ``report.html``.
"""

from anavi.report.build import build_report
from anavi.report.inputs import ReportInputs
from anavi.report.render import render_html, render_markdown

__all__ = ["ReportInputs", "build_report", "render_html", "render_markdown"]
