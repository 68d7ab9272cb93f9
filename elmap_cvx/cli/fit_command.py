"""``elmap-cvx fit``: one input, its stiffness defaults, via-points and keep-out regions from the
command line, the zig-zag warning."""

from __future__ import annotations

import argparse
import sys
import warnings
from typing import Sequence

import numpy as np

from .. import datasets
from ..core.em import fit
from ..constraints import Box, Capsule, KeepOut, Sphere, ViaPoint
from ..tasks.atomic import AtomicBatch
from .outputs import _check_outputs, _floats, _make_folders, _select, _write_nodes
from .parser import _DEFAULT_METHOD, NODE_FORMATS, ZIGZAG_FACTOR


#: fit's argument names and values in its messages, as the command line spells them
_CLI_SPELLING = (
    ("weights='uniform'", "--weights uniform"),
    ('init="cloud"', "--init cloud"),
    ("init='cloud'", "--init cloud"),
    ("accelerate=True", "--accelerate"),
    (  # elmap-cvx fit has no soft via-points: only the solver half of the library's advice applies
        "use soft=True for via-points to insert them as heavy data points as the paper does, "
        "or choose another solver (elmap_cvx.solvers.available())",
        "choose another --solver, or leave --solver out to take the cheapest one that can",
    ),
)


def cli_spelling(message: str) -> str:
    """A message of :func:`elmap_cvx.fit` in the options of ``elmap-cvx fit``: ``weights='uniform'`` as
    ``--weights uniform``, ``init="cloud"`` as ``--init cloud``, a leading ``weights:`` or ``init:`` as
    ``--weights:`` / ``--init:``.

    Parameters
    ----------
    message : str
        The error message of :func:`elmap_cvx.fit`.

    Returns
    -------
    str
        The message in the command's spelling.
    """
    for python, cli in _CLI_SPELLING:
        message = message.replace(python, cli)
    for name in ("weights", "init"):
        if message.startswith(f"{name}: "):
            message = f"--{message}"
    return message


def default_stiffness(n_demos: int) -> tuple[float, float]:
    """(lambda, mu) for a fit of ``n_demos`` demonstrations: the paper's (0.01, 0.001) for one, (0.1, 0.01) for more.

    Measured on the 26 LASA shapes (100 nodes, curvature weights): one demonstration at (0.01, 0.001) gives
    maps 0.98 (median) of the demonstration's length; two to seven at (0.1, 0.01) give 0.94-0.95 (median,
    at most 1.29), where (0.01, 0.001) gives 1.17 for seven (at most 2.31: the map hops between demos).

    Parameters
    ----------
    n_demos : int
        Number D >= 1 of demonstrations in the fit.

    Returns
    -------
    tuple of float
        (lambda, mu), the stretching and bending stiffness of eqs. (2)-(3).
    """
    if n_demos < 1:
        raise ValueError(f"n_demos must be at least 1, got {n_demos}")
    return (0.01, 0.001) if n_demos == 1 else (0.1, 0.01)


def length_ratio(nodes: np.ndarray, demos: Sequence) -> float:
    """Polyline length of the map over the demonstrations' mean polyline length: sum_i |y_{i+1} - y_i| / mean L_d.

    Parameters
    ----------
    nodes : (N, d) array
        The map's nodes [data units].
    demos : sequence of Demonstration
        The demonstrations it was fitted to.

    Returns
    -------
    float
        The ratio (dimensionless); above :data:`ZIGZAG_FACTOR` the map zig-zags.
    """

    def length(x: np.ndarray) -> float:
        return float(np.linalg.norm(np.diff(x, axis=0), axis=1).sum())

    mean = float(np.mean([length(np.asarray(d.positions)) for d in demos]))
    return length(np.asarray(nodes)) / mean if mean > 0 else float("inf")


