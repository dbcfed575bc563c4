"""The README is short and names only things that exist: subcommands, make targets, flow modules, files,
and output paths that docs/ARCHITECTURE.md's data table lists (tests/integration/test_docs.py holds the
table to a run)."""

from __future__ import annotations

import argparse
import fnmatch
import re
import shlex
from pathlib import Path

import pytest

from anavi.cli import main
from anavi.cli.parser import build_parser
from tests.support.docs import data_table

ROOT = Path(__file__).resolve().parents[1]
README = (ROOT / "README.md").read_text()
LINES = README.splitlines()
MAX_LINES = 150


def bash_lines() -> list[str]:
    """The lines of every ```bash block, comments dropped, continuation lines joined."""
    out = []
    for block in re.findall(r"^```bash\n(.*?)^```", README, flags=re.DOTALL | re.MULTILINE):
        for line in block.replace("\\\n", " ").splitlines():
            line = line.split(" #", 1)[0].strip() if not line.lstrip().startswith("#") else ""
            if line:
                out.append(line)
    return out


def code_spans() -> list[str]:
    """Inline `code` of the prose (outside fenced blocks) and the lines of the bash blocks."""
    prose = re.sub(r"^```.*?^```", "", README, flags=re.DOTALL | re.MULTILINE)
    return re.findall(r"`([^`\n]+)`", prose) + bash_lines()


def subparsers(p: argparse.ArgumentParser) -> dict[str, argparse.ArgumentParser]:
    for action in p._actions:
        if isinstance(action, argparse._SubParsersAction):
            return dict(action.choices)
    return {}


def anavi_commands() -> list[list[str]]:
    """The subcommand path (e.g. ``["scenes", "import"]``) of every ``anavi ...`` command the README shows."""
    found = []
    for code in code_spans():
        for cmd in re.split(r"&&|\|", code):
            words = shlex.split(cmd.strip()) if cmd.strip().startswith("anavi ") else []
            if len(words) < 2 or words[1].startswith("<"):  # `anavi <stage>`: a placeholder, not a command
                continue
            path, parser = [], build_parser()
            for w in words[1:]:
                choices = subparsers(parser)
                if w not in choices:
                    if not path:
                        path.append(w)  # an unknown subcommand: --help must fail on it
                    break
                path.append(w)
                parser = choices[w]
            found.append(path)
    return found


def test_readme_is_short():
    assert len(LINES) <= MAX_LINES, f"README.md: {len(LINES)} lines, over {MAX_LINES}: move detail to docs/"
    long = [i + 1 for i, line in enumerate(LINES) if len(line) > 120 and not line.startswith("|")]
    assert not long, f"README.md lines over 120 characters: {long}"


def test_readme_shows_the_commands_it_promises():
    assert "## Two commands" in README and "### Models, one command each" in README
    assert {"make repro", "make test"} <= set(bash_lines())
    assert len(anavi_commands()) >= 10


@pytest.mark.parametrize("path", sorted({" ".join(p) for p in anavi_commands()}))
def test_every_anavi_subcommand_has_help(path, capsys):
    with pytest.raises(SystemExit) as done:
        main([*path.split(), "--help"])
    assert done.value.code == 0, f"README.md: `anavi {path}` is not a subcommand"
    assert capsys.readouterr().out.startswith("usage: anavi")


def test_every_make_target_exists():
    makefile = (ROOT / "Makefile").read_text()
    targets = set(re.findall(r"^([\w.-]+):", makefile, flags=re.MULTILINE))
    named = {m for code in code_spans() for m in re.findall(r"(?:^|&&\s*|;\s*)make ([\w-]+)", code)}
    assert {"repro", "test"} <= named
    assert named <= targets, f"README.md names make targets the Makefile lacks: {sorted(named - targets)}"


def test_every_flow_module_exists():
    modules = set(re.findall(r"python -m (flows(?:\.\w+)+)", README))
    assert modules, "the README shows how to run a flow as a script"
    missing = [m for m in sorted(modules) if not (ROOT / (m.replace(".", "/") + ".py")).is_file()]
    assert not missing, f"README.md names flow modules that do not exist: {missing}"


