"""The import rule of ``docs/ARCHITECTURE.md``, read from the source (``ast``, also imports inside functions):

* the top-level packages of ``anavi/`` (``anavi.scenes``, ``anavi.acoustics``, ``anavi.semantics``,
  ``anavi.config``, ...; the single modules ``anavi.schemas``, ``anavi.seeds``, ...) import each other without
  a cycle;
* the modules of ``anavi/`` import each other without a cycle either: every import counts, at module level,
  inside functions and under ``TYPE_CHECKING`` (a circle there is one a refactor turns into an import error);
  inference and maps (``anavi.models.predict``, ``anavi.maps.model_maps``) reach the checkpoint format without
  the trainer (``anavi.models.train``);
* the library (everything of ``anavi/`` but ``anavi/stages/`` and ``anavi/cli/``) never imports
  ``anavi.stages``, ``anavi.cli`` or ``flows``.
"""

from __future__ import annotations

import ast
from pathlib import Path

import networkx as nx

from tests.code_deps import ROOT, _absolute, module_file

GLUE = ("anavi.stages", "anavi.cli")


def _module_name(path: Path) -> str:
    parts = list(path.relative_to(ROOT).with_suffix("").parts)
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def imports_of(path: Path) -> set[str]:
    """Absolute names of the modules (and, for ``from m import x``, of ``m.x``) that ``path`` imports."""
    name = _module_name(path)
    out: set[str] = set()
    for node in ast.walk(ast.parse(path.read_text(), filename=str(path))):
        if isinstance(node, ast.Import):
            out |= {a.name for a in node.names}
        elif isinstance(node, ast.ImportFrom):
            mod = _absolute(name, node)
            out.add(mod)
            out |= {f"{mod}.{a.name}" for a in node.names}
    return out


def _top(name: str) -> str | None:
    """``anavi.scenes.mesh`` -> ``anavi.scenes``; None outside ``anavi`` or for the bare ``anavi`` package."""
    parts = name.split(".")
    return ".".join(parts[:2]) if parts[0] == "anavi" and len(parts) > 1 else None


def package_graph() -> nx.DiGraph:
    """Edges between top-level modules/packages of ``anavi/``, each with the files that make it."""
    graph = nx.DiGraph()
    for f in sorted((ROOT / "anavi").rglob("*.py")):
        src = _top(_module_name(f))
        if src is None:
            continue
        graph.add_node(src)
        for imported in imports_of(f):
            dst = _top(imported)
            if dst is None or dst == src or not ((ROOT / dst.replace(".", "/")).is_dir()
                                                 or (ROOT / dst.replace(".", "/")).with_suffix(".py").is_file()):
                continue  # ``from anavi import __version__`` and the like: the package root, no module
            graph.add_edge(src, dst)
            graph.edges[src, dst].setdefault("files", set()).add(str(f.relative_to(ROOT)))
    return graph


def test_the_packages_of_anavi_import_each_other_without_a_cycle():
    graph = package_graph()
    assert {"anavi.scenes", "anavi.acoustics", "anavi.semantics"} <= set(graph)  # the parser sees the tree
    cycles = list(nx.simple_cycles(graph))
    described = [" -> ".join([*c, c[0]]) + " (" + "; ".join(
        f"{a}->{b}: {', '.join(sorted(graph.edges[a, b]['files']))}" for a, b in zip(c, [*c[1:], c[0]])) + ")"
        for c in cycles]
    assert not cycles, "import cycles between packages of anavi/: " + " | ".join(described)


def _anavi_module(name: str) -> str | None:
    """The module of ``anavi/`` a dotted import name denotes (``anavi.models.nets.AnpNet`` -> ``anavi.models.nets``,
    ``anavi.models.nets`` itself, a package's ``__init__``), None outside ``anavi/``."""
    while name:
        if name.split(".")[0] == "anavi" and module_file(name) is not None:
            return name
        name = name.rpartition(".")[0]
    return None


