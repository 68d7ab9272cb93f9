"""Generalisation to new initial points on the RAIL pushing and reaching skills (paper Sec. V-D, Fig. 9).

What a scenario is
------------------
Each RAIL user file (``rail/<skill>/<user>.mat``) holds 6 demonstrations of one user, and they are
not 6 repetitions of one situation: demonstration k (a "slot", 0..5) has the object at position
``k % 2`` and starts in start region ``k // 2``. The object poses (``obj``) are identical for all
even slots and for all odd slots, in every user's file; the start points of one slot agree across the
10 users to within a few centimetres, and the three start regions are 18-55 cm apart. So a user file
mixes two object configurations and three starts, and demonstrations of one user from different
starts do not form one bundle an elastic map could follow (fitting them gives loops).

A scenario here is therefore one (skill, object position, start region) cell, i.e. one slot, and its
demonstrations are that slot from several users (default users 1-5: five demos). The two scenarios
of each skill are the two object positions, from start region 1 (slots 2 and 3): the region where
the users' start points agree best (within 1.4-4.7 cm; regions 0 and 2 spread up to 12 cm).

New initial points
------------------
Two per scenario, each imposed as a constraint on node 0 together with the demonstrated end point
(the mean of the demos' last samples) on the last node:

* ``"shifted"``: the mean demonstrated start moved ``shift`` metres (default 0.10 m) horizontally,
  perpendicular to the horizontal start-to-end direction (to the left when looking from start to
  end). No demonstration starts there.
* ``"held-out"``: the start of the same slot demonstrated by a user not used for fitting (default
  user 10); that demonstration is also a reference for how a person moved from there.

Each new start is fitted twice with the paper's settings (N = 100, lambda = 0.01, mu = 0.1, distance
initialisation, curvature weights): with hard constraints (``solver="kkt"``: node 0 and node N-1
pinned exactly at every M-step) and with the paper's soft constraints (heavy data points of weight
(M + n) d). Without constraints (``free``) the same settings show how far the map winds between the
demonstrations.

A labelled variant (``variant=True``): settings that follow the demonstrations instead of the paper's
statement. :func:`follow_demos_settings` takes the smallest lambda of a grid (mu = 10 lambda, the paper's
ratio for this experiment) whose unconstrained map is at most ``max_ratio`` (1.1) times as long as the
mean demonstration, i.e. follows the bundle instead of winding between its members; the new starts are
then fitted again with hard constraints at those settings. :func:`run_scenario` returns the numbers;
nothing here draws or prints.

Beyond the paper: :func:`compare_assignments` fits a scenario with each E-step of ``fit(assignment=...)``
(the paper's nearest node and the order-preserving kinds of :mod:`elmap_cvx.core.monotone`) at the same
settings, without constraints and from the held-out user's start, and returns the path lengths, Fréchet
distances, iterations and times of each.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Sequence

import time

import numpy as np

from .. import datasets, metrics
from ..constraints import ViaPoint
from ..core.demonstration import Demonstration, common_length
from ..core.em import Reproduction, fit

#: The paper's settings for the RAIL experiment (Sec. V-D; N = 100 from Sec. V-B on).
PAPER_SETTINGS = dict(n_nodes=100, lam=0.01, mu=0.1, init="distance", weights="curvature")
DEFAULT_DATA = Path(__file__).resolve().parents[3] / "shared" / "data" / "rail"
SKILLS = ("pushing", "reaching")
N_SLOTS = 6
TRAIN_USERS = (1, 2, 3, 4, 5)
HELD_OUT_USER = 10
SHIFT = 0.10  # m
START_KINDS = ("shifted", "held-out")
#: Largest spread [m] of the demonstrated end points allowed in one scenario (a guard against mixing
#: object positions; the users' end points of one slot agree within 3 cm).
MAX_END_SPREAD = 0.06
#: lambda grid of the "settings follow the demos" variant (mu = VARIANT_MU_RATIO x lambda)
VARIANT_LAMBDAS = (0.01, 0.03, 0.1, 0.3, 1.0, 3.0, 10.0)
VARIANT_MU_RATIO = 10.0
VARIANT_MAX_RATIO = 1.1


@dataclass(frozen=True)
class Scenario:
    """One RAIL cell (module docstring).

    Parameters
    ----------
    skill : str
        A RAIL skill of :data:`SKILLS`.
    slot : int
        The demonstration slot 0..5: object ``slot % 2``, start region ``slot // 2``.
    users : tuple of int
        The users whose demonstration of that slot are fitted.
    held_out_user : int
        The held-out user (not among ``users``).

    Raises
    ------
    ValueError
        For an unknown skill, a slot out of range, no users, or the held-out user among them.
    """

    skill: str
    slot: int
    users: tuple = TRAIN_USERS
    held_out_user: int = HELD_OUT_USER

    def __post_init__(self) -> None:
        if self.skill not in SKILLS:
            raise ValueError(f"skill must be one of {SKILLS}, got {self.skill!r}")
        if not 0 <= int(self.slot) < N_SLOTS:
            raise ValueError(f"slot must be in 0..{N_SLOTS - 1}, got {self.slot!r}")
        users = tuple(int(u) for u in self.users)
        if not users:
            raise ValueError("a scenario needs at least one user")
        if self.held_out_user in users:
            raise ValueError(f"held-out user {self.held_out_user} is also among the fitted users {users}")
        object.__setattr__(self, "users", users)

    @property
    def object_index(self) -> int:
        """0 or 1: which of the two objects (A, B) the scenario uses."""
        return self.slot % 2

    @property
    def start_region(self) -> int:
        """Index of the start region of the held-out demonstration."""
        return self.slot // 2

    @property
    def label(self) -> str:
        """A label such as 'pushing, object A, start region 0'."""
        return f"{self.skill}, object {'AB'[self.object_index]}, start region {self.start_region}"


DEFAULT_SCENARIOS = tuple(Scenario(skill, slot) for skill in SKILLS for slot in (2, 3))


@dataclass
class Generalisation:
    """One new start of one scenario: the hard (kkt) and soft (paper) reproductions and their numbers.

    Attributes
    ----------
    kind : str
        ``"shifted"`` or ``"held-out"``; ``how`` says how the start was made.
    start, end : (3,) ndarray
        The new start and the demonstrated end [m].
    start_offset : float
        Distance of the start from the mean demonstrated start [m].
    hard, soft : Reproduction
        The hard (kkt) and soft (the paper's heavy points) fits.
    hard_residual, soft_residual : float
        Largest distance of the constrained nodes (first, last) from their constraint points [m];
        ``hard_violation`` the hard fit's largest constraint violation, ``hard_start_error`` |y_0 - start|.
    frechet_hard_mean, frechet_soft_mean : float
        Discrete Fréchet distance from the reproduction to the sample-wise mean of the fitted demos [m].
    frechet_hard_held_out : float
        The same to the held-out user's demonstration (the reference for the "held-out" start;
        reported for both starts) [m].
    soft_data_share : float
        The demonstrations' share of the total weight b in the soft fit.
    hard_length_ratio : float
        Path length of the hard reproduction over that of the mean demo (1 = as long; larger when the map
        winds between the demonstrations).
    """

    kind: str
    how: str
    start: np.ndarray
    end: np.ndarray
    start_offset: float
    hard: Reproduction
    soft: Reproduction
    hard_residual: float
    hard_violation: float
    soft_residual: float
    hard_start_error: float
    frechet_hard_mean: float
    frechet_soft_mean: float
    frechet_hard_held_out: float
    soft_data_share: float
    hard_length_ratio: float

    @property
    def hard_iterations(self) -> int:
        """EM iterations of the hard-constrained fit."""
        return self.hard.iterations

    @property
    def soft_iterations(self) -> int:
        """EM iterations of the soft-constrained (paper-style) fit."""
        return self.soft.iterations


@dataclass
class ScenarioResult:
    """One RAIL scenario, the result of :func:`run_scenario`.

    Attributes
    ----------
    scenario : Scenario
        The scenario.
    demos : list of Demonstration
        The fitted demonstrations; ``mean_demo`` (T, d) their sample-wise mean [m].
    held_out : Demonstration
        The held-out user's demonstration of the slot.
    runs : list of Generalisation
        One per kind of new start.
    free : Reproduction or None
        The unconstrained fit; ``free_length_ratio`` its path length over the mean demo's.
    variant_settings : dict
        The :func:`follow_demos_settings` of the variant (empty without).
    variant_runs : list of tuple
        The hard fits at those settings: (kind, Reproduction, Fréchet to the mean demo, to the held-out
        demo [m], length ratio).
    """

    scenario: Scenario
    demos: list
    held_out: Demonstration
    mean_demo: np.ndarray
    runs: list = field(default_factory=list)
    free: Reproduction | None = None
    free_length_ratio: float = float("nan")
    variant_settings: dict = field(default_factory=dict)
    variant_runs: list = field(default_factory=list)

    def run(self, kind: str) -> Generalisation:
        """The run of ``kind`` (KeyError naming the kinds there are)."""
        for r in self.runs:
            if r.kind == kind:
                return r
        raise KeyError(f"no run of kind {kind!r}; have {[r.kind for r in self.runs]}")


def _user_file(root: str | Path, skill: str, user: int) -> Path:
    return Path(root) / skill / f"{user}.mat"


def load_scenario(scenario: Scenario, root: str | Path = DEFAULT_DATA) -> tuple[list[Demonstration], Demonstration]:
    """The fitted demonstrations of a scenario (one per user) and the held-out user's demonstration.

    Parameters
    ----------
    scenario : Scenario
        The RAIL cell.
    root : str or Path
        The RAIL data folder (holding ``<skill>/<user>.mat``).
    """

    def slot_demo(user: int) -> Demonstration:
        demos = datasets.rail(_user_file(root, scenario.skill, user))
        if len(demos) != N_SLOTS:
            raise ValueError(
                f"{_user_file(root, scenario.skill, user)}: expected {N_SLOTS} demonstrations "
                f"(3 starts x 2 object positions), found {len(demos)}"
            )
        return demos[scenario.slot]

    demos = [slot_demo(u) for u in scenario.users]
    held_out = slot_demo(scenario.held_out_user)
    ends = np.array([d.positions[-1] for d in demos + [held_out]])
    spread = float(np.max(np.linalg.norm(ends - ends.mean(axis=0), axis=1)))
    if spread > MAX_END_SPREAD:
        raise ValueError(
            f"{scenario.label}: the demonstrations end up to {spread:.3f} m apart "
            f"(more than {MAX_END_SPREAD} m): not one object position"
        )
    return demos, held_out


def demonstrated_end(demos: Sequence[Demonstration]) -> np.ndarray:
    """The end-point constraint: the mean of the demonstrations' last samples."""
    return np.mean([d.positions[-1] for d in demos], axis=0)


