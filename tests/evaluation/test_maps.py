"""The evaluate stage's acoustic-maps part on a tiny maps folder: model maps of the chosen runs beside the
simulator's, error numbers, pictures, and the ``maps`` entry of evaluation.json."""

import json

import numpy as np
import pytest
from PIL import Image

from anavi import stages
from anavi.config import EvaluateParams
from anavi.evaluation.map_metrics import loud_scores, map_errors, maps_metrics
from anavi.maps import load_maps
from anavi.maps.index import load_index
from anavi.models.baselines import heuristic_db
from tests.support.tables import make_maps, make_project


@pytest.fixture(scope="module")
def project(tmp_path_factory):
    root = tmp_path_factory.mktemp("evaluate-maps")
    return {**make_project(root, runs=("heuristic", "pano")), **make_maps(root)}


def test_map_models_must_be_evaluated(project):
    free = EvaluateParams(primary=[], reference_candidates=[])
    units = stages.plan_evaluate(free, None, project["train"])
    assert stages.plan_map_scenes(free, units, project["maps"]) == ["rooms_test"]
    with pytest.raises(KeyError, match="evaluate.map_models: 'pano_ce16' is not an evaluated model"):
        stages.plan_map_scenes(EvaluateParams(map_models=["pano_ce16"]), units, project["maps"])


def test_map_scene_rows_pictures_and_metrics(project, tmp_path):
    cfg = EvaluateParams(map_models=["pano", "heuristic"], mark_db=60.0, bootstrap=50, primary=[],
                         reference_candidates=[])
    units = stages.plan_evaluate(cfg, None, project["train"])
    rows = stages.map_scene("rooms_test", cfg, dict(units), project["maps"], project["map_poses"],
                            project["map_scenes"], tmp_path)
    sims = load_maps(project["maps"], scene_id="rooms_test")
    assert len(sims) == 2 and len(rows) == 2 * len(sims)
    assert [(r["map_id"], r["model"]) for r in rows] == [(s.map_id, m) for s in sims for m in ("pano", "heuristic")]
    for sim in sims:
        # the heuristic's map error, recomputed from the simulator map's own geometry
        h = next(r for r in rows if r["map_id"] == sim.map_id and r["model"] == "heuristic")
        pred = np.clip(heuristic_db(sim.distance_m), 0, 128)
        ok = np.isfinite(sim.max_db)
        assert h["n_cells"] == ok.sum()
        assert h["mae_db"] == pytest.approx(np.abs(pred - sim.max_db)[ok].mean(), abs=1e-4)  # float32 model
        assert h["bias_db"] == pytest.approx((pred - sim.max_db)[ok].mean(), abs=1e-4)
        assert h["loud_cells_true"] == int((sim.max_db[ok] >= 60.0).sum())
        # the scene's spacing as the maps index records it: 1.0 m asked, widened to keep at most 12 cells
        index = next(e for e in load_index(project["maps"])["scenes"] if e["scene_id"] == "rooms_test")
        assert h["spacing_m"] == index["spacing_m"] > 1.0
        with Image.open(tmp_path / "maps" / f"{sim.map_id}.png") as im:
            assert im.format == "PNG" and im.width > 600
    m = stages.maps_metrics(cfg, rows)
    assert list(m["by_model"]) == ["pano", "heuristic"] and m["mark_db"] == 60.0
    assert m["by_model"]["heuristic"]["n_cells"] == sum(r["n_cells"] for r in rows if r["model"] == "heuristic")
    json.dumps(m, allow_nan=False)

    results = [stages.predict_run(r, ck, project["labels"], project["views"], "test") for r, ck in units]
    metrics = stages.finish_evaluate(cfg, results, project["labels"], project["poses"], tmp_path, maps=m)
    on_disk = json.loads((tmp_path / "evaluation.json").read_text())
    assert on_disk["maps"] == m == metrics["maps"]
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert "tables/maps.md" in summary["files"] and f"maps/{sims[0].map_id}.png" in summary["files"]


