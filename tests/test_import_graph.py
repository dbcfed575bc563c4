"""The import rule of ``docs/ARCHITECTURE.md``, read from the source (``ast``, also imports inside functions):

* the top-level packages of ``anavi/`` (``anavi.scenes``, ``anavi.acoustics``, ``anavi.semantics``,
  ``anavi.config``, ...; the single modules ``anavi.schemas``, ``anavi.seeds``, ...) import each other without
  a cycle;
* the library (everything of ``anavi/`` but ``anavi/stages/`` and ``anavi/cli/``) never imports
  ``anavi.stages``, ``anavi.cli`` or ``flows``.
"""

from __future__ import annotations

import ast
from pathlib import Path

import networkx as nx

from tests.code_deps import ROOT, _absolute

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