def shifted_start(demos: Sequence[Demonstration], shift: float = SHIFT) -> np.ndarray:
    """The mean demonstrated start moved ``shift`` [m] horizontally, perpendicular to (and left of) the
    horizontal start-to-end direction.

    Parameters
    ----------
    demos : sequence of Demonstration
        The fitted demonstrations [m].
    shift : float
        The shift [m].
    """
    start = np.mean([d.positions[0] for d in demos], axis=0)
    direction = demonstrated_end(demos) - start
    left = np.array([-direction[1], direction[0], 0.0])
    norm = float(np.linalg.norm(left))
    if norm == 0.0:  # vertical motion: shift along x
        left, norm = np.array([1.0, 0.0, 0.0]), 1.0
    return start + shift * left / norm


def constraints_for(start: np.ndarray, end: np.ndarray, soft: bool) -> list[ViaPoint]:
    """The new initial point on node 0 and the demonstrated end point on the last node (``soft``: the
    paper's heavy data points instead of hard via-points)."""
    return [ViaPoint(start, node=0, soft=soft), ViaPoint(end, node=-1, soft=soft)]


def reproduce(
    demos: Sequence[Demonstration], start: np.ndarray, end: np.ndarray, **settings
) -> tuple[Reproduction, Reproduction]:
    """(hard, soft) reproductions from ``start`` to ``end``: kkt-pinned nodes, and the paper's soft points.

    Parameters
    ----------
    demos : sequence of Demonstration
        The fitted demonstrations [m].
    start, end : (d,) ndarray
        The new start and the end [m].
    **settings
        :func:`elmap_cvx.fit` settings over :data:`PAPER_SETTINGS`.
    """
    opts = {**PAPER_SETTINGS, **settings}
    hard = fit(demos, constraints=constraints_for(start, end, soft=False), solver="kkt", **opts)
    soft = fit(demos, constraints=constraints_for(start, end, soft=True), **opts)
    return hard, soft


