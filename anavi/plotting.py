"""The one plotting style of anavi, and one lock for every Matplotlib figure it draws.

* :data:`PALETTE` -- a qualitative palette of 20 colours (tab10 without its grey, then ten more picked to stay
  apart from it and from each other in CIELAB; grey and black draw references); :func:`series_style` cycles line styles beyond it and markers along it;
* :func:`model_colour` / :func:`model_style` -- each model name's stable colour (the same model has the same
  colour in every figure, whatever other models a figure shows): the project's models (:data:`MODEL_ORDER`)
  take the palette in order, other names a slot from a hash of the name;
* :func:`shared_norm` -- one sequential scale over several arrays (their finite min and max, dB);
  :func:`diverging_norm` -- a scale symmetric about 0 (errors, dB);
* :func:`fit_title` / :func:`set_title` / :func:`set_suptitle` -- long titles wrapped to the width they get;
* :func:`new_figure` -- a Figure on an Agg canvas, not registered with pyplot (nothing to close); figure
  builders return it (``x_figure(...) -> Figure``) and ``x_png(...)`` is ``png_bytes(x_figure(...))``.

Matplotlib is not thread-safe: its FreeType font objects are shared process-wide, and two threads
drawing text at once abort the interpreter (seen with the thread-pool task runner drawing two scene
previews).  Every function that builds or saves a figure is decorated with :func:`serialised`.
"""

from __future__ import annotations

import functools
import hashlib
import textwrap
import threading
from collections.abc import Callable, Iterable
from typing import Any, TypeVar

import numpy as np

MPL_LOCK = threading.RLock()

F = TypeVar("F", bound=Callable)

#: 20 qualitative colours: tab10 with navy for its grey (grey and black are kept for references), then ten
#: picked greedily for the largest CIELAB distance to those before.
PALETTE: tuple[str, ...] = (
    "#1f77b4", "#ff7f0e", "#2ca02c", "#d62728", "#9467bd", "#8c564b", "#e377c2", "#000080", "#bcbd22", "#17becf",
    "#ff00ff", "#00d000", "#556b2f", "#f99379", "#c2b280", "#a1caf1", "#008856", "#8b0000", "#ffd700", "#b8860b",
)
#: Line styles, one per pass through the palette (series 0-19 solid, 20-39 dashed, ...).
LINESTYLES: tuple[Any, ...] = ("-", "--", "-.", ":")
#: Markers, cycling along the series (a second cue next to the colour).
MARKERS: tuple[str, ...] = ("o", "s", "^", "D", "v", "P", "X", "<", ">", "h")
#: The project's models (``train.models`` of params.yaml and the paper's ablation runs) in palette order.
MODEL_ORDER: tuple[str, ...] = (
    "heuristic", "dislinreg", "distance_law", "oracle_geometry", "dirdismlp", "pano", "ego", "look_rgb",
    "look_depth", "look_rgbd", "pano_depth", "pano_rgbd", "pano_ce16", "pano_ce64", "pano_ce128",
)
#: Colour of the reference series (the simulator, the true labels, a ceiling).
REFERENCE_COLOUR = "#303030"
#: Colour maps: levels (dB) and signed errors (dB, centred on 0).
SEQUENTIAL_CMAP = "viridis"
DIVERGING_CMAP = "RdBu_r"


def serialised(fn: F) -> F:
    """Run ``fn`` while holding :data:`MPL_LOCK` (re-entrant, so decorated functions may nest)."""

    @functools.wraps(fn)
    def wrapper(*args, **kwargs):
        with MPL_LOCK:
            return fn(*args, **kwargs)

    return wrapper  # type: ignore[return-value]


