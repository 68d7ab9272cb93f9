"""Packaging: the core installs, imports and fits without the optional extras; the lock pins what pyproject asks.

The extras-free check runs in a subprocess whose import system refuses every module that only an extra
brings in (an import hook on ``sys.meta_path``), so it needs no second environment; the by-hand check
(``pip install .`` in a fresh venv) is described in README.md, section Installation.
"""

from __future__ import annotations

import json
import re
import subprocess
import sys
import textwrap
from importlib import metadata
from pathlib import Path

import pytest

try:
    import tomllib
except ModuleNotFoundError:  # Python 3.10
    import tomli as tomllib  # type: ignore[no-redef]

from packaging.markers import default_environment
from packaging.requirements import Requirement
from packaging.utils import canonicalize_name
from packaging.version import Version

ROOT = Path(__file__).resolve().parents[1]
PYPROJECT = tomllib.loads((ROOT / "pyproject.toml").read_text())
LOCK = ROOT / "requirements" / "lock-py311-linux.txt"
EXTRAS_PACKAGES = {"movement-primitives", "pytransform3d", "gmr", "dask", "piqp", "proxsuite", "mkdocs", "mypy"}


def _requirements(extra: str | None = None) -> list[Requirement]:
    project = PYPROJECT["project"]
    lines = project["dependencies"] if extra is None else project["optional-dependencies"][extra]
    return [Requirement(line) for line in lines]


def _applies(req: Requirement, extra: str = "") -> bool:
    if req.marker is None:
        return True
    return bool(req.marker.evaluate({**default_environment(), "extra": extra}))


def _closure(roots: list[Requirement]) -> set[str]:
    """Canonical names of the installed distributions that ``roots`` need, transitively (their markers applied)."""
    seen: set[str] = set()
    todo = [r for r in roots if _applies(r)]
    while todo:
        req = todo.pop()  # its marker already holds
        name = canonicalize_name(req.name)
        for wanted in req.extras or {""}:
            key = f"{name}[{wanted}]"
            if key in seen:
                continue
            seen.add(key)
            try:
                dist = metadata.distribution(name)
            except metadata.PackageNotFoundError:
                continue
            for line in dist.requires or ():
                sub = Requirement(line)
                if _applies(sub, wanted):
                    todo.append(sub)
    return {k.split("[")[0] for k in seen}


def _extras_only_modules() -> list[str]:
    """Top-level modules that come only with an extra (no core dependency needs their distribution)."""
    core = _closure(_requirements())
    extras = set()
    for extra in PYPROJECT["project"]["optional-dependencies"]:
        extras |= _closure(_requirements(extra))
    only = extras - core
    modules = []
    for module, dists in metadata.packages_distributions().items():
        if dists and all(canonicalize_name(d) in only for d in dists) and module.isidentifier():
            modules.append(module)
    return sorted(modules)


def test_core_dependencies_leave_the_extras_out() -> None:
    core = {canonicalize_name(r.name) for r in _requirements()}
    assert not core & EXTRAS_PACKAGES, f"extras' packages in the core dependencies: {sorted(core & EXTRAS_PACKAGES)}"
    for name in ("numpy", "scipy", "cvxpy", "clarabel", "osqp", "qpsolvers", "toppra", "pin"):
        assert name in core
    extras = PYPROJECT["project"]["optional-dependencies"]
    for extra in ("baselines", "solvers", "distributed", "docs", "test", "lint"):
        assert extra in extras, f"extra [{extra}] missing"
    baselines = {canonicalize_name(r.name) for r in _requirements("baselines")}
    assert {"movement-primitives", "pytransform3d", "gmr"} <= baselines


def test_the_blocked_modules_include_every_extra() -> None:
    """The hook below must really block the extras (else the subprocess test proves nothing)."""
    blocked = set(_extras_only_modules())
    for module in ("movement_primitives", "pytransform3d", "gmr", "dask", "distributed", "piqp", "mkdocs", "mypy"):
        assert module in blocked, module
    for module in ("numpy", "scipy", "cvxpy", "pinocchio", "toppra", "numba", "matplotlib", "h5py"):
        assert module not in blocked, module