def length_ratio(nodes: np.ndarray, mean_demo: np.ndarray) -> float:
    """Path length of ``nodes`` over that of the mean demonstration (above 1: the map winds)."""
    return metrics.path_length(nodes) / metrics.path_length(mean_demo)


def distance_from_segment(nodes: np.ndarray, a: np.ndarray, b: np.ndarray) -> float:
    """Largest distance [m] of the nodes from the straight line through a and b (0: a collapsed map).

    Parameters
    ----------
    nodes : (N, d) ndarray
        The map [m].
    a, b : (d,) ndarray
        Two points of the line [m].
    """
    u = (b - a) / np.linalg.norm(b - a)
    rel = nodes - a
    return float(np.linalg.norm(rel - np.outer(rel @ u, u), axis=1).max())


def follow_demos_settings(
    demos: Sequence[Demonstration],
    lambdas: Sequence[float] = VARIANT_LAMBDAS,
    mu_ratio: float = VARIANT_MU_RATIO,
    max_ratio: float = VARIANT_MAX_RATIO,
    **settings,
) -> dict:
    """The smallest lambda of ``lambdas`` (mu = mu_ratio lambda) whose unconstrained map is at most
    ``max_ratio`` times as long as the mean demonstration (the last one if none is).

    Parameters
    ----------
    demos : sequence of Demonstration
        The fitted demonstrations.
    lambdas : sequence of float
        The grid of stretching stiffnesses lambda, tried in order.
    mu_ratio : float
        mu / lambda.
    max_ratio : float
        Largest accepted path length over the mean demonstration's.
    **settings
        Other :func:`elmap_cvx.fit` settings.

    Returns
    -------
    dict
        The chosen settings (``lam``, ``mu``, ...) and their map's ``"length_ratio"``.
    """
    opts = {**PAPER_SETTINGS, **settings}
    mean_demo = np.mean([d.positions for d in demos], axis=0)
    chosen = {}
    for lam in lambdas:
        rep = fit(demos, **{**opts, "lam": float(lam), "mu": float(mu_ratio * lam)})
        chosen = {
            **opts,
            "lam": float(lam),
            "mu": float(mu_ratio * lam),
            "length_ratio": length_ratio(rep.nodes, mean_demo),
        }
        if chosen["length_ratio"] <= max_ratio:
            break
    return chosen


