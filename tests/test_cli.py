"""The elmap-cvx command line: fit to files and LASA shapes, and one-line errors without tracebacks."""

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from elmap_cvx.cli import main

from conftest import wavy_curve


def test_fit_lasa_writes_nodes_and_plot(tmp_path, capsys):
    out, png = tmp_path / "nodes.csv", tmp_path / "fit.png"
    assert main(["fit", "lasa:Angle", "--nodes", "50", "--demos", "0", "--out", str(out), "--plot", str(png)]) == 0
    nodes = np.loadtxt(out, delimiter=",", skiprows=1)
    assert nodes.shape == (50, 2)
    assert png.stat().st_size > 1000
    assert "EM iterations" in capsys.readouterr().out


def test_fit_csv_matches_the_api(tmp_path):
    import elmap_cvx as em

    X = wavy_curve(200, 3)
    src, out = tmp_path / "demo.csv", tmp_path / "nodes.npy"
    np.savetxt(src, X, delimiter=",")
    assert (
        main(
            [
                "fit",
                str(src),
                "--nodes",
                "30",
                "--lam",
                "0.05",
                "--mu",
                "0.002",
                "--init",
                "naive",
                "--weights",
                "uniform",
                "--out",
                str(out),
            ]
        )
        == 0
    )
    ref = em.fit(X, n_nodes=30, lam=0.05, mu=0.002, init="naive", weights="uniform")
    np.testing.assert_allclose(np.load(out), ref.nodes, atol=1e-12)


@pytest.mark.parametrize(
    "argv, needle",
    [
        (["fit", "missing_file.csv"], "missing_file.csv"),
        (["fit", "lasa:NoSuchShape"], "NoSuchShape"),
        (["fit", "lasa:Angle", "--nodes", "1"], "n_nodes"),
        (["fit", "lasa:Angle", "--lam", "-1"], "lam"),
        (["fit", "lasa:Angle", "--demos", "9"], "--demos"),
        (["fit", "lasa:Angle", "--demos", "0,0"], "listed twice"),
        (["fit", "lasa:Angle", "--via", "0:0,0", "--solver", "closed-form"], "choose another --solver, or leave"),
        (["fit", "lasa:Angle", "--keep-out", "sphere:0,0,1", "--accelerate"], "do not combine with --accelerate"),
        (["fit", "lasa:Angle", "--mu", "nan"], "--mu"),
        (["fit", "lasa:Angle", "--via", "1,2"], "NODE:X,Y"),
        (["fit", "lasa:Angle", "--via", "a:1,2"], "not an integer"),
        (["fit", "lasa:Angle", "--via", "100:1,2"], "out of range"),
        (["fit", "lasa:Angle", "--via=-101:1,2"], "out of range"),
        (["fit", "lasa:Angle", "--via", "3:1,2,3"], "d=2"),
        (["fit", "lasa:Angle", "--via", "3:1,inf"], "finite"),
        (["fit", "lasa:Angle", "--solver", "kktt"], "did you mean 'kkt'"),
        (["fit", "lasa:Angle", "--energy-tol", "-1"], "--energy-tol"),
        (["fit", "lasa:Angle", "--keep-out", "cone:1,2,3"], "KIND one of sphere, capsule, box"),
        (["fit", "lasa:Angle", "--keep-out", "sphere:1,2"], "3 or 4 numbers"),
        (["fit", "lasa:Angle", "--keep-out", "box:1,2,a,4"], "comma-separated numbers"),
        (["fit", "lasa:Angle", "--keep-out", "capsule:0,0,1,1,inf"], "finite"),
        (["fit", "lasa:Angle", "--energy-tol", "nan"], "--energy-tol"),
    ],
)
def test_errors_are_one_line_without_traceback(argv, needle, capsys):
    assert main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("elmap-cvx: error:") and needle in err
    assert "\n" not in err and "Traceback" not in err


def test_console_script_entry_point_runs():
    r = subprocess.run([sys.executable, "-m", "elmap_cvx.cli", "fit", "lasa:Nope"], capture_output=True, text=True)
    assert r.returncode == 2 and "Traceback" not in r.stderr and "Nope" in r.stderr