def _parse_via(text: str, n_nodes: int, dim: int) -> ViaPoint:
    """``NODE:X,Y[,Z]`` -> ViaPoint(position, node=NODE), checked against N nodes in d dimensions."""
    node_text, sep, point_text = text.partition(":")
    if not sep:
        raise ValueError(f"--via must be NODE:X,Y[,Z] (node index, then the point), got {text!r}")
    try:
        node = int(node_text)
    except ValueError:
        raise ValueError(f"--via {text!r}: the node {node_text!r} is not an integer index") from None
    if not -n_nodes <= node < n_nodes:
        raise ValueError(
            f"--via {text!r}: node {node} out of range for --nodes {n_nodes} "
            f"(0..{n_nodes - 1}, or -{n_nodes}..-1 from the end)"
        )
    point = _floats(point_text, dim, f"--via {text!r}: the point (the demonstrations have d={dim} coordinates)")
    if not np.isfinite(point).all():
        raise ValueError(f"--via {text!r}: the point must be finite")
    return ViaPoint(np.array(point), node=node % n_nodes)


KEEP_OUT_KINDS = ("sphere", "capsule", "box")


def _parse_keep_out(text: str, dim: int) -> KeepOut:
    """``sphere:C,R[,MARGIN]``, ``capsule:A,B,R[,MARGIN]`` or ``box:L,U[,MARGIN]`` (d coordinates per point)."""
    kind, sep, values_text = text.partition(":")
    kind = kind.strip().lower()
    if not sep or kind not in KEEP_OUT_KINDS:
        raise ValueError(f"--keep-out must be KIND:VALUES with KIND one of {', '.join(KEEP_OUT_KINDS)}, got {text!r}")
    try:
        v = [float(x) for x in values_text.split(",")]
    except ValueError:
        raise ValueError(f"--keep-out {text!r}: the values must be comma-separated numbers") from None
    if not np.isfinite(v).all():
        raise ValueError(f"--keep-out {text!r}: the values must be finite")
    size = {"sphere": dim + 1, "capsule": 2 * dim + 1, "box": 2 * dim}[kind]
    layout = {"sphere": "C1..Cd,R", "capsule": "A1..Ad,B1..Bd,R", "box": "L1..Ld,U1..Ud"}[kind]
    if len(v) not in (size, size + 1):
        raise ValueError(
            f"--keep-out {text!r}: {kind} takes {layout}[,MARGIN] with d={dim}: {size} or "
            f"{size + 1} numbers, got {len(v)}"
        )
    margin = v[size] if len(v) > size else 0.0
    region: Sphere | Capsule | Box
    try:
        if kind == "sphere":
            region = Sphere(np.array(v[:dim]), v[dim])
        elif kind == "capsule":
            region = Capsule(np.array(v[:dim]), np.array(v[dim : 2 * dim]), v[2 * dim])
        else:
            region = Box(np.array(v[:dim]), np.array(v[dim : 2 * dim]))
        return KeepOut(region, margin=margin)
    except ValueError as exc:  # the region's own check ("Sphere: radius must be ..."), under the option's name
        raise ValueError(f"--keep-out {text!r}: {exc}") from None


def em_options(args: argparse.Namespace) -> dict:
    """fit's ``assignment``, ``accelerate`` and ``acceleration_options`` from ``--assignment``, ``--accelerate``
    and ``--acceleration-method``, checked before any data is read.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed options of ``fit`` or ``execute``.

    Returns
    -------
    dict
        Keyword arguments of :func:`elmap_cvx.fit`.

    Raises
    ------
    ValueError
        ``--acceleration-method`` without ``--accelerate``, or an order-preserving ``--assignment`` with
        ``--accelerate``.
    """
    if args.acceleration_method is not None and not args.accelerate:
        raise ValueError(
            f"--acceleration-method {args.acceleration_method} chooses the method of --accelerate: "
            "add --accelerate, or leave --acceleration-method out"
        )
    if args.assignment != "nearest" and args.accelerate:
        raise ValueError(
            f"--assignment {args.assignment} does not combine with --accelerate (the acceleration runs with the "
            "nearest-node E-step): leave one of them out"
        )
    method = args.acceleration_method
    return dict(
        assignment=args.assignment,
        accelerate=args.accelerate,
        acceleration_options=None if method is None else {"method": method},
    )


