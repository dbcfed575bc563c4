"""The report's wording: each sentence that explains a number exists and its numbers equal the outputs they
were computed from (train summaries, predictions, labels, plan results, maps, recordings), recomputed here."""

import json
import re

import numpy as np
import pyarrow.parquet as pq
import pytest

from anavi import stages
from anavi.config import EvaluateParams, Params
from anavi.evaluation.metrics import fmt
from anavi.models.data import load_split
from anavi.planning.evaluate import at_budget, budget_comparisons, pareto_points, summarise
from anavi.report import quality_section
from anavi.report.build import build_report
from anavi.report.inputs import ReportInputs
from anavi.report.recordings_section import comparison_sentence
from anavi.report.render import render_markdown
from tests.support.tables import md_tables

IMAGE_NETWORKS = ("pano", "ego")


def _md(inp: ReportInputs) -> str:
    return render_markdown(build_report(inp, "t"))


@pytest.fixture(scope="module")
def built(project):
    inp = stages.read_report_inputs(Params(), project["evaluate"], project["train"])
    return inp, _md(inp)


def test_encoder_of_every_image_model_is_stated_from_its_train_summary(project, built):
    _, md = built
    line = next(x for x in md.splitlines() if x.startswith("- **Image encoders**"))
    stated = {}
    for group in line.split(": ", 1)[1].split(". Frozen:")[0].split("; "):
        names, how = group.rsplit(": ", 1)
        stated.update({n.strip("` "): how for n in names.split(", ")})
    metrics = json.loads((project["evaluate"] / "evaluation.json").read_text())
    image = [r for r, m in metrics["models"].items() if m["network"] in IMAGE_NETWORKS]
    assert sorted(stated) == sorted(image)
    specs = json.loads((project["evaluate"] / "summary.json").read_text())["specs"]  # the fixture has no train summary
    for run in image:
        spec = specs[run]
        weights = {"none": "random initialisation", "sim": "pretrained on our renders", "imagenet": "ImageNet weights"}
        want = f"{weights[spec['weights']]}, {'frozen' if spec['frozen'] else 'trained end to end'}"
        assert stated[run] == want, run
    random_frozen = [r for r in image if stated[r] == "random initialisation, frozen"]
    assert random_frozen and ("see the images through fixed random features" in line)  # the fixture's pano / ego


def test_a_fine_tuned_pretrained_encoder_is_said_so(project):
    metrics = json.loads((project["evaluate"] / "evaluation.json").read_text())
    inp = stages.read_report_inputs(Params(), project["evaluate"], project["train"])
    inp.train = {r: {"spec": {"name": m["network"], "weights": "sim", "frozen": False}}
                 for r, m in metrics["models"].items() if r != "ego"}  # a train summary's spec wins
    line = next(x for x in _md(inp).splitlines() if x.startswith("- **Image encoders**"))
    assert "`pano`: pretrained on our renders, trained end to end" in line
    assert "`ego`: random initialisation, frozen" in line  # the evaluate stage's spec where no summary is


def test_baseline_biases_equal_the_predictions_and_name_their_cause(project, built):
    _, md = built
    pred = pq.read_table(project["evaluate"] / "predictions.parquet").to_pandas()
    for run, network in (("heuristic", "heuristic"), ("dislinreg", "dislinreg")):
        p = pred[pred["model"] == run]
        bias = float((p["pred_db"] - p["true_db"]).mean())
        way = "too loud" if bias > 0 else "too quiet"
        sentence = next(x for x in md.splitlines() if x.startswith(f"- `{run}` predicts"))
        assert f"predicts {way} on the `test` split: bias {bias:+.2f} dB" in sentence
        assert f"over {len(p)} samples" in sentence
        share = abs(bias) / float((p["pred_db"] - p["true_db"]).abs().mean())
        assert (f"|bias| is {share:.3f} of its MAE, so its error is mostly this constant offset" in sentence) == (
            share >= quality_section.OFFSET_SHARE)
        assert quality_section.BASELINE_CAUSES[network] in sentence
    heur = next(x for x in md.splitlines() if x.startswith("- `heuristic` predicts"))
    assert "free-field 1/r law" in heur and "reverberant field" in heur


