"""SIGINT and SIGTERM at every stage of writing: ``elmap-cvx run`` and ``elmap-cvx execute`` exit 130 /
143 with one line, leave no temporary file, and leave the output folder holding either the complete
previous set of outputs or the complete new set.

Timing does not depend on the machine's load: the processes run with the test hook
``ELMAP_CVX_TEST_PAUSE=<point>`` (``elmap_cvx/tasks/outputs.py``), print ``elmap-cvx-test-hook: <point>``
when they reach the point and wait there until the signal arrives. The points: ``before-write``
(everything computed, nothing staged), ``staged`` (temporaries written, nothing replaced), ``commit``
(first file replaced, signals blocked until the set is complete), ``after-write`` (set replaced).
"""

from __future__ import annotations

import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from elmap_cvx.cli import main

S = np.linspace(0.0, 1.0, 120)
CURVE3 = np.column_stack([0.30 + 0.20 * S, -0.30 + 0.10 * np.sin(3 * S), 0.30 - 0.10 * S**2])
POINTS = ("before-write", "staged", "commit", "after-write")
#: the folder keeps the previous set before the first replacement, holds the new one from then on
KEEPS_OLD = {"before-write": True, "staged": True, "commit": False, "after-write": False}
SIGNALS = {"SIGINT": (signal.SIGINT, 130), "SIGTERM": (signal.SIGTERM, 143)}
CLI = [sys.executable, "-c", "import sys; from elmap_cvx.cli import main; sys.exit(main())"]


def _task(folder: Path, n_nodes: int) -> Path:
    np.save(folder / "demo3.npy", CURVE3)
    path = folder / f"task{n_nodes}.toml"
    path.write_text(
        f'name = "t"\n[demonstrations]\nfiles = ["demo3.npy"]\n[map]\nn_nodes = {n_nodes}\n[outputs]\nsummary = false\n'
    )
    return path


def _snapshot(folder: Path) -> dict:
    return {p.name: p.read_bytes() for p in sorted(folder.iterdir()) if p.is_file()}


def _temporaries(folder: Path) -> list:
    return [p.name for p in folder.rglob("*") if ".tmp" in p.name]


