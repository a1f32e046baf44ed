"""The package's layers point down (docs/design.md): envs < transforms < modules < objectives < training < evaluation.

Every import of a ``dwqpp`` module is read from the source (module level and inside functions alike); an import
that only a type checker runs (under ``if TYPE_CHECKING:``) is allowed upwards within a layer but still not across
layers. Module-level imports must form no cycle.
"""

from __future__ import annotations

import ast
from pathlib import Path

PACKAGE = Path(__file__).resolve().parents[1] / "dwqpp"
LAYERS = ("envs", "transforms", "modules", "objectives", "training", "evaluation")


def module_name(path: Path) -> str:
    rel = path.relative_to(PACKAGE.parent).with_suffix("")
    parts = rel.parts[:-1] if rel.name == "__init__" else rel.parts
    return ".".join(parts)


def imports(path: Path) -> list[tuple[str, int, bool]]:
    """(imported dwqpp module, line, at module level outside TYPE_CHECKING) for each import in ``path``."""
    tree = ast.parse(path.read_text())
    out: list[tuple[str, int, bool]] = []

    def visit(node: ast.AST, top: bool) -> None:
        for child in ast.iter_child_nodes(node):
            if isinstance(child, ast.If) and "TYPE_CHECKING" in ast.unparse(child.test):
                visit(child, False)
            elif isinstance(child, (ast.FunctionDef, ast.AsyncFunctionDef, ast.ClassDef, ast.Lambda)):
                visit(child, False)
            elif isinstance(child, ast.ImportFrom) and child.module and child.module.startswith("dwqpp"):
                subs = [f"{child.module}.{a.name}" for a in child.names if is_module(f"{child.module}.{a.name}")]
                out.extend((m, child.lineno, top) for m in subs or [child.module])
            elif isinstance(child, ast.Import):
                out.extend((a.name, child.lineno, top) for a in child.names if a.name.startswith("dwqpp"))
            else:
                visit(child, top)

    visit(tree, True)
    return out


def is_module(name: str) -> bool:
    path = PACKAGE.parent.joinpath(*name.split("."))
    return path.with_suffix(".py").exists() or (path / "__init__.py").exists()


def layer(module: str) -> int | None:
    parts = module.split(".")
    return LAYERS.index(parts[1]) if len(parts) > 1 and parts[1] in LAYERS else None


def sources() -> list[Path]:
    return sorted(PACKAGE.rglob("*.py"))


def test_no_import_points_up_a_layer() -> None:
    bad = []
    for path in sources():
        src = layer(module_name(path))
        for mod, line, _ in imports(path):
            dst = layer(mod)
            if src is not None and dst is not None and dst > src:
                bad.append(f"{path.relative_to(PACKAGE.parent)}:{line} imports {mod} ({LAYERS[dst]} above "
                           f"{LAYERS[src]})")
    assert not bad, "\n".join(bad)


def test_module_level_imports_form_no_cycle() -> None:
    graph = {module_name(p): {m for m, _, top in imports(p) if top} for p in sources()}
    state: dict[str, int] = {}                      # 1: on the current path, 2: done
    cycles: list[str] = []

    def walk(node: str, path: list[str]) -> None:
        state[node] = 1
        for nxt in sorted(graph.get(node, ())):
            if state.get(nxt) == 1:
                cycles.append(" -> ".join([*path[path.index(nxt):], nxt]))
            elif nxt in graph and nxt not in state:
                walk(nxt, [*path, nxt])
        state[node] = 2

    for mod in sorted(graph):
        if mod not in state:
            walk(mod, [mod])
    assert not cycles, "\n".join(cycles)


def test_the_checker_sees_an_upward_import(tmp_path: Path) -> None:
    src = tmp_path / "m.py"
    src.write_text("from typing import TYPE_CHECKING\nif TYPE_CHECKING:\n    from dwqpp.training.x import Y\n"
                   "def f():\n    from dwqpp.evaluation.runner import z\nfrom dwqpp.envs import layout, QuadrupedCfg\n")
    assert imports(src) == [("dwqpp.training.x", 3, False), ("dwqpp.evaluation.runner", 5, False),
                            ("dwqpp.envs.layout", 6, True)]
    assert layer("dwqpp.evaluation.runner") > layer("dwqpp.training.export")
