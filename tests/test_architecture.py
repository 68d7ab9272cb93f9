"""The package's layout is its architecture: imports only go down, never in a circle.

Every module of ``elmap_cvx`` is parsed (AST, nothing executed); each ``import`` of the package,
including those inside functions, is an edge. Imports under ``if TYPE_CHECKING:`` are type-only
back-references and are not edges. ARCHITECTURE.md states the same rules in words.
"""

from __future__ import annotations

import ast
import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGE = ROOT / "elmap_cvx"

#: The rooms of the package and their floors: a module may import its own room or a lower floor, never
#: a room on its own floor or above (ARCHITECTURE.md, "Who may import whom").
FLOORS = {
    "numerics": 0,
    "constraints": 1,
    "solvers": 2,
    "core": 3,
    "metrics": 4,
    "datasets": 4,
    "robot": 5,
    "baselines": 5,
    "plotting": 5,
    "paper": 6,
    "tasks": 6,
    "cli": 7,
    "__init__": 7,
    "__main__": 7,
}
#: what the top level may hold besides the rooms' folders: the public face (metrics, plotting); the
#: constraints, the loaders and the CLI grew into packages of their own (constraints/, datasets/, cli/)
#: with the same import paths
TOP_LEVEL_MODULES = {"__init__", "metrics", "plotting"}
TOP_LEVEL_PACKAGES = {"constraints", "datasets", "cli"}
MAX_LINES = 600


