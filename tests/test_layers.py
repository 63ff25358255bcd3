"""The package's layers import one way and no module imports itself back (docs/architecture.md)."""

from __future__ import annotations

import ast
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PACKAGE = ROOT / "hexapod_env"
LAYERS = (
    "resources",
    "checks",
    "jit",
    "model",
    "energy",
    "dynamics",
    "control",
    "planner",
    "walker",
    "envs",
    "experiments",
    "rl",
)
"""Lowest first: a module may import its own layer and the ones before it."""


def module_name(path: Path) -> str:
    return ".".join(path.relative_to(ROOT).with_suffix("").parts).removesuffix(".__init__")


def imports(path: Path) -> set[str]:
    """Modules of the package that ``path`` imports, at any depth of its code."""
    found = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            subs = [f"{node.module}.{a.name}" for a in node.names]
            modules = [s for s in subs if (ROOT / (s.replace(".", "/") + ".py")).is_file()]
            found.update(modules or [node.module])
        elif isinstance(node, ast.Import):
            found.update(a.name for a in node.names)
    return {m for m in found if m.split(".")[0] == "hexapod_env"}


GRAPH = {module_name(p): imports(p) for p in sorted(PACKAGE.rglob("*.py"))}


def layer(module: str) -> str | None:
    parts = module.split(".")
    return parts[1] if len(parts) > 1 else None


def test_every_module_belongs_to_a_layer():
    assert {layer(m) for m in GRAPH} - {None} == set(LAYERS)


def test_no_layer_imports_a_higher_one():
    upward = [
        (m, t)
        for m, targets in GRAPH.items()
        for t in targets
        if layer(m) and layer(t) and LAYERS.index(layer(t)) > LAYERS.index(layer(m))
    ]
    assert not upward, upward


def test_no_import_cycle_between_modules():
    edges = {m: {t for t in ts if t in GRAPH and t != m} for m, ts in GRAPH.items()}
    state: dict[str, int] = {}  # 1: on the current path, 2: done

    def visit(m: str, path: list[str]) -> list[str] | None:
        state[m] = 1
        for t in sorted(edges[m]):
            if state.get(t) == 1:
                return [*path[path.index(t) :], t]
            if t not in state and (cycle := visit(t, [*path, t])):
                return cycle
        state[m] = 2
        return None

    for m in sorted(edges):
        if m not in state:
            cycle = visit(m, [m])
            assert cycle is None, " -> ".join(cycle)
