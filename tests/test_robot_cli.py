"""`elmap-cvx execute`: exports by extension, approach from --from-joints, collisions, guards, scales."""

from __future__ import annotations

import numpy as np
import pytest

from elmap_cvx import datasets
from elmap_cvx.cli import main
from elmap_cvx.robot import JointTrajectory
from elmap_cvx.robot.export import read_mcap, read_urscript


@pytest.fixture(scope="module")
def pushing(shared_data):
    return shared_data / "ur5e" / "pushing_2.h5"


def test_execute_writes_a_urscript_with_the_approach(pushing, tmp_path, capsys):
    out = tmp_path / "p.script"
    home = "0.0,-1.57,1.57,-1.57,-1.57,0.0"
    assert (
        main(
            [
                "execute",
                str(pushing),
                "--out",
                str(out),
                "--from-joints",
                home,
                "--retreat",
                "--tcp",
                "0,0,0.1,0,0,0",
                "--payload",
                "0.5",
            ]
        )
        == 0
    )
    text = capsys.readouterr().out
    assert "jerk-limited: duration" in text and "vs TOPP-RA" in text and "approach" in text and "retreat" in text
    t, q = read_urscript(out.read_text())
    np.testing.assert_allclose(q[0], [0.0, -1.57, 1.57, -1.57, -1.57, 0.0], atol=1e-10)
    np.testing.assert_allclose(q[-1], q[0], atol=1e-10)
    # a servoj stream within the limits: finite differences of the parsed samples
    dt = 0.002
    v = np.abs(np.diff(q, axis=0)) / dt
    a = np.abs(np.diff(q, 2, axis=0)) / dt**2
    assert v.max() <= np.pi * 1.02 and a.max() <= 5.0 * 1.02
    assert "set_tcp(p[" in out.read_text() and "set_payload(" in out.read_text()


def test_execute_default_approach_starts_at_the_recorded_joints(pushing, tmp_path):
    out = tmp_path / "p.npz"
    assert main(["execute", str(pushing), "--out", str(out)]) == 0
    traj = JointTrajectory.load(out)
    demo = datasets.ur5e(pushing)[0]
    np.testing.assert_allclose(traj.q[0], demo.extras["joint_positions"][0], atol=1e-12)
    np.testing.assert_allclose(traj.jerk_limit, 50.0)
    np.testing.assert_allclose(traj.velocity_limit, np.pi)


def test_execute_mcap_and_toppra(pushing, tmp_path):
    out = tmp_path / "p.mcap"
    assert main(["execute", str(pushing), "--out", str(out), "--timing", "toppra", "--from-joints", "none"]) == 0
    back = read_mcap(out)
    assert back.n_joints == 6 and back.duration > 1.0


@pytest.mark.parametrize(
    "argv,message",
    [
        (["--velocity-scale", "1.5"], "--velocity-scale must be a number with 0 < --velocity-scale <= 1"),
        (["--acceleration-scale", "0"], "--acceleration-scale must be a number"),
        (["--jerk-scale", "2"], "--jerk-scale must be"),
        (["--out", "x.txt"], "unknown extension '.txt'"),
        (["--tcp", "0,0,0.1,0,0,0"], "--tcp, --payload and --script-mode go into a URScript export"),
        (["--from-joints", "0,0,0"], "--from-joints must have 6 numbers"),
        (
            ["--via", "0.0,-0.6,-0.25"],
            r"collision at t = .* caused by --via 0 \(0.0,-0.6,-0.25\) at \[0.0, -0.6, -0.25\] m",
        ),
        # beyond the arm's reach: refused before fitting (35bcf1d), naming the via-point, its node and the reach
        (
            ["--via", "0.0,-1.3,0.3"],
            r"--via 0 \(0.0,-1.3,0.3\) on node \d+: \[0.0, -1.3, 0.3\] m is 1.307 m from the arm's first joint, "
            r"beyond its reach of 1.039 m",
        ),
    ],
)
def test_execute_errors_name_their_cause(pushing, tmp_path, capsys, argv, message):
    import re

    if "--out" not in argv:
        argv = argv + ["--out", str(tmp_path / "t.csv")]
    assert main(["execute", str(pushing)] + argv) == 2
    err = capsys.readouterr().err
    assert re.search(message, err), err
    assert not (tmp_path / "t.csv").exists()