def series_style(k: int) -> dict[str, Any]:
    """Matplotlib line keywords (``color``, ``linestyle``, ``marker``) of the ``k``-th series (k >= 0)."""
    k = int(k)
    return {"color": PALETTE[k % len(PALETTE)], "linestyle": LINESTYLES[(k // len(PALETTE)) % len(LINESTYLES)],
            "marker": MARKERS[k % len(MARKERS)]}


def model_slot(name: str) -> int:
    """The series index of a model name: its place in :data:`MODEL_ORDER`, else one after it chosen by the
    SHA-256 of the name (stable across processes and machines)."""
    if name in MODEL_ORDER:
        return MODEL_ORDER.index(name)
    h = int.from_bytes(hashlib.sha256(str(name).encode()).digest()[:4], "big")
    return len(MODEL_ORDER) + h % (len(PALETTE) * len(LINESTYLES) - len(MODEL_ORDER))


def model_style(name: str) -> dict[str, Any]:
    """:func:`series_style` of the model's :func:`model_slot`: the same keywords in every figure."""
    return series_style(model_slot(name))


def model_colour(name: str) -> str:
    """The model's colour (hex), the same in every figure."""
    return model_style(name)["color"]


def _finite(arrays: Iterable[Any]) -> np.ndarray:
    parts = [np.asarray(a, dtype=np.float64).ravel() for a in arrays]
    v = np.concatenate(parts) if parts else np.zeros(0)
    return v[np.isfinite(v)]


def shared_limits(*arrays: Any, default: tuple[float, float] = (0.0, 1.0)) -> tuple[float, float]:
    """(min, max) of the finite values of all ``arrays`` (same unit, e.g. dB); ``default`` without any;
    a constant is widened by 0.5 on each side."""
    v = _finite(arrays)
    if not len(v):
        return default
    lo, hi = float(v.min()), float(v.max())
    if hi <= lo:
        lo, hi = lo - 0.5, hi + 0.5
    return lo, hi


def shared_norm(*arrays: Any, vmin: float | None = None, vmax: float | None = None):
    """A sequential ``Normalize`` over the finite values of ``arrays`` (one scale for the panels that are compared);
    ``vmin``/``vmax`` override either end."""
    from matplotlib.colors import Normalize

    lo, hi = shared_limits(*arrays)
    lo, hi = lo if vmin is None else float(vmin), hi if vmax is None else float(vmax)
    return Normalize(lo, hi if hi > lo else lo + 1.0)


def diverging_limit(*arrays: Any, minimum: float = 0.1) -> float:
    """The largest |finite value| of ``arrays``, at least ``minimum`` (the half-width of a diverging scale)."""
    v = _finite(arrays)
    return max(float(minimum), float(np.abs(v).max()) if len(v) else 0.0)


def diverging_norm(*arrays: Any, limit: float | None = None):
    """A ``Normalize(-L, L)`` centred on 0 with ``L`` = ``limit`` or :func:`diverging_limit` of ``arrays``."""
    from matplotlib.colors import Normalize

    lim = diverging_limit(*arrays) if limit is None else float(limit)
    return Normalize(-lim, lim)


def fit_title(text: str, width_in: float, fontsize: float = 9.0) -> str:
    """``text`` with each line wrapped to fit ``width_in`` inches at ``fontsize`` points (about 0.55 em a
    character), so that no title is cut at the figure's edge."""
    n = max(12, int(width_in * 72.0 / (0.55 * fontsize)))
    return "\n".join(textwrap.fill(line, n, break_on_hyphens=False) if len(line) > n else line
                     for line in str(text).split("\n"))


def set_title(ax, text: str, fontsize: float = 9.0, **kwargs):
    """``ax.set_title`` with :func:`fit_title` to the axes' width (plus a little: titles may overhang)."""
    fig = ax.figure
    fig = getattr(fig, "figure", None) or fig  # a SubFigure's root Figure
    w = ax.get_position().width * fig.get_figwidth() * 1.1
    return ax.set_title(fit_title(text, w, fontsize), fontsize=fontsize, **kwargs)


def set_suptitle(fig, text: str, fontsize: float = 10.0, **kwargs):
    """``fig.suptitle`` with :func:`fit_title` to the figure's width."""
    root = getattr(fig, "figure", None) or fig
    return fig.suptitle(fit_title(text, root.get_figwidth() * 0.95, fontsize), fontsize=fontsize, **kwargs)


def new_figure(figsize: tuple[float, float], dpi: float = 110, **kwargs):
    """A Matplotlib Figure (``figsize`` in inches) on its own Agg canvas, not registered with pyplot."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=figsize, dpi=dpi, **kwargs)
    FigureCanvasAgg(fig)
    return fig


@serialised
def png_bytes(fig) -> bytes:
    """PNG bytes of a Matplotlib figure (110 dpi, tight box; :func:`anavi.png.figure_png`: the same bytes on
    every CPU); closes it."""
    import matplotlib.pyplot as plt

    from anavi.png import figure_png

    png = figure_png(fig, dpi=110, bbox_inches="tight")
    plt.close(fig)
    return png
