"""The evaluate stage's glue on a tiny project: which runs, predictions, and every output file."""

import csv
import io
import json

import numpy as np
import pytest
from PIL import Image

from anavi import stages
from anavi.config import EvaluateParams, TrainParams
from anavi.evaluation.metrics import compact_metrics, fmt, summary
from anavi.io import read_table
from tests.support.tables import RUNS, make_project


@pytest.fixture(scope="module")
def project(tmp_path_factory):
    return make_project(tmp_path_factory.mktemp("evaluate"))


@pytest.fixture(scope="module")
def evaluated(project):
    cfg = EvaluateParams(bootstrap=100, primary=["pano", "ego"], reference_candidates=["dislinreg", "dirdismlp"])
    units = stages.plan_evaluate(cfg, None, project["train"])
    results = [stages.predict_run(r, ck, project["labels"], project["views"], "test") for r, ck in units]
    out = project["evaluate"]
    metrics = stages.finish_evaluate(cfg, results, project["labels"], project["poses"], out)
    return cfg, results, metrics, out


def test_plan_evaluate_order_and_errors(project):
    train = project["train"]
    free = {"primary": [], "reference_candidates": []}  # nothing pre-registered
    assert [r for r, _ in stages.plan_evaluate(EvaluateParams(**free), None, train)] == sorted(RUNS)
    tp = TrainParams(models={"pano": {}, "heuristic": {}})
    assert [r for r, _ in stages.plan_evaluate(EvaluateParams(**free), tp, train)] == ["pano", "heuristic"]
    assert [r for r, _ in stages.plan_evaluate(EvaluateParams(models=["ego"], **free), tp, train)] == ["ego"]
    with pytest.raises(FileNotFoundError, match=r"pano_ce16/best.pt: no checkpoint of model 'pano_ce16'"):
        stages.plan_evaluate(EvaluateParams(models=["pano_ce16"], **free), None, train)
    with pytest.raises(FileNotFoundError, match="no trained model"):
        stages.plan_evaluate(EvaluateParams(**free), None, project["train"] / "nothing")
    # the pre-registered models and the reference's candidates must be evaluated: a claim cannot go missing
    with pytest.raises(KeyError, match="evaluate.primary: 'look_rgb' is not an evaluated model"):
        stages.plan_evaluate(EvaluateParams(), None, train)
    with pytest.raises(KeyError, match="evaluate.reference_candidates: 'distance_law'"):
        stages.plan_evaluate(EvaluateParams(primary=["pano"]), None, train)


def test_read_samples_joins_poses(project):
    samples, labels, calls = stages.read_samples(project["labels"], project["poses"], "test")
    assert len(samples) == labels.num_rows == 2 * 6 * 4 and calls == 1
    assert set(samples.scene_id) == {"home_0003", "office_0004"}
    assert samples.line_of_sight.any() and not samples.line_of_sight.all()
    np.testing.assert_allclose(samples.true_db, labels.column("max_db").to_numpy())


def test_outputs_exist_and_agree(evaluated):
    _, _, metrics, out = evaluated
    stage_summary = json.loads((out / "summary.json").read_text())
    for f in stage_summary["files"]:
        assert (out / f).is_file(), f
    for name in ("metrics.json", "evaluation.json", "predictions.parquet", "tables/models.md", "tables/models.csv",
                 "tables/vs_baselines.md", "tables/by_distance.csv", "tables/by_scene.md", "tables/ablations.md",
                 "plots/distance_vs_db.png", "plots/eps_accuracy.png", "plots/ablations.png",
                 "plots/label_histogram.png", "plots/eps_accuracy.csv", "plots/distance_vs_db.csv",
                 "plots/label_histogram.csv"):
        assert name in stage_summary["files"], name
    on_disk = json.loads((out / "evaluation.json").read_text())
    assert on_disk == metrics and list(on_disk["models"]) == sorted(RUNS)
    assert json.loads((out / "metrics.json").read_text()) == compact_metrics(metrics)
    # evaluation.json recomputed from predictions.parquet
    pred = read_table(out / "predictions.parquet", stages.PREDICTIONS).to_pandas()
    assert len(pred) == len(RUNS) * 48
    for run, g in pred.groupby("model"):
        s = summary(g["true_db"], g["pred_db"])
        assert on_disk["models"][run]["mae_db"] == pytest.approx(s["mae_db"], abs=1e-6)
        assert on_disk["models"][run]["acc_3db"] == pytest.approx(s["acc_3db"], abs=1e-6)
    np.testing.assert_allclose(pred["error_db"], pred["pred_db"] - pred["true_db"])
    # heuristic predictions are the closed form
    h = pred[pred["model"] == "heuristic"]
    np.testing.assert_allclose(h["pred_db"], np.clip(120 - 20 * np.log10(h["distance_m"]), 0, 128), atol=1e-4)
    # the vision models are compared with both distance baselines
    assert set(on_disk["models"]["pano"]["vs_baselines"]) == {"heuristic", "dislinreg", "dirdismlp"}
    assert on_disk["labels"]["all"]["n"] == 4 * 6 * 4



