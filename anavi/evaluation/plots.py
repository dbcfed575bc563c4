"""Figures of the evaluation (PNG bytes) and the long tables ``dvc plots`` draws from.

Every ``*_figure`` function holds :data:`anavi.plotting.MPL_LOCK` (``@serialised``) and returns the Matplotlib
Figure, drawn in :mod:`anavi.plotting`'s style (each model its :func:`~anavi.plotting.model_colour` in every figure);
the ``*_png`` function of the same name returns its PNG bytes (:func:`anavi.plotting.png_bytes`).

* :func:`distance_vs_db_png` -- the paper's main figure: distance vs dB, true labels (dark grey) with each
  model's predictions (its colour), one panel per model;
* :func:`eps_curves_png` -- epsilon-accuracy of all models in one chart, with the label-noise ceiling;
* :func:`ablations_png` -- the ablation overlays (bins 16/64/128, ego vs pano, RGB vs depth vs RGB-D);
* :func:`label_histogram_png` -- the simulated label distribution against the paper's modes (the one
  label histogram of the library, :mod:`anavi.acoustics.label_histogram`; the ``labels`` stage draws it too).

The ``*_rows`` functions return the same data as long tables (a ``series`` column names the curve)
for the CSV files that ``dvc plots`` reads with the templates in ``anavi/evaluation/dvc_templates``.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
from matplotlib.figure import Figure

from anavi.acoustics.label_histogram import histogram_rows, label_histogram_figure, label_histogram_png
from anavi.acoustics.labels import PAPER_MODES_DB
from anavi.evaluation.metrics import fmt
from anavi.plotting import (
    REFERENCE_COLOUR,
    model_colour,
    model_style,
    new_figure,
    png_bytes,
    serialised,
    series_style,
    set_suptitle,
    set_title,
)

__all__ = [
    "ABLATIONS",
    "PAPER_MODES_DB",
    "PRED_COLOUR",
    "TRUE_COLOUR",
    "ablation_groups",
    "ablations_figure",
    "ablations_png",
    "action_spectra_figure",
    "action_spectra_png",
    "distance_rows",
    "distance_vs_db_figure",
    "distance_vs_db_png",
    "eps_curves_figure",
    "eps_curves_png",
    "histogram_rows",
    "label_histogram_figure",
    "label_histogram_png",
    "listener_scatter_figure",
    "listener_scatter_png",
    "training_curves_figure",
    "training_curves_png",
]

TRUE_COLOUR = REFERENCE_COLOUR
PRED_COLOUR = "tab:red"  # kept for callers; predictions are drawn in each model's colour
# the paper's ablations: network names compared in one panel each
ABLATIONS: dict[str, tuple[str, ...]] = {
    "bins (cross-entropy, m bins) vs regression": ("pano_ce16", "pano_ce64", "pano_ce128", "pano"),
    "ego view vs panorama": ("ego", "pano"),
    "RGB vs depth vs RGB-D": ("pano", "pano_depth", "pano_rgbd"),
}


def _grid(n: int, max_cols: int = 5) -> tuple[int, int]:
    cols = min(max_cols, max(n, 1))
    return -(-max(n, 1) // cols), cols


@serialised
def distance_vs_db_figure(distance_m: Any, true_db: Any, preds: Mapping[str, Any],
                          titles: Mapping[str, str] | None = None) -> Figure:
    """Distance vs dB, the true labels (dark grey) and one model's predictions (its :func:`model_colour`) per panel.

    Parameters
    ----------
    distance_m : (N,) robot -> listener distance, m
    true_db : (N,) labels, dB
    preds : model -> (N,) predicted dB (one panel each, in this order)
    titles : model -> panel title (default: the model name)

    Returns
    -------
    matplotlib Figure (one visible axes per model; each holds two scatter collections: true, predicted)
    """
    r, t = np.asarray(distance_m, float), np.asarray(true_db, float)
    rows, cols = _grid(len(preds))
    fig = new_figure((3.2 * cols, 2.8 * rows + 0.4), layout="constrained")
    axes = fig.subplots(rows, cols, sharex=True, sharey=True, squeeze=False)
    for ax in axes.flat[len(preds):]:
        ax.remove()
    for ax, (name, p) in zip(axes.flat, preds.items()):
        ax.scatter(r, t, s=7, c=TRUE_COLOUR, alpha=0.45, lw=0, label="simulated (true)")
        ax.scatter(r, np.asarray(p, float), s=7, c=model_colour(name), alpha=0.6, lw=0, label=f"{name} (predicted)")
        set_title(ax, (titles or {}).get(name, name), fontsize=9)
        ax.set_ylim(0, 128)
        ax.grid(alpha=0.3)
        ax.set_xlabel("distance (m)")
        ax.set_ylabel("max dB (dB)")
        ax.legend(fontsize=6, loc="lower left", markerscale=2)
    set_suptitle(fig, f"Distance vs max dB on the held-out samples (N = {len(t)})", fontsize=10)
    return fig


@serialised
def distance_vs_db_png(distance_m: Any, true_db: Any, preds: Mapping[str, Any],
                       titles: Mapping[str, str] | None = None) -> bytes:
    """PNG bytes of :func:`distance_vs_db_figure` (same parameters)."""
    return png_bytes(distance_vs_db_figure(distance_m, true_db, preds, titles))


def _eps_axis(ax, grid_db: Sequence[float]) -> None:
    ax.set_xscale("log")
    ax.set_xlabel("epsilon (dB; 1 dB = 1/128 in normalised units)")
    ax.set_ylabel("epsilon-accuracy (fraction of samples)")
    ax.set_ylim(-0.02, 1.02)
    ax.set_xlim(min(grid_db) * 0.8, max(grid_db) * 1.25)
    ax.grid(alpha=0.3, which="both")
    for d in (1, 3, 5):
        ax.axvline(d, color="0.6", lw=0.8, ls=":")


def _eps_into(ax, metrics: Mapping[str, Any], names: Sequence[str], title: str) -> None:
    grid_db = [e * 128.0 for e in metrics["eps_grid"]]
    keys = metrics["eps_keys"]
    for name in names:
        m = metrics["models"][name]
        acc = [np.nan if m["eps_accuracy"][k] is None else m["eps_accuracy"][k] for k in keys]
        ax.plot(grid_db, acc, ms=3.5, lw=1.5, **model_style(name),
                label=f"{name} (MAE {fmt(m['mae_db'], 'mae_db')} dB)")
    noise = metrics["label_noise"]
    if noise.get("measured"):
        ax.plot(grid_db, [noise["perfect"][k] for k in keys], color="0.55", ls="--", lw=2.0, marker="",
                label=f"label-noise ceiling (measured sd {noise['sd_db']:.2f} dB)")
    _eps_axis(ax, grid_db)
    set_title(ax, title, fontsize=10)


@serialised
def eps_curves_figure(metrics: Mapping[str, Any], models: Sequence[str] | None = None,
                      title: str | None = None) -> Figure:
    """epsilon-accuracy curves of ``models`` (default all) of an ``evaluate_models`` result, one
    :func:`model_style` line each, plus the label-noise ceiling (dashed grey: a predictor of the noise-free label).

    Returns
    -------
    matplotlib Figure (one axes; one line per model, then the ceiling when it was measured)
    """
    fig = new_figure((9.0, 4.8), layout="constrained")
    ax = fig.add_subplot()
    names = list(models) if models is not None else list(metrics["models"])
    _eps_into(ax, metrics, names, title or f"epsilon-accuracy on the held-out samples (N = {metrics['n_samples']})")
    ax.legend(fontsize=7, bbox_to_anchor=(1.02, 1), loc="upper left", title="model", title_fontsize=8)
    return fig


@serialised
def eps_curves_png(metrics: Mapping[str, Any], models: Sequence[str] | None = None, title: str | None = None,
                   ax=None) -> bytes | None:
    """PNG bytes of :func:`eps_curves_figure`; with ``ax`` given, draws into it instead and returns None."""
    if ax is not None:
        names = list(models) if models is not None else list(metrics["models"])
        _eps_into(ax, metrics, names, title or "epsilon-accuracy")
        ax.legend(fontsize=7, loc="lower right")
        return None
    return png_bytes(eps_curves_figure(metrics, models, title))


def ablation_groups(networks: Mapping[str, str]) -> dict[str, list[str]]:
    """The ablation panels that can be drawn: title -> run names (in :data:`ABLATIONS` order) whose network
    belongs to the panel; panels with fewer than two runs are left out."""
    out = {}
    for title, nets in ABLATIONS.items():
        runs = [r for net in nets for r, n in networks.items() if n == net]
        if len(runs) >= 2:
            out[title] = runs
    return out


@serialised
def ablations_figure(metrics: Mapping[str, Any], groups: Mapping[str, Sequence[str]]) -> Figure | None:
    """One epsilon-accuracy panel per ablation group (title -> run names); None when ``groups`` is empty."""
    if not groups:
        return None
    fig = new_figure((5.2 * len(groups), 4.4), layout="constrained")
    axes = fig.subplots(1, len(groups), squeeze=False)
    for ax, (title, runs) in zip(axes[0], groups.items()):
        eps_curves_png(metrics, runs, title=title, ax=ax)
    return fig


@serialised
def ablations_png(metrics: Mapping[str, Any], groups: Mapping[str, Sequence[str]]) -> bytes | None:
    """PNG bytes of :func:`ablations_figure`; None when ``groups`` is empty."""
    fig = ablations_figure(metrics, groups)
    return None if fig is None else png_bytes(fig)


def distance_rows(sample_id: Sequence[str], distance_m: Any, true_db: Any,
                  preds: Mapping[str, Any]) -> list[dict[str, Any]]:
    """Long table for the distance-vs-dB plot: series (``true`` or a model), sample_id, distance_m, db."""
    r, t = np.asarray(distance_m, float), np.asarray(true_db, float)
    rows = [{"series": "true", "sample_id": s, "distance_m": float(a), "db": float(b)}
            for s, a, b in zip(sample_id, r, t)]
    for name, p in preds.items():
        rows += [{"series": name, "sample_id": s, "distance_m": float(a), "db": float(b)}
                 for s, a, b in zip(sample_id, r, np.asarray(p, float))]
    return rows


@serialised
def training_curves_figure(curves: Mapping[str, tuple[Sequence[float], Sequence[float]]]) -> Figure | None:
    """Validation MAE (dB) per epoch of each run (run -> (epochs, val MAE in dB)), one :func:`model_style` line
    per run with at least two epochs; None when no run has two."""
    short = [k for k, v in curves.items() if len(v[0]) < 2]
    curves = {k: v for k, v in curves.items() if len(v[0]) >= 2}
    if not curves:
        return None
    fig = new_figure((9.0, 4.4), layout="constrained")
    ax = fig.add_subplot()
    for name, (ep, mae) in curves.items():
        ax.plot(ep, mae, lw=1.4, ms=3, markevery=max(1, len(ep) // 12), **model_style(name), label=name)
    ax.set_xlabel("epoch")
    ax.set_ylabel("validation MAE (dB)")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7, bbox_to_anchor=(1.02, 1), loc="upper left", title="model", title_fontsize=8)
    left = f" (single-epoch runs not drawn: {', '.join(short)})" if short else ""
    set_title(ax, f"Training: validation MAE per epoch{left}", fontsize=10)
    return fig


@serialised
def training_curves_png(curves: Mapping[str, tuple[Sequence[float], Sequence[float]]]) -> bytes | None:
    """PNG bytes of :func:`training_curves_figure`; None when no run has two epochs."""
    fig = training_curves_figure(curves)
    return None if fig is None else png_bytes(fig)


@serialised
def listener_scatter_figure(rows: Sequence[Mapping[str, Any]], models: Sequence[str],
                            labels: Mapping[str, str] | None = None) -> Figure | None:
    """Predicted vs exact listener LAeq, one panel per action, one :func:`model_colour` per model (``models`` order).

    Parameters
    ----------
    rows : :func:`anavi.evaluation.listener.listener_rows` rows (``action``, ``model``, ``true_laeq_db``,
        ``pred_laeq_db``, dB(A))
    models : the models drawn; labels : model -> legend text (default: the name)

    Returns
    -------
    matplotlib Figure, or None without rows of those models.
    """
    actions = list(dict.fromkeys(r["action"] for r in rows))
    if not actions or not any(r["model"] in models for r in rows):
        return None
    fig = new_figure((3.8 * len(actions), 4.0), layout="constrained")
    axes = fig.subplots(1, len(actions), squeeze=False)
    for ax, action in zip(axes.flat, actions):
        sub = [r for r in rows if r["action"] == action]
        t_all = np.array([r["true_laeq_db"] for r in sub], float)
        lo, hi = float(np.nanmin(t_all)) - 3, float(np.nanmax(t_all)) + 3
        for m in models:
            mr = [r for r in sub if r["model"] == m]
            if not mr:
                continue
            t = np.array([r["true_laeq_db"] for r in mr], float)
            p = np.array([r["pred_laeq_db"] for r in mr], float)
            mae = float(np.mean(np.abs(p - t)))
            st = model_style(m)
            ax.scatter(t, p, s=9, alpha=0.6, lw=0, c=st["color"], marker=st["marker"],
                       label=f"{(labels or {}).get(m, m)} (MAE {mae:.2f} dB)")
            lo, hi = min(lo, float(np.nanmin(p)) - 3), max(hi, float(np.nanmax(p)) + 3)
        ax.plot([lo, hi], [lo, hi], color="0.4", lw=0.8, ls="--")
        ax.set_xlim(lo, hi)
        ax.set_ylim(lo, hi)
        ax.set_aspect("equal")
        set_title(ax, action, fontsize=9)
        ax.set_xlabel("simulated LAeq at the listener (dB(A))", fontsize=8)
        ax.set_ylabel("predicted LAeq (dB(A))", fontsize=8)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=6, loc="upper left", markerscale=2)
    set_suptitle(fig, "What the listener hears: predicted vs simulated dB(A) at the held-out listeners", fontsize=10)
    return fig


@serialised
def listener_scatter_png(rows: Sequence[Mapping[str, Any]], models: Sequence[str], labels: Mapping[str, str] | None = None
                         ) -> bytes | None:
    """PNG bytes of :func:`listener_scatter_figure`, or None without rows of those models."""
    fig = listener_scatter_figure(rows, models, labels)
    return None if fig is None else png_bytes(fig)


@serialised
def action_spectra_figure(names: Sequence[str], bands_hz: Sequence[float], band_la_db: Sequence[Sequence[float]],
                          laeq_db: Sequence[float]) -> Figure | None:
    """The actions' A-weighted octave spectra at 1 m in free field (one :func:`series_style` line per action),
    dB(A) per band; None without actions."""
    if not names:
        return None
    fig = new_figure((6.4, 3.8), layout="constrained")
    ax = fig.add_subplot()
    x = np.arange(len(bands_hz))
    for k, (name, lv, la) in enumerate(zip(names, band_la_db, laeq_db)):
        ax.plot(x, np.asarray(lv, float), ms=4, **series_style(k), label=f"{name} (LAeq {la:.1f} dB(A))")
    ax.set_xticks(x, [f"{fc:g}" if fc < 1000 else f"{fc / 1000:g}k" for fc in bands_hz])
    ax.set_xlabel("octave band centre (Hz)")
    ax.set_ylabel("band level at 1 m (dB(A))")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7)
    set_title(ax, "The actions' octave spectra (source recordings brought to 1 m)", fontsize=9)
    return fig


@serialised
def action_spectra_png(names: Sequence[str], bands_hz: Sequence[float], band_la_db: Sequence[Sequence[float]],
                       laeq_db: Sequence[float]) -> bytes | None:
    """PNG bytes of :func:`action_spectra_figure`; None without actions."""
    fig = action_spectra_figure(names, bands_hz, band_la_db, laeq_db)
    return None if fig is None else png_bytes(fig)