_SCRIPT = """
import importlib.abc, json, sys
BLOCKED = set(json.loads(sys.argv[1]))

class Block(importlib.abc.MetaPathFinder):
    def find_spec(self, name, path=None, target=None):
        if name.split(".")[0] in BLOCKED:
            raise ModuleNotFoundError(f"No module named {name!r} (blocked: an extra)", name=name)
        return None

sys.meta_path.insert(0, Block())
import numpy as np
import elmap_cvx as em
from elmap_cvx import baselines

demo = em.datasets.lasa("Angle")[0]
rep = em.fit(demo)
assert rep.nodes.shape[1] == 2 and np.isfinite(rep.nodes).all()
goal = demo.positions[-1] + np.array([1.0, -2.0])
con = em.fit(demo, n_nodes=50, constraints=[em.ViaPoint(goal, node=-1)])
assert np.abs(con.nodes[-1] - goal).max() <= 1e-6, con.nodes[-1]
model = baselines.make("elmap").fit([demo])
assert model.reproduce(goal=goal).shape[1] == 2
baselines.make("pastor-dmp").fit([demo]).reproduce(goal=goal)
for name in ("dmp", "promp", "gmr"):
    try:
        baselines.make(name).fit([demo])
    except ImportError as exc:
        assert "elmap_cvx[baselines]" in str(exc), str(exc)
    else:
        raise AssertionError(f"{name} fitted without the [baselines] extra")
leaked = sorted(m for m in sys.modules if m.split(".")[0] in BLOCKED)
assert not leaked, leaked
print("core ok")
"""


def test_core_imports_and_fits_without_the_extras() -> None:
    blocked = _extras_only_modules()
    out = subprocess.run(
        [sys.executable, "-c", textwrap.dedent(_SCRIPT), json.dumps(blocked)],
        capture_output=True,
        text=True,
        cwd=ROOT,
        timeout=600,
    )
    assert out.returncode == 0, out.stderr[-3000:]
    assert out.stdout.strip().endswith("core ok")


def _lock_pins() -> dict[str, Version]:
    pins = {}
    for line in LOCK.read_text().splitlines():
        m = re.match(r"^([A-Za-z0-9_.\-]+)==(\S+)", line)
        if m:
            pins[canonicalize_name(m[1])] = Version(m[2])
    return pins


def test_lock_pins_every_requirement_within_its_range() -> None:
    pins = _lock_pins()
    assert len(pins) > 50
    env = {
        **default_environment(),
        "python_version": "3.11",
        "python_full_version": "3.11.7",
        "sys_platform": "linux",
        "platform_system": "Linux",
        "platform_machine": "x86_64",
    }
    groups = [None, *PYPROJECT["project"]["optional-dependencies"]]
    for extra in groups:
        if extra == "qpbenchmark":  # not installed by make (benchmarks/qpbenchmark/ installs it itself)
            continue
        for req in _requirements(extra):
            if req.marker is not None and not req.marker.evaluate({**env, "extra": ""}):
                continue
            name = canonicalize_name(req.name)
            assert name in pins, f"{req} ([{extra or 'core'}]) is not pinned in {LOCK.name}: run make lock"
            assert req.specifier.contains(pins[name], prereleases=True), (
                f"{LOCK.name} pins {name}=={pins[name]} outside pyproject's {req} : run make lock"
            )


def test_makefile_installs_the_lock_with_every_extra() -> None:
    text = (ROOT / "Makefile").read_text()
    m = re.search(r"^EXTRAS := (\S+)$", text, re.M)
    assert m, "EXTRAS := ... missing from the Makefile"
    extras = set(m[1].split(","))
    assert extras == set(PYPROJECT["project"]["optional-dependencies"]) - {"qpbenchmark"}
    assert f"LOCK ?= requirements/{LOCK.name}" in text
    assert "-c $(LOCK)" in text


@pytest.mark.parametrize("name", ["dmp", "promp", "gmr"])
def test_baselines_name_the_extra_when_their_package_is_missing(name: str) -> None:
    script = _SCRIPT.split("sys.meta_path.insert(0, Block())")[0] + textwrap.dedent(f"""
        sys.meta_path.insert(0, Block())
        import numpy as np
        from elmap_cvx import baselines
        from elmap_cvx.core.demonstration import Demonstration
        try:
            baselines.make({name!r}).fit([Demonstration(np.c_[np.linspace(0, 1, 50), np.zeros(50)])])
        except ImportError as exc:
            print(exc)
        """)
    out = subprocess.run(
        [sys.executable, "-c", script, json.dumps(["movement_primitives", "pytransform3d", "gmr"])],
        capture_output=True,
        text=True,
        cwd=ROOT,
        timeout=300,
    )
    assert out.returncode == 0, out.stderr[-2000:]
    assert "pip install 'elmap_cvx[baselines]'" in out.stdout
