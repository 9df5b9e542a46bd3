"""What the executor checks of a plan before it opens the port: the plan it is given, judged
again here (the verdict written in the file is not trusted), and that it was made for this
arm's limits and calibration."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ...core.errors import TenaciError
from ...plans.plan import Plan
from ...robot.arm import Arm
from .errors import PlanRefused

_OVERRIDE_VERIFICATION = "--allow-unverified"
_OVERRIDE_ROBOT = "--allow-other-robot"
_WHAT = {"plan": "the plan's limits, waypoints or stages", "task": "the task file",
         "scene": "the scene file"}


def _reverified(plan: Plan, arm: Arm, source: str, period: float):
    """The plan verified again, here, against its task and this arm; and what differs from
    what its own verification was reached on."""
    from ...pipeline import task_of_plan
    from ...verify import digests, verify_plan

    try:
        task, scene = task_of_plan(plan, Path(source))
    except TenaciError as exc:
        raise PlanRefused(f"{source} cannot be verified again: {exc}; it will not run (pass "
                          f"{_OVERRIDE_VERIFICATION} to run it anyway)") from None
    now = digests(plan, task)
    report = plan.verification.report
    then = report.digests.to_dict() if report is not None else {}
    changed = [_WHAT[key] for key, value in now.to_dict().items() if then.get(key) != value]
    verdict = verify_plan(plan, arm, scene, margin=plan.settings.get("margin_m", 0.0),
                          task=task, period=period)
    return verdict, changed


def check_plan(plan: Plan, arm: Arm, allow_unverified: bool = False,
               allow_other_robot: bool = False, source: str = "the plan",
               period: float = 0.01):
    """Refuse a plan made for another robot, or one that fails verification here, its
    gripper's holds judged for a stream at `period`."""
    if not allow_other_robot:
        _check_robot(plan, arm, source)
    if allow_unverified:
        return
    if plan.verification.report is None:
        raise PlanRefused(f"{source} has no verification; run `tenaci-opt verify --write` "
                          f"on it (or pass {_OVERRIDE_VERIFICATION} to run it anyway)")
    verdict, changed = _reverified(plan, arm, source, period)
    if not verdict.passed:
        raise PlanRefused(f"{source} fails its verification, checked again here "
                          f"({verdict.summary}); it will not run (pass "
                          f"{_OVERRIDE_VERIFICATION} to run it anyway)")
    if changed:
        raise PlanRefused(f"{source}: {', '.join(changed)} changed since it was verified; "
                          f"run `tenaci-opt verify --write` on it (or pass "
                          f"{_OVERRIDE_VERIFICATION} to run it anyway)")


def _check_robot(plan: Plan, arm: Arm, source: str):
    mismatched = [name for name in ("lower", "upper", "velocity", "acceleration", "jerk")
                  if not np.allclose(getattr(plan.limits, name), getattr(arm.limits, name),
                                     rtol=0, atol=1e-9)]
    if mismatched:
        name = mismatched[0]
        raise PlanRefused(
            f"{source} was made for other limits than this robot's: {name} "
            f"{list(getattr(plan.limits, name))} in the plan, {list(getattr(arm.limits, name))} "
            f"in the robot file; re-plan with --robot (or pass {_OVERRIDE_ROBOT})")
    offsets = plan.settings.get("servo_offsets")
    if offsets is None:
        raise PlanRefused(f"{source} does not record the servo calibration it was made for; "
                          f"re-plan it (or pass {_OVERRIDE_ROBOT})")
    if not np.allclose(offsets, arm.servos.offsets, rtol=0, atol=1e-9):
        raise PlanRefused(f"{source} was made for another calibration: servo offsets "
                          f"{list(offsets)} in the plan, {list(arm.servos.offsets)} in the "
                          f"robot file; re-plan with --robot (or pass {_OVERRIDE_ROBOT})")
