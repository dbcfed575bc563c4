"""The report on a tiny project: numbers equal evaluation.json, every figure it names exists, optional sections
say "not run" (or show the recordings and planning outputs when present), and Chromium renders report.html."""

import json
import re
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pyarrow as pa
import pytest
from PIL import Image

from anavi import stages
from anavi.config import EvaluateParams, Params
from anavi.evaluation.metrics import fmt
from anavi.io import write_table
from anavi.report.claims_section import VERDICT_WORDS
from anavi.schemas import RECORDINGS
from tests.support.tables import md_tables

CHROMIUM = Path("/usr/bin/chromium")


def build(project, out: Path, recordings=None, plan=None) -> dict:
    inp = stages.read_report_inputs(Params(), project["evaluate"], project["train"], recordings, plan)
    return stages.write_report(inp, Params().report, out)


@pytest.fixture(scope="module")
def report(project, tmp_path_factory):
    out = tmp_path_factory.mktemp("out")
    written = build(project, out, out / "no_recordings", out / "no_plan")
    return out, written


def test_model_numbers_equal_metrics_json(project, report):
    out, _ = report
    metrics = json.loads((project["evaluate"] / "evaluation.json").read_text())
    md = (out / "report.md").read_text()
    models = next(t for t in md_tables(md) if t and "RMSE (dB)" in t[0] and t[0]["model"] in metrics["models"])
    assert [r["model"] for r in models] == list(metrics["models"])
    keys = {"MAE (dB)": "mae_db", "RMSE (dB)": "rmse_db", "bias (dB)": "bias_db", "R²": "r2", "acc ≤1 dB": "acc_1db",
            "acc ≤3 dB": "acc_3db", "acc ≤5 dB": "acc_5db", "N": "n"}
    for row in models:
        m = metrics["models"][row["model"]]
        for head, key in keys.items():
            assert row[head] == fmt(m[key], key), (row["model"], head)
            if key != "n" and m[key] is not None:  # the printed number is the JSON value rounded
                assert float(row[head]) == pytest.approx(m[key], abs=0.006)
    base = next(t for t in md_tables(md) if t and "MAE ratio" in t[0])
    for row in base:
        c = metrics["models"][row["model"]]["vs_baselines"][row["baseline"]]
        assert row["MAE ratio"] == fmt(c["ratio"], "ratio")
        assert row["MAE difference (dB)"] == fmt(c["mae_gain_db"], "mae_gain_db")
        assert row["scenes better"] == f"{c['scenes_better']} of {c['n_scenes']}"
    # the summary states the claim against the reference chosen on validation, in counts of pairs
    claims = metrics["claims"]
    assert f"is `{claims['reference']}`" in md and f"{claims['all_pairs']['n_pairs']} independent test pairs" in md
    noise = metrics["label_noise"]
    assert f"sd {fmt(noise['sd_db'], 'sd_db')} dB" in md
    assert f"**{fmt(noise['perfect']['eps_0_0078125'])} within 1 dB**" in md


def test_claims_tables_equal_the_metrics(project, report):
    out, _ = report
    metrics = json.loads((project["evaluate"] / "evaluation.json").read_text())
    md = (out / "report.md").read_text()
    claims, ref = metrics["claims"], metrics["claims"]["reference"]
    assert claims["primary"] == ["pano", "ego"]
    # the reference is the candidate of lowest validation MAE (the train stage's), not of lowest test MAE
    val = claims["candidates_val_mae_db"]
    assert ref == min(val, key=val.get)
    tables = [t for t in md_tables(md) if t and "R = MAE / MAE(reference)" in t[0]]
    assert len(tables) == 3  # all pairs, no line of sight, the other models
    for tab, part in zip(tables, (claims["all_pairs"]["comparisons"], claims["no_line_of_sight"]["comparisons"],
                                  claims["others"])):
        assert [r["model"] for r in tab] == list(part)
        for row in tab:
            c = part[row["model"]]
            assert row["R = MAE / MAE(reference)"] == fmt(c["ratio"], "ratio")
            want = "n/a" if c["ci95"][0] is None else f"{fmt(c['ci95'][0], 'ratio')}–{fmt(c['ci95'][1], 'ratio')}"
            assert row["95 % interval"] == want  # n/a: fewer than 3 scenes (the tiny project has 2)
            assert row["scenes better"] == f"{c['scenes_better']} of {c['n_scenes']}"
            if "verdict" in row:
                assert row["verdict"] == VERDICT_WORDS[c["verdict"]].format(ref=ref)
    vision = next(t for t in md_tables(md) if t and "share of the geometry recovered" in t[0])
    assert [r["model"] for r in vision] == list(metrics["models"])
    for row in vision:
        m = metrics["models"][row["model"]]
        assert row["test MAE (dB)"] == fmt(m["mae_db"], "mae_db")
        assert row["validation MAE (dB)"] == fmt(metrics["val_mae_db"][row["model"]], "_db")
        if row["model"] in metrics.get("seeds", {}):
            s = metrics["seeds"][row["model"]]
            assert row["test MAE over seeds (dB)"] == f"{fmt(s['mae_db_mean'], '_db')} ± {fmt(s['mae_db_sd'], '_db')}"
    assert not re.search(r"\*\*(met|missed)\*\*", md) and "target ≤" not in md and "(target" not in md


