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
from anavi.plotting import png_bytes, serialised

__all__ = ["histogram_rows", "label_histogram_png"]


@serialised
def label_histogram_png(db_by_split: Mapping[str, Any], bin_db: float = 2.0,
                        paper_modes_db: Sequence[float] = PAPER_MODES_DB) -> bytes:
    """Histogram (density) of the simulated labels of each split with the paper's modes marked.

    Parameters
    ----------
    db_by_split : split (or any series name) -> (N,) labels, dB
    bin_db : bin width, dB
    paper_modes_db : the paper's label modes, dB (dashed lines)
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7.5, 4))
    bins = np.arange(0.0, 128.0 + bin_db, bin_db)
    for name, db in db_by_split.items():
        v = np.asarray(db, float)
        ax.hist(v, bins=bins, density=True, histtype="stepfilled", alpha=0.35, label=f"{name} (N = {v.size})")
    for mode in paper_modes_db:
        ax.axvline(mode, color="k", ls="--", lw=1)
        ax.text(mode, ax.get_ylim()[1] * 0.97, f" paper mode {mode:g} dB", fontsize=8, va="top")
    ax.set_xlim(0, 128)
    ax.set_xlabel("max dB (the paper's label)")
    ax.set_ylabel("density")
    ax.set_title("Simulated label distribution against the paper's modes", fontsize=10)
    ax.legend(fontsize=8)
    return png_bytes(fig)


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