def test_split_difference_equals_the_labels(project, built):
    _, md = built
    means = {s: float(np.mean(load_split(project["labels"], None, s)[0].column("max_db").to_numpy()))
             for s in ("train", "val", "test")}
    pred = pq.read_table(project["evaluate"] / "predictions.parquet").to_pandas()
    pred = pred[pred["network"] != "heuristic"]
    bias = (pred["pred_db"] - pred["true_db"]).groupby(pred["model"]).mean()
    line = next(x for x in md.splitlines() if "**Every fitted model is biased" in x or "**Bias on `test`.**" in x)
    assert f"the `test` labels average {fmt(means['test'], '_db')} dB against {fmt(means['val'], '_db')} dB on `val`" \
        in line
    assert f"(test − val {means['test'] - means['val']:+.2f} dB; `train` {fmt(means['train'], '_db')} dB)" in line
    assert f"{bias.min():+.2f} to {bias.max():+.2f} dB" in line
    same = (bias > 0).all() or (bias < 0).all()
    assert ("**Every fitted model is biased the same way on `test`:**" in line) == bool(same)


def test_split_sentence_when_every_model_is_too_loud_on_quieter_test_scenes():
    models = {"heuristic": {"network": "heuristic", "bias_db": 30.0}, "a": {"network": "pano", "bias_db": 2.0},
              "b": {"network": "dislinreg", "bias_db": 5.0}}
    metrics = {"split": "test", "models": models,
               "labels": {"train": {"mean_db": 82.0}, "val": {"mean_db": 88.0}, "test": {"mean_db": 79.5}}}
    text = quality_section.split_sentence(metrics)
    assert text.startswith("**Every fitted model is biased the same way on `test`:** all 2 predict too loud "
                           "(bias +2.00 to +5.00 dB), in line with the split: the `test` scenes are quieter")
    assert "(test − val -8.50 dB; `train` 82.00 dB)" in text
    models["a"]["bias_db"] = -1.0
    assert quality_section.split_sentence(metrics).startswith("**Bias on `test`.** The fitted models' biases range from "
                                                      "-1.00 to +5.00 dB (1 of 2 too loud)")


def _plan_rows(n_triples: int = 12, seed: int = 0) -> list[dict]:
    """Per-triple plan results of three sources over the params' lambda grid: ``simulator`` 1 dB quieter
    than ``distance`` at every lambda, ``anp`` equal to ``distance`` up to noise."""
    rng = np.random.default_rng(seed)
    grid = Params().plan.lambda_grid
    rows = []
    for t in range(n_triples):
        rows.append({"triple": t, "source": "shortest", "noise_lambda": 0.0, "main": False, "feasible": True,
                     "time_s": 10.0, "length_m": 10.0, "exposure_db": 50.0, "peak_db": 45.0, "time_overhead_pct": 0.0,
                     "d_exposure_db": 0.0, "d_peak_db": 0.0, "predicted_exposure_db": 50.0,
                     "insample_d_exposure_db": 0.0, "path_changed": False})
        for src, offset in (("simulator", -1.0), ("anp", 0.0), ("distance", 0.0)):
            for k, lam in enumerate([*grid, Params().plan.noise_lambda]):
                main = k == len(grid)
                d = -0.3 * np.log10(1 + lam * 1e4) + offset + rng.normal(0, 0.3)
                over = 20.0 * np.log10(1 + lam * 1e4)
                rows.append({"triple": t, "source": src, "noise_lambda": lam, "main": main, "feasible": True,
                             "time_s": 10 * (1 + over / 100), "length_m": 10.0, "exposure_db": 50 + d, "peak_db": 45.0,
                             "time_overhead_pct": over, "d_exposure_db": d, "d_peak_db": 0.0,
                             "predicted_exposure_db": 50 + d, "insample_d_exposure_db": d, "path_changed": True})
    return rows


