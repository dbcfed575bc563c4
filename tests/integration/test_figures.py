"""The figures of the tiny run (the ``smoke`` fixture's copy ``a``) checked against the data they claim to show.

Each figure is rebuilt from the run's files with its ``*_figure`` builder (the Figure before it is saved) and
checked for: one series per model of the data, axis labels with units, the colour scale of a simulator/model
comparison spanning exactly those two maps, error maps on a scale symmetric about 0 dB, no empty panels.
"""

from __future__ import annotations

import csv
import json
import re
from pathlib import Path

import numpy as np
import pyarrow.parquet as pq
import pytest

from anavi.plotting import model_colour

UNIT = re.compile(r"\(.*(\bm\b|\bs\b|dB|Hz|%|fraction of samples|per dB)")


def _data(smoke) -> Path:
    return Path(smoke["a"]) / "data"


def _labelled(ax) -> None:
    for label in (ax.get_xlabel(), ax.get_ylabel()):
        assert label and (UNIT.search(label) or label == "epoch"), f"axis label without a unit: {label!r}"


def test_eps_accuracy_draws_one_line_per_model(smoke):
    from anavi.evaluation.plots import eps_curves_figure

    metrics = json.loads((_data(smoke) / "evaluate/evaluation.json").read_text())
    fig = eps_curves_figure(metrics)
    ax = fig.axes[0]
    models = list(metrics["models"])
    lines = [ln for ln in ax.get_lines() if not ln.get_label().startswith(("_", "label-noise"))]
    assert len(lines) == len(models)
    for ln, name in zip(lines, models):
        assert ln.get_label().startswith(name) and ln.get_color() == model_colour(name)
    assert {t.get_text().split(" (")[0] for t in ax.get_legend().get_texts()} >= set(models)
    _labelled(ax)


def test_training_curves_draw_every_run_with_two_epochs(smoke):
    from anavi.evaluation.plots import training_curves_figure

    curves = {}
    for f in sorted((_data(smoke) / "train").glob("*/metrics.csv")):
        rows = [r for r in csv.DictReader(f.open()) if r.get("val_mae_db") not in (None, "", "nan")]
        curves[f.parent.name] = ([int(r["epoch"]) for r in rows], [float(r["val_mae_db"]) for r in rows])
    fig = training_curves_figure(curves)
    drawn = [k for k, v in curves.items() if len(v[0]) >= 2]
    if not drawn:
        assert fig is None
        return
    ax = fig.axes[0]
    assert [ln.get_label() for ln in ax.get_lines()] == drawn
    _labelled(ax)
    assert "dB" in ax.get_ylabel()


def test_distance_vs_db_has_one_panel_per_model(smoke):
    from anavi.evaluation.plots import distance_vs_db_figure

    df = pq.read_table(_data(smoke) / "evaluate/predictions.parquet").to_pandas()
    models = list(dict.fromkeys(df.model))
    first = df[df.model == models[0]].sort_values("sample_id")
    preds = {m: df[df.model == m].sort_values("sample_id").pred_db.to_numpy() for m in models}
    fig = distance_vs_db_figure(first.distance_m, first.true_db, preds)
    assert len(fig.axes) == len(models)  # no empty panels
    for ax, m in zip(fig.axes, models):
        assert len(ax.collections) == 2 and ax.get_title().startswith(m)
        assert ax.get_xlabel() == "distance (m)" and "dB" in ax.get_ylabel()


def test_label_histogram_has_one_series_per_split(smoke):
    from anavi.acoustics.label_histogram import label_histogram_figure

    rows = list(csv.DictReader((_data(smoke) / "evaluate/plots/label_histogram.csv").open()))
    splits = list(dict.fromkeys(r["series"] for r in rows))
    rng = np.random.default_rng(0)
    fig = label_histogram_figure({s: rng.uniform(40, 100, 50) for s in splits})
    ax = fig.axes[0]
    assert len(ax.patches) == len(splits)
    _labelled(ax)


