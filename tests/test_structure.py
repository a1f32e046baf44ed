"""The package's structure: layers point down, no import cycles, no library file over 300 lines.

Layers (docs/design.md): ``dwqpp.keys`` (the TensorDict key names, imported by all); envs; transforms (may read
envs' layout and rotations); modules and objectives (plain torch);
training on those; evaluation on training; recipes on top (outside the package). Imports under ``TYPE_CHECKING``
are annotations only and are not counted.
"""

from __future__ import annotations

import ast
import sys
from pathlib import Path

PACKAGE = Path(__file__).resolve().parents[1] / "dwqpp"
MAX_LINES = 300
ALLOWED = {                    # package -> the packages it may import (dwqpp.keys, the key names, is for everyone)
    "keys": set(),
    "deploy": set(),           # numpy only, for a robot's computer (tests/deploy/test_state.py: no torch)
    "envs": {"keys"},
    "transforms": {"keys", "envs"},
    "modules": {"keys"},
    "objectives": {"keys"},
    "training": {"keys", "envs", "transforms", "modules", "objectives"},
    "evaluation": {"keys", "envs", "transforms", "modules", "objectives", "training"},
}


def _module(path: Path) -> str:
    parts = path.relative_to(PACKAGE.parent).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def import_graph() -> dict[str, set[str]]:
    """module -> the dwqpp modules it imports (anywhere in the file, except under ``if TYPE_CHECKING:``)."""
    graph: dict[str, set[str]] = {}
    for path in sorted(PACKAGE.rglob("*.py")):
        tree = ast.parse(path.read_text())
        typing_only = {id(n) for node in ast.walk(tree) if isinstance(node, ast.If)
                       and "TYPE_CHECKING" in ast.unparse(node.test) for n in ast.walk(node)}
        deps = set()
        for node in ast.walk(tree):
            if id(node) in typing_only:
                continue
            if isinstance(node, ast.ImportFrom) and node.module == "dwqpp":      # from dwqpp import keys
                deps |= {f"dwqpp.{a.name}" for a in node.names}
            elif isinstance(node, ast.ImportFrom) and node.module and node.module.split(".")[0] == "dwqpp":
                deps.add(node.module)
            elif isinstance(node, ast.Import):
                deps |= {a.name for a in node.names if a.name.split(".")[0] == "dwqpp"}
        graph[_module(path)] = deps
    return graph


def _package(module: str) -> str:
    parts = module.split(".")
    return parts[1] if len(parts) > 1 else ""


def test_layers_point_down() -> None:
    wrong = [f"{m} imports {d}" for m, deps in import_graph().items() for d in deps
             if _package(m) in ALLOWED and _package(d) != _package(m) and _package(d) not in ALLOWED[_package(m)]]
    assert wrong == []


def test_no_import_cycles() -> None:
    graph = import_graph()
    state: dict[str, int] = {}               # 1: on the current path, 2: done
    cycles: list[list[str]] = []

    def visit(m: str, path: list[str]) -> None:
        state[m] = 1
        for d in sorted(graph.get(m, ())):
            if state.get(d) == 1:
                cycles.append([*path[path.index(d):], d])
            elif d not in state:
                visit(d, [*path, d])
        state[m] = 2

    for m in sorted(graph):
        if m not in state:
            visit(m, [m])
    assert cycles == []


def test_no_library_file_over_the_limit() -> None:
    long = {str(p.relative_to(PACKAGE.parent)): n for p in PACKAGE.rglob("*.py")
            if (n := len(p.read_text().splitlines())) > MAX_LINES}
    assert long == {}


def test_the_checker_sees_a_cycle_and_an_upward_import(tmp_path, monkeypatch) -> None:
    """The checks above can fail: a fake package with envs -> training -> envs."""
    pkg = tmp_path / "dwqpp"
    (pkg / "envs").mkdir(parents=True)
    (pkg / "training").mkdir()
    (pkg / "envs" / "a.py").write_text("from dwqpp.training.b import x\n")
    typing_only = "if TYPE_CHECKING:\n    import dwqpp.evaluation\n"
    (pkg / "training" / "b.py").write_text("from dwqpp.envs.a import y\n" + typing_only)
    monkeypatch.setattr(sys.modules[__name__], "PACKAGE", pkg)
    graph = import_graph()
    assert graph["dwqpp.envs.a"] == {"dwqpp.training.b"} and graph["dwqpp.training.b"] == {"dwqpp.envs.a"}
    try:
        test_layers_point_down()
    except AssertionError:
        pass
    else:
        raise AssertionError("the upward import envs -> training was not seen")
    try:
        test_no_import_cycles()
    except AssertionError:
        pass
    else:
        raise AssertionError("the cycle was not seen")
