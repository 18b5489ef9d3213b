"""The package's import structure: no cycle among its modules, counting the imports inside functions
(which hide a cycle from Python until the function runs), and every module importable on its own in a
fresh interpreter."""

from __future__ import annotations

import ast
import importlib.util
import pathlib
import subprocess
import sys

import pytest

import rhex_gym

ROOT = pathlib.Path(rhex_gym.__file__).parent


def _modules() -> dict[str, pathlib.Path]:
    out = {}
    for path in sorted(ROOT.rglob("*.py")):
        rel = path.relative_to(ROOT.parent).with_suffix("")
        parts = list(rel.parts)
        if parts[-1] == "__init__":
            parts = parts[:-1]
        out[".".join(parts)] = path
    return out


MODULES = _modules()


def _target(name: str) -> str | None:
    """The package module a dotted import name lands in (the longest known prefix)."""
    while name and name not in MODULES:
        name = name.rpartition(".")[0]
    return name or None


def import_edges(module: str, path: pathlib.Path) -> set[str]:
    """The package modules ``module`` imports anywhere in its text (module level or inside functions).
    ``from pkg import name`` counts as an import of ``pkg.name`` where that is a module, else of ``pkg``;
    an import of the root package ``rhex_gym`` (whose ``__init__`` only re-exports) is left out."""
    package = module if path.name == "__init__.py" else module.rpartition(".")[0]
    edges = set()
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.Import):
            names = [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.rsplit(".", node.level - 1)[0] if node.level > 1 else package
                base = f"{base}.{node.module}" if node.module else base
            else:
                base = node.module or ""
            names = [f"{base}.{a.name}" if f"{base}.{a.name}" in MODULES else base for a in node.names]
        else:
            continue
        for n in names:
            t = _target(n) if n.startswith("rhex_gym") else None
            if t is not None and t != "rhex_gym" and t != module:
                edges.add(t)
    return edges


def find_cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """The strongly connected components with more than one module (Tarjan)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on: set[str] = set()
    out: list[list[str]] = []

    def visit(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        on.add(v)
        for w in graph.get(v, ()):
            if w not in index:
                visit(w)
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
                out.append(sorted(comp))

    for v in sorted(graph):
        if v not in index:
            visit(v)
    return out


def test_the_cycle_finder_finds_a_hidden_cycle():
    graph = {"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}
    assert find_cycles(graph) == [["a", "b", "c"]]
    assert find_cycles({"a": {"b"}, "b": set()}) == []


def test_function_level_imports_count_as_edges(tmp_path):
    src = tmp_path / "m.py"
    src.write_text("def f():\n    from rhex_gym import claims\n    import rhex_gym.readings as r\n")
    assert import_edges("rhex_gym.x", src) == {"rhex_gym.claims", "rhex_gym.readings"}


def test_the_package_has_no_import_cycle():
    graph = {m: import_edges(m, p) for m, p in MODULES.items()}
    assert find_cycles(graph) == []


@pytest.mark.parametrize("module", sorted(MODULES))
def test_each_module_imports_on_its_own(module):
    """In a fresh interpreter, so that no earlier import hides an order-dependent cycle. A module whose
    optional third-party dependency (ray, torch, SB3) is absent may fail with ModuleNotFoundError for it,
    and for nothing else."""
    code = (
        "import importlib, sys\n"
        "try:\n"
        f"    importlib.import_module({module!r})\n"
        "except ModuleNotFoundError as e:\n"
        "    if (e.name or '').startswith('rhex_gym'):\n"
        "        raise\n"
        "    print('missing', e.name)\n"
    )
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd="/")
    assert r.returncode == 0, r.stderr
    if r.stdout.startswith("missing"):
        assert importlib.util.find_spec(r.stdout.split()[1].split(".")[0]) is None, r.stdout