def test_every_figure_named_exists_and_html_is_self_contained(report):
    out, written = report
    md = (out / "report.md").read_text()
    named = re.findall(r"!\[[^\]]*\]\(([^)]+)\)", md)
    assert set(named) == set(written["figures"]) and len(named) >= 4
    for rel in named:
        with Image.open(out / rel) as im:
            assert im.format == "PNG" and im.width > 300
    html = (out / "report.html").read_text()
    srcs = re.findall(r'<img src="([^"]+)"', html)
    assert len(srcs) == len(named) and all(s.startswith("data:image/png;base64,") for s in srcs)
    links = re.findall(r'(?:href|src)="([^"]+)"', html)
    assert all(u.startswith(("#", "data:image/png;base64,")) for u in links)  # nothing outside the file
    assert "<link" not in html and "<script" not in html
    for section in ("Summary", "Ablations", "Provenance"):
        assert f">{section}</h2>" in html


def test_optional_sections_say_not_run(report):
    out, _ = report
    md = (out / "report.md").read_text()
    for line in ("Acoustic maps: not run.", "Recordings (`recordings` stage): not run.",
                 "Planning (`plan` stage): not run."):
        assert line in md
    assert "## Provenance" in md and "anavi 0.1.0" in md and "evaluate:" in md  # params and code version


def _recordings_table(n: int = 2, synthetic: tuple[bool, ...] = (False, False)) -> pa.Table:
    rows = []
    for i in range(n):
        row = {f.name: None for f in RECORDINGS}
        row.update({"line": i + 2, "recording_id": f"take{i}", "file": f"take{i}.wav", "session": "bedroom",
                    "role": "listener", "robot": "stretch", "action": "forward", "speed": "fast",
                    "distance_m": 1.0 + i, "direction": f"{i + 1}m-west", "direction_deg": 180.0, "device": "phone",
                    "calibration": "offset", "status": "ok", "flags": "", "level_unit": "dB SPL",
                    "lafmax_db": 54.2 - 2 * i, "laeq_db": 50.0 - 2 * i, "synthetic": synthetic[i]})
        rows.append(row)
    return pa.Table.from_pylist(rows, schema=RECORDINGS)


@pytest.mark.parametrize(("synthetic", "title"), [
    ((False, False), "## Real recordings"), ((True, True), "## Synthetic recordings (not measurements)"),
    ((True, False), "## Recordings: real and synthetic")])
def test_recordings_say_what_they_are(project, tmp_path, synthetic, title):
    rec = tmp_path / "recordings"
    write_table(_recordings_table(synthetic=synthetic), rec / "recordings.parquet", RECORDINGS)
    build(project, tmp_path / "out", rec, None)
    md = (tmp_path / "out" / "report.md").read_text()
    assert title in md
    section = md.split(title)[1].split("\n## ")[0]
    recs = next(t for t in md_tables(section) if t and "recording" in t[0])
    if any(synthetic):
        assert [r["synthetic (made up)"] for r in recs] == [str(v) for v in synthetic]  # every row says what it is
        assert f"{sum(synthetic)} of them are synthetic" in section
        assert "Real recordings" not in md
    else:
        assert "synthetic" not in section and len(recs) == 2