def _data_share(rep: Reproduction, n_soft: int) -> float:
    w = rep.weights
    return float(w[: len(w) - n_soft].sum() / w.sum())


def run_scenario(
    scenario: Scenario,
    root: str | Path = DEFAULT_DATA,
    shift: float = SHIFT,
    kinds: Sequence[str] = START_KINDS,
    variant: bool = False,
    **settings,
) -> ScenarioResult:
    """Fit the scenario from each kind of new start (see the module docstring); returns the numbers.

    Parameters
    ----------
    scenario : Scenario
        The RAIL cell.
    root : str or Path
        The RAIL data folder.
    shift : float
        The shift of the ``"shifted"`` start [m].
    kinds : sequence of str
        Kinds of new start: ``"shifted"``, ``"held-out"``.
    variant : bool
        Also the hard fits at :func:`follow_demos_settings` (in ``variant_runs``).
    **settings
        :func:`elmap_cvx.fit` settings over :data:`PAPER_SETTINGS`.
    """
    demos, held_out = load_scenario(scenario, root)
    mean_demo = np.mean([d.positions for d in demos], axis=0)
    mean_start = mean_demo[0]
    end = demonstrated_end(demos)
    result = ScenarioResult(scenario, demos, held_out, mean_demo)
    result.free = fit(demos, **{**PAPER_SETTINGS, **settings})
    result.free_length_ratio = length_ratio(result.free.nodes, mean_demo)
    starts = {}
    for kind in kinds:
        if kind == "shifted":
            start = shifted_start(demos, shift)
            how = f"mean start of the {len(demos)} demos + {100 * shift:.0f} cm horizontally, left of the motion"
        elif kind == "held-out":
            start = held_out.positions[0].copy()
            how = f"start of held-out user {scenario.held_out_user}'s demo of the same slot"
        else:
            raise ValueError(f"kind must be one of {START_KINDS}, got {kind!r}")
        starts[kind] = start
        hard, soft = reproduce(demos, start, end, **settings)
        result.runs.append(
            Generalisation(
                kind=kind,
                how=how,
                start=start,
                end=end,
                start_offset=float(np.linalg.norm(start - mean_start)),
                hard=hard,
                soft=soft,
                hard_residual=hard.max_constraint_error,
                hard_violation=hard.max_constraint_violation,
                soft_residual=soft.max_constraint_error,
                hard_start_error=float(np.linalg.norm(hard.nodes[0] - start)),
                frechet_hard_mean=metrics.frechet(mean_demo, hard.nodes),
                frechet_soft_mean=metrics.frechet(mean_demo, soft.nodes),
                frechet_hard_held_out=metrics.frechet(held_out.positions, hard.nodes),
                soft_data_share=_data_share(soft, 2),
                hard_length_ratio=metrics.path_length(hard.nodes) / metrics.path_length(mean_demo),
            )
        )
    if variant:
        chosen = follow_demos_settings(demos, **settings)
        result.variant_settings = chosen
        opts = {k: v for k, v in chosen.items() if k != "length_ratio"}
        for kind, start in starts.items():
            hard = fit(demos, constraints=constraints_for(start, end, soft=False), solver="kkt", **opts)
            result.variant_runs.append(
                (
                    kind,
                    hard,
                    metrics.frechet(mean_demo, hard.nodes),
                    metrics.frechet(held_out.positions, hard.nodes),
                    length_ratio(hard.nodes, mean_demo),
                )
            )
    return result


