"""The label histogram: the distribution of simulated labels against the paper's modes (PNG and long table).

One function for every stage that shows labels: the ``labels`` stage (``data/labels/histogram.png``) and the
``evaluate`` stage (``plots/label_histogram.png`` and its ``dvc plots`` CSV, through
:mod:`anavi.evaluation.plots`).  The modes are the paper's (:data:`anavi.acoustics.labels.PAPER_MODES_DB`).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from anavi.acoustics.labels import PAPER_MODES_DB
from anavi.plotting import new_figure, png_bytes, serialised, series_style, set_title

__all__ = ["histogram_rows", "label_histogram_figure", "label_histogram_png"]


@serialised
def label_histogram_figure(db_by_split: Mapping[str, Any], bin_db: float = 2.0,
                           paper_modes_db: Sequence[float] = PAPER_MODES_DB):
    """Histogram (density, per dB) of the simulated labels of each split with the paper's modes marked.

    Parameters
    ----------
    db_by_split : split (or any series name) -> (N,) labels, dB
    bin_db : bin width, dB
    paper_modes_db : the paper's label modes, dB (dashed lines)

    Returns
    -------
    matplotlib Figure (one axes, one histogram patch per split in :func:`anavi.plotting.series_style` colours)
    """
    fig = new_figure((7.5, 4.2), layout="constrained")
    ax = fig.add_subplot()
    bins = np.arange(0.0, 128.0 + bin_db, bin_db)
    for k, (name, db) in enumerate(db_by_split.items()):
        v = np.asarray(db, float)
        colour = series_style(k)["color"]
        ax.hist(v, bins=bins, density=True, histtype="stepfilled", alpha=0.3, color=colour, ec=colour, lw=1.2,
                label=f"{name} (N = {v.size})")
    for mode in paper_modes_db:
        ax.axvline(mode, color="k", ls="--", lw=1)
        ax.text(mode, ax.get_ylim()[1] * 0.97, f" paper mode {mode:g} dB", fontsize=8, va="top")
    ax.set_xlim(0, 128)
    ax.set_xlabel("max dB (the paper's label, dB)")
    ax.set_ylabel("density (per dB)")
    set_title(ax, "Simulated label distribution against the paper's modes", fontsize=10)
    ax.legend(fontsize=8, title="split", title_fontsize=8)
    return fig


@serialised
def label_histogram_png(db_by_split: Mapping[str, Any], bin_db: float = 2.0,
                        paper_modes_db: Sequence[float] = PAPER_MODES_DB) -> bytes:
    """PNG bytes of :func:`label_histogram_figure` (same parameters)."""
    return png_bytes(label_histogram_figure(db_by_split, bin_db, paper_modes_db))


def histogram_rows(db_by_split: Mapping[str, Any], bin_db: float = 2.0) -> list[dict[str, Any]]:
    """Long table of the label histograms: series, db (bin centre), count, density (per dB)."""
    bins = np.arange(0.0, 128.0 + bin_db, bin_db)
    rows = []
    for name, db in db_by_split.items():
        v = np.asarray(db, float)
        counts, _ = np.histogram(v, bins=bins)
        for lo, c in zip(bins[:-1], counts):
            rows.append({"series": name, "db": float(lo + bin_db / 2), "count": int(c),
                         "density": float(c / (v.size * bin_db)) if v.size else math.nan})
    return rows
