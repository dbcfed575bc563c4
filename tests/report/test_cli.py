"""`anavi evaluate` then `anavi report` through the command line on a tiny project (Prefect flows included)."""

import json
import os
from pathlib import Path

import pytest
import yaml

from anavi.cli import main
from tests.evaluation import RUNS, make_project


@pytest.fixture(scope="module")
def workdir(tmp_path_factory) -> Path:
    root = tmp_path_factory.mktemp("cli")
    make_project(root)
    params = {"train": {"models": {k: {"image_height": 16, "image_width": 64, "batch_size": 16, **v}
                                   for k, v in RUNS.items()}},
              "evaluate": {"bootstrap": 50, "map_models": []}}
    (root / "params.yaml").write_text(yaml.safe_dump(params, sort_keys=False))
    return root


def run(workdir: Path, *args: str) -> int:
    old = Path.cwd()
    os.chdir(workdir)
    try:
        return main(list(args))
    finally:
        os.chdir(old)


@pytest.mark.slow
def test_evaluate_then_report(workdir, capsys):
    assert run(workdir, "evaluate") == 0
    metrics = json.loads((workdir / "data/evaluate/metrics.json").read_text())
    assert list(metrics["models"]) == list(RUNS)  # params train.models order
    assert "anavi evaluate: 5 models on 48 test samples" in capsys.readouterr().out
    assert run(workdir, "report") == 0
    out = capsys.readouterr().out
    assert "open data/report/report.html" in out
    assert (workdir / "data/report/report.html").stat().st_size > 50_000
    assert (workdir / "data/report/report.md").read_text().startswith("# anavi")


def test_bad_input_is_one_line(tmp_path, capsys):
    workdir = tmp_path
    (workdir / "bad.yaml").write_text(yaml.safe_dump({"evaluate": {"models": ["pano_ce64"]}}))
    assert run(workdir, "--params", "bad.yaml", "evaluate") == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("anavi evaluate: error:") and "pano_ce64/best.pt" in err and "\n" not in err
    assert run(workdir, "--params", "bad.yaml", "report", "--evaluate", "data/nothing") == 2
    assert "data/nothing/metrics.json: no metrics (run the evaluate stage)" in capsys.readouterr().err
