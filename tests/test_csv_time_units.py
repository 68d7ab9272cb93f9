"""A CSV time column is read only in seconds: ``time (ms)`` was taken as seconds (every duration 1000 times
too long) and ``T [K]`` (a temperature) became the times, dropping a coordinate without a word. The text is
read as UTF-8 whatever the locale."""

from __future__ import annotations

import os
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import elmap_cvx as em

REPO = Path(__file__).resolve().parents[1]

T = np.array([0.0, 0.25, 0.5, 1.0, 1.5, 2.0])
X = np.array([[0.0, 0.0], [1.0, 0.5], [2.0, 1.0], [3.0, 0.5], [4.0, 0.0], [5.0, -0.5]])


def _write(tmp_path: Path, header: str, sep: str = ",") -> Path:
    path = tmp_path / "demo.csv"
    rows = [sep.join(repr(float(v)) for v in (t, *x)) for t, x in zip(T, X)]
    path.write_text("\n".join([sep.join(header.split(",")), *rows]) + "\n", encoding="utf-8")
    return path


@pytest.mark.parametrize(
    "name",
    [
        "t",
        "time",
        "T",
        "TIME",
        "t [s]",
        "t[s]",
        "time (s)",
        "Time (sec)",
        "t [second]",
        "time [Seconds]",
        "t [ S ]",
        '"t [s]"',
        "t []",
    ],
)
def test_seconds_give_the_times(name, tmp_path):
    (demo,) = em.datasets.load(_write(tmp_path, f"{name},x,y"))
    np.testing.assert_array_equal(demo.times, T)
    np.testing.assert_array_equal(demo.positions, X)


@pytest.mark.parametrize(
    "name, unit",
    [
        ("time (ms)", "ms"),
        ("t [ms]", "ms"),
        ("t [min]", "min"),
        ("Time (h)", "h"),
        ("t [us]", "us"),
        ("T [K]", "k"),
        ("t (°C)", "°c"),
        ('"time (ms)"', "ms"),
        ("t [s/1000]", "s/1000"),
    ],
)
@pytest.mark.parametrize("sep", [",", ";"])
def test_another_unit_is_refused_naming_the_column(name, unit, sep, tmp_path):
    path = _write(tmp_path, f"{name},x,y", sep)
    shown = name.strip('"')
    with pytest.raises(ValueError) as info:
        em.datasets.load(path)
    message = str(info.value)
    assert message.startswith(f"{path}: time column {shown!r}: give the times in seconds"), message
    assert f"unit {unit!r} is not read" in message


@pytest.mark.parametrize(
    "header, column, name",
    [("x,y,t", 3, "t"), ("x,t [s],y", 2, "t [s]"), ("x,y,time (ms)", 3, "time (ms)"), ("t,x,time", 3, "time")],
)
def test_a_time_like_name_in_a_later_column_is_refused(header, column, name, tmp_path):
    """Read as a coordinate, the fit silently ran in one dimension more, on (x, y, t)."""
    path = _write(tmp_path, header)
    with pytest.raises(ValueError, match=re.escape(f"{path}: column {column} {name!r} is named like a time column")):
        em.datasets.load(path)


@pytest.mark.parametrize("name", ["temperature", "tx", "times_x", "dt", "t1", "x"])
def test_other_names_stay_coordinates(name, tmp_path):
    (demo,) = em.datasets.load(_write(tmp_path, f"{name},x,y"))
    assert demo.times is None
    np.testing.assert_array_equal(demo.positions, np.column_stack([T, X]))


@pytest.mark.parametrize(
    "text, column",
    [
        ("time (ms),x,y\n0,0,0\n10,1,1\n20,2,1\n30,3,0\n", "time (ms)"),
        ("T [K],x,y\n300,0,0\n301,1,1\n302,2,1\n303,3,0\n", "T [K]"),
    ],
)
def test_the_reviewer_s_files(text, column, tmp_path):
    path = tmp_path / "r.csv"
    path.write_text(text)
    with pytest.raises(ValueError, match=re.escape(f"time column {column!r}: give the times in seconds")):
        em.datasets.load(path)


def test_utf8_with_a_byte_order_mark_is_read_under_an_ascii_locale(tmp_path):
    """read_text() used the locale's encoding: under a non-UTF-8 locale the byte-order mark (and a name such
    as 'x [µm]') did not decode, and the file was 'not a text file'."""
    path = tmp_path / "bom.csv"
    rows = [",".join(repr(float(v)) for v in (t, *x)) for t, x in zip(T, X)]
    path.write_text("\n".join(["t [s],x [µm],y", *rows]) + "\n", encoding="utf-8-sig")
    code = (
        "import sys, locale, elmap_cvx as em\n"
        "assert locale.getpreferredencoding(False) != 'UTF-8', locale.getpreferredencoding(False)\n"
        "d = em.datasets.load(sys.argv[1])[0]\n"
        "print(repr(d.times.tolist()), repr(d.positions.tolist()))\n"
    )
    env = {**os.environ, "LC_ALL": "C", "LANG": "C", "PYTHONUTF8": "0", "PYTHONCOERCECLOCALE": "0"}
    done = subprocess.run(
        [sys.executable, "-c", code, str(path)], capture_output=True, text=True, env=env, cwd=REPO, timeout=120
    )
    assert done.returncode == 0, done.stderr
    assert done.stdout.strip() == f"{T.tolist()!r} {X.tolist()!r}"
