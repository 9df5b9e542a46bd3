"""The verdict on a plan: every check run on the data in front of it, and the failures in
one line."""


from __future__ import annotations

from ..plans.plan import Plan, Verification
from ..plans.plan_file import content_digest, file_digest
from ..plans.verification import (
    ORDERS,
    CubeRecord,
    Digests,
    TaskReport,
    VerificationReport,
    WorstLimit,
)
from ..program.goals import task_goals
from ..program.task_file import Task
from ..robot.arm import Arm
from ..world.replay import replay
from ..world.scene import Scene
from .clearance_check import check_clearance
from .gripper_check import EXECUTOR_PERIOD, check_gripper
from .limits_check import check_limits
from .task_done import check_goals


def digests(plan: Plan, task: Task | None) -> Digests:
    """What this verdict was reached on: the plan's content, and its task and scene files."""
    if task is None:
        return Digests(content_digest(plan))
    return Digests(content_digest(plan), file_digest(task.path), file_digest(task.scene_path))


def verify_plan(plan: Plan, arm: Arm, scene: Scene, margin: float = 0.0,
                continuous: bool = True, robot_meshes: dict | None = None,
                task: Task | None = None, period: float = EXECUTOR_PERIOD) -> Verification:
    """The verdict on `plan` for this arm (its limits) in this scene (the task's start), and,
    given its `task`, whether it does that task; `robot_meshes` replaces the built-in
    collision boxes (`tenaci_opt.robot.meshes`); the gripper's holds are judged for an
    executor streaming at `period`."""
    limits = check_limits(plan, arm.limits)
    replayed = replay(plan, arm, scene)
    gripper, sweep = check_gripper(plan, replayed, period)
    clearance = check_clearance(plan, arm, scene, margin=margin, continuous=continuous,
                                robot_meshes=robot_meshes, replayed=replayed, sweep=sweep)
    outcomes = check_goals(replayed, task_goals(task)) if task is not None else None
    worst_name = max(ORDERS, key=lambda n: limits.order(n).ratio)
    failures = [f"{n} {limits.order(n).ratio:.2f}x its limit" for n in ORDERS
                if not limits.order(n).passed]
    if not limits.position.passed:
        failures.append(f"a joint {limits.position.excess_rad:.3f} rad past its limit")
    if not limits.jumps.passed:
        failures.append(f"{limits.jumps.count} joint jumps "
                        f"(up to {limits.jumps.max_rad:.2f} rad)")
    with_itself = clearance.self_collision.contacts
    if clearance.n_collisions > len(with_itself):
        first = next((c for c in clearance.collisions if c.kind != "self"), None)
        failures.append(f"{clearance.n_collisions - len(with_itself)} contacts" + (
            "" if first is None else f" (first: {first.body} with {first.object}, "
            f"stage {first.stage}, {first.kind})"))
    if with_itself:
        deepest = min(with_itself, key=lambda c: c.distance_m or 0.0)
        failures.append(f"{len(with_itself)} self-contacts (deepest: {deepest.body} "
                        f"{-(deepest.distance_m or 0.0) * 1000:.1f} mm into {deepest.object}, "
                        f"stage {deepest.stage})")
    failures += [f"gripper {problem}" for problem in gripper.problems]
    for fault in replayed.faults:
        failures.append(f"{fault.text()} (stage {fault.stage})")
    for outcome in outcomes or ():
        if outcome.problems:
            failures.append(f"{outcome.name} ({outcome.field}) is not done: "
                            f"{'; '.join(outcome.problems)}")
    passed = not failures
    report = VerificationReport(
        limits=limits,
        worst_limit=WorstLimit(worst_name, limits.order(worst_name).ratio),
        clearance=clearance,
        gripper=gripper,
        min_clearance_m=clearance.min_clearance.clearance_m,
        min_clearance_in_transit_m=clearance.min_clearance_in_transit.clearance_m,
        task=None if outcomes is None else TaskReport(
            passed=all(not o.problems for o in outcomes),
            cubes=tuple(CubeRecord.from_dict(o.to_dict()) for o in outcomes)),
        digests=digests(plan, task),
    )
    summary = "every check passed" if passed else "; ".join(failures)
    return Verification(passed=passed, summary=summary, report=report)