def _interrupt(argv: list, point: str, signum: int, cwd: Path) -> subprocess.CompletedProcess:
    env = dict(
        os.environ,
        ELMAP_CVX_TEST_PAUSE=point,
        ELMAP_CVX_TEST_PAUSE_SECONDS="600",
        MPLBACKEND="Agg",
        PYTHONUNBUFFERED="1",
    )
    proc = subprocess.Popen(CLI + argv, cwd=cwd, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    seen, deadline = [], time.monotonic() + 600
    try:
        while time.monotonic() < deadline:
            line = proc.stderr.readline()
            if not line:
                break  # the process ended without reaching the point
            seen.append(line)
            if line.strip() == f"elmap-cvx-test-hook: {point}":
                proc.send_signal(signum)
                break
        out, err = proc.communicate(timeout=600)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    assert any(f"elmap-cvx-test-hook: {point}" in s for s in seen), "".join(seen) + err
    return subprocess.CompletedProcess(argv, proc.returncode, out, "".join(seen) + err)


def _check(result, folder: Path, before: dict, point: str, code: int, name: str, valid) -> None:
    lines = [
        s
        for s in result.stderr.splitlines()
        if s.strip() and not s.startswith("elmap-cvx-test-hook:") and "Warning" not in s and not s.startswith("  ")
    ]
    assert result.returncode == code, result.stderr
    assert "Traceback" not in result.stderr
    assert len(lines) == 1 and lines[0].startswith(f"elmap-cvx: interrupted by {name}"), result.stderr
    assert _temporaries(folder) == []
    after = _snapshot(folder)
    assert set(after) == set(before)
    if KEEPS_OLD[point]:
        assert after == before and "nothing written" in lines[0]
    else:
        assert all(after[k] != before[k] for k in before), "a mixed set: some files old, some new"
        assert "already written" in lines[0]
        valid(folder)


@pytest.fixture(scope="module")
def run_previous(tmp_path_factory):
    """A task folder with the outputs of a first run (N = 20); the interrupted runs use N = 30."""
    root = tmp_path_factory.mktemp("run")
    _task(root, 20)
    _task(root, 30)
    assert main(["run", str(root / "task20.toml"), "--out", str(root / "out")]) == 0
    return root


@pytest.mark.parametrize("point", POINTS)
@pytest.mark.parametrize("sig", sorted(SIGNALS))
def test_interrupted_run_keeps_a_complete_set(run_previous, tmp_path, point, sig):
    shutil.copytree(run_previous, tmp_path / "w")
    root = tmp_path / "w"
    before = _snapshot(root / "out")
    assert set(before) == {"nodes.csv", "fit.png", "report.json"}
    signum, code = SIGNALS[sig]
    result = _interrupt(["run", "task30.toml", "--out", "out"], point, signum, root)

    def valid(out):
        assert np.loadtxt(out / "nodes.csv", delimiter=",", skiprows=1).shape == (30, 3)
        assert (out / "fit.png").read_bytes()[:4] == b"\x89PNG"
        assert '"n_nodes": 30' in (out / "report.json").read_text()

    _check(result, root / "out", before, point, code, sig, valid)


@pytest.fixture(scope="module")
def execute_previous(shared_data, tmp_path_factory):
    root = tmp_path_factory.mktemp("execute")
    src = shared_data / "ur5e" / "pressing.h5"
    assert (
        main(
            [
                "execute",
                str(src),
                "--nodes",
                "40",
                "--no-collision-check",
                "--out",
                str(root / "traj.csv"),
                "--plot",
                str(root / "traj.png"),
            ]
        )
        == 0
    )
    return root, src


@pytest.mark.parametrize("point", POINTS)
@pytest.mark.parametrize("sig", sorted(SIGNALS))
def test_interrupted_execute_keeps_a_complete_set(execute_previous, tmp_path, point, sig):
    prev, src = execute_previous
    root = tmp_path / "w"
    shutil.copytree(prev, root)
    before = _snapshot(root)
    signum, code = SIGNALS[sig]
    result = _interrupt(
        ["execute", str(src), "--nodes", "50", "--no-collision-check", "--out", "traj.csv", "--plot", "traj.png"],
        point,
        signum,
        root,
    )

    def valid(folder):
        rows = np.loadtxt(folder / "traj.csv", delimiter=",", skiprows=1)
        assert rows.ndim == 2 and rows.shape[0] > 10 and np.isfinite(rows).all()
        assert (folder / "traj.png").read_bytes()[:4] == b"\x89PNG"

    _check(result, root, before, point, code, sig, valid)


def test_interrupt_before_any_output_exits_130_in_process(monkeypatch, tmp_path, capsys):
    """KeyboardInterrupt anywhere in a command (here: while loading) is one line and status 130."""
    import elmap_cvx.datasets as ds

    def boom(*a, **k):
        raise KeyboardInterrupt

    monkeypatch.setattr(ds, "load", boom)
    assert main(["fit", "lasa:Angle", "--out", str(tmp_path / "n.csv")]) == 130
    err = capsys.readouterr().err.strip()
    assert err == "elmap-cvx: interrupted by SIGINT; nothing written"
    assert not list(tmp_path.iterdir())


def test_interrupt_message_starts_its_own_line_after_a_progress_bar(monkeypatch, tmp_path, capsys):
    """An interrupt inside a tqdm loop (here the demo's): the bar's line is ended before the message."""
    import elmap_cvx.paper.lasa_figure as lasa_figure
    from tqdm import tqdm

    def fit_shape(k):
        if k == 3:
            raise KeyboardInterrupt

    def interrupted(out_dir, shapes=None, progress=True, command=""):
        # as in make_figure: the bar's iterator is an argument of the comprehension, which the traceback
        # keeps alive, so the bar is still open when the message is printed
        return [fit_shape(k) for k in tqdm(range(26), desc="LASA Fig. 6", file=sys.stderr)]

    monkeypatch.setattr(lasa_figure, "make_figure", interrupted)
    assert main(["demo", "--out", str(tmp_path)]) == 130
    err = capsys.readouterr().err
    assert "LASA Fig. 6" in err
    assert err.endswith("\nelmap-cvx: interrupted by SIGINT; nothing written\n"), repr(err[-120:])
