"""The code a DVC stage runs: the modules of ``anavi/`` and ``flows/`` its command imports, transitively (AST).

A stage's ``cmd`` is ``anavi <command> ...``; its entry points are the names the ``cmd_<command>`` function of the
``anavi/cli/`` package imports (the stage's flow, or the library functions it calls) plus ``anavi.config`` (every
command reads the params through it).  From there every ``import`` and ``from ... import`` of a module is
followed (also those inside functions: anavi imports lazily), with one refinement that keeps the set to what
a stage runs: a name taken from a package (``from anavi.maps import load_maps``, or ``stages.plan_labels``
after ``from anavi import stages``) leads to the module that defines it, through the package's re-exports,
instead of to every module the package's ``__init__.py`` imports.  The package's ``__init__.py`` file itself
counts (it runs), and a name defined in it follows all of its imports.

Data files of the package (``.json``, ``.yaml``, ``.csv``: the material database, the paper's tables) count
with every module of their folder, including non-package subfolders (``anavi/recordings/reference/``).

The ``anavi/cli/`` package (argument parsing only) and the run-record writer are not counted: neither changes
what a stage writes into its output folder.
"""

from __future__ import annotations

import ast
from functools import cache
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("anavi", "flows")
#: Modules (with their submodules) a stage runs that do not change its outputs (see the module docstring).
NOT_COUNTED = ("anavi.cli", "anavi.io.runs")
DATA_SUFFIXES = (".json", ".yaml", ".csv")
#: The package whose ``cmd_<command>`` functions (in any of its modules) are the entry points of the stages.
CLI = "anavi.cli"


def module_file(name: str) -> Path | None:
    """The file of module ``name`` of this repository (``a/b.py`` or ``a/b/__init__.py``), None when outside."""
    if name.split(".")[0] not in PACKAGES:
        return None
    base = ROOT.joinpath(*name.split("."))
    for f in (base.with_suffix(".py"), base / "__init__.py"):
        if f.is_file():
            return f
    return None


def not_counted(name: str) -> bool:
    """Whether module ``name`` is one of :data:`NOT_COUNTED` or inside one of them."""
    return any(name == m or name.startswith(f"{m}.") for m in NOT_COUNTED)


def is_package(name: str) -> bool:
    f = module_file(name)
    return f is not None and f.name == "__init__.py"


@cache
def _tree(name: str) -> ast.Module:
    return ast.parse(module_file(name).read_text(), filename=str(module_file(name)))


def _absolute(name: str, node: ast.ImportFrom) -> str:
    """The absolute module of ``from <node.module> import ...`` inside module ``name``."""
    if not node.level:
        return node.module or ""
    base = name.split(".") if is_package(name) else name.split(".")[:-1]
    base = base[: len(base) - (node.level - 1)]
    return ".".join([*base, *([node.module] if node.module else [])])


def _attribute_uses(tree: ast.Module, alias: str) -> set[str] | None:
    """Attributes ``alias.X`` used in ``tree``; None when ``alias`` is also used otherwise (as a whole)."""
    attrs, whole = set(), False
    parents = {child: node for node in ast.walk(tree) for child in ast.iter_child_nodes(node)}
    for node in ast.walk(tree):
        if isinstance(node, ast.Name) and node.id == alias:
            parent = parents.get(node)
            if isinstance(parent, ast.Attribute) and parent.value is node:
                attrs.add(parent.attr)
            else:
                whole = True
    return None if whole else attrs


def _defined_names(tree: ast.Module) -> set[str]:
    out = set()
    for node in tree.body:
        if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef, ast.ClassDef)):
            out.add(node.name)
        elif isinstance(node, (ast.Assign, ast.AnnAssign)):
            targets = node.targets if isinstance(node, ast.Assign) else [node.target]
            out |= {t.id for t in targets if isinstance(t, ast.Name)}
    return out


def _reexport(package: str, name: str) -> tuple[str, str] | None:
    """(module, name) a package's ``__init__`` takes ``name`` from: a top-level ``from ... import``, or a lazy
    re-export through a module-level ``_EXPORTS = {"name": "package.module", ...}`` literal (PEP 562
    ``__getattr__``, as ``anavi/stages/__init__.py`` does)."""
    for node in _tree(package).body:
        if isinstance(node, ast.ImportFrom):
            for a in node.names:
                if (a.asname or a.name) == name:
                    return _absolute(package, node), a.name
        target = node.target if isinstance(node, ast.AnnAssign) else (
            node.targets[0] if isinstance(node, ast.Assign) and len(node.targets) == 1 else None)
        if isinstance(target, ast.Name) and target.id == "_EXPORTS" and node.value is not None:
            exports = ast.literal_eval(node.value)
            if name in exports:
                return exports[name], name
    return None