def _maps(smoke):
    from anavi.maps.levelmap import LevelMap
    from anavi.scenes.navigability import NavGrid

    d = _data(smoke)
    index = json.loads((d / "maps/maps.json").read_text())
    entry = index["maps"][0]
    sim = LevelMap.load_npz(d / "maps" / entry["file"])
    grid = NavGrid.load_npz(d / "poses/grids" / f"{entry['scene_id']}.npz")
    return grid, sim


def test_map_comparison_scales_come_from_the_simulator_and_that_model(smoke):
    from anavi.maps.pictures import map_figure

    grid, sim = _maps(smoke)
    rng = np.random.default_rng(1)
    near = sim.with_values(sim.max_db + rng.normal(0.0, 2.0, len(sim)), "near")
    far = sim.with_values(sim.max_db + 25.0, "far")
    fig = map_figure(grid, [sim, near, far], ["simulator", "near", "far"], reference=sim)
    images = {im.get_gid(): im for ax in fig.axes for im in ax.images if im.get_gid()}
    for k, model in enumerate((near, far)):
        both = np.concatenate([sim.max_db, model.max_db])
        both = both[np.isfinite(both)]
        for who in ("simulator", model.source):
            norm = images[f"level:{k}|{who}"].norm
            assert (norm.vmin, norm.vmax) == pytest.approx((both.min(), both.max()))
        err = images[f"error:{k}|{model.source} - simulator"].norm
        assert err.vmin == pytest.approx(-err.vmax) and err.vmax > 0
        d = (model.max_db - sim.max_db)[np.isfinite(model.max_db - sim.max_db)]
        assert err.vmax == pytest.approx(max(0.1, np.abs(d).max()))
    panels = [ax for ax in fig.axes if ax.images]
    assert len(panels) == 6  # simulator, model, error per row: no empty panel
    for ax in panels:
        assert ax.get_xlabel() == "x (m)" and ax.get_ylabel() == "y (m)"
    bars = [ax for ax in fig.axes if not ax.images and ax.get_ylabel()]
    assert bars and all("dB" in ax.get_ylabel() for ax in bars)  # colour bars with units


def test_pareto_labels_do_not_overlap(smoke):
    from anavi.planning.picture import pareto_figure

    path = _data(smoke) / "plan/pareto.csv"
    num = ("noise_lambda", "time_overhead_pct", "d_exposure_db", "d_peak_db")
    rows = [{k: (float(v) if k in num else v) for k, v in r.items()} for r in csv.DictReader(path.open())]
    fig = pareto_figure(rows, 1.0)
    ax = fig.axes[0]
    sources = list(dict.fromkeys(r["source"] for r in rows))
    assert [ln.get_label() for ln in ax.get_lines() if ln.get_label().endswith(" cost")] == [f"{s} cost" for s in sources]
    pts = [ax.transData.transform(t.xy) for t in ax.texts]
    assert pts
    assert all(np.hypot(*(a - b)) >= 14.0 for i, a in enumerate(pts) for b in pts[i + 1:])
    _labelled(ax)


def test_contact_sheet_is_drawn_large_enough_for_its_captions(smoke):
    import io

    from PIL import Image

    from anavi.vision import contact_sheet

    with Image.open(_data(smoke) / "views/contact_sheet.png") as im:
        assert im.width >= 1000  # the tiny run's small renders are scaled up too
    pano = np.full((32, 4 * 48, 3), 128, np.uint8)
    ego = np.full((32, 48, 3), 90, np.uint8)
    png = contact_sheet([("scene pose " * 8, pano)], [("sample: listener at bearing 12 deg, 1.0 m", ego, 12.0)])
    with Image.open(io.BytesIO(png)) as im:
        k = -(-1000 // pano.shape[1])  # the smallest scale that makes the panorama 1000 px wide
        assert im.width == k * pano.shape[1] + 16
        assert im.height > k * (pano.shape[0] + ego.shape[0]) + 3 * 16  # captions wrap onto more lines