def test_demo_writes_the_figure_for_chosen_shapes(tmp_path):
    assert main(["demo", "--out", str(tmp_path), "--shapes", "Angle,Worm", "--quiet"]) == 0
    assert (tmp_path / "lasa_fig6.png").stat().st_size > 1000
    table = (tmp_path / "lasa_fig6.md").read_text()
    assert "| Angle |" in table and "| Worm |" in table


def test_execute_pressing_writes_a_checked_trajectory(shared_data, tmp_path, capsys):
    out, png = tmp_path / "traj.npz", tmp_path / "traj.png"
    assert (
        main(["execute", str(shared_data / "ur5e" / "pressing.h5"), "--presses", "--out", str(out), "--plot", str(png)])
        == 0
    )
    text = capsys.readouterr().out
    assert "checks: OK" in text and "4 via-points" in text
    data = np.load(out)
    assert data["q"].shape[1] == 6 and np.allclose(np.diff(data["t"]), 0.002)
    assert png.stat().st_size > 1000


def test_execute_unreachable_via_point_names_the_node(shared_data, tmp_path, capsys):
    assert (
        main(["execute", str(shared_data / "ur5e" / "pressing.h5"), "--via", "2,2,2", "--out", str(tmp_path / "t.csv")])
        == 2
    )
    err = capsys.readouterr().err
    assert "node" in err and "reach" in err and "Traceback" not in err
    assert not (tmp_path / "t.csv").exists()


def test_run_and_check_task_files(shared_data, tmp_path, capsys):
    from pathlib import Path

    examples = Path(__file__).resolve().parents[1] / "examples"
    assert main(["check", str(examples / "writing_box.toml")]) == 0
    assert main(["run", str(examples / "writing_box.toml"), "--out", str(tmp_path / "box")]) == 0
    assert (tmp_path / "box" / "nodes.csv").exists()
    bad = tmp_path / "bad.toml"
    bad.write_text('[map]\nlam = "0.1"\n')
    assert main(["check", str(bad)]) == 2
    err = capsys.readouterr().err.strip().splitlines()[-1]
    assert err.startswith("elmap-cvx: error:") and "Traceback" not in err


# --- fuzz: no argument combination prints a traceback without --debug (issue 15) --------------------

import contextlib  # noqa: E402
import io  # noqa: E402

from hypothesis import HealthCheck, given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402

NASTY = [
    "",
    "-",
    "--",
    "0",
    "-1",
    "1",
    "3",
    "2.5",
    "nan",
    "inf",
    "-inf",
    "1e309",
    "abc",
    "1,2",
    "1,2,3",
    "0,0,0,1,1,1",
    "none",
    "x.png",
    "nodir/x.png",
    "a.xyz",
    "a.csv",
    "a.npz",
    "a.script",
    "{d}",
    "{d}/o.csv",
    "{d}/o.png",
    "\x00",
    "é",
    " 1 ",
    "1;2;3",
    "0:1,2",
    "-1:1,2",
    "4:0,0,0",
    "1:",
    ":1,2",
    "kkt",
    "cvxpy:OSQP",
    "sphere:0,0,1",
    "box:0,0,1,1,0.1",
    "capsule:0,0,1,1,0.5",
]
INPUTS = [
    "{d}/demo.csv",
    "{d}/missing.csv",
    "{d}/garbage.mat",
    "{d}/garbage.h5",
    "{d}/garbage.npz",
    "{d}/empty.npy",
    "{d}/garbage.toml",
    "{d}/demo.xyz",
    "{d}",
    "lasa:Nope",
    "",
    "-",
]
OPTIONS = {
    "fit": [
        "--nodes",
        "--lam",
        "--mu",
        "--via",
        "--solver",
        "--init",
        "--weights",
        "--demos",
        "--max-iter",
        "--out",
        "--plot",
        "--stop",
        "--energy-tol",
        "--keep-out",
        "--assignment",
        "--acceleration-method",
    ],
    "execute": [
        "--via",
        "--via-file",
        "--nodes",
        "--lam",
        "--mu",
        "--solver",
        "--orientation",
        "--velocity-scale",
        "--acceleration-scale",
        "--timing",
        "--jerk-limit",
        "--jerk-scale",
        "--from-joints",
        "--table-z",
        "--obstacle",
        "--tool-length",
        "--max-node-step",
        "--path-tolerance",
        "--tool-down-within",
        "--fixed-orientation",
        "--tcp",
        "--payload",
        "--script-mode",
        "--urdf",
        "--out",
        "--plot",
        "--assignment",
        "--acceleration-method",
    ],
    "run": ["--out"],
    "check": [],
    "demo": ["--out", "--shapes"],
}
FLAGS = {
    "fit": ["--accelerate"],
    "execute": ["--presses", "--no-ends", "--retreat", "--no-table", "--no-collision-check", "--accelerate"],
    "run": [],
    "check": [],
    "demo": ["--quiet"],
}


