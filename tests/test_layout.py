"""The package's layering, read from the source (the reference is the layer table in the README):
every import of a ``humar_jax`` module, at module level or inside a function, goes to the same
layer or a lower one; the module-level import graph has no cycle; every module imports."""

from __future__ import annotations

import ast
import importlib
import pkgutil
from pathlib import Path

import pytest

import humar_jax

PKG = Path(humar_jax.__file__).parent

#: Bottom to top, as the README's layout section lists them. A module may import its own layer
#: and those below it.
LAYERS: tuple[tuple[str, ...], ...] = (
    ("humar_jax", "conventions", "errors", "paths", "precision", "validate", "interrupts", "safe_io", "chunks",
     "wheels", "devices"),
    ("camera",),
    ("triangulation",),
    ("skeletons",),
    ("consistency",),
    ("body",),
    ("io",),
    ("augmenter",),
    ("ik",),
    ("synth",),
    ("recognition",),
    ("pose",),
    ("pipeline",),
    ("robot",),
    ("demo",),
    ("commands", "cli"),
)
LAYER_OF = {name: i for i, names in enumerate(LAYERS) for name in names}


def _modules() -> list[tuple[str, Path]]:
    out = []
    for f in sorted(PKG.rglob("*.py")):
        parts = ("humar_jax",) + f.relative_to(PKG).with_suffix("").parts
        if parts[-1] == "__init__":
            parts = parts[:-1]
        out.append((".".join(parts), f))
    return out


def _group(module: str) -> str:
    parts = module.split(".")
    return parts[1] if len(parts) > 1 else parts[0]


def _imports(path: Path) -> list[tuple[str, int, bool]]:
    """``(imported humar_jax module, line, at module level)`` for every import in the file."""
    tree = ast.parse(path.read_text())
    top = {id(n) for n in tree.body}
    out = []
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom) and node.module and node.module.split(".")[0] == "humar_jax":
            for alias in node.names:  # `from humar_jax import triangulation` names a module
                sub = f"{node.module}.{alias.name}"
                target = sub if (PKG / Path(*sub.split(".")[1:])).with_suffix(".py").exists() or (
                    PKG / Path(*sub.split(".")[1:])).is_dir() else node.module
                out.append((target, node.lineno, id(node) in top))
        elif isinstance(node, ast.Import):
            out += [(a.name, node.lineno, id(node) in top) for a in node.names if a.name.split(".")[0] == "humar_jax"]
    return out


def test_every_group_has_a_layer():
    groups = {_group(m) for m, _ in _modules()}
    assert groups <= set(LAYER_OF), f"add {sorted(groups - set(LAYER_OF))} to LAYERS (and the README)"


def test_nothing_imports_upward():
    bad = []
    for mod, path in _modules():
        here = LAYER_OF[_group(mod)]
        for target, line, _ in _imports(path):
            if LAYER_OF[_group(target)] > here:
                bad.append(f"{path.relative_to(PKG.parent)}:{line} ({_group(mod)}) imports {target} ({_group(target)})")
    assert not bad, "upward imports:\n" + "\n".join(bad)


def test_module_level_imports_have_no_cycle():
    graph = {mod: {t for t, _, top in _imports(path) if top and t != mod} for mod, path in _modules()}
    state: dict[str, int] = {}

    def visit(node, stack):
        state[node] = 1
        for nxt in graph.get(node, ()):
            if state.get(nxt) == 1:
                raise AssertionError("import cycle: " + " -> ".join(stack[stack.index(nxt):] + [nxt]))
            if nxt in graph and not state.get(nxt):
                visit(nxt, stack + [nxt])
        state[node] = 2

    for mod in graph:
        if not state.get(mod):
            visit(mod, [mod])


@pytest.mark.parametrize("name", [m.name for m in pkgutil.walk_packages(humar_jax.__path__, "humar_jax.")])
def test_every_module_imports(name):
    importlib.import_module(name)
