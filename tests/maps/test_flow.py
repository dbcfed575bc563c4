"""``anavi maps`` end to end through its Prefect flow on the tiny box project; a rerun comes from the cache."""

from __future__ import annotations

import json

import pytest
import yaml

from tests.maps.conftest import TINY


@pytest.mark.slow
def test_cli_maps_writes_the_stage_and_reruns_from_cache(project, prefect_server, tmp_path, capsys):
    from anavi.cli import main

    params = tmp_path / "params.yaml"
    params.write_text(yaml.safe_dump(TINY))
    out = tmp_path / "maps"
    argv = ["--params", str(params), "maps", "--scenes", str(project / "scenes"), "--poses", str(project / "poses"),
            "--out", str(out)]
    assert main(argv) == 0
    first = json.loads((out / "summary.json").read_text())
    assert first["n_maps"] == 3 and first["n_units_cached"] == 0
    assert "anavi maps: wrote 3 maps of 1 test scenes" in capsys.readouterr().out
    assert main(argv) == 0
    again = json.loads((out / "summary.json").read_text())
    assert again["n_units_cached"] == again["n_units"] == first["n_units"]

    bad = tmp_path / "bad.yaml"
    bad.write_text(yaml.safe_dump({**TINY, "maps": {**TINY["maps"], "scenes": ["box_train"]}}))
    assert main(["--params", str(bad), *argv[2:]]) == 2
    assert "is in split 'train'" in capsys.readouterr().err