def test_every_relative_link_and_image_exists():
    targets = re.findall(r"!?\[[^\]]*\]\(([^)\s]+)\)", README)
    local = [t.split("#", 1)[0] for t in targets if not re.match(r"[a-z]+:|#", t)]
    assert any(t.startswith("docs/img/") for t in local), "the README shows a committed picture"
    missing = [t for t in local if not (ROOT / t).exists()]
    assert not missing, f"README.md links to files that do not exist: {missing}"


def data_paths() -> list[str]:
    """Every ``data/...`` path the README names (``<name>`` as ``*``); not in quotes (a regex of
    ``dvc exp show --drop 'data/|...'``), not inside another path or a URL."""
    paths = re.findall(r"(?<![\w/.'-])(data/[\w.*<>=/-]*)", README)
    return sorted({re.sub(r"<[^>]+>", "*", p).rstrip(".") for p in paths})


def documented(path: str, rows: list[tuple[str, list[str]]]) -> bool:
    """Whether the data table lists ``path``: its folder (a row) or a path in a row, or a folder above one."""
    for folder, entries in rows:
        folder = folder.rstrip("/")
        bare = path.rstrip("/")
        if fnmatch.fnmatch(bare, folder) or fnmatch.fnmatch(folder, bare):
            return True
        head = bare.split("/")
        depth = len(folder.split("/"))
        if len(head) <= depth or not fnmatch.fnmatch("/".join(head[:depth]), folder):
            continue
        rest = head[depth:]
        for entry in entries:
            parts = entry.rstrip("/").split("/")
            if len(parts) >= len(rest) and all(fnmatch.fnmatch(r, p) or fnmatch.fnmatch(p, r)
                                               for r, p in zip(rest, parts)):
                return True
    return False


def test_every_data_path_is_in_the_data_table():
    rows = data_table()
    paths = data_paths()
    assert "data/report/report.html" in paths
    undocumented = [p for p in paths if not documented(p, rows)]
    assert not undocumented, f"README.md names data paths missing from docs/ARCHITECTURE.md: {undocumented}"


def test_the_data_table_check_refuses_what_the_table_lacks():
    rows = data_table()
    assert documented("data/labels/samples/", rows) and documented("data/train/*/best.pt", rows)
    assert not documented("data/labels/no_such_file.csv", rows) and not documented("data/nowhere/", rows)


#: Words of a lab notebook, not of a product page: commit hashes, dates, machines, work targets.
NOTEBOOK = [
    (re.compile(r"(?<![\w./-])(?=[0-9a-f]*\d)(?=[0-9a-f]*[a-f])[0-9a-f]{7,40}(?![\w./-])"), "a commit hash"),
    (re.compile(r"\b20\d\d-\d\d-\d\d\b"), "a date"),
    (re.compile(r"\btargets?\b", re.IGNORECASE), "a work target"),
    (re.compile(r"\b(previous|this|last) (session|measurement|machine)\b", re.IGNORECASE), "a work note"),
    (re.compile(r"\b(EPYC|Xeon|Ryzen|Threadripper)\b", re.IGNORECASE), "a machine"),
]


def test_no_lab_notebook_lines():
    hits = [f"line {i + 1} ({what}): {line.strip()[:80]}" for i, line in enumerate(LINES)
            for pattern, what in NOTEBOOK if pattern.search(line)]
    why = "README.md reads like a lab notebook (measured figures belong in benchmarks/RESULTS.md):"
    assert not hits, "\n".join([why, *hits])


def test_the_notebook_patterns_catch_what_they_mean():
    samples = {"measured at commit 213323d": "a commit hash", "on 2026-12-25": "a date",
               "the 15-minute target": "a work target", "on a 2-core AMD EPYC": "a machine"}
    for text, what in samples.items():
        assert any(p.search(text) for p, w in NOTEBOOK if w == what), text
    assert not any(p.search("resnet18-f37072fd.pth, 5,000 rays, 256 x 1024") for p, _ in NOTEBOOK)
