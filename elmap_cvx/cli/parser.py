"""The argument parser of ``elmap-cvx``: its subcommands, options and their help texts."""

from __future__ import annotations

import argparse

from ..core.acceleration import DEFAULTS as ACCELERATION_DEFAULTS
from ..core.acceleration import METHODS as ACCELERATION_METHODS
from ..core.em import STOP_RULES
from ..core.initialisation import INITIALISERS
from ..core.monotone import KINDS as MONOTONE_KINDS
from ..core.weights import WEIGHTINGS

NODE_FORMATS = (".csv", ".npy", ".npz")
#: the map zig-zags when its length exceeds the demonstrations' mean length by this factor: on the 26 LASA
#: shapes the 1-demo maps at the paper's (0.01, 0.001) reach at most 0.99, the 7-demo maps at (0.1, 0.01) at
#: most 1.29 (Line, visibly wavy) and 12 of 26 exceed it at (0.01, 0.001) (Angle 1.32: the zig-zag of issue 16)
ZIGZAG_FACTOR = 1.2
FIGURE_FORMATS = (".png", ".pdf", ".svg")


def _version() -> str:
    """The installed package's version (the source tree's when it is not installed)."""
    try:
        from importlib.metadata import version

        return version("elmap_cvx")
    except Exception:  # not installed (run from a source tree)
        from .. import __version__

        return __version__


#: ``--assignment``: fit's E-steps, the paper's first
ASSIGNMENTS = ("nearest",) + MONOTONE_KINDS
#: ``--acceleration-method``: fit's default method first
_DEFAULT_METHOD = ACCELERATION_DEFAULTS["method"]
METHOD_CHOICES = (_DEFAULT_METHOD,) + tuple(m for m in ACCELERATION_METHODS if m != _DEFAULT_METHOD)