class Closure:
    """The files reached from some entry points (see the module docstring)."""

    def __init__(self) -> None:
        self.files: set[Path] = set()
        self._whole: set[str] = set()
        self._names: set[tuple[str, str]] = set()

    def _touch(self, name: str) -> None:
        """Count ``name``'s file and the ``__init__.py`` of every package above it (they run on import)."""
        parts = name.split(".")
        for k in range(1, len(parts) + 1):
            f = module_file(".".join(parts[:k]))
            if f is not None and not not_counted(".".join(parts[:k])):
                self.files.add(f)

    def whole(self, name: str) -> None:
        """Everything module ``name`` runs: its file and every import in it, followed."""
        if name in self._whole or module_file(name) is None or not_counted(name):
            return
        self._whole.add(name)
        self._touch(name)
        tree = _tree(name)
        for node in ast.walk(tree):
            if isinstance(node, ast.Import):
                for a in node.names:
                    if a.asname and is_package(a.name):
                        uses = _attribute_uses(tree, a.asname)
                        if uses is not None:
                            self._touch(a.name)
                            for attr in uses:
                                self.name(a.name, attr)
                            continue
                    self.whole(a.name)
            elif isinstance(node, ast.ImportFrom):
                mod = _absolute(name, node)
                for a in node.names:
                    sub = f"{mod}.{a.name}"
                    if module_file(sub) is not None:
                        uses = _attribute_uses(tree, a.asname or a.name) if is_package(sub) else None
                        if uses is None:
                            self.whole(sub)
                        else:  # ``from anavi import stages`` then ``stages.plan_labels``: the names used
                            self._touch(sub)
                            for attr in uses:
                                self.name(sub, attr)
                    else:
                        self.name(mod, a.name)

    def name(self, module: str, attr: str) -> None:
        """What using ``module.attr`` runs: the module defining it (through a package's re-exports)."""
        if (module, attr) in self._names or module_file(module) is None or not_counted(module):
            return
        self._names.add((module, attr))
        sub = f"{module}.{attr}"
        if module_file(sub) is not None:
            return self.whole(sub)
        if is_package(module) and attr not in _defined_names(_tree(module)):
            src = _reexport(module, attr)
            if src is not None:
                self._touch(module)
                return self.name(*src)
        self.whole(module)


def cli_modules() -> list[str]:
    """The modules of the :data:`CLI` package: the package itself and every ``.py`` file in its folder."""
    folder = module_file(CLI).parent
    return [CLI, *(f"{CLI}.{f.stem}" for f in sorted(folder.glob("*.py")) if f.stem not in ("__init__", "__main__"))]


def command_entry(command: str) -> list[tuple[str, str]]:
    """(module, name) pairs of the code ``anavi <command>`` runs: what its ``cmd_<command>`` function of the
    ``anavi/cli/`` package imports inside it (its stage's code) or, for a stage with no such function (the CLI's
    ``cmd_stage`` runs it), what ``cmd_stage`` imports plus the flow, plan, unit and finish functions its registry
    entry names by dotted path (``anavi.stages.registry``)."""

    def imports(name: str) -> list[tuple[str, str]] | None:
        for module in cli_modules():
            fn = next((n for n in _tree(module).body if isinstance(n, ast.FunctionDef) and n.name == name), None)
            if fn is not None:
                return [(_absolute(module, node), a.name) for node in ast.walk(fn)
                        if isinstance(node, ast.ImportFrom) for a in node.names]
        return None

    own = imports(f"cmd_{command}")
    if own is not None:
        return own
    from anavi.stages.registry import STAGES

    if command not in STAGES:
        raise KeyError(f"anavi/cli/ has no cmd_{command} and the registry no stage {command!r} (`anavi {command}`)")
    st = STAGES[command]
    dotted = [st.flow.replace(":", "."), *(d for d in (st.plan, st.unit, st.finish) if d)]
    return [*(imports("cmd_stage") or []), *(tuple(d.rsplit(".", 1)) for d in dotted)]


def stage_code(cmd: str) -> set[Path]:
    """The code files (absolute paths) a stage whose ``cmd`` is ``anavi <command> ...`` runs."""
    import shlex

    from anavi.cli.parser import build_parser

    words = shlex.split(cmd)
    if len(words) < 2 or words[0] != "anavi":
        raise ValueError(f"stage command {cmd!r} is not `anavi <command> ...`")
    command = build_parser().parse_args(words[1:]).command  # options before the command are allowed
    c = Closure()
    c.whole("anavi.config")
    for module, name in command_entry(command):
        c.name(module, name)
    return c.files | {d for f in c.files for d in data_files(f.parent)}


def data_files(folder: Path) -> set[Path]:
    """Package data in ``folder`` and its subfolders that are not packages (see the module docstring)."""
    out = {f for f in folder.iterdir() if f.is_file() and f.suffix in DATA_SUFFIXES}
    for sub in folder.iterdir():
        if sub.is_dir() and not (sub / "__init__.py").exists() and sub.name != "__pycache__":
            out |= data_files(sub)
    return out