#: The E-steps compared by :func:`compare_assignments` (the paper's first).
ASSIGNMENTS = ("nearest", "monotone", "monotone-onto", "monotone-shared")


@dataclass
class AssignmentRun:
    """One set of demonstrations fitted with one E-step (``assignment``) at the same settings.

    Attributes
    ----------
    assignment : str
        The E-step.
    free : Reproduction
        The fit without constraints.
    held_out : Reproduction or None
        Hard (kkt) start on the held-out demonstration's start and the demonstrated end (None without a
        held-out demonstration).
    free_ratio, held_out_ratio : float
        Path lengths over the mean demonstration's (the sample-wise mean after resampling to a common length).
    free_ratio_to_demos : float
        The free map's path length over the mean of the demonstrations' own path lengths.
    frechet_demos : tuple of float
        Fréchet distances from the free map to each fitted demonstration [data units]; ``frechet_mean``
        to the mean demo, ``frechet_held_out`` from the held-out map to the held-out demonstration.
    seconds : float
        Wall time of the free fit [s].
    energy_monotone : bool
        The free fit's energy never rose (relative 1e-12).
    """

    assignment: str
    free: Reproduction
    held_out: Reproduction | None
    free_ratio: float
    free_ratio_to_demos: float
    held_out_ratio: float
    frechet_demos: tuple
    frechet_mean: float
    frechet_held_out: float
    seconds: float
    energy_monotone: bool