@pytest.fixture(scope="module")
def fuzz_dir(tmp_path_factory):
    d = tmp_path_factory.mktemp("fuzz")
    np.savetxt(d / "demo.csv", wavy_curve(30, 2), delimiter=",")
    for name in ("garbage.mat", "garbage.h5", "garbage.npz", "garbage.toml", "demo.xyz"):
        (d / name).write_bytes(bytes(range(256)))
    (d / "empty.npy").write_bytes(b"")
    return d


@st.composite
def argvs(draw):
    cmd = draw(st.sampled_from(sorted(OPTIONS)))
    argv = [cmd]
    if cmd in ("fit", "execute", "run", "check"):
        src = draw(st.sampled_from(INPUTS))
        if cmd == "execute" and src.endswith("demo.csv"):
            src = "{d}/garbage.h5"  # a real recording would run IK and timing: slow, and not the point
        argv.append(src)
    for opt in draw(st.lists(st.sampled_from(OPTIONS[cmd]), max_size=4)) if OPTIONS[cmd] else []:
        value = draw(st.sampled_from(NASTY))
        if opt == "--shapes" and value in ("1", "3", "abc"):
            value = "Nope"
        if opt in ("--nodes", "--max-iter") and value not in ("0", "-1", "1", "abc", "nan", ""):
            value = "5"
        argv += [opt, value]
    if cmd == "demo":  # never the whole LASA figure (15 s), never into the default folder
        argv += ["--shapes", draw(st.sampled_from(["Nope", "", ",", "Angle,,", "angle", " "])), "--out", "{d}/demo"]
    argv += draw(st.lists(st.sampled_from(FLAGS[cmd]), max_size=2, unique=True)) if FLAGS[cmd] else []
    if draw(st.integers(0, 5)) == 0:
        argv.append(draw(st.sampled_from(["--bogus", "extra", "-x"])))
    return argv


@settings(
    max_examples=200,
    deadline=None,
    derandomize=True,
    suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow],
)
@given(argv=argvs())
def test_fuzz_no_traceback_without_debug(fuzz_dir, argv, monkeypatch):
    monkeypatch.chdir(fuzz_dir)  # relative outputs ("x.png", "-") land in the scratch folder
    argv = [a.replace("{d}", str(fuzz_dir)) for a in argv]
    err, out = io.StringIO(), io.StringIO()
    with contextlib.redirect_stderr(err), contextlib.redirect_stdout(out):
        code = main(argv)
    text = err.getvalue()
    assert "Traceback" not in text, (argv, text)
    assert code in (0, 2), (argv, code, text)  # 1 would be an internal error: a bug the fuzzer found
    if code == 2:
        last = text.strip().splitlines()[-1]
        assert last.startswith(
            (
                "elmap-cvx: error: ",
                "elmap-cvx fit: error:",
                "elmap-cvx execute: error:",
                "elmap-cvx run: error:",
                "elmap-cvx check: error:",
                "elmap-cvx demo: error:",
                "elmap-cvx: interrupted",
            )
        ), (argv, text)
    assert not [p.name for p in fuzz_dir.rglob("*") if ".tmp" in p.name]