def test_budget_comparisons_equal_at_budget_and_find_the_quieter_source():
    rows = _plan_rows()
    comps = budget_comparisons(rows, n_boot=400, seed=1)
    budget = at_budget(pareto_points(rows))
    for pair, levels in comps.items():
        a, b = pair.split("_vs_")
        for level, c in levels.items():
            assert c["d_exposure_db"] == pytest.approx(budget[a][level] - budget[b][level], abs=1e-12)
            lo, hi = c["ci95_db"]
            assert lo <= c["d_exposure_db"] <= hi
            want = f"{a}_quieter" if hi < 0 else f"{b}_quieter" if lo > 0 else "not_significant"
            assert c["verdict"] == want
    assert all(c["verdict"] == "simulator_quieter" for c in comps["simulator_vs_distance"].values())
    # anp and distance differ by noise only: not significant at most budgets
    assert sum(c["verdict"] == "not_significant" for c in comps["anp_vs_distance"].values()) >= 4


def test_plan_beats_claim_carries_its_intervals_and_speeds_lambdas_read_from_params(project, tmp_path):
    rows = _plan_rows()
    cfg = Params().plan
    summary = {"n_triples": 12, "noise_lambda": cfg.noise_lambda, "judge_independent": True,
               "actions": [{"name": a.name, "speed_m_s": a.speed_m_s, "source_db": a.source_db, "level_from": "params"}
                           for a in cfg.actions],
               **summarise(rows, n_boot=400, seed=3), "pareto": pareto_points(rows)}
    (tmp_path / "summary.json").write_text(json.dumps(summary))
    inp = stages.read_report_inputs(Params(), project["evaluate"], None, None, tmp_path)
    md = _md(inp)
    budget, comps = summary["at_time_budget"], summary["budget_comparisons"]["anp_vs_distance"]
    wins = sum(budget["anp"][lv] < budget["distance"][lv] for lv in budget["anp"])
    sig = sum(budget["anp"][lv] < budget["distance"][lv] and comps[lv]["verdict"] == "anp_quieter" for lv in comps)
    assert (f"The vision-informed (`anp`) cost beats the distance cost at {wins} of {len(budget['anp'])} time budgets, "
            f"significantly (95 % interval below 0) at {sig} of them.") in md
    for lv, c in comps.items():
        lo, hi = c["ci95_db"]
        word = "not significant" if lo <= 0 <= hi else "significant"
        assert f"{lv}: {c['d_exposure_db']:+.2f} dB [{lo:+.2f}, {hi:+.2f}] {word}" in md
    # the matched operating point: each source's best exposure change within each time budget
    matched = next(t for t in md_tables(md) if t and "`anp`: exposure change (dB)" in t[0])
    assert [r["`anp`: exposure change (dB)"] for r in matched] == [fmt(v, "_db") for v in budget["anp"].values()]
    # every pair at every budget: the first rows in the text (the model against distance), all in the appendix
    pairs = [t for t in md_tables(md) if t and "sources" in t[0] and "time budget" in t[0]]
    assert [r["sources"] for r in pairs[0]] == ["anp − distance"] * len(budget["anp"])
    table = max(pairs, key=len)
    assert len(table) == 3 * len(budget["anp"]) and md.index("## Appendix") < md.rindex("anp − distance")
    for row in table:
        a, b = row["sources"].split(" − ")
        c = summary["budget_comparisons"][f"{a}_vs_{b}"][row["time budget"]]
        assert row["difference (dB)"] == fmt(c["d_exposure_db"], "_db")
        assert (row["95 % low (dB)"], row["95 % high (dB)"]) == tuple(fmt(x, "_db") for x in c["ci95_db"])
        assert row["verdict"] == c["verdict"].replace("_", " ")
    actions = next(t for t in md_tables(md) if t and "planner's speed (m/s)" in t[0])
    assert [float(r["planner's speed (m/s)"]) for r in actions] == [a.speed_m_s for a in cfg.actions]  # 0.25, not 0.2
    pareto = next(t for t in md_tables(md) if t and "lambda" in t[0] and "cost source" in t[0])
    for src in ("anp", "distance", "simulator"):
        lams = [r["lambda"] for r in pareto if r["cost source"] == src]
        assert [float(x) for x in lams] == sorted(cfg.lambda_grid)  # 0.0001 and 0.0003 print as they are
        assert len(set(lams)) == len(lams)


