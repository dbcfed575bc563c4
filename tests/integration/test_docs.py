"""docs/ARCHITECTURE.md's data table matches what a whole pipeline run writes (tiny params, scenes -> report)."""

from __future__ import annotations

import fnmatch
from pathlib import Path

from tests.support.docs import data_table

ROOT = Path(__file__).resolve().parents[2]


def test_the_table_is_read():
    rows = dict(data_table())
    assert {"data/scenes/", "data/train/*/", "data/plan/", "data/report/"} <= set(rows)
    assert "results.csv" in rows["data/plan/"] and "meshes/*.ply" in rows["data/scenes/"]


def test_every_documented_path_exists(e2e_project):
    missing = []
    for folder, paths in data_table():
        if not folder.endswith("/"):  # a row of files beside the folders (the run records)
            missing += [] if any(p.is_file() for p in e2e_project.glob(folder)) else [folder]
            continue
        dirs = sorted(p for p in e2e_project.glob(folder.rstrip("/")) if p.is_dir())
        if not dirs:
            missing.append(folder)
        for d in dirs:
            missing += [f"{d.relative_to(e2e_project)}/{p}" for p in paths if not any(d.glob(p.rstrip("/")))]
    assert not missing, f"named in docs/ARCHITECTURE.md but not written by the run: {missing}"


def test_every_written_file_is_documented(e2e_project):
    rows = data_table()
    undocumented = []
    for folder, paths in rows:
        tops = {p.split("/")[0] for p in paths}
        for d in (p for p in e2e_project.glob(folder.rstrip("/")) if p.is_dir()):
            undocumented += [str(e.relative_to(e2e_project)) for e in d.iterdir()
                             if not e.name.startswith(".") and not any(fnmatch.fnmatch(e.name, t) for t in tops)]
    folders = [f.rstrip("/") for f, _ in rows]
    undocumented += [str(e.relative_to(e2e_project)) for e in (e2e_project / "data").glob("*/")
                     if e.is_dir() and not any(fnmatch.fnmatch(str(e.relative_to(e2e_project)), f)
                                               or f.startswith(f"{e.relative_to(e2e_project)}/") for f in folders)]
    assert not undocumented, f"written by the run but not in docs/ARCHITECTURE.md's data table: {undocumented}"


def readme_commands(heading: str) -> list[list[str]]:
    """The ``anavi`` command lines of the first ``bash`` block after a README heading, comments dropped."""
    import shlex

    text = (ROOT / "README.md").read_text()
    block = text[text.index(heading):].split("```bash\n", 1)[1].split("```", 1)[0]
    return [shlex.split(line.split("#", 1)[0]) for line in block.splitlines() if line.startswith("anavi ")]


def test_readme_model_examples_run_as_written(e2e_project, tmp_path, capsys):
    from tests.support.projects import run_cli

    (tmp_path / "data").symlink_to(e2e_project / "data")  # the project's data; what the examples write stays here
    (tmp_path / "params.yaml").write_bytes((e2e_project / "params.yaml").read_bytes())
    commands = readme_commands("### Models, one command each")
    assert len(commands) >= 5
    for cmd in commands:
        if cmd[1] == "train":  # the train stage's own command: run by the fixtures already
            continue
        capsys.readouterr()
        assert run_cli(tmp_path, *cmd[1:]) == 0, (cmd, capsys.readouterr().err)
    assert (tmp_path / "pano-grid.png").is_file() and any((tmp_path / "view").glob("*.depth.npy"))
