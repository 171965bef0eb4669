"""The package's layout: wings named by what they hold, imports running one way, no cycle (issue 29)."""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

SRC = Path(__file__).resolve().parents[1] / "src" / "jumpopt"

#: the wings, lowest first: a module may import its own wing's modules and those of lower wings only
WINGS = ["collocation", "config", "workers", "robot", "sim", "jump", "baseline", "check", "plots", "app"]
RANK = {w: i for i, w in enumerate(WINGS)}
FRONT = {"__init__", "__main__"}  # the package's front door: may re-export from any wing


def sources() -> dict:
    """module name -> (its source, whether it is a package's __init__)."""
    out = {}
    for path in sorted(SRC.rglob("*.py")):
        parts = list(path.relative_to(SRC.parent).with_suffix("").parts)
        is_pkg = parts[-1] == "__init__"
        out[".".join(parts[:-1] if is_pkg else parts)] = (path.read_text(), is_pkg)
    return out


def imports_of(module: str, text: str, is_pkg: bool, top_level_only: bool = False) -> list[tuple[str, int]]:
    """The jumpopt modules ``module`` imports (lazy imports inside functions too, unless ``top_level_only``)."""
    tree = ast.parse(text)
    pkg = module if is_pkg else module.rpartition(".")[0]
    out = []
    for node in (tree.body if top_level_only else ast.walk(tree)):
        if isinstance(node, ast.Import):
            out += [(a.name, node.lineno) for a in node.names if a.name.split(".")[0] == "jumpopt"]
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = pkg.split(".")[:len(pkg.split(".")) - node.level + 1]
                mod = ".".join(base + ([node.module] if node.module else []))
            else:
                mod = node.module or ""
            if mod.split(".")[0] == "jumpopt":
                out.append((mod, node.lineno))
    return out


def wing_of(module: str) -> str | None:
    parts = module.split(".")
    return parts[1] if len(parts) > 1 else None


def violations(srcs: dict) -> list[str]:
    bad = []
    for me, (text, is_pkg) in srcs.items():
        mine = wing_of(me)
        if mine is None or mine in FRONT:
            continue
        for mod, line in imports_of(me, text, is_pkg):
            theirs = wing_of(mod)
            if theirs is None:
                bad.append(f"{me}:{line} imports the package's front door")
            elif RANK[theirs] > RANK[mine]:
                bad.append(f"{me}:{line} ({mine}) imports {mod} ({theirs}), a higher wing")
    return bad


def test_the_package_holds_only_wings():
    top = {p.stem for p in SRC.iterdir() if p.name != "__pycache__" and (p.suffix == ".py" or p.is_dir())}
    assert top - FRONT == set(WINGS)
    for w in WINGS:
        if (SRC / w).is_dir():
            init = SRC / w / "__init__.py"
            assert init.is_file() and ast.get_docstring(ast.parse(init.read_text())), f"{w}/__init__.py: no docstring"


def test_imports_run_one_way():
    assert violations(sources()) == []


def test_the_direction_check_catches_an_upward_import():
    srcs = sources()
    text, is_pkg = srcs["jumpopt.robot.model"]
    srcs["jumpopt.robot.model"] = (text + "\n\ndef f():\n    from jumpopt.app.cli import main\n", is_pkg)
    assert any("jumpopt.robot.model" in v and "jumpopt.app.cli (app)" in v for v in violations(srcs))


def find_cycle(graph: dict) -> list | None:
    """A cycle of the module graph, or None."""
    state, stack = {}, []

    def visit(n):
        state[n] = 1
        stack.append(n)
        for d in sorted(graph.get(n, ())):
            if d not in graph or d == n:
                continue
            if state.get(d) == 1:
                return stack[stack.index(d):] + [d]
            if state.get(d) is None and (c := visit(d)):
                return c
        stack.pop()
        state[n] = 2
        return None

    for n in sorted(graph):
        if state.get(n) is None and (c := visit(n)):
            return c
    return None


def test_no_import_cycle():
    """Module-level imports (what runs at import time) form no cycle; a module importing its own package's
    ``__init__`` (which re-exports it) is left out, and the front door re-exports from every wing."""
    graph = {}
    for me, (text, is_pkg) in sources().items():
        if wing_of(me) is None:
            continue
        graph[me] = {m for m, _ in imports_of(me, text, is_pkg, top_level_only=True)
                     if not me.startswith(m + ".") and wing_of(m) is not None}
    assert find_cycle(graph) is None


def test_the_cycle_check_finds_one():
    assert find_cycle({"a.x": {"a.y"}, "a.y": {"a.z"}, "a.z": {"a.x"}}) == ["a.x", "a.y", "a.z", "a.x"]
    assert find_cycle({"a.x": {"a.y"}, "a.y": set()}) is None


@pytest.mark.parametrize("old", ["track", "tracking", "results", "result_files", "mujoco_cmd", "mujoco_run",
                                 "mujoco_model", "shooting_exact", "bspline_jump", "commands", "cli", "config"])
def test_no_flat_module_of_the_old_layout(old):
    assert not (SRC / f"{old}.py").exists()


@pytest.mark.slow
def test_one_robot_per_config_on_a_solve_path(coarse_a, cfg_a, monkeypatch):
    """verify, the metrics and the tracking check share one robot per spring model (the plan's smoothed
    spring, the replay's exact one): built once, whichever step asks."""
    from jumpopt import track_plan, verify
    from jumpopt.check.metrics import jump_metrics
    from jumpopt.robot import model

    _, js = coarse_a
    built = []
    init = model.Robot.__init__

    def counting(self, params, spring_width=None, guide_friction=(0.0, 0.0)):
        built.append((id(params), spring_width))
        init(self, params, spring_width, guide_friction)
    monkeypatch.setattr(model.Robot, "__init__", counting)
    model.robot_of.cache_clear()
    for _ in range(2):
        verify(js.trajectory, cfg_a)
        jump_metrics(js.trajectory, cfg_a)
        track_plan(cfg_a, js.trajectory, trials=0, progress=False)
    assert len(built) <= 2, built