def test_execute_tool_down_within_and_fixed_orientation(pushing, tmp_path):
    out = tmp_path / "d.npz"
    assert main(["execute", str(pushing), "--out", str(out), "--tool-down-within", "20"]) == 0
    traj = JointTrajectory.load(out)
    from elmap_cvx.robot import UR5e

    Rs, _ = UR5e().rotations_batch(traj.q[-200:])  # the end of the path (no retreat): inside the cone
    assert np.degrees(np.arccos(np.clip(-Rs[:, 2, 2], -1, 1))).max() <= 20.5
    demo = datasets.ur5e(pushing)[0]
    q = ",".join(str(v) for v in demo.extras["quaternion_xyzw"][0])
    # (with the collision check the forearm hits the table)
    assert (
        main(
            [
                "execute",
                str(pushing),
                "--out",
                str(tmp_path / "f.csv"),
                f"--fixed-orientation={q}",
                "--no-collision-check",
            ]
        )
        == 0
    )
    assert main(["execute", str(pushing), "--out", str(tmp_path / "g.csv"), "--fixed-orientation", "0,0,0,0"]) == 2


def test_execute_movej_program(pushing, tmp_path):
    out = tmp_path / "m.script"
    assert main(["execute", str(pushing), "--out", str(out), "--script-mode", "movej"]) == 0
    text = out.read_text()
    assert "servoj(" not in text and text.count("movej(") > 10 and ", r=0.01)" in text


@pytest.mark.parametrize(
    "argv,message",
    [
        (["--jerk-limit", "0"], "--jerk-limit: must be a finite number > 0, got 0"),
        (["--tool-length", "-1"], "--tool-length: must be a finite number >= 0, got -1"),
        (["--path-tolerance", "-1"], "--path-tolerance: must be a finite number > 0, got -1"),
        (["--max-node-step", "nan"], "--max-node-step: must be a finite number > 0, got nan"),
        (["--tool-down-within", "200"], r"--tool-down-within: must be an angle in \[0, 180\) degrees, got 200"),
        (["--from-joints", "10,0,0,0,0,0"], r"--from-joints: joint 0 \(shoulder_pan_joint\) = 10 rad lies outside"),
        (["--fixed-orientation", "0,0,0,0"], "--fixed-orientation must not be the zero quaternion"),
    ],
)
def test_execute_checks_robot_options_before_the_fit(pushing, tmp_path, capsys, argv, message):
    """A bad robot option is refused before EM runs (no "fit: ..." line), naming the option."""
    import re

    assert main(["execute", str(pushing), "--out", str(tmp_path / "t.csv")] + argv) == 2
    out, err = capsys.readouterr()
    assert re.search(message, err), err
    assert "fit:" not in out, out


def test_execute_via_file_errors_name_the_option_file_and_line(pushing, tmp_path, capsys):
    nan_row = tmp_path / "nan.csv"
    nan_row.write_text("x,y,z\n0.1,-0.5,0.3\n0.1,nan,0.3\n")
    cases = [
        (tmp_path / "missing.csv", "--via-file: no such file: "),
        (nan_row, r"--via-file: .*nan.csv: line 3 \(sample 1\), column 2: non-finite value 'nan'"),
    ]
    import re

    for path, message in cases:
        assert main(["execute", str(pushing), "--via-file", str(path), "--out", str(tmp_path / "t.csv")]) == 2
        out, err = capsys.readouterr()
        assert re.search(message, err), err
        assert "fit:" not in out


def test_read_table_takes_a_header_and_names_bad_fields(tmp_path):
    from elmap_cvx.datasets.plain_files import read_table

    p = tmp_path / "v.csv"
    p.write_text("# via-points\nx,y,z\n0.1,-0.5,0.3\n\n1,2,3\n")
    header, data = read_table(p)
    assert header == ["x", "y", "z"]
    np.testing.assert_array_equal(data, [[0.1, -0.5, 0.3], [1.0, 2.0, 3.0]])
    p.write_text("1,2,3\n4,x,6\n")
    with pytest.raises(ValueError, match=r"line 2 \(sample 1\), column 2: 'x' is not a number"):
        read_table(p)