def assignment_runs(
    demos: Sequence[Demonstration],
    assignments: Sequence[str] = ASSIGNMENTS,
    held_out: Demonstration | None = None,
    **settings,
) -> list[AssignmentRun]:
    """One :class:`AssignmentRun` per E-step of ``assignments`` for ``demos``, all at
    ``{**PAPER_SETTINGS, **settings}``; with ``held_out``, also the hard fit from its start.

    Parameters
    ----------
    demos : sequence of Demonstration
        The fitted demonstrations.
    assignments : sequence of str
        The E-steps (``map.assignment`` kinds).
    held_out : Demonstration, optional
        A held-out demonstration.
    **settings
        :func:`elmap_cvx.fit` settings.
    """
    mean_demo = np.mean([d.positions for d in common_length(list(demos))], axis=0)
    mean_length = float(np.mean([metrics.path_length(d.positions) for d in demos]))
    end = demonstrated_end(demos)
    opts = {**PAPER_SETTINGS, **settings}
    runs = []
    for kind in assignments:
        t0 = time.perf_counter()
        free = fit(demos, assignment=kind, **opts)
        seconds = time.perf_counter() - t0
        held = None
        if held_out is not None:
            pins = constraints_for(held_out.positions[0], end, soft=False)
            held = fit(demos, constraints=pins, solver="kkt", assignment=kind, **opts)
        e = free.energies
        runs.append(
            AssignmentRun(
                assignment=kind,
                free=free,
                held_out=held,
                free_ratio=length_ratio(free.nodes, mean_demo),
                free_ratio_to_demos=metrics.path_length(free.nodes) / mean_length,
                held_out_ratio=float("nan") if held is None else length_ratio(held.nodes, mean_demo),
                frechet_demos=tuple(metrics.frechet(d.positions, free.nodes) for d in demos),
                frechet_mean=metrics.frechet(mean_demo, free.nodes),
                frechet_held_out=(
                    float("nan")
                    if held is None or held_out is None
                    else metrics.frechet(held_out.positions, held.nodes)
                ),
                seconds=seconds,
                energy_monotone=bool(np.all(np.diff(e) <= 1e-12 * np.max(np.abs(e)))),
            )
        )
    return runs


def compare_assignments(
    scenario: Scenario,
    root: str | Path = DEFAULT_DATA,
    assignments: Sequence[str] = ASSIGNMENTS,
    **settings,
) -> tuple[ScenarioResult, list[AssignmentRun]]:
    """The scenario's demonstrations (a :class:`ScenarioResult` without runs) and
    :func:`assignment_runs` on them, with the held-out user's demonstration.

    Parameters
    ----------
    scenario : Scenario
        The RAIL cell.
    root : str or Path
        The RAIL data folder.
    assignments : sequence of str
        The E-steps.
    **settings
        :func:`elmap_cvx.fit` settings.
    """
    demos, held_out = load_scenario(scenario, root)
    mean_demo = np.mean([d.positions for d in demos], axis=0)
    base = ScenarioResult(scenario, demos, held_out, mean_demo)
    return base, assignment_runs(demos, assignments, held_out, **settings)