def em_summary(args: argparse.Namespace, rep) -> str | None:
    """One line on a non-default E-step or the acceleration of the fit ``rep`` (None for the paper's EM)."""
    parts = []
    if args.assignment != "nearest":
        parts.append(f"E-step: {args.assignment}")
    if args.accelerate:
        acc = rep.acceleration
        method = args.acceleration_method or _DEFAULT_METHOD
        parts.append(
            f"acceleration: {method}, {acc.get('accepted', 0)} of {acc.get('proposed', 0)} extrapolated steps "
            f"accepted, {acc.get('e_steps', 0)} E-steps"
        )
    return "; ".join(parts) or None


def check_onto(assignment: str, n_samples: int, n_nodes: int) -> None:
    """``--assignment monotone-onto`` gives every node points of every demonstration: refuse fewer samples T per
    demonstration (after resampling to a common length) than nodes N, before the fit's set-up."""
    if assignment == "monotone-onto" and n_samples < n_nodes:
        raise ValueError(
            f"--assignment monotone-onto gives every node points of every demonstration: it needs at least as "
            f"many samples per demonstration ({n_samples}) as nodes (--nodes {n_nodes})"
        )


def _energy_tol(args: argparse.Namespace) -> float:
    """``--energy-tol`` (default 1e-9), refused without ``--stop energy``, the only rule that reads it."""
    if args.energy_tol is None:
        return 1e-9
    if not (np.isfinite(args.energy_tol) and args.energy_tol >= 0):
        raise ValueError(f"--energy-tol must be a finite number >= 0, got {args.energy_tol}")
    if args.stop != "energy":
        raise ValueError(
            f"--energy-tol is the tolerance of --stop energy, and the stopping rule is --stop {args.stop}: "
            "add --stop energy, or leave --energy-tol out"
        )
    return float(args.energy_tol)


def check_solver(name: str) -> None:
    """``--solver NAME``: ``auto`` or an installed backend, else a one-line error with a did-you-mean.

    Parameters
    ----------
    name : str
        The option's value.

    Raises
    ------
    ValueError
        ``NAME`` is not ``auto`` nor a name of :func:`elmap_cvx.solvers.available`.
    """
    from ..solvers import available

    known = ["auto", *available()]
    if name not in known:
        import difflib

        close = difflib.get_close_matches(name, known, n=1)
        hint = f" (did you mean {close[0]!r}?)" if close else ""
        raise ValueError(f"--solver: unknown solver {name!r}{hint}; installed: {', '.join(known)}")


def check_fit_numbers(args: argparse.Namespace) -> None:
    """``--nodes``, ``--lam``, ``--mu`` (None: the command's default) and ``--solver`` (None: the command
    picks one), checked under their own names before any file is read (fit would name its arguments,
    ``n_nodes`` or ``lam``, and only after the loading).

    Raises
    ------
    ValueError
        ``--nodes`` below 2, a negative or non-finite stiffness, or an unknown solver.
    """
    if args.nodes < 2:
        raise ValueError(f"--nodes: n_nodes must be at least 2, got {args.nodes}")
    for flag in ("lam", "mu"):
        value = getattr(args, flag)
        if value is not None and not (np.isfinite(value) and value >= 0):
            raise ValueError(f"--{flag} must be a finite number >= 0, got {value}")
    if args.solver is not None:
        check_solver(args.solver)


