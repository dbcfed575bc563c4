"""The tests' own layout: helpers shared by test modules live in helper modules (tests/support/, and the few
other modules that are neither ``test_*.py`` nor ``conftest.py``); no module under tests/ imports a test module or
a conftest (pytest loads those itself; importing one runs it twice under two names and couples the tests)."""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

TESTS = Path(__file__).resolve().parent
ROOT = TESTS.parent


def _is_test_module(name: str) -> bool:
    last = name.rsplit(".", 1)[-1]
    return last.startswith("test_") or last == "conftest"


def _package(rel: Path) -> list[str]:
    """The dotted package of a module at ``rel`` (relative to the repository root)."""
    return list(rel.with_suffix("").parts[:-1])  # a package's __init__ too: its folder


def imported_test_modules(text: str, rel: Path) -> list[tuple[int, str]]:
    """(line, module) of every import in ``text`` (the module at ``rel``) of a ``test_*`` or ``conftest`` module."""
    found = []
    for node in ast.walk(ast.parse(text)):
        if isinstance(node, ast.Import):
            found += [(node.lineno, a.name) for a in node.names if any(_is_test_module(p) for p in a.name.split("."))]
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                pkg = _package(rel)
                base = pkg[: len(pkg) - (node.level - 1)]
                module = ".".join([*base, *([node.module] if node.module else [])])
            else:
                module = node.module or ""
            if any(_is_test_module(p) for p in module.split(".")):
                found.append((node.lineno, module))
            else:  # ``from tests.acoustics import test_physics``, ``from . import conftest``
                found += [(node.lineno, f"{module}.{a.name}") for a in node.names if _is_test_module(a.name)]
    return found


def test_no_module_imports_a_test_module_or_a_conftest():
    bad = []
    for path in sorted(TESTS.rglob("*.py")):
        rel = path.relative_to(ROOT)
        for line, module in imported_test_modules(path.read_text(), rel):
            bad.append(f"{rel}:{line}: imports {module}")
    assert not bad, "move what these import into tests/support/ and import it from there:\n" + "\n".join(bad)


def test_shared_helpers_live_in_helper_modules():
    """tests/support is a package of helpers: no test module in it."""
    support = TESTS / "support"
    assert (support / "__init__.py").is_file()
    assert not [p for p in support.rglob("*.py") if _is_test_module(p.stem)]


@pytest.mark.parametrize("text, rel, expected", [
    ("from tests.acoustics.test_physics import eyring\n", "tests/acoustics/test_fit.py",
     ["tests.acoustics.test_physics"]),
    ("import tests.report.test_report\n", "tests/report/test_wording.py", ["tests.report.test_report"]),
    ("from .conftest import DEMO\n", "tests/recordings/test_spectra.py", ["tests.recordings.conftest"]),
    ("from ..conftest import run_cli\n", "tests/recordings/test_stage.py", ["tests.conftest"]),
    ("from . import test_physics\n", "tests/acoustics/test_fit.py", ["tests.acoustics.test_physics"]),
    ("from tests import conftest\n", "tests/test_flows.py", ["tests.conftest"]),
    ("def f():\n    from tests.planning.conftest import ACTIONS\n", "tests/planning/test_stage.py",
     ["tests.planning.conftest"]),
    ("from . import synth\nfrom tests.support.params import tiny_params\nfrom tests.engine_noise import mean_se\n",
     "tests/recordings/test_audio.py", []),
    ("from .support import params\n", "tests/__init__.py", []),
], ids=["absolute", "import", "relative", "parent", "from-package", "conftest-name", "lazy", "helpers", "support"])
def test_the_check_finds_every_form_of_import(text, rel, expected):
    assert [m for _, m in imported_test_modules(text, Path(rel))] == expected
