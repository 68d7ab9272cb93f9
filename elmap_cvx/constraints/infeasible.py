"""The error of hard constraints that cannot all hold, and its message naming the constraints in conflict."""

from __future__ import annotations


class InfeasibleConstraints(ValueError):
    """The hard constraints cannot all hold; the message names the constraints in conflict."""


def _conflict(message: str, *objects: object) -> InfeasibleConstraints:
    return InfeasibleConstraints(f"{message}: " + " and ".join(repr(o) for o in objects))
