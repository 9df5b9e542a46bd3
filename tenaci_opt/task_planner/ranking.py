"""The ranking of the searched transfers' clear candidates: one chain, the fastest by ruckig's
rest-to-rest times from stop to stop (`estimate`), with the reference's own stop kept within
the estimate's error."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..robot.arm import HOME_POSE, Arm
from .candidates import Candidate
from .checks import Checked
from .estimate import rest_to_rest
from .transfer import Transfer

REFERENCE_PREFERENCE = 0.15  # of a step's estimate, its error at the 90th percentile


@dataclass(frozen=True)
class Step:
    """A transfer with its clear candidates, and a note on the reference's stop for it."""

    transfer: Transfer
    checked: Checked
    reference_note: str


def ranked(arm: Arm, steps: list[Step], start: np.ndarray | None = None
           ) -> tuple[list[Candidate], float]:
    """The chain of candidates (one per step) with the least stop-to-stop time: a dynamic
    programme over the steps, rest to rest from each stop to the next. The reference's stop
    is kept unless the steps to it and on from it are faster by more than
    `REFERENCE_PREFERENCE` of their time another way (the estimate's error against the
    optimiser's motions). The chain starts at `start` (4,), by default the home pose."""
    start = arm.ik_one(np.array(HOME_POSE)) if start is None else start
    costs = [0.0]
    ends = [start]
    back: list[list[int]] = []
    for step in steps:
        options = step.checked.clear
        new_costs, new_back = [], []
        for candidate in options:
            legs = [rest_to_rest(arm.limits, q, candidate.q_pick) + candidate.seconds
                    for q in ends]
            totals = [cost + leg for cost, leg in zip(costs, legs, strict=True)]
            j = int(np.argmin(totals))
            bonus = REFERENCE_PREFERENCE * legs[j] if candidate.reference else 0.0
            new_costs.append(totals[j] - bonus)
            new_back.append(j)
        costs, ends = new_costs, [c.q_place for c in options]
        back.append(new_back)
    chosen: list[Candidate] = []
    k = int(np.argmin(costs)) if steps else 0
    for step, pointers in zip(reversed(steps), reversed(back), strict=True):
        chosen.append(step.checked.clear[k])
        k = pointers[k]
    chosen.reverse()
    return chosen, _chain_time(arm, chosen, start)


def _chain_time(arm: Arm, chosen: list[Candidate], start: np.ndarray) -> float:
    ends = [start] + [c.q_place for c in chosen]
    return sum(rest_to_rest(arm.limits, q, c.q_pick) + c.seconds
               for q, c in zip(ends, chosen, strict=False))