def test_map_errors_on_known_cells():
    """Four cells, one without a model value: errors over the three others, loud cells at >= 80 dB."""
    sim = np.array([70.0, 82.0, 90.0, 60.0])
    pred = np.array([72.0, 78.0, 91.0, np.nan])
    e = map_errors(sim, pred - sim, pred, mark_db=80.0)
    assert e["n_cells"] == 3
    assert e["mae_db"] == pytest.approx((2 + 4 + 1) / 3)
    assert e["rmse_db"] == pytest.approx(np.sqrt((4 + 16 + 1) / 3))
    assert e["bias_db"] == pytest.approx((2 - 4 + 1) / 3)
    # loud in the simulator: 82, 90; in the model: 91 (90's cell); both: that one cell
    assert (e["loud_cells_true"], e["loud_cells_pred"], e["loud_cells_both"]) == (2, 1, 1)
    assert e["loud_precision"] == 1.0  # the one cell the model calls loud is loud
    assert e["loud_recall"] == 0.5  # it finds 1 of the simulator's 2 loud cells
    quiet = map_errors(sim[:1], pred[:1] - sim[:1], pred[:1], mark_db=80.0)
    assert np.isnan(quiet["loud_precision"]) and np.isnan(quiet["loud_recall"]) and quiet["n_cells"] == 1
    none = map_errors(sim[3:], pred[3:] - sim[3:], pred[3:], mark_db=80.0)
    assert none["n_cells"] == 0 and np.isnan(none["mae_db"]) and none["loud_cells_pred"] == 0


def test_loud_precision_and_recall_by_hand():
    """The mark is inclusive; precision is n/a when the model calls nothing loud, recall when the simulator
    has no loud cell (the maps of the default's scenes: at most 93.4 dB against the 96 dB mark)."""
    sim = np.array([96.0, 95.9, 97.0, 80.0, 99.0])
    pred = np.array([95.0, 96.0, 98.0, 96.5, 100.0])
    e = map_errors(sim, pred - sim, pred, mark_db=96.0)
    # simulator loud: 96.0, 97.0, 99.0 (3); model loud: 96.0, 98.0, 96.5, 100.0 (4); both: cells 2 and 4 (2)
    assert (e["loud_cells_true"], e["loud_cells_pred"], e["loud_cells_both"]) == (3, 4, 2)
    assert e["loud_precision"] == pytest.approx(2 / 4) and e["loud_recall"] == pytest.approx(2 / 3)
    # no loud simulator cell, a model that calls every cell loud (the heuristic's case): precision 0, recall n/a
    quiet_sim = np.array([90.0, 93.4, 88.0])
    e = map_errors(quiet_sim, np.full(3, 30.0), quiet_sim + 30.0, mark_db=96.0)
    assert (e["loud_cells_true"], e["loud_cells_pred"], e["loud_cells_both"]) == (0, 3, 0)
    assert e["loud_precision"] == 0.0 and np.isnan(e["loud_recall"])
    # neither has a loud cell: both n/a
    e = map_errors(quiet_sim, np.full(3, -1.0), quiet_sim - 1.0, mark_db=96.0)
    assert np.isnan(e["loud_precision"]) and np.isnan(e["loud_recall"])
    assert loud_scores(0, 0, 0)[0] != loud_scores(0, 0, 0)[0]  # NaN, NaN
    assert loud_scores(4, 2, 1) == (0.5, 0.25)


def test_maps_metrics_sum_the_counts_before_dividing():
    """Per model, precision and recall are those of the summed counts over maps, not a mean of the maps'."""
    rows = [{"map_id": f"m{k}", "model": "pano", "n_cells": 10, "mae_db": 1.0, "rmse_db": 1.0, "bias_db": 0.0,
             "loud_cells_true": t, "loud_cells_pred": p, "loud_cells_both": b}
            for k, (t, p, b) in enumerate(((4, 1, 1), (0, 3, 0), (0, 0, 0)))]
    m = maps_metrics(EvaluateParams(map_models=["pano"]), rows)["by_model"]["pano"]
    assert (m["loud_cells_true"], m["loud_cells_pred"], m["loud_cells_both"]) == (4, 4, 1)
    assert m["loud_precision"] == 0.25 and m["loud_recall"] == 0.25
    none = maps_metrics(EvaluateParams(map_models=["pano"]), rows[2:])["by_model"]["pano"]
    assert none["loud_precision"] is None and none["loud_recall"] is None  # JSON: n/a
