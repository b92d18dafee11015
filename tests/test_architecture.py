"""The code's shape, checked: one-way imports, short functions, small modules.

The import graph is read from the source (every ``import`` of a project module, at module
level or inside a function, except under ``if TYPE_CHECKING:``), so a lazy import that
closes a cycle is caught as well as a top-level one.
"""
from __future__ import annotations

import ast
import graphlib
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
PACKAGES = ("pipeline", "analysis")
MAX_FUNCTION_LINES = 80
MAX_MODULE_LINES = 400
# a function may be longer if the comment line right above its ``def`` starts with this
LONG_MARK = "# long:"
# modules allowed to be longer, and why
LONG_MODULES = {"pipeline/config.py": (540, "the typed schema: one dataclass per config group "
                                            "with its checks, no other logic; every default's "
                                            "one home and the source of docs/config.md")}


def _modules() -> dict:
    """Dotted module name -> path, for every .py file of the project's packages."""
    out = {}
    for pkg in PACKAGES:
        for path in sorted((ROOT / pkg).rglob("*.py")):
            parts = path.relative_to(ROOT).with_suffix("").parts
            name = ".".join(parts[:-1] if parts[-1] == "__init__" else parts)
            out[name] = path
    return out


def _is_type_checking(node: ast.If) -> bool:
    test = node.test
    return (isinstance(test, ast.Name) and test.id == "TYPE_CHECKING") or \
        (isinstance(test, ast.Attribute) and test.attr == "TYPE_CHECKING")


def _imports(tree: ast.AST, module: str, known: set) -> set:
    """Project modules imported anywhere in ``tree`` (TYPE_CHECKING blocks excluded)."""
    found = set()

    def visit(node):
        if isinstance(node, ast.If) and _is_type_checking(node):
            for child in node.orelse:
                visit(child)
            return
        if isinstance(node, ast.Import):
            found.update(a.name for a in node.names)
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:  # relative import
                pkg = module.split(".")[: -node.level] if not module.endswith("__init__") else []
                base = ".".join(pkg + ([base] if base else []))
            found.add(base)
            found.update(f"{base}.{a.name}" for a in node.names)
        for child in ast.iter_child_nodes(node):
            visit(child)

    visit(tree)
    # keep the longest known prefix of each name (``pipeline.store.load_records`` ->
    # ``pipeline.store``); a package's __init__ does not count as importing itself
    out = set()
    for name in found:
        parts = name.split(".")
        for i in range(len(parts), 0, -1):
            cand = ".".join(parts[:i])
            if cand in known:
                if cand != module:
                    out.add(cand)
                break
    return out


def _graph() -> dict:
    mods = _modules()
    known = set(mods)
    return {m: _imports(ast.parse(p.read_text()), m, known) for m, p in mods.items()}


def test_no_import_cycle():
    graph = _graph()
    # a package __init__ re-exporting its submodules is not a cycle with them
    for mod, deps in graph.items():
        graph[mod] = {d for d in deps if not d.startswith(mod + ".") or mod in PACKAGES}
        graph[mod] = {d for d in graph[mod] if not mod.startswith(d + ".")}
    try:
        order = list(graphlib.TopologicalSorter(graph).static_order())
    except graphlib.CycleError as exc:
        pytest.fail(f"import cycle: {' -> '.join(exc.args[1])}")
    assert set(order) == set(graph)


def test_every_module_imports_in_dependency_order():
    """Import each module in a fresh interpreter, leaves first: none needs a later one."""
    graph = _graph()
    for mod, deps in graph.items():
        graph[mod] = {d for d in deps if not mod.startswith(d + ".")}
    order = [m for m in graphlib.TopologicalSorter(graph).static_order()
             if m not in PACKAGES]
    code = "import importlib\nfor m in %r:\n    importlib.import_module(m)\n" % order
    proc = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True,
                          text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr[-3000:]


def test_config_is_upstream_of_schedule():
    graph = _graph()
    assert graph["pipeline.enums"] == set(), "the leaf module imports nothing of the project"
    assert "pipeline.schedule" not in graph["pipeline.config"]
    assert "pipeline.config" not in graph["pipeline.schedule"]


def _long_functions(path: Path):
    lines = path.read_text().splitlines()
    tree = ast.parse("\n".join(lines))
    for node in ast.walk(tree):
        if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
            length = node.end_lineno - node.lineno + 1
            first = min([node.lineno] + [d.lineno for d in node.decorator_list])
            marked = first >= 2 and lines[first - 2].strip().startswith(LONG_MARK)
            if length > MAX_FUNCTION_LINES and not marked:
                yield f"{path.relative_to(ROOT)}::{node.name} ({length} lines)"


def test_functions_are_short():
    """No function over 80 lines in pipeline/ or analysis/, unless a comment says why."""
    long = [f for p in _modules().values() for f in _long_functions(p)]
    assert not long, "functions over %d lines without a '%s' comment: %s" % (
        MAX_FUNCTION_LINES, LONG_MARK, ", ".join(long))


def test_modules_are_small():
    big = [f"{p.relative_to(ROOT)} ({n} lines)" for p in _modules().values()
           if (n := len(p.read_text().splitlines()))
           > LONG_MODULES.get(str(p.relative_to(ROOT)), (MAX_MODULE_LINES,))[0]]
    assert not big, f"modules over {MAX_MODULE_LINES} lines: {', '.join(big)}"
