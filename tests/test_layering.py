"""The direction of imports: the layering the README states, read from the code's own imports.

Every `import` and `from ... import` of every module under unifs/ and analysis/ counts, also the
lazy ones inside functions (parsed with ast; nothing is imported). A package of unifs stands on a
floor; an import never goes up a floor, the README's rules hold, and no packages or modules import
each other in a circle.
"""
from __future__ import annotations

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]

# the part of unifs a module belongs to -> its floor; imports stay on a floor or go down (so config
# imports nothing of unifs but the ground floor)
FLOORS = {
    # the ground floor: exceptions, signals, the device, the machine record, atomic writes, the command line, results.csv's
    # columns, the torchrun command line
    "unifs": 0, "unifs.errors": 0, "unifs.signals": 0, "unifs.device": 0, "unifs.machine": 0, "unifs.atomic": 0,
    "unifs.cli": 0, "unifs.results_schema": 0, "unifs.torchrun": 0,
    "unifs.config": 1,
    "unifs.model": 2, "unifs.envs": 2, "unifs.data": 2, "unifs.run_dirs": 2,
    "unifs.collect": 3,
    "unifs.train": 4, "unifs.evaluate": 4, "unifs.bench": 4, "unifs.gpu_bench": 4,
    "unifs.run": 5, "unifs.sweep": 5,
}
GROUND = {part for part, floor in FLOORS.items() if floor == 0}
# the README's rules: what a part never imports
NEVER = {
    "unifs.model": {"unifs.envs", "unifs.data", "unifs.collect", "unifs.train", "unifs.evaluate", "unifs.sweep"},
    "unifs.envs": {"unifs.model", "unifs.data", "unifs.collect"},
    "unifs.data": {"unifs.model", "unifs.envs", "unifs.collect"},  # reading demos needs no simulator
    "unifs.sweep": {"unifs.model", "unifs.envs", "unifs.data", "unifs.collect", "unifs.train"},  # runs them as commands
}
# the modules a part may import all the same: the sweep's plan names the demo files its trainings will
# collect (a function of the spec, no simulator), without collecting anything
NEVER_EXCEPT = {"unifs.sweep": {"unifs.collect.settings"}}
# analysis reads result files only: of unifs it imports atomic writes and results.csv's columns, the torchrun command line
ANALYSIS_MAY_IMPORT = {"unifs.atomic", "unifs.results_schema"}