def test_version(capsys):
    from elmap_cvx import __version__
    from elmap_cvx.cli import main

    try:
        code = main(["--version"])
    except SystemExit as exc:  # argparse's version action exits
        code = exc.code
    assert code == 0
    assert capsys.readouterr().out.strip() == f"elmap-cvx {__version__}"


def _length(x):
    return float(np.sum(np.sqrt(np.sum(np.diff(np.asarray(x), axis=0) ** 2, axis=1))))


def test_fit_defaults_depend_on_the_number_of_demonstrations(tmp_path, capsys):
    import elmap_cvx as em

    demos = em.datasets.lasa("Angle")
    for which, lam, mu in (("0", 0.01, 0.001), ("0,1,2,3,4,5,6", 0.1, 0.01)):
        out = tmp_path / f"n{len(which)}.npy"
        assert main(["fit", "lasa:Angle", "--demos", which, "--nodes", "40", "--out", str(out)]) == 0
        chosen = [demos[int(k)] for k in which.split(",")]
        ref = em.fit(chosen, n_nodes=40, lam=lam, mu=mu)
        np.testing.assert_allclose(np.load(out), ref.nodes, atol=1e-12)
        assert f"lambda={lam:g}, mu={mu:g}" in capsys.readouterr().out


def test_fit_help_documents_the_defaults_and_the_via_format(capsys):
    assert main(["fit", "--help"]) == 0
    text = " ".join(capsys.readouterr().out.split())
    for needle in (
        "0.01 for one demonstration",
        "0.1 for two or more",
        "NODE:X,Y[,Z]",
        "-1 the last",
        "1.2 times as long",
    ):
        assert needle in text, needle


def test_zigzag_warning_with_soft_settings_on_seven_demos(capsys):
    import elmap_cvx as em
    from elmap_cvx.cli import ZIGZAG_FACTOR

    demos = em.datasets.lasa("Angle")
    soft = em.fit(demos, lam=0.01, mu=0.001)
    ratio = _length(soft.nodes) / np.mean([_length(d.positions) for d in demos])
    assert ratio > ZIGZAG_FACTOR  # the map of issue 16 (1.32): the warning must fire
    assert main(["fit", "lasa:Angle", "--lam", "0.01", "--mu", "0.001"]) == 0
    err = capsys.readouterr().err
    assert "warning" in err and "zig-zag" in err and f"{ratio:.2f} times" in err
    assert "--lam 0.03 --mu 0.003" in err  # stiffer than the given settings
    assert main(["fit", "lasa:Angle"]) == 0  # the 7-demo defaults: a smooth map, no warning
    assert "warning" not in capsys.readouterr().err


def test_no_zigzag_warning_for_one_demonstration(capsys):
    for shape in ("Angle", "Sshape", "Worm"):
        assert main(["fit", f"lasa:{shape}", "--demos", "0"]) == 0
        assert "warning" not in capsys.readouterr().err, shape


def test_fit_via_points_are_met_exactly_and_match_the_api(tmp_path, capsys):
    import elmap_cvx as em

    demo = em.datasets.lasa("Sshape")[0]
    p_mid, p_end = demo.positions[500] + np.array([2.0, -1.5]), np.array([1.0, 1.0])
    out = tmp_path / "nodes.npy"
    via_mid = f"20:{float(p_mid[0])!r},{float(p_mid[1])!r}"
    assert (
        main(
            ["fit", "lasa:Sshape", "--demos", "0", "--nodes", "60", "--via", via_mid, "--via=-1:1,1", "--out", str(out)]
        )
        == 0
    )
    nodes = np.load(out)
    assert np.abs(nodes[20] - p_mid).max() <= 1e-6 and np.abs(nodes[59] - p_end).max() <= 1e-6
    ref = em.fit(demo, n_nodes=60, constraints=[em.ViaPoint(p_mid, node=20), em.ViaPoint(p_end, node=59)])
    np.testing.assert_allclose(nodes, ref.nodes, atol=1e-9)
    assert "2 via-point(s)" in capsys.readouterr().out