def test_dvc_metrics_are_one_small_file_per_model(evaluated):
    """``dvc metrics show`` prints one row per file: metrics/<model>.json, the same few keys each (MAE, accuracy
    within 1/3/5 dB, the ratio to the claims' reference and its scene-bootstrap interval), equal to metrics.json
    and evaluation.json."""
    from anavi.evaluation.dvc_metrics import MODEL_METRIC_KEYS

    _, _, metrics, out = evaluated
    compact = json.loads((out / "metrics.json").read_text())
    ref = compact["reference"]
    assert ref in ("dislinreg", "dirdismlp")
    files = sorted((out / "metrics").iterdir())
    assert [f.name for f in files] == sorted(f"{run}.json" for run in RUNS)
    listed = json.loads((out / "summary.json").read_text())["files"]
    for f in files:
        run, row = f.stem, json.loads(f.read_text())
        assert f"metrics/{f.name}" in listed
        assert list(row) == list(MODEL_METRIC_KEYS) and len(row) == 8
        assert {k: row[k] for k in compact["models"][run]} == compact["models"][run]
        ci = metrics["models"][run]["vs_baselines"].get(ref, {}).get("ratio_ci95") or [None, None]
        assert [row["ratio_ci95_low"], row["ratio_ci95_high"]] == ci  # two test scenes: no interval here
        if run == ref:
            assert row["ratio_vs_reference"] == 1.0 and row["ratio_ci95_low"] is None is row["ratio_ci95_high"]

def test_pictures_are_pngs_with_both_colours(evaluated):
    *_, out = evaluated
    with Image.open(out / "plots" / "distance_vs_db.png") as im:
        rgb = np.asarray(im.convert("RGB")).reshape(-1, 3).astype(int)
    r, g, b = rgb.T
    blueish = (b > r + 60) & (b > g + 20)  # tab:blue points (true labels), alpha-blended on white
    reddish = (r > g + 60) & (r > b + 60)  # tab:red points (predictions)
    assert blueish.sum() > 50 and reddish.sum() > 50
    for name in ("eps_accuracy", "ablations", "label_histogram"):
        with Image.open(out / "plots" / f"{name}.png") as im:
            assert im.width > 400 and im.height > 200


def test_dvc_plot_csvs_are_long_tables_with_series(evaluated):
    _, _, metrics, out = evaluated
    with (out / "plots" / "eps_accuracy.csv").open() as fh:
        rows = list(csv.DictReader(fh))
    series = {r["series"] for r in rows}
    assert set(RUNS) <= series and "label_noise_perfect" in series
    assert len(rows) == (len(RUNS) + 2) * len(metrics["eps_grid"])
    with (out / "plots" / "distance_vs_db.csv").open() as fh:
        rows = list(csv.DictReader(fh))
    assert {r["series"] for r in rows} == {"true", *RUNS} and len(rows) == 48 * (len(RUNS) + 1)
    head = (out / "plots" / "label_histogram.csv").read_text().splitlines()[0]
    assert head == "series,db,count,density"


def test_tables_match_metrics(evaluated):
    _, _, metrics, out = evaluated
    lines = (out / "tables" / "models.md").read_text().splitlines()
    header = [c.strip() for c in lines[0].strip("|").split("|")]
    for line in lines[2:]:
        cells = dict(zip(header, (c.strip() for c in line.strip("|").split("|"))))
        m = metrics["models"][cells["model"]]
        assert cells["mae_db"] == fmt(m["mae_db"], "mae_db")
        assert cells["acc_1db"] == fmt(m["acc_1db"], "acc_1db")
    rows = list(csv.DictReader(io.StringIO((out / "tables" / "by_scene.csv").read_text())))
    assert {r["group"] for r in rows} == {"home_0003", "office_0004"}


def test_predict_encodes_once_per_image_and_equals_per_sample_forward(project):
    import torch

    from anavi.models.data import AnpDataset, load_split
    from anavi.models.predict import load_checkpoint, predict

    for run in ("pano", "ego"):
        model, spec = load_checkpoint(project["train"] / run / "best.pt")
        ds = AnpDataset(*load_split(project["labels"], project["views"], "test"), spec)
        batch = ds.__getitems__(list(range(len(ds))))
        with torch.no_grad():
            direct = np.clip(model(batch["dirdis"], batch["image"])[:, 0].double().numpy() * 128, 0, 128)
        np.testing.assert_allclose(predict(model, ds, device="cpu"), direct, atol=1e-4)
