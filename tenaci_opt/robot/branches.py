"""Choosing one IK branch per pose, and explaining why a pose has none."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..core.errors import UnreachableError
from ..core.validation import finite_array
from .ik import BRANCH_NAMES, IKSolution
from .limits import JointLimits


@dataclass(frozen=True)
class BranchChoice:
    """One configuration per pose.

    q: (..., 4) the chosen servo angles (NaN where no branch is valid).
    branch: (...,) index into BRANCH_NAMES, -1 where none is valid.
    valid: (...,) a branch was found.
    """

    q: np.ndarray
    branch: np.ndarray
    valid: np.ndarray


def _pick(solution: IKSolution, branch: np.ndarray, q: np.ndarray) -> BranchChoice:
    valid = solution.any_valid
    chosen = np.take_along_axis(q, branch[..., None, None], axis=-2)[..., 0, :]
    chosen = np.where(valid[..., None], chosen, np.nan)
    return BranchChoice(q=chosen, branch=np.where(valid, branch, -1), valid=valid)


def first_valid(solution: IKSolution) -> BranchChoice:
    """The first branch inside the joint limits, in the reference order."""
    return _pick(solution, np.argmax(solution.within_limits, axis=-1), solution.q)


def nearest_valid(solution: IKSolution, q_seed, limits: JointLimits) -> BranchChoice:
    """The valid branch closest (Euclidean, in joint space) to q_seed (..., 4) or (4,).

    Joint 1 can turn a little past +-pi, so a branch's q1 is also tried one turn up or down
    when that stays inside the limits: a path that crosses behind the base stays continuous.
    """
    seed = finite_array(q_seed, "q_seed", last_dim=4)
    q = solution.q.copy()
    q1 = q[..., 0]
    seed_q1 = np.broadcast_to(seed[..., None, 0], q1.shape)
    for turn in (2 * math.pi, -2 * math.pi):
        shifted = q1 + turn
        better = (
            (shifted >= limits.lower[0])
            & (shifted <= limits.upper[0])
            & (np.abs(shifted - seed_q1) < np.abs(q1 - seed_q1))
        )
        q1[better] = shifted[better]
    distance = np.linalg.norm(q - seed[..., None, :], axis=-1)
    distance = np.where(solution.within_limits, distance, np.inf)
    return _pick(solution, np.argmin(distance, axis=-1), q)


def explain_unreachable(solution: IKSolution, limits: JointLimits) -> tuple[str, str]:
    """(reason, detail) for one pose with no valid branch: out of reach, or joint limit."""
    if not solution.reachable.any():
        return "out of reach", "no branch of the arm reaches the wrist point"
    violations = []
    for b, name in enumerate(BRANCH_NAMES):
        if not solution.reachable[b]:
            continue
        parts = []
        for j, value in enumerate(solution.q[b]):
            if value < limits.lower[j]:
                parts.append(f"q{j + 1}={value:.3f} below {limits.lower[j]:.3f}")
            elif value > limits.upper[j]:
                parts.append(f"q{j + 1}={value:.3f} above {limits.upper[j]:.3f}")
        violations.append(f"{name}: {', '.join(parts)}")
    return "joint limit", "; ".join(violations)


def solve_one(
    solution: IKSolution,
    pose,
    limits: JointLimits,
    q_seed=None,
    name: str | None = None,
) -> np.ndarray:
    """The chosen configuration (4,) for a single pose, or UnreachableError with the reason."""
    choice = first_valid(solution) if q_seed is None else nearest_valid(solution, q_seed, limits)
    if not bool(choice.valid):
        reason, detail = explain_unreachable(solution, limits)
        raise UnreachableError(pose, reason, detail, name=name)
    return choice.q