def test_fit_solver_choice_gives_the_same_map(tmp_path):
    outs = []
    for solver in ("kkt", "cvxpy:CLARABEL"):
        out = tmp_path / f"{solver.replace(':', '_')}.npy"
        assert (
            main(
                [
                    "fit",
                    "lasa:Angle",
                    "--demos",
                    "0",
                    "--nodes",
                    "30",
                    "--via",
                    "10:-30,20",
                    "--solver",
                    solver,
                    "--out",
                    str(out),
                ]
            )
            == 0
        )
        outs.append(np.load(out))
    np.testing.assert_allclose(outs[0], outs[1], atol=1e-6)
    assert np.abs(outs[0][10] - [-30.0, 20.0]).max() <= 1e-6


@pytest.mark.parametrize(
    "extra, options",
    [
        (["--stop", "movement"], dict(stop="movement")),
        (["--stop", "energy", "--energy-tol", "1e-4"], dict(stop="energy", energy_tol=1e-4)),
        (["--accelerate"], dict(accelerate=True)),
    ],
)
def test_fit_passes_the_em_options(tmp_path, extra, options):
    import elmap_cvx as em

    out = tmp_path / "nodes.npy"
    assert main(["fit", "lasa:Worm", "--demos", "0", "--nodes", "50", *extra, "--out", str(out)]) == 0
    ref = em.fit(em.datasets.lasa("Worm")[0], n_nodes=50, lam=0.01, mu=0.001, **options)
    np.testing.assert_allclose(np.load(out), ref.nodes, atol=1e-12)


def _dense(nodes, per_segment=50):
    """Points on every segment of the polyline (both ends included)."""
    t = np.linspace(0.0, 1.0, per_segment)[:, None, None]
    return (nodes[:-1][None] * (1 - t) + nodes[1:][None] * t).reshape(-1, nodes.shape[1])


@pytest.mark.parametrize(
    "spec, outside",
    [
        ("sphere:-20,34,4,0.5", lambda P: np.linalg.norm(P - [-20.0, 34.0], axis=1) >= 4.5 - 1e-6),
        (
            "box:-25,30,-15,38",
            lambda P: ~np.all((P > [-25.0 + 1e-6, 30.0 + 1e-6]) & (P < [-15.0 - 1e-6, 38.0 - 1e-6]), axis=1),
        ),
    ],
)
def test_fit_keep_out_regions_hold_for_nodes_and_segments(tmp_path, spec, outside):
    import elmap_cvx as em

    demo = em.datasets.lasa("Angle")[0]
    assert not outside(demo.positions).all()  # the demonstration passes through the region: a real test
    out = tmp_path / "nodes.npy"
    assert main(["fit", "lasa:Angle", "--demos", "0", "--keep-out", spec, "--out", str(out)]) == 0
    nodes = np.load(out)
    assert outside(_dense(nodes)).all()


def test_fit_names_max_iter_and_says_how_the_data_were_read(tmp_path, capsys):
    assert main(["fit", "lasa:Angle", "--demos", "0", "--max-iter", "0"]) == 2
    assert "--max-iter: must be at least 1, got 0" in capsys.readouterr().err
    np.save(tmp_path / "x.npy", np.random.default_rng(0).random((4, 5, 6)))
    assert main(["fit", str(tmp_path / "x.npy")]) == 2
    err = capsys.readouterr().err
    assert "--nodes: 100 exceeds the number of data points M = 20" in err
    assert "4 demonstration(s) of 5 samples in 6-D" in err


def test_a_negative_via_node_needs_no_equals_sign(capsys):
    assert main(["fit", "lasa:Angle", "--demos", "0", "--nodes", "30", "--via", "-1:0,0"]) == 0
    out = capsys.readouterr().out
    assert "largest via-point error 0.00e+00" in out


