"""`anavi ablations` (`make ablations`) end to end on the tiny project: an overlay's models are trained,
judged against the claims' reference with the claims' statistics, and the report shows them; a bad
overlay fails with one line that names the key, writing nothing."""

from __future__ import annotations

import json
import shutil

import yaml

from tests.support.projects import run_cli

#: one ablation model: the direction-aware RGB model without its auxiliary targets, as tiny as the others
OVERLAY = {"train": {"models": {"look_rgb_noaux": {
    "name": "look_rgb", "frozen": True, "epochs": 2, "image_height": 32, "image_width": 128, "weights": "sim",
    "n_seeds": 1, "aux_weight": 0.0, "batch_size": 32}}}}


def test_ablations_are_trained_judged_and_reported(e2e_project, tmp_path):
    proj = tmp_path / "p"
    shutil.copytree(e2e_project, proj, ignore=shutil.ignore_patterns(".prefect", "ablations"))
    (proj / "overlay.yaml").write_text(yaml.safe_dump(OVERLAY))
    assert run_cli(proj, "ablations", "--overlay", "overlay.yaml", "--no-progress") == 0
    out = proj / "data" / "ablations"
    assert (out / "train" / "look_rgb_noaux" / "best.pt").is_file()
    ev = json.loads((out / "evaluate" / "evaluation.json").read_text())
    main = json.loads((proj / "data" / "evaluate" / "evaluation.json").read_text())
    ref = main["claims"]["reference"]
    assert ev["claims"]["reference"] == ref  # the default's reference, chosen on validation
    other = ev["claims"]["others"]["look_rgb_noaux"]
    lo, hi = other["ci95"]  # None: too few test scenes for an interval (the tiny project has few)
    assert other["ratio"] > 0 and (lo is None or lo <= other["ratio"] <= hi)
    assert other["n_scenes"] == main["claims"]["all_pairs"]["n_scenes"]
    assert ev["claims"]["primary"] == [] and other.get("verdict") in (None, "not_tested")  # no verdicts
    # the reference's test errors are the default run's: its checkpoint was copied, not retrained
    assert ev["models"][ref]["mae_db"] == main["models"][ref]["mae_db"]
    assert run_cli(proj, "report") == 0
    md = (proj / "data" / "report" / "report.md").read_text()
    section = md[md.index("## Ablations"):]
    assert "look_rgb_noaux" in section.split("\n## ")[0] and f"R vs {ref}" in section


def test_an_overlay_that_repeats_a_default_model_fails_naming_it(e2e_project, tmp_path, capsys):
    proj = tmp_path / "p"
    shutil.copytree(e2e_project, proj, ignore=shutil.ignore_patterns(".prefect", "ablations", "train", "views"))
    (proj / "overlay.yaml").write_text(yaml.safe_dump({"train": {"models": {"pano": {"epochs": 1}}}}))
    assert run_cli(proj, "ablations", "--overlay", "overlay.yaml", "--no-progress") != 0
    err = capsys.readouterr().err.strip().splitlines()
    assert err and "overlay.yaml: train.models.pano: already a model of params.yaml" in err[-1]
    assert not (proj / "data" / "ablations").exists()
