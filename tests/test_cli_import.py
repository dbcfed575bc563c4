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


def test_dry_run_prints_every_groups_material(tmp_path, capsys):
    _project(tmp_path)
    (tmp_path / "map.yaml").write_text("categories:\n  wall: concrete\n")  # the STL's one group is auto
    assert _run(tmp_path, "room.stl", "--units", "mm", "--mapping", "map.yaml", "--dry-run") == 0
    out = capsys.readouterr().out
    assert ("room.stl: material of room.stl: ceiling plaster (default); floor wood_floor (default); "
            "wall concrete [categories.wall]") in out
    assert _run(tmp_path, "room.stl", "--units", "mm", "--dry-run") == 0  # no mapping: the import defaults
    out = capsys.readouterr().out
    assert ("room.stl: material of room.stl: ceiling plaster (default); floor wood_floor (default); "
            "wall plaster (default)") in out


def test_bad_material_in_mapping_registers_nothing(tmp_path, capsys):
    _project(tmp_path)
    before = (tmp_path / "params.yaml").read_text()
    (tmp_path / "map.yaml").write_text("names:\n  room: {category: wall, absorption: [0.1, 0.2, 0.3, 0.4, 0.5]}\n")
    assert _run(tmp_path, "room.stl", "--units", "mm", "--mapping", "map.yaml") == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "map.yaml: names.room.absorption: needs 6 values" in err[0]
    assert (tmp_path / "params.yaml").read_text() == before and not (tmp_path / "data").exists()


def test_import_copies_the_label_file_of_a_semantic_mapping(tmp_path):
    import numpy as np
    import trimesh

    _project(tmp_path)
    box = trimesh.creation.box(extents=(4, 3, 2.5), transform=trimesh.transformations.translation_matrix((2, 1.5, 1.25)))
    nz = np.round(box.face_normals[:, 2])
    box.face_attributes["face_category"] = np.where(nz < 0, 2, np.where(nz > 0, 3, 1)).astype(np.int32)
    (tmp_path / "scan.ply").write_bytes(box.export(file_type="ply", include_attributes=True))
    (tmp_path / "labels").mkdir()
    (tmp_path / "labels" / "cats.tsv").write_text("index\traw_category\tmpcat40\n1\twall\twall\n2\tfloor\tfloor\n"
                                                  "3\tceiling\tceiling\n")
    (tmp_path / "scan.yaml").write_text("# semantic scan\nface_property: face_category\nlabels: labels/cats.tsv\n")
    assert _run(tmp_path, "scan.ply", "--mapping", "scan.yaml") == 0
    copied = tmp_path / "data" / "imports" / "scan"
    assert (copied / "cats.tsv").is_file()
    text = (copied / "mapping.yaml").read_text()
    assert "# semantic scan" in text and "labels: cats.tsv" in text
    spec = load_params(tmp_path / "params.yaml").scenes.imports[0]
    from anavi.scenes.importer import import_mesh, load_mapping

    _, _, report = import_mesh(tmp_path / spec.path, spec, load_mapping(tmp_path / spec.mapping), "scan")
    assert report.category_faces == {"wall": 8, "floor": 2, "ceiling": 2}


def _added_lines(before: str, after: str) -> tuple[list[str], list[str]]:
    """The lines a unified diff of ``before`` -> ``after`` removes and adds (no context)."""
    import difflib

    diff = list(difflib.unified_diff(before.splitlines(), after.splitlines(), lineterm="", n=0))[2:]
    return ([d[1:] for d in diff if d.startswith("-")], [d[1:] for d in diff if d.startswith("+")])


def test_import_adds_only_its_entry_to_the_repositorys_params(tmp_path):
    """On the repository's own params.yaml, an import is a diff of exactly its entry's lines (no value re-wrapped,
    no comment moved, no null dropped), placed after the last entry of scenes.imports; importing the same scene
    again replaces its lines in place."""
    repo = Path(__file__).resolve().parents[1]
    shutil.copy(repo / "params.yaml", tmp_path / "params.yaml")
    shutil.copy(DATA / "pra_INRIA_MUSIS.stl", tmp_path / "room.stl")
    before = (tmp_path / "params.yaml").read_text()
    assert _run(tmp_path, "room.stl", "--units", "mm", "--split", "val") == 0
    after = (tmp_path / "params.yaml").read_text()
    removed, added = _added_lines(before, after)
    entry = ["    - path: data/imports/room/room.stl", "      scene_id: room", "      split: val", "      units: mm"]
    assert removed == [] and added == entry
    lines = after.splitlines()
    at = lines.index(entry[0])
    assert lines[at - 1].startswith("      ") and lines[at + len(entry)].startswith("  task_runner:")  # in the list
    imports = load_params(tmp_path / "params.yaml").scenes.imports
    assert [s.scene_id for s in imports] == [s.scene_id for s in load_params(repo / "params.yaml").scenes.imports] + [
        "room"]

    assert _run(tmp_path, "room.stl", "--units", "mm", "--split", "test") == 0  # again: replaced in place
    again = (tmp_path / "params.yaml").read_text()
    assert _added_lines(after, again) == (["      split: val"], ["      split: test"])
    assert [s.split for s in load_params(tmp_path / "params.yaml").scenes.imports][-1] == "test"


def test_import_into_an_empty_list_and_into_no_params(tmp_path):
    """``imports: []`` becomes a block list (the comment stays); a missing params.yaml gets a scenes block."""
    shutil.copy(DATA / "pra_INRIA_MUSIS.stl", tmp_path / "room.stl")
    (tmp_path / "params.yaml").write_text("scenes:\n  n_scenes: 2\n  imports: []   # real meshes\n  seed: 3\n")
    assert _run(tmp_path, "room.stl", "--units", "mm") == 0
    assert (tmp_path / "params.yaml").read_text() == (
        "scenes:\n  n_scenes: 2\n  imports:      # real meshes\n    - path: data/imports/room/room.stl\n"
        "      scene_id: room\n      split: test\n      units: mm\n  seed: 3\n")
    (tmp_path / "params.yaml").unlink()
    assert _run(tmp_path, "room.stl", "--units", "mm") == 0
    assert load_params(tmp_path / "params.yaml").scenes.imports[0].scene_id == "room"


def test_import_never_replaces_a_params_path_that_is_no_file(tmp_path, capsys):
    """``--params`` naming a device (a link to /dev/null here) is an error, and the device stays a device."""
    shutil.copy(DATA / "pra_INRIA_MUSIS.stl", tmp_path / "room.stl")
    (tmp_path / "params.yaml").symlink_to(os.devnull)
    assert _run(tmp_path, "room.stl", "--units", "mm") != 0
    assert (tmp_path / "params.yaml").is_symlink() and Path(os.devnull).is_char_device()
    assert len(capsys.readouterr().err.strip().splitlines()) == 1
