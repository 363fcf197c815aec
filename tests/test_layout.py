"""The repository's shape: one installed package ``tilebots``, dependencies that point one way
(``maps <- planner <- executor -> robots``), and a core that never imports the bridges,
rerun or zenoh."""

from __future__ import annotations

import ast
import subprocess
import sys
import tomllib
from pathlib import Path

import networkx as nx
import pytest

ROOT = Path(__file__).resolve().parents[1]
FOLDERS = ("maps", "planner", "robots", "executor", "bench", "bridge")

# What each core package may import of ours (besides itself).
ALLOWED = {
    "maps": set(),
    "planner": {"maps"},
    "robots": {"maps"},
    "executor": {"maps", "planner", "robots"},
}
FOREIGN = {"rerun", "zenoh"}

# The executor's stages, lowest first: a module may import the modules of its own stage and of
# lower ones only ("": the front door, the modules at the top of executor/). Stages of one rank
# are apart: neither imports the other.
STAGES = {
    "core": 0,
    "search": 1,
    "check": 1,
    "dispatch": 2,
    "scheduler": 2,
    "joint": 3,
    "improve": 3,
    "": 4,
}


def imports_of(path: Path) -> list[str]:
    names: list[str] = []
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            names += [alias.name for alias in node.names]
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            names.append(node.module)
    return names


def executor_modules() -> dict[str, Path]:
    """The executor's modules by dotted name (``tilebots.executor.core.tasks``)."""
    found = {}
    for path in (ROOT / "executor").rglob("*.py"):
        parts = path.relative_to(ROOT / "executor").with_suffix("").parts
        if parts[-1] == "__init__":
            parts = parts[:-1]
        found[".".join(("tilebots", "executor", *parts))] = path
    return found


def stage_of(module: str) -> str:
    """The stage of an executor module: its sub-package, or "" for the front door."""
    rest = module.split(".")[2:]
    return rest[0] if len(rest) > 1 and rest[0] in STAGES else ""


def sources() -> list[Path]:
    found = [p for folder in FOLDERS for p in (ROOT / folder).rglob("*.py")]
    return found + list((ROOT / "tests").rglob("*.py"))


def test_every_import_of_ours_goes_through_the_tilebots_namespace():
    for path in sources():
        for name in imports_of(path):
            top = name.split(".")[0]
            assert top not in FOLDERS, f"{path.relative_to(ROOT)}: bare import {name}"


@pytest.mark.parametrize("package", sorted(ALLOWED))
def test_dependencies_point_one_way_and_the_core_imports_no_bridge(package):
    for path in (ROOT / package).rglob("*.py"):
        for name in imports_of(path):
            parts = name.split(".")
            assert parts[0] not in FOREIGN, f"{path.relative_to(ROOT)}: {name}"
            if parts[0] == "tilebots" and len(parts) > 1 and parts[1] != package:
                assert parts[1] in ALLOWED[package], f"{path.relative_to(ROOT)}: {name}"


def test_every_sub_package_is_installed():
    config = tomllib.loads((ROOT / "pyproject.toml").read_text())
    listed = set(config["tool"]["setuptools"]["packages"])
    for folder in FOLDERS:
        for init in (ROOT / folder).rglob("__init__.py"):
            relative = init.parent.relative_to(ROOT)
            assert "tilebots." + ".".join(relative.parts) in listed, f"{relative} not installed"


def test_only_the_namespace_is_importable_outside_the_repository(tmp_path):
    code = (
        "import importlib.util, tilebots.planner.rrt, tilebots.bridge.cli\n"
        f"print([importlib.util.find_spec(n) is None for n in {list(FOLDERS)!r}])"
    )
    done = subprocess.run(
        [sys.executable, "-c", code], cwd=tmp_path, capture_output=True, text=True, check=True
    )
    assert done.stdout.strip() == str([True] * len(FOLDERS))


def test_every_executor_folder_is_a_stage():
    folders = {p.name for p in (ROOT / "executor").iterdir() if (p / "__init__.py").exists()}
    assert folders == set(STAGES) - {""}


@pytest.mark.parametrize("stage", sorted(STAGES))
def test_executor_stages_import_only_their_own_and_lower_ones(stage):
    modules = executor_modules()
    for name, path in modules.items():
        if stage_of(name) != stage or name == "tilebots.executor":
            continue
        for imported in imports_of(path):
            if not imported.startswith("tilebots.executor.") or imported not in modules:
                continue
            other = stage_of(imported)
            allowed = other == stage or STAGES[other] < STAGES[stage]
            assert allowed, f"{path.relative_to(ROOT)} ({stage or 'front door'}) imports {imported}"


def test_the_executor_has_no_import_cycle_and_imports_nothing_lazily():
    modules = executor_modules()
    graph = nx.DiGraph()
    for name, path in modules.items():
        tree = ast.parse(path.read_text())
        graph.add_node(name)
        for node in ast.walk(tree):
            if isinstance(node, ast.ImportFrom) and node.module in modules:
                graph.add_edge(name, node.module)
        # An import inside a function hides an edge from this check (and a cycle with it).
        for function in ast.walk(tree):
            if isinstance(function, ast.FunctionDef | ast.AsyncFunctionDef):
                inner = [
                    n for n in ast.walk(function) if isinstance(n, ast.Import | ast.ImportFrom)
                ]
                assert not inner, f"{path.relative_to(ROOT)}: import inside {function.name}()"
    cycles = list(nx.simple_cycles(graph))
    assert not cycles, f"import cycles: {cycles[:3]}"


def test_the_executor_exports_its_public_api():
    code = (
        "import sys, tilebots.executor as e\n"
        "names = {n: getattr(e, n) for n in e.__all__}\n"
        "print(sorted(names) == sorted(e.__all__), callable(names['plan_schedule']))\n"
    )
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert done.stdout.split() == ["True", "True"]
    for name in ("plan_schedule", "plan_schedules", "execute", "drive", "ExecutionSettings"):
        assert name in __import__("tilebots.executor", fromlist=["__all__"]).__all__


def test_a_record_of_the_core_does_not_import_the_scheduler():
    # A bridge process imports the events alone: the front door (scipy) stays out.
    code = (
        "import sys, tilebots.executor.core.events\n"
        "print(any(m in sys.modules for m in ('scipy', 'tilebots.executor.planning')))"
    )
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert done.stdout.strip() == "False"


def imported_test_modules(path: Path) -> list[str]:
    """The ``test_*`` modules ``path`` imports (``from tests.x.test_y import ...``,
    ``from tests.x import test_y``, ``import tests.x.test_y``, relative ones too)."""
    found = []
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            names = [alias.name for alias in node.names]
        elif isinstance(node, ast.ImportFrom):
            base = "." * node.level + (node.module or "")
            names = [base] if is_test(base) else [f"{base}.{alias.name}" for alias in node.names]
        else:
            continue
        found += [name for name in names if is_test(name)]
    return found


def is_test(module: str) -> bool:
    return any(part.startswith("test_") for part in module.split("."))


def test_no_test_file_imports_another():
    # What several test files share lives in helper modules (tests/executor/helpers.py,
    # instances.py, checker.py, tests/planner/helpers.py): a test file moves or goes alone.
    for path in (ROOT / "tests").rglob("test_*.py"):
        imported = imported_test_modules(path)
        assert not imported, f"{path.relative_to(ROOT)} imports {imported}"