def test_recordings_and_plan_sections_when_present(project, tmp_path):
    rec, plan = tmp_path / "recordings", tmp_path / "plan"
    write_table(_recordings_table(), rec / "recordings.parquet", RECORDINGS)
    plan.mkdir()
    (plan / "summary.json").write_text(json.dumps({"n_triples": 12, "noise_lambda": 0.5,
                                                   "sources": {"simulator": {"d_exposure_db_mean": -3.25}}}))
    shutil.copy(project["evaluate"] / "plots" / "eps_accuracy.png", plan / "pareto.png")
    written = build(project, tmp_path / "out", rec, plan)
    md = (tmp_path / "out" / "report.md").read_text()
    assert "2 recordings in the manifest: 2 processed, 0 with errors." in md
    recs = next(t for t in md_tables(md) if t and "recording" in t[0])
    assert [r["LAFmax (dB, level unit)"] for r in recs] == ["54.20", "52.20"]
    assert "12 random (start, goal, listener) queries" in md
    sources = next(t for t in md_tables(md) if t and "cost source" in t[0] and "feasible" in t[0])
    assert [(r["cost source"], r["exposure change (dB)"]) for r in sources] == [("simulator", "-3.25")]
    assert "## Appendix: long tables" in md and md.index("## Appendix") > md.index("## Provenance")
    assert "figures/plan_pareto.png" in written["figures"] and (tmp_path / "out" / "figures" / "plan_pareto.png").is_file()
    assert "not run" not in md.split("## Real recordings")[1].split("## Training")[0]


@pytest.mark.skipif(not CHROMIUM.exists(), reason="/usr/bin/chromium is not installed (headless screenshot test)")
def test_chromium_renders_the_figures(report, tmp_path):
    out, _ = report
    shot = tmp_path / "shot.png"
    cmd = [str(CHROMIUM), "--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
           "--disable-background-networking", "--disable-component-update", "--disable-sync",
           f"--user-data-dir={tmp_path / 'chrome'}", f"--screenshot={shot}", "--window-size=1280,2000",
           (out / "report.html").resolve().as_uri()]
    subprocess.run(cmd, capture_output=True, timeout=120, check=False)
    assert shot.is_file(), "chromium wrote no screenshot"
    with Image.open(shot) as im:
        rgb = np.asarray(im.convert("RGB"))
    assert rgb.shape[:2] == (2000, 1280)
    flat = rgb.reshape(-1, 3).astype(int)
    non_white = np.mean(flat.sum(axis=1) < 720)
    colours = len(np.unique(flat[:, 0] * 65536 + flat[:, 1] * 256 + flat[:, 2]))
    r, g, b = flat.T
    figure_colours = ((r > g + 60) & (r > b + 60)).sum() + ((b > r + 60) & (b > g + 20)).sum()
    assert non_white > 0.05, non_white  # text, tables and figures, not a blank page
    assert colours > 500, colours  # anti-aliased figures, not flat text only
    assert figure_colours > 500, figure_colours  # the plotted curves (tab:red / tab:blue) are on screen


def test_maps_section_numbers(project, tmp_path):
    rows = [{"map_id": f"rooms-{k}-0", "scene_id": "rooms", "kind": k, "model": m, "network": m, "n_cells": n,
             "mae_db": mae, "rmse_db": mae + 1, "bias_db": -mae / 2, "loud_cells_true": 3, "loud_cells_pred": 2,
             "loud_cells_both": 1, "loud_precision": 0.5, "loud_recall": 1 / 3, "spacing_m": 1.5}
            for k, n in (("fixed_listener", 10), ("fixed_robot", 30)) for m, mae in (("pano", 4.0), ("heuristic", 20.0))]
    maps = stages.maps_metrics(EvaluateParams(), rows)
    inp = stages.read_report_inputs(Params(), project["evaluate"], None)
    inp.maps, inp.map_figures = maps, {"rooms-fixed_listener-0.png": (project["evaluate"] / "plots" / "eps_accuracy.png")
                                       .read_bytes()}
    written = stages.write_report(inp, Params().report, tmp_path)
    md = (tmp_path / "report.md").read_text()
    by_model = next(t for t in md_tables(md) if t and "precision of loud cells" in t[0] and "maps" in t[0])
    assert [(r["model"], r["cells"], r["MAE (dB)"]) for r in by_model] == [("pano", "40", "4.00"),
                                                                           ("heuristic", "40", "20.00")]
    # summed counts over the two maps: 6 loud in the simulator, 4 in the model, 2 in both
    assert [(r["loud cells, simulator"], r["loud cells, model"], r["loud cells, both"], r["precision of loud cells"],
             r["recall of loud cells"]) for r in by_model] == [("6", "4", "2", "0.500", "0.333")] * 2
    per_map = next(t for t in md_tables(md) if t and "cell spacing (m)" in t[0])
    assert len(per_map) == 4 and per_map[0]["map"] == "rooms-fixed_listener-0"
    assert "so the spacing actually used is `rooms` 1.50 m" in md  # params.yaml asks for 0.50 m
    assert "figures/maps_rooms-fixed_listener-0.png" in written["figures"]
    assert "Acoustic maps: not run." not in md and "Training summaries: not run." in md
