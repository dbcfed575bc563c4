"""The reproducible report: ``data/report/report.md`` and a self-contained ``report.html``.

* :mod:`anavi.report.build` -- :class:`ReportInputs` (pipeline outputs, already read) -> blocks
  (:func:`build_report`) -> markdown (:func:`render_markdown`) and HTML (:func:`render_html`).
* :mod:`anavi.report.templates` -- the page skeleton and style sheet of ``report.html``.
"""

from anavi.report.build import ReportInputs, build_report, render_html, render_markdown

__all__ = ["ReportInputs", "build_report", "render_html", "render_markdown"]
