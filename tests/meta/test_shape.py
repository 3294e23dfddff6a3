"""The package's shape, checked: no import circles between mavplan modules, no module over 450 lines, imports of
mavplan's own modules at module top, and the README's Python example runs as written."""

from __future__ import annotations

import ast
import re
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
PKG = ROOT / "mavplan"
MAX_LINES = 450


def _modules() -> dict[str, Path]:
    out = {}
    for path in PKG.rglob("*.py"):
        rel = path.relative_to(ROOT).with_suffix("")
        parts = list(rel.parts)
        if parts[-1] == "__init__":
            parts = parts[:-1]
        out[".".join(parts)] = path
    return out


def _imports(path: Path, name: str, modules: dict[str, Path], *, top_only: bool) -> set[str]:
    """The mavplan modules ``path`` imports (``from a.b import c`` counts a.b.c when c is a module, else a.b)."""
    tree = ast.parse(path.read_text())
    nodes = tree.body if top_only else list(ast.walk(tree))
    return _imports_from_tree(ast.Module(body=nodes, type_ignores=[]), path, name, modules)


def _imports_from_tree(tree: ast.Module, path: Path, name: str, modules: dict[str, Path]) -> set[str]:
    found: set[str] = set()
    is_pkg = path.name == "__init__.py"
    for node in tree.body:
        if isinstance(node, ast.Import):
            found.update(a.name for a in node.names if a.name.startswith("mavplan"))
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                pkg = name.split(".") if is_pkg else name.split(".")[:-1]
                pkg = pkg[: len(pkg) - node.level + 1]
                base = ".".join(pkg + ([base] if base else []))
            if not base.startswith("mavplan"):
                continue
            for a in node.names:
                sub = f"{base}.{a.name}"
                found.add(sub if sub in modules else base)
    return {m for m in found if m in modules and m != name}


def _guarded_imports(path: Path, name: str, mods: dict[str, Path]) -> set[str]:
    """Imports inside a module-level ``if TYPE_CHECKING:`` / ``try:`` block count as module top."""
    tree = ast.parse(path.read_text())
    found: set[str] = set()
    for node in tree.body:
        if isinstance(node, (ast.If, ast.Try)):
            sub = ast.Module(body=[n for n in ast.walk(node) if isinstance(n, (ast.Import, ast.ImportFrom))],
                             type_ignores=[])
            tmp = path.with_name(path.name)  # same path for relative-import resolution
            found |= _imports_from_tree(sub, tmp, name, mods)
    return found


def _graph(top_only: bool) -> dict[str, set[str]]:
    mods = _modules()
    return {name: _imports(path, name, mods, top_only=top_only) for name, path in mods.items()}


def test_no_import_circle_between_mavplan_modules():
    graph = _graph(top_only=False)
    # A package's __init__ re-exporting its children is not a circle back up the flow; leave the public API
    # (mavplan/__init__.py, imported lazily) and subpackage __init__s that only re-export out of the edges.
    graph = {k: {m for m in v if m != "mavplan"} for k, v in graph.items() if k != "mavplan"}
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on: set[str] = set()
    cycles: list[list[str]] = []
    sys.setrecursionlimit(10_000)

    def strong(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        on.add(v)
        for w in graph.get(v, ()):
            if w not in index:
                strong(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on.discard(w)
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1:
                cycles.append(sorted(comp))

    for v in graph:
        if v not in index:
            strong(v)
    assert cycles == [], f"import circles: {cycles}"


def test_no_module_over_450_lines():
    long = {str(p.relative_to(ROOT)): n for p in PKG.rglob("*.py") if (n := len(p.read_text().splitlines())) > MAX_LINES}
    assert long == {}


def test_mavplan_imports_are_at_module_top():
    """Function-level imports of mavplan's own modules hide the graph; only the public API may defer them."""
    mods = _modules()
    late = {}
    for name, path in mods.items():
        if name == "mavplan":
            continue
        every = _imports(path, name, mods, top_only=False)
        top = _imports(path, name, mods, top_only=True) | _guarded_imports(path, name, mods)
        if every - top:
            late[name] = sorted(every - top)
    assert late == {}


@pytest.mark.slow
def test_readme_python_example_runs_as_written(tmp_path):
    text = (ROOT / "README.md").read_text()
    m = re.search(r"```python\n(.*?)```", text, re.S)
    assert m, "README.md has no ```python block"
    proc = subprocess.run([sys.executable, "-c", m.group(1)], cwd=ROOT, capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr[-2000:]
