"""`anavi evaluate` and `anavi report` on bad input: one line, exit 2.  (Both stages run through the command
line and DVC in the end-to-end smoke run, tests/integration/test_smoke.py.)"""

import os
from pathlib import Path

import yaml

from anavi.cli import main


def run(workdir: Path, *args: str) -> int:
    old = Path.cwd()
    os.chdir(workdir)
    try:
        return main(list(args))
    finally:
        os.chdir(old)


def test_bad_input_is_one_line(tmp_path, capsys):
    workdir = tmp_path
    (workdir / "bad.yaml").write_text(yaml.safe_dump({"evaluate": {"models": ["pano_ce64"]}}))
    assert run(workdir, "--params", "bad.yaml", "evaluate") == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("anavi evaluate: error:") and "pano_ce64/best.pt" in err and "\n" not in err
    assert run(workdir, "--params", "bad.yaml", "report", "--evaluate", "data/nothing") == 2
    assert "data/nothing/evaluation.json: no metrics (run the evaluate stage)" in capsys.readouterr().err