def module_name(path: Path) -> str:
    parts = list(path.relative_to(ROOT).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts = parts[:-1]
    return ".".join(parts)


def package_modules() -> dict[str, Path]:
    return {module_name(p): p for p in sorted(PACKAGE.rglob("*.py"))}


def _is_type_checking(test: ast.expr) -> bool:
    return (isinstance(test, ast.Name) and test.id == "TYPE_CHECKING") or (
        isinstance(test, ast.Attribute) and test.attr == "TYPE_CHECKING"
    )


def _imports(tree: ast.AST):
    """Import nodes of a module, skipping the bodies of ``if TYPE_CHECKING:``."""
    stack = [tree]
    while stack:
        node = stack.pop()
        if isinstance(node, ast.If) and _is_type_checking(node.test):
            stack.extend(node.orelse)
            continue
        if isinstance(node, (ast.Import, ast.ImportFrom)):
            yield node
        stack.extend(ast.iter_child_nodes(node))


def import_edges(name: str, path: Path, modules: set[str]) -> set[str]:
    """The package modules that module ``name`` (file ``path``) imports."""
    package = name if path.name == "__init__.py" else name.rpartition(".")[0]
    edges = set()
    for node in _imports(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.Import):
            targets = [a.name for a in node.names]
            for t in targets:
                # "import a.b.c" imports a, a.b and a.b.c
                parts = t.split(".")
                edges.update(".".join(parts[:k]) for k in range(1, len(parts) + 1))
            continue
        if node.level:
            base = package.split(".")
            base = base[: len(base) - (node.level - 1)]
            target = ".".join(base + ([node.module] if node.module else []))
        else:
            target = node.module or ""
        edges.add(target)
        for alias in node.names:
            if f"{target}.{alias.name}" in modules:  # "from pkg import module"
                edges.add(f"{target}.{alias.name}")
    return {e for e in edges if e in modules and e != name and not name.startswith(e + ".")}


def import_graph() -> dict[str, set[str]]:
    mods = package_modules()
    names = set(mods)
    return {n: import_edges(n, p, names) for n, p in mods.items()}


def room(name: str) -> str:
    parts = name.split(".")
    return "__init__" if len(parts) == 1 else parts[1]


def find_cycle(graph: dict[str, set[str]]) -> list[str] | None:
    """One import cycle of the graph as a list of modules (first == last), or None."""
    state: dict[str, int] = {}
    path: list[str] = []

    def visit(n: str) -> list[str] | None:
        state[n] = 1
        path.append(n)
        for m in sorted(graph.get(n, ())):
            if state.get(m) == 1:
                return path[path.index(m) :] + [m]
            if m not in state:
                found = visit(m)
                if found:
                    return found
        state[n] = 2
        path.pop()
        return None

    for n in sorted(graph):
        if n not in state:
            found = visit(n)
            if found:
                return found
    return None


def layer_violations(graph: dict[str, set[str]]) -> list[str]:
    bad = []
    for a, targets in graph.items():
        for b in targets:
            ra, rb = room(a), room(b)
            if ra == rb or (ra == "__init__" and len(b.split(".")) > 1):
                continue
            if FLOORS[rb] >= FLOORS[ra]:
                bad.append(f"{a} (floor {FLOORS[ra]}, {ra}) imports {b} (floor {FLOORS[rb]}, {rb})")
    return sorted(bad)


# --------------------------------------------------------------------------------------------------
# the checker itself can fail


def test_cycle_finder_finds_a_cycle_and_accepts_a_dag():
    assert find_cycle({"a": {"b"}, "b": {"c"}, "c": {"a"}}) == ["a", "b", "c", "a"]
    assert find_cycle({"a": {"b", "c"}, "b": {"c"}, "c": set()}) is None


def test_layer_checker_flags_the_method_importing_higher_rooms():
    graph = {
        "elmap_cvx.core.em": {"elmap_cvx.paper.tables", "elmap_cvx.solvers.base"},
        "elmap_cvx.robot.ik": {"elmap_cvx.baselines.dmp"},
    }
    bad = layer_violations(graph)
    assert len(bad) == 2
    assert any("core.em" in b and "paper.tables" in b for b in bad)
    assert any("robot.ik" in b and "baselines.dmp" in b for b in bad)  # same floor, other room


def test_edges_skip_type_checking_and_see_function_level_imports(tmp_path):
    pkg = tmp_path / "elmap_cvx" / "robot"
    pkg.mkdir(parents=True)
    (tmp_path / "elmap_cvx" / "__init__.py").write_text("")
    (pkg / "__init__.py").write_text("")
    (pkg / "model.py").write_text("")
    (pkg / "pipeline.py").write_text("")
    src = pkg / "ik.py"
    src.write_text(
        "from typing import TYPE_CHECKING\nif TYPE_CHECKING:\n    from .model import RobotModel\n"
        "def f():\n    from . import pipeline\n"
    )
    modules = {
        "elmap_cvx",
        "elmap_cvx.robot",
        "elmap_cvx.robot.model",
        "elmap_cvx.robot.pipeline",
        "elmap_cvx.robot.ik",
    }
    # the parent package itself is not an edge (it is imported first anyway); the sibling is
    assert import_edges("elmap_cvx.robot.ik", src, modules) == {"elmap_cvx.robot.pipeline"}


# --------------------------------------------------------------------------------------------------
# the package


def test_every_module_belongs_to_a_room_with_a_floor():
    unknown = sorted({room(n) for n in package_modules()} - set(FLOORS))
    assert unknown == [], f"rooms without a floor in FLOORS (and ARCHITECTURE.md): {unknown}"


def test_no_import_cycle_inside_the_package():
    cycle = find_cycle(import_graph())
    assert cycle is None, "import cycle: " + " -> ".join(cycle)


def test_imports_only_go_down():
    bad = layer_violations(import_graph())
    assert bad == [], "imports of a higher (or same-floor) room:\n" + "\n".join(bad)


def test_no_module_is_longer_than_about_600_lines():
    long = {n: len(p.read_text().splitlines()) for n, p in package_modules().items()}
    long = {n: k for n, k in long.items() if k > MAX_LINES}
    assert long == {}


def test_top_level_holds_the_public_face_and_the_folders():
    top = {p.stem for p in PACKAGE.glob("*.py")}
    assert top == TOP_LEVEL_MODULES
    folders = set(_folders())
    assert TOP_LEVEL_PACKAGES <= folders
    assert folders - TOP_LEVEL_PACKAGES <= set(FLOORS), "a folder that is not a room with a floor"


def _folders() -> list[str]:
    return sorted(p.name for p in PACKAGE.iterdir() if p.is_dir() and (p / "__init__.py").exists())


def test_architecture_md_names_every_folder_and_only_real_paths():
    text = (ROOT / "ARCHITECTURE.md").read_text()
    for folder in _folders():
        assert f"`{folder}/`" in text, f"ARCHITECTURE.md does not describe elmap_cvx/{folder}/"
    for floor_room in FLOORS:
        if floor_room not in ("__init__", "__main__"):
            assert floor_room in text
    for ref in set(re.findall(r"elmap_cvx/[\w/]+(?:\.py)?", text)):
        assert (ROOT / ref).exists(), f"ARCHITECTURE.md names {ref}, which does not exist"


def _section(text: str, heading: str) -> str:
    start = text.index(heading + "\n")
    nxt = re.search(r"^#{1,3} ", text[start + len(heading) :], re.M)
    return text[start : start + len(heading) + (nxt.start() if nxt else len(text))]


@pytest.mark.parametrize("doc, heading", [("README.md", "## What is inside"), ("ARCHITECTURE.md", "## Rooms")])
def test_module_maps_match_the_tree(doc, heading):
    """Every `room/module` or `module` in the doc's module table exists, and every room is listed."""
    text = _section((ROOT / doc).read_text(), heading)
    rows = [line for line in text.splitlines() if line.startswith("| `")]
    named = set()
    for line in rows:
        first = line.split("|")[1]
        named.update(re.findall(r"`([\w/.]+)`", first))
    assert named, f"{doc} has no module table"
    for item in named:
        item = item.rstrip("/")
        path = PACKAGE / item
        assert path.with_suffix(".py").exists() or (path / "__init__.py").exists(), (
            f"{doc} lists `{item}`, which is not a module or folder of elmap_cvx"
        )
    for folder in _folders():
        assert any(n.rstrip("/").split("/")[0] == folder for n in named), f"{doc} does not list {folder}/"