def _cmd_fit(args: argparse.Namespace) -> int:
    _check_outputs(args, NODE_FORMATS)
    check_fit_numbers(args)
    if args.max_iter < 1:
        raise ValueError(f"--max-iter: must be at least 1, got {args.max_iter}")
    energy_tol = _energy_tol(args)
    options = em_options(args)
    demos = _select(datasets.load(args.input), args.demos)
    dims = sorted({int(np.asarray(d.positions).shape[1]) for d in demos})
    if len(dims) > 1:
        shown = ", ".join(f"{k}-D" for k in dims)
        raise ValueError(f"{args.input}: the demonstrations have different dimensions ({shown})")
    dim = dims[0]
    T = max(int(np.asarray(d.positions).shape[0]) for d in demos)
    if args.nodes > len(demos) * T:  # (demonstrations of different lengths are resampled to the longest)
        hint = "; one sample a row; transposed?" if dim > T else ""
        raise ValueError(
            f"--nodes: {args.nodes} exceeds the number of data points M = {len(demos) * T} "
            f"(read as {len(demos)} demonstration(s) of {T} samples in {dim}-D{hint})"
        )
    vias: list[object] = [_parse_via(text, args.nodes, dim) for text in args.via]
    keep_out = [_parse_keep_out(text, dim) for text in args.keep_out]
    lam0, mu0 = default_stiffness(len(demos))
    lam = lam0 if args.lam is None else args.lam
    mu = mu0 if args.mu is None else args.mu
    check_onto(args.assignment, T, args.nodes)
    try:
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            rep = fit(
                demos,
                n_nodes=args.nodes,
                lam=lam,
                mu=mu,
                init=args.init,
                weights=args.weights,
                max_iter=args.max_iter,
                constraints=vias + keep_out,
                solver=args.solver,
                stop=args.stop,
                energy_tol=energy_tol,
                **options,
            )
    except ValueError as exc:
        message = cli_spelling(str(exc))
        if dim == 1 and "weights" in message:  # curvature of a 1-D series is zero everywhere
            message += f" ({args.input} was read as one column, d = 1: --weights uniform fits a 1-D map)"
        raise ValueError(message) from None
    for w in caught:
        print(f"elmap-cvx: warning: {cli_spelling(str(w.message))}", file=sys.stderr)
    print(
        f"{len(demos)} demonstration(s) in {dim}-D, M={rep.data.shape[0]} points, N={rep.n_nodes} nodes, "
        f"lambda={lam:g}, mu={mu:g}: {rep.iterations} EM iterations ({rep.stop_reason}), "
        f"energy {rep.energies[-1]:.6g}, {1e3 * rep.timings['total']:.1f} ms"
    )
    summary = em_summary(args, rep)
    if summary:
        print(summary)
    if vias:
        print(f"{len(vias)} via-point(s), solver {rep.solver}, largest via-point error {rep.max_constraint_error:.2e}")
    if keep_out:
        print(f"{len(keep_out)} keep-out region(s), solver {rep.solver}: nodes and segments outside by the margin")
    if not rep.converged:
        print(
            f"elmap-cvx: warning: EM stopped after --max-iter {args.max_iter} iterations without meeting the "
            f"stopping rule (--stop {args.stop}); the map is not a fixed point: raise --max-iter",
            file=sys.stderr,
        )
    ratio = length_ratio(rep.nodes, demos)
    if ratio > ZIGZAG_FACTOR:
        print(
            f"elmap-cvx: warning: the map is {ratio:.2f} times as long as the demonstrations on average "
            f"(more than {ZIGZAG_FACTOR:g}): it zig-zags; try stiffer settings, e.g. --lam {3 * lam:.3g} "
            f"--mu {3 * mu:.3g}",
            file=sys.stderr,
        )
    if not (args.out or args.plot):
        return 0
    _make_folders(args)
    with AtomicBatch() as batch:
        if args.out:
            _write_nodes(batch.path(args.out), rep.nodes)
        if args.plot:
            from ..plotting import save_reproduction

            save_reproduction(batch.path(args.plot), demos, rep.nodes, title=f"{args.input}, N={rep.n_nodes}")
    if args.out:
        print(f"nodes written to {args.out}")
    if args.plot:
        print(f"figure written to {args.plot}")
    return 0