def test_loud_precision_and_recall_are_na_with_their_reason(project):
    rows = [{"map_id": f"rooms-{k}-0", "scene_id": "rooms", "kind": k, "model": m, "network": m, "n_cells": 10,
             "mae_db": 4.0, "rmse_db": 5.0, "bias_db": 1.0, "loud_cells_true": 0, "loud_cells_pred": loud,
             "loud_cells_both": 0, "loud_precision": 0.0 if loud else float("nan"), "loud_recall": float("nan")}
            for k in ("fixed_listener", "fixed_robot") for m, loud in (("pano", 0), ("heuristic", 3))]
    maps = stages.maps_metrics(EvaluateParams(), rows)
    assert maps["by_model"]["pano"]["loud_precision"] is None and maps["by_model"]["pano"]["loud_recall"] is None
    assert maps["by_model"]["heuristic"]["loud_precision"] == 0.0 and maps["by_model"]["heuristic"]["loud_recall"] is None
    inp = stages.read_report_inputs(Params(), project["evaluate"], None)
    inp.maps = maps
    md = _md(inp)
    by_model = {r["model"]: r for r in next(t for t in md_tables(md) if t and "precision of loud cells" in t[0])}
    assert (by_model["pano"]["precision of loud cells"], by_model["pano"]["recall of loud cells"]) == ("n/a", "n/a")
    assert (by_model["heuristic"]["precision of loud cells"], by_model["heuristic"]["recall of loud cells"]) == (
        "0.000", "n/a")
    assert (by_model["heuristic"]["loud cells, simulator"], by_model["heuristic"]["loud cells, model"],
            by_model["heuristic"]["loud cells, both"]) == ("0", "6", "0")
    assert ("`pano`: precision and recall n/a: neither the simulator nor the model has a cell ≥ 96.00 dB on these "
            "maps") in md
    assert ("`heuristic`: precision 0.000 (0 of the 6 cells it calls loud are loud in the simulator); recall n/a "
            "(the simulator has no loud cell on these maps).") in md
    assert "loud agreement" not in md.lower()


@pytest.mark.parametrize("synthetic", [True, False])
def test_measured_vs_predicted_errors_are_stated(synthetic):
    errs = [(15.52, 23.65), (14.63, 23.19), (21.81, 23.15), (None, None)]
    rows = [{"recording_id": f"r{i}", "error_linear_db": a, "error_physical_db": b} for i, (a, b) in enumerate(errs)]
    recs = [{"recording_id": f"r{i}", "synthetic": synthetic} for i in range(len(errs))]
    text = comparison_sentence(rows, recs)
    lin = [a for a, _ in errs if a is not None]
    phy = [b for _, b in errs if b is not None]
    assert (f"the paper's linear approximation errs by {min(lin):+.2f} to {max(lin):+.2f} dB (mean "
            f"{np.mean(lin):+.2f} dB, mean |error| {np.mean(np.abs(lin)):.2f} dB over 3 recordings: measured louder "
            "than predicted)") in text
    assert f"the physical one errs by {min(phy):+.2f} to {max(phy):+.2f} dB" in text
    assert ("All of these recordings are synthetic (the manifest's `synthetic` column" in text) == synthetic
    assert ("say nothing about how well the model predicts a real robot" in text) == synthetic


def test_baselines_interval_is_said_to_be_over_scenes(project, built):
    _, md = built
    metrics = json.loads((project["evaluate"] / "evaluation.json").read_text())
    assert f"its 95 % interval a studentised bootstrap over the {metrics['n_scenes']} test scenes" in md
    assert f"over the {metrics['n_pairs']} independent test pairs" in md
    assert "bootstrap over samples" not in md


def test_noise_sentence_counts_calls_as_whole_numbers(built):
    """The measured-noise sentence names its pairs and calls as counts (``4 engine calls``, not ``4.00``)."""
    _, md = built
    assert re.search(r"\*\*Label noise \(measured\)\.\*\* \d+ test pairs were simulated with \d+ engine calls each ", md), \
        md[md.find("Label noise"):][:300]