def module_edges(name: str, text: str) -> set[str]:
    """The modules of ``anavi/`` that module ``name`` (source ``text``) imports, itself left out."""
    out: set[str] = set()
    for node in ast.walk(ast.parse(text)):
        if isinstance(node, ast.Import):
            targets = [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            mod = _absolute(name, node)
            targets = [f"{mod}.{a.name}" for a in node.names]
        else:
            continue
        out |= {m for m in map(_anavi_module, targets) if m is not None and m != name}
    return out


def module_graph() -> nx.DiGraph:
    """Edges between the modules of ``anavi/``: every import (module level, in functions, under TYPE_CHECKING)."""
    graph = nx.DiGraph()
    for f in sorted((ROOT / "anavi").rglob("*.py")):
        src = _module_name(f)
        graph.add_node(src)
        graph.add_edges_from((src, dst) for dst in module_edges(src, f.read_text()))
    return graph


def test_the_modules_of_anavi_import_each_other_without_a_cycle():
    graph = module_graph()
    assert {"anavi.models.train", "anavi.models.data", "anavi.models.checkpoint"} <= set(graph)
    cycles = sorted(" -> ".join([*c, c[0]]) for c in nx.simple_cycles(graph))
    assert not cycles, f"{len(cycles)} import cycles between modules of anavi/: " + " | ".join(cycles)


def test_inference_and_maps_reach_the_checkpoints_without_the_trainer():
    graph = module_graph()
    for user in ("anavi.models.predict", "anavi.maps.model_maps", "anavi.models.data"):
        assert "anavi.models.train" not in nx.descendants(graph, user), (
            f"{user} imports the trainer: " + " -> ".join(nx.shortest_path(graph, user, "anavi.models.train")))
    assert graph.has_edge("anavi.models.predict", "anavi.models.checkpoint")


def test_the_module_graph_sees_circles_through_type_checking_and_functions():
    """The cycle check rests on :func:`module_edges`: a TYPE_CHECKING import and a function-local one are edges."""
    text = ("from typing import TYPE_CHECKING\nif TYPE_CHECKING:\n    from anavi.models.train import ModelSpec\n\n"
            "def f():\n    from .nets import AnpNet\n    from anavi import schemas\n")
    assert module_edges("anavi.models.data", text) == {"anavi.models.train", "anavi.models.nets", "anavi.schemas"}


def test_scenes_and_acoustics_share_only_the_ground_floor():
    graph = package_graph()
    assert not graph.has_edge("anavi.scenes", "anavi.acoustics")
    assert not graph.has_edge("anavi.acoustics", "anavi.scenes")
    assert graph.has_edge("anavi.scenes", "anavi.semantics") and graph.has_edge("anavi.acoustics", "anavi.semantics")


def test_the_library_never_imports_the_glue():
    bad = []
    for f in sorted((ROOT / "anavi").rglob("*.py")):
        name = _module_name(f)
        if name.startswith(GLUE):
            continue
        for imported in imports_of(f):
            if imported.split(".")[0] == "flows" or imported.startswith(tuple(f"{g}." for g in GLUE)) \
                    or imported in GLUE:
                bad.append(f"{f.relative_to(ROOT)} imports {imported}")
    assert not bad, "the library imports stages/cli/flows: " + "; ".join(sorted(set(bad)))


def test_the_parser_sees_function_local_and_relative_imports(tmp_path):
    """The checks above rest on :func:`imports_of`: it must see imports inside functions and relative ones."""
    src = ROOT / "anavi" / "stages" / "common.py"
    found = imports_of(src)
    assert "anavi.semantics.mesh" in found  # a function-local import of common.py
    text = "from .. import stages\n\ndef f():\n    from ..stages.rir import scene_acoustics\n"
    fake = ROOT / "anavi" / "maps" / "simulate.py"
    tree_names = set()
    for node in ast.walk(ast.parse(text)):
        if isinstance(node, ast.ImportFrom):
            tree_names.add(_absolute(_module_name(fake), node))
    assert tree_names == {"anavi", "anavi.stages.rir"}