def test_fit_makes_missing_output_folders_once_the_map_is_computed(tmp_path, capsys):
    """Like run (outputs.dir) and demo (--out DIR): fit makes the folders of --out and --plot, after the fit."""
    out, plot = tmp_path / "a" / "b" / "nodes.csv", tmp_path / "figs" / "fit.png"
    assert main(["fit", "lasa:Angle", "--nodes", "20", "--out", str(out), "--plot", str(plot)]) == 0
    assert np.loadtxt(out, delimiter=",", skiprows=1).shape == (20, 2)
    assert plot.read_bytes()[:4] == b"\x89PNG"
    # a fit that fails makes no folder
    line = tmp_path / "line.csv"
    np.savetxt(line, np.arange(50.0)[:, None], header="x", comments="")
    assert main(["fit", str(line), "--nodes", "5", "--out", str(tmp_path / "never" / "n.csv")]) == 2
    assert not (tmp_path / "never").exists()
    capsys.readouterr()


def test_fit_messages_speak_the_command_line(tmp_path, capsys):
    """fit's hints name the options (--weights uniform, --init cloud), not the Python arguments."""
    line = tmp_path / "line.csv"
    np.savetxt(line, np.arange(50.0)[:, None], header="x", comments="")  # one column: a straight line
    assert main(["fit", str(line), "--nodes", "5"]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("elmap-cvx: error: --weights")
    assert "--weights uniform" in err and "weights='uniform'" not in err
    cloud = tmp_path / "cloud.csv"
    np.savetxt(cloud, np.random.default_rng(0).permutation(wavy_curve(300)), delimiter=",")
    assert main(["fit", str(cloud), "--nodes", "20", "--weights", "uniform"]) == 0
    err = capsys.readouterr().err
    assert "elmap-cvx: warning: demonstration 0" in err and "--init cloud" in err and 'init="cloud"' not in err


def test_demo_leaves_an_unchanged_figure_as_it_is(tmp_path, monkeypatch):
    """make demo must not dirty the committed paper_figures/lasa_fig6.png: a figure whose picture is the
    same is not rewritten though its metadata (the git commit) would differ; a changed picture is."""
    import elmap_cvx.paper.provenance as provenance

    argv = ["demo", "--out", str(tmp_path), "--shapes", "Angle", "--quiet"]
    assert main(argv) == 0
    png = tmp_path / "lasa_fig6.png"
    first = png.read_bytes()
    real = provenance.figure_metadata
    monkeypatch.setattr(
        provenance, "figure_metadata", lambda c, t: {**real(c, t), "Subject": "git commit: another one"}
    )
    import elmap_cvx.paper.figures as figures

    monkeypatch.setattr(figures, "figure_metadata", provenance.figure_metadata)
    assert main(argv) == 0
    assert png.read_bytes() == first
    assert main(["demo", "--out", str(tmp_path), "--shapes", "Worm", "--quiet"]) == 0
    assert png.read_bytes() != first and b"another one" in png.read_bytes()


def test_fit_warns_when_em_stops_at_max_iter(capsys):
    """A fit cut off by --max-iter is not a fixed point of EM: the command says so (exit status 0)."""
    assert main(["fit", "lasa:Angle", "--demos", "0", "--max-iter", "2"]) == 0
    assert "without meeting the stopping rule (--stop assignment)" in capsys.readouterr().err
    assert main(["fit", "lasa:Angle", "--demos", "0"]) == 0
    assert "without meeting the stopping rule" not in capsys.readouterr().err


def test_fit_of_a_one_column_csv_says_it_was_read_as_1d(tmp_path, capsys):
    p = tmp_path / "one.csv"
    p.write_text("\n".join(str(k) for k in range(1, 11)) + "\n")
    assert main(["fit", str(p), "--nodes", "5"]) == 2
    assert "was read as one column, d = 1: --weights uniform fits a 1-D map" in capsys.readouterr().err
    assert main(["fit", str(p), "--nodes", "5", "--weights", "uniform"]) == 0


@pytest.mark.skipif(not Path("/proc/self").is_dir(), reason="needs Linux's /proc (an unwritable folder even for root)")
def test_an_unwritable_output_folder_is_refused_before_the_fit(capsys):
    """os.access says yes to root and on read-only mounts: a probe file decides, before EM runs."""
    assert main(["fit", "lasa:Angle", "--demos", "0", "--out", "/proc/x.csv"]) == 2
    out, err = capsys.readouterr()
    assert "--out /proc/x.csv: folder /proc is not writable" in err and "EM iterations" not in out