def add_em_options(parser: argparse.ArgumentParser) -> None:
    """The E-step and acceleration options of a subcommand that fits (``fit``, ``execute``):
    ``--assignment``, ``--accelerate`` and ``--acceleration-method``, passed to :func:`elmap_cvx.fit` as
    ``assignment``, ``accelerate`` and ``acceleration_options={"method": ...}``."""
    parser.add_argument(
        "--assignment",
        default="nearest",
        choices=ASSIGNMENTS,
        help="E-step: nearest (every point to its nearest node, the paper, default), monotone (each demo's points "
        "to nodes in order), monotone-onto (also every node gets points of every demo), monotone-shared (one "
        "in-order assignment for all demos: follows them at equal phase); not with --accelerate",
    )
    parser.add_argument(
        "--accelerate",
        action="store_true",
        help="safeguarded acceleration of the EM iterates (fewer iterations; on LASA about even in time "
        "or slower); the method: --acceleration-method",
    )
    parser.add_argument(
        "--acceleration-method",
        default=None,
        choices=METHOD_CHOICES,
        help=f"the method of --accelerate (default {_DEFAULT_METHOD}): squarem (SQUAREM extrapolation from two EM "
        "steps), overrelax (adaptive over-relaxation: more iterations saved, more time spent), anderson "
        "(Anderson mixing of the last iterates)",
    )


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="elmap-cvx",
        description="Elastic maps for robot learning from demonstration.",
        epilog="exit status: 0 ok, 2 bad input or infeasible, 1 internal error, 130/143 interrupted (SIGINT/SIGTERM)",
    )
    p.add_argument("--debug", action="store_true", default=False, help="show Python tracebacks of errors")
    p.add_argument("--version", action="version", version=f"elmap-cvx {_version()}")
    common = argparse.ArgumentParser(add_help=False)
    common.add_argument(
        "--debug", action="store_true", default=argparse.SUPPRESS, help="show Python tracebacks of errors"
    )
    sub = p.add_subparsers(dest="command", required=True)

    def add(name, **kwargs):
        return sub.add_parser(name, parents=[common], **kwargs)

    f = add(
        "fit",
        help="fit an elastic map to demonstrations in a file or a LASA shape",
        description="Fit an elastic map (Algorithm 1) to the demonstrations of INPUT. The default stiffness "
        "depends on the number D of demonstrations used: lambda = 0.01, mu = 0.001 for D = 1 (the "
        "paper's values), lambda = 0.1, mu = 0.01 for D >= 2 (softer maps zig-zag between the "
        "demonstrations). A warning suggests stiffer settings when the map is more than "
        f"{ZIGZAG_FACTOR:g} times as long as the demonstrations on average.",
    )
    f.add_argument("input", help="a .csv/.npy/.npz/.mat/.h5 file, or lasa:SHAPE (e.g. lasa:Angle)")
    f.add_argument("--nodes", type=int, default=100, help="number of nodes N (default 100)")
    f.add_argument(
        "--lam",
        type=float,
        default=None,
        help="stretching stiffness lambda (default: 0.01 for one demonstration, 0.1 for two or more)",
    )
    f.add_argument(
        "--mu",
        type=float,
        default=None,
        help="bending stiffness mu (default: 0.001 for one demonstration, 0.01 for two or more)",
    )
    f.add_argument(
        "--via",
        action="append",
        default=[],
        metavar="NODE:X,Y[,Z]",
        help="a hard via-point: node NODE (0 the first, N-1 or -1 the last) passes exactly through the "
        "point X,Y[,Z] [data units] (repeatable)",
    )
    f.add_argument(
        "--keep-out",
        action="append",
        default=[],
        metavar="KIND:VALUES",
        help="a region the map (nodes and segments) stays outside of [data units] (repeatable): "
        "sphere:C1,..,Cd,R[,MARGIN], capsule:A1,..,Ad,B1,..,Bd,R[,MARGIN] or "
        "box:L1,..,Ld,U1,..,Ud[,MARGIN]",
    )
    f.add_argument(
        "--solver",
        default="auto",
        help="M-step solver, a name of elmap_cvx.solvers.available() (default auto: the cheapest "
        "that enforces the via-points)",
    )
    f.add_argument(
        "--init",
        default="distance",
        choices=sorted(INITIALISERS),
        help="initialisation (default distance; cloud, where listed: for unordered point clouds)",
    )
    f.add_argument(
        "--weights",
        default="curvature",
        choices=sorted(WEIGHTINGS),
        help="data weights w_j of eq. (1) (default curvature; uniform for straight or 1-D data)",
    )
    f.add_argument(
        "--demos", default=None, help="which demonstrations of the input to use, e.g. '0' or '0,2,3' (default: all)"
    )
    f.add_argument("--max-iter", type=int, default=1000, help="EM iteration cap (default 1000)")
    f.add_argument(
        "--stop",
        default="assignment",
        choices=list(STOP_RULES),
        help="stopping rule: assignment (no point changes node: the published rule, default), movement "
        "(also when no node moved more than the tolerance), energy (the energy fell by no more "
        "than --energy-tol over the last 10 iterations: large noisy data)",
    )
    f.add_argument(
        "--energy-tol",
        type=float,
        default=None,
        help="relative energy decrease of --stop energy (default 1e-9; only with --stop energy)",
    )
    add_em_options(f)
    f.add_argument(
        "--out",
        default=None,
        help="write the nodes to this file: .csv (header x,y[,z]), .npy or .npz (array 'nodes'); missing folders "
        "are made",
    )
    f.add_argument("--plot", default=None, help="write a figure of demos and map to this .png (.pdf, .svg)")

    x = add("execute", help="fit a UR5e recording, then IK + TOPP-RA into a 500 Hz joint trajectory")
    x.add_argument("input", help="a UR5e .h5 recording (format of ../shared/data/ur5e)")
    x.add_argument(
        "--via",
        action="append",
        default=[],
        metavar="X,Y,Z",
        help="a hard via-point [m] on the nearest node of the initial map (repeatable)",
    )
    x.add_argument("--via-file", default=None, help="a .csv of via-points, one x,y,z per row [m]")
    x.add_argument(
        "--presses",
        action="store_true",
        help="add the demonstration's button presses (local minima in z) as via-points",
    )
    x.add_argument("--no-ends", action="store_true", help="do not pin the start and end of the demonstration")
    x.add_argument("--nodes", type=int, default=100, help="number of nodes N (default 100)")
    x.add_argument("--lam", type=float, default=0.01, help="stretching stiffness lambda (default 0.01)")
    x.add_argument("--mu", type=float, default=0.01, help="bending stiffness mu (default 0.01)")
    x.add_argument("--solver", default=None, help="M-step solver (default: kkt, or closed-form without via-points)")
    add_em_options(x)
    x.add_argument(
        "--orientation",
        default="monotone",
        choices=["monotone", "nearest", "phase", "position-only"],
        help="orientations: recorded quaternions Slerp-ed at matched times, or position-only IK",
    )
    x.add_argument(
        "--velocity-scale", type=float, default=1.0, help="fraction 0 < s <= 1 of the joint velocity limits (default 1)"
    )
    x.add_argument(
        "--acceleration-scale",
        type=float,
        default=1.0,
        help="fraction 0 < s <= 1 of the acceleration limits (default 1)",
    )
    x.add_argument(
        "--timing",
        default="jerk-limited",
        choices=["jerk-limited", "toppra"],
        help="jerk-limited (continuous acceleration, default) or toppra (time-optimal, acceleration jumps)",
    )
    x.add_argument(
        "--jerk-limit", type=float, default=None, help="joint jerk limit [rad/s^3] (default 50: UR publishes none)"
    )
    x.add_argument("--jerk-scale", type=float, default=1.0, help="fraction 0 < s <= 1 of the jerk limit")
    x.add_argument(
        "--from-joints",
        default=None,
        metavar="Q1,...,Q6",
        help="the robot's current joints [rad]: an approach move from there starts the trajectory "
        "(default: the recording's first joint sample; 'none': no approach)",
    )
    x.add_argument("--retreat", action="store_true", help="end with a move back to the --from-joints joints")
    x.add_argument(
        "--table-z",
        type=float,
        default=None,
        help="table plane height [m] in the base frame for the collision check (default -0.05)",
    )
    x.add_argument("--no-table", action="store_true", help="no table plane in the collision check")
    x.add_argument(
        "--obstacle",
        action="append",
        default=[],
        metavar="X0,Y0,Z0,X1,Y1,Z1",
        help="an axis-aligned box obstacle, lower and upper corner [m] (repeatable)",
    )
    x.add_argument("--no-collision-check", action="store_true", help="skip the collision check")
    x.add_argument(
        "--tool-length",
        type=float,
        default=0.0,
        help="a tool (cylinder, radius 4 cm) this long [m] along tool0 z in the collision check",
    )
    x.add_argument(
        "--max-node-step",
        type=float,
        default=0.5,
        help="largest joint change between consecutive nodes [rad] before it is a branch flip (default 0.5)",
    )
    x.add_argument(
        "--path-tolerance",
        type=float,
        default=0.01,
        help="largest distance [m] of the tool from the node polyline (default 0.01)",
    )
    x.add_argument(
        "--tool-down-within",
        type=float,
        default=None,
        metavar="DEG",
        help="keep the tool axis within DEG degrees of straight down on the path (node orientations "
        "moved into the cone, every sample checked)",
    )
    x.add_argument(
        "--fixed-orientation",
        default=None,
        metavar="QX,QY,QZ,QW",
        help="one tool orientation (quaternion xyzw, base frame) for every node, instead of --orientation",
    )
    x.add_argument(
        "--tcp",
        default=None,
        metavar="X,Y,Z,RX,RY,RZ",
        help="tool centre point for set_tcp in a .script export [m, rad]",
    )
    x.add_argument("--payload", type=float, default=None, help="payload [kg] for set_payload in a .script export")
    x.add_argument(
        "--script-mode",
        default=None,
        choices=["servoj", "movej"],
        help="a .script export: servoj stream at 500 Hz (default) or a coarse movej program "
        "(every 50th sample, 1 cm blend)",
    )
    x.add_argument("--urdf", default=None, help="a robot URDF instead of the built-in UR5e (frames base, tool0)")
    x.add_argument(
        "--out",
        default="trajectory.csv",
        help="trajectory file; the extension picks the format: .csv, .npz (with the limits), .script "
        "(URScript: movej + servoj at 500 Hz), .yaml (ROS 2 JointTrajectory), .mcap (the same as "
        "an MCAP bag) (default trajectory.csv)",
    )
    x.add_argument(
        "--plot", default=None, help="figure of the path and q, qd, qdd against the limits (.png, .pdf, .svg)"
    )

    r = add(
        "run",
        help="run a task file (fit, optional IK + TOPP-RA) and write its outputs",
        description="Run the TOML task file TASK: load its demonstrations, fit the elastic map with its "
        "constraints, plan the robot step if it has one, and write its outputs all at once (nothing on "
        "an error or an interrupt). The keys are documented in examples/README.md.",
    )
    r.add_argument("task", help="a TOML task file (schema: examples/README.md)")
    r.add_argument("--out", default=None, help="output folder (default: the task's outputs.dir)")
    c = add(
        "check",
        help="validate a task file without running it",
        description="Check the TOML task file TASK without fitting: keys, values, files, conflicting "
        "constraints, solver and robot reach; every problem is named by its key.",
    )
    c.add_argument("task", help="a TOML task file")

    d = add("demo", help="fit the 26 LASA shapes as in the paper's Fig. 6 and write the figure")
    d.add_argument("--out", default="paper_figures", help="output folder (default paper_figures)")
    d.add_argument("--shapes", default=None, help="comma-separated LASA shapes (default: all 26)")
    d.add_argument("--quiet", action="store_true", help="no progress bar")
    return p