def module_name(path: Path, root: Path) -> str:
    parts = path.relative_to(root).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def imported(tree: ast.AST, module: str, is_package: bool, known: set[str]) -> set[str]:
    """The modules of `known` that `module` imports anywhere in its code, lazily or not."""
    out = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            out.update(alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = module.split(".")[: len(module.split(".")) - node.level + is_package]
                source = ".".join(base + ([node.module] if node.module else []))
            else:
                source = node.module or ""
            submodules = {f"{source}.{alias.name}" for alias in node.names} & known  # `from pkg import module`
            out.update(submodules or {source})
    return {name for name in out if name in known or name.split(".")[0] in ("unifs", "analysis")}


def import_graph(root: Path) -> dict[str, set[str]]:
    """Module -> the modules of unifs and analysis it imports."""
    files = {module_name(p, root): p for top in ("unifs", "analysis") for p in sorted((root / top).rglob("*.py"))}
    known = set(files)
    return {name: imported(ast.parse(path.read_text(), str(path)), name, path.name == "__init__.py", known) - {name}
            for name, path in files.items()}


def part_of(module: str) -> str:
    """unifs.collect.settings -> unifs.collect; analysis.io -> analysis; unifs -> unifs."""
    parts = module.split(".")
    return "analysis" if parts[0] == "analysis" else ".".join(parts[:2])


def part_imports(graph: dict[str, set[str]]) -> dict[tuple[str, str], list[str]]:
    """(importing part, imported part) -> the modules that make the import, for parts that differ."""
    out: dict[tuple[str, str], list[str]] = {}
    for module, targets in graph.items():
        for target in targets:
            if part_of(module) != part_of(target):
                out.setdefault((part_of(module), part_of(target)), []).append(f"{module} -> {target}")
    return out


def find_cycle(edges: dict[str, set[str]]) -> list[str]:
    """One circle of the graph as [a, b, ..., a], or [] when there is none."""
    state: dict[str, int] = {}  # 1: on the current path, 2: done
    path: list[str] = []

    def visit(node: str) -> list[str]:
        state[node] = 1
        path.append(node)
        for nxt in sorted(edges.get(node, ())):
            if state.get(nxt) == 1:
                return path[path.index(nxt):] + [nxt]
            if nxt not in state and (found := visit(nxt)):
                return found
        state[node] = 2
        path.pop()
        return []

    for node in sorted(edges):
        if node not in state and (found := visit(node)):
            return found
    return []


def layering_faults(root: Path) -> list[str]:
    """Every broken rule of the tree at `root`, one line each."""
    graph = import_graph(root)
    pairs = part_imports(graph)
    faults = [f"{part_of(m)} has no floor in FLOORS ({m})" for m in graph
              if part_of(m) != "analysis" and part_of(m) not in FLOORS]
    for (src, dst), modules in sorted(pairs.items()):
        where = ", ".join(sorted(modules))
        if src == "analysis":
            if dst not in ANALYSIS_MAY_IMPORT:
                faults.append(f"analysis reads result files only, but imports {dst}: {where}")
        elif dst == "analysis":
            faults.append(f"{src} imports analysis: {where}")
        elif src in FLOORS and dst in FLOORS and FLOORS[dst] > FLOORS[src]:
            faults.append(f"{src} (floor {FLOORS[src]}) imports {dst} (floor {FLOORS[dst]}), up a floor: {where}")
        banned = sorted(m for m in modules if m.split(" -> ")[1] not in NEVER_EXCEPT.get(src, ()))
        if dst in NEVER.get(src, ()) and banned:
            faults.append(f"{src} never imports {dst}: {', '.join(banned)}")
    part_edges: dict[str, set[str]] = {}
    for src, dst in pairs:
        part_edges.setdefault(src, set()).add(dst)
    for name, edges in (("packages", part_edges), ("modules", graph)):
        if cycle := find_cycle(edges):
            faults.append(f"{name} import each other in a circle: {' -> '.join(cycle)}")
    return faults


def test_imports_follow_the_layering():
    assert layering_faults(ROOT) == []


def test_the_ground_floor_imports_only_the_ground_floor():
    graph = import_graph(ROOT)
    assert {t for m, ts in graph.items() if part_of(m) in GROUND for t in ts if part_of(t) not in GROUND} == set()


def test_every_part_of_unifs_stands_on_a_floor():
    tops = {p.stem for p in (ROOT / "unifs").iterdir() if p.suffix == ".py" or (p / "__init__.py").is_file()}
    assert {f"unifs.{t}" for t in tops if t != "__init__"} | {"unifs"} == set(FLOORS)


# --- the checker fails where it should: bad imports in a small tree of its own ----------------------

def tree(tmp_path: Path, files: dict[str, str]) -> Path:
    for name, text in {"unifs/__init__.py": "", "analysis/__init__.py": "", **files}.items():
        (tmp_path / name).parent.mkdir(parents=True, exist_ok=True)
        (tmp_path / name).write_text(text)
    return tmp_path


@pytest.mark.parametrize("files,fault", [
    ({"unifs/model/__init__.py": "def f():\n    from unifs.envs import make_env\n", "unifs/envs/__init__.py": ""},
     "unifs.model never imports unifs.envs: unifs.model -> unifs.envs"),  # a lazy import counts
    ({"unifs/data/__init__.py": "", "unifs/data/x.py": "import unifs.collect.settings\n",
      "unifs/collect/__init__.py": "", "unifs/collect/settings.py": ""},
     "unifs.data (floor 2) imports unifs.collect (floor 3), up a floor"),
    ({"unifs/config/__init__.py": "from unifs.cli import run_main\n", "unifs/cli.py": "from unifs import config\n"},
     "packages import each other in a circle: unifs.cli -> unifs.config -> unifs.cli"),
    ({"unifs/envs/__init__.py": "", "unifs/envs/a.py": "from .b import B\nA = 1\n", "unifs/envs/b.py": "from . import a\n"},
     "modules import each other in a circle: unifs.envs.a -> unifs.envs.b -> unifs.envs.a"),  # relative imports
    ({"analysis/io.py": "from unifs.sweep.results import write_results\n", "unifs/sweep/__init__.py": "",
      "unifs/sweep/results.py": ""}, "analysis reads result files only, but imports unifs.sweep"),
    ({"unifs/newpart.py": ""}, "unifs.newpart has no floor in FLOORS"),
])
def test_the_checker_finds_a_bad_import(tmp_path, files, fault):
    faults = layering_faults(tree(tmp_path, files))
    assert any(fault in f for f in faults), faults
