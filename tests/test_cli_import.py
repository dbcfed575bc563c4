"""`anavi scenes import`: check, copy and register real meshes in params.yaml."""

from __future__ import annotations

import os
import shutil
from pathlib import Path

import yaml

from anavi.cli import main
from anavi.config import load_params

DATA = Path(__file__).resolve().parent / "data" / "meshes"


def _run(tmp_path, *args):
    old = Path.cwd()
    os.chdir(tmp_path)
    try:
        return main(["--params", "params.yaml", "scenes", "import", *args])
    finally:
        os.chdir(old)


def _project(tmp_path):
    (tmp_path / "params.yaml").write_text("# my comment\nscenes:\n  n_scenes: 2  # keep me\n")
    shutil.copy(DATA / "pra_INRIA_MUSIS.stl", tmp_path / "room.stl")
    return tmp_path


def test_import_registers_and_keeps_comments(tmp_path, capsys):
    _project(tmp_path)
    assert _run(tmp_path, "room.stl", "--units", "mm", "--split", "val") == 0
    out = capsys.readouterr().out
    assert "room.stl: scene room: 24 faces" in out
    text = (tmp_path / "params.yaml").read_text()
    assert "# my comment" in text and "# keep me" in text
    spec = load_params(tmp_path / "params.yaml").scenes.imports[0]
    assert spec.scene_id == "room" and spec.split == "val" and spec.units == "mm"
    assert (tmp_path / spec.path).is_file() and spec.path.startswith("data/imports/room/")
    # importing again replaces the entry instead of adding a second one
    assert _run(tmp_path, "room.stl", "--units", "mm", "--split", "test") == 0
    imports = load_params(tmp_path / "params.yaml").scenes.imports
    assert len(imports) == 1 and imports[0].split == "test"


def test_dry_run_changes_nothing(tmp_path):
    _project(tmp_path)
    before = (tmp_path / "params.yaml").read_text()
    assert _run(tmp_path, "room.stl", "--units", "mm", "--dry-run") == 0
    assert (tmp_path / "params.yaml").read_text() == before
    assert not (tmp_path / "data").exists()


def test_bad_mesh_registers_nothing(tmp_path, capsys):
    _project(tmp_path)
    (tmp_path / "broken.obj").write_text("v 0 0 0\nthis is not obj\n")
    before = (tmp_path / "params.yaml").read_text()
    assert _run(tmp_path, "room.stl", "broken.obj", "--units", "mm") == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "broken.obj" in err[0]
    assert (tmp_path / "params.yaml").read_text() == before
    assert not (tmp_path / "data").exists()


def test_unknown_category_in_mapping(tmp_path, capsys):
    _project(tmp_path)
    (tmp_path / "map.yaml").write_text(yaml.safe_dump({"names": {"room": "settee"}}))
    assert _run(tmp_path, "room.stl", "--units", "mm", "--mapping", "map.yaml") == 2
    err = capsys.readouterr().err
    assert "map.yaml" in err and "settee" in err
