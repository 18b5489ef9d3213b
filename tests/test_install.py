"""The tests run against the installed package, not the source folder; its metadata declares what it imports."""

import ast
import importlib.metadata
import pathlib
import sys

import pytest
from packaging.markers import default_environment
from packaging.requirements import Requirement

import rhex_gym

ROOT = pathlib.Path(__file__).resolve().parents[1]
OLDEST = "3.10"  # requires-python's lower bound


def test_package_is_the_installed_wheel():
    path = pathlib.Path(rhex_gym.__file__).resolve()
    assert "site-packages" in path.parts, path
    assert (path.parent / "py.typed").exists()
    assert rhex_gym._rhex.__file__.endswith((".so", ".pyd"))


def _gate(test: ast.expr) -> tuple[str, tuple[int, ...]] | None:
    """``(op, version)`` of an ``if sys.version_info OP (3, 11):`` test, else None."""
    if not (isinstance(test, ast.Compare) and len(test.ops) == 1 and isinstance(test.comparators[0], ast.Tuple)):
        return None
    left = test.left
    if not (isinstance(left, ast.Attribute) and left.attr == "version_info"):
        return None
    version = tuple(int(e.value) for e in test.comparators[0].elts if isinstance(e, ast.Constant))
    return type(test.ops[0]).__name__, version


def _imported(nodes: list[ast.stmt]) -> set[str]:
    out = set()
    for node in nodes:
        for sub in ast.walk(node):
            if isinstance(sub, ast.Import):
                out |= {a.name.split(".")[0] for a in sub.names}
            elif isinstance(sub, ast.ImportFrom) and sub.module and not sub.level:
                out.add(sub.module.split(".")[0])
    return out


def version_gated_imports(package: pathlib.Path) -> dict[str, tuple[int, ...]]:
    """The modules the package imports only below some Python version: ``{module: version}``."""
    found: dict[str, tuple[int, ...]] = {}
    for path in sorted(package.rglob("*.py")):
        for node in ast.walk(ast.parse(path.read_text(), str(path))):
            if not isinstance(node, ast.If) or (gate := _gate(node.test)) is None:
                continue
            op, version = gate
            below = {"GtE": node.orelse, "Gt": node.orelse, "Lt": node.body, "LtE": node.body}.get(op, [])
            for module in _imported(below) - set(sys.stdlib_module_names):
                found[module] = version
    return found


def requires_dist() -> list[str]:
    """Requires-Dist of the installed distribution; for a source checkout on a path (no metadata), the same
    lines built from its pyproject.toml."""
    try:
        return importlib.metadata.requires("rhex-gym") or []
    except importlib.metadata.PackageNotFoundError:
        import tomllib

        project = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]
        extras = [f"{r.split(';')[0]}; extra == '{name}'" for name, rs in project["optional-dependencies"].items()
                  for r in rs if ";" not in r]
        return list(project["dependencies"]) + extras


def _selected(r: Requirement, python: str, extra: str = "") -> bool:
    if r.marker is None:
        return not extra
    env = {**default_environment(), "python_version": python, "python_full_version": python + ".0", "extra": extra}
    return r.marker.evaluate(env) and (not extra or not r.marker.evaluate({**env, "extra": ""}))


def test_the_scan_finds_the_tomli_fallback():
    # The scan must see readings.py's `if sys.version_info >= (3, 11): import tomllib / else: import tomli`,
    # or the next test would pass on nothing.
    assert version_gated_imports(pathlib.Path(rhex_gym.__file__).parent).get("tomli") == (3, 11)


def test_every_version_gated_import_is_a_dependency_with_its_marker():
    """A module imported only below Python 3.x must be a base requirement (no extra) whose marker selects it
    below 3.x and not from 3.x on: on the oldest Python the package declares, every command imports it."""
    gated = version_gated_imports(pathlib.Path(rhex_gym.__file__).parent)
    reqs = [Requirement(r) for r in requires_dist()]
    for module, version in gated.items():
        below = ".".join(map(str, (version[0], version[1] - 1)))
        at = ".".join(map(str, version[:2]))
        matching = [r for r in reqs if r.name.lower() == module.lower()]
        assert matching, f"{module} is imported below Python {at} but not in Requires-Dist {[str(r) for r in reqs]}"
        for r in matching:
            assert r.marker is not None, f"{r}: needs a python_version marker"
            assert _selected(r, below) and _selected(r, OLDEST), f"{r}: not installed on Python {below}"
            assert not _selected(r, at), f"{r}: installed on Python {at}, which has it in the standard library"


@pytest.mark.parametrize("python", [OLDEST, "3.13"])
def test_render_extra_brings_pygame_and_an_encoder(python):
    """The `render` extra, which the missing-pygame error names, brings pygame and Pillow (the GIF encoder)."""
    names = {r.name.lower() for r in map(Requirement, requires_dist()) if _selected(r, python, extra="render")}
    assert {"pygame", "pillow"} <= names, names
