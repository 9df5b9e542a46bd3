"""A plan in words, as `tenaci-opt plan` and `tenaci-opt verify` print it: its times, what the
task planner and the optimiser chose, and its verdict."""

from __future__ import annotations

from ..plans.plan import Plan
from ..plans.verification import Closest


def _clearance_text(closest: Closest) -> str:
    if closest.clearance_m is None:
        return "n/a"
    where = (f" ({closest.body} to {closest.object}, stage {closest.stage})"
             if closest.body else " or more")
    return f"{closest.clearance_m * 1000:.1f} mm{where}"


def plan_summary(plan: Plan, label: str) -> str:
    """What `tenaci-opt plan` and `verify` print of a plan: its times, its verdict and what
    its planner says of it."""
    v = plan.verification
    report = v.report
    lines = [f"{label}: planner {plan.planner}, {len(plan.stages)} stages, "
             f"motion time {plan.duration:.2f} s"]
    actions = [s.gripper_action for s in plan.stages if s.gripper_action is not None]
    if actions:
        lines.append(f"whole task: {plan.whole_time:.2f} s (the arm's motions "
                     f"{plan.duration:.2f} s, holds for {len(actions)} gripper actions "
                     f"{plan.gripper_time:.2f} s, of which the gripper moves "
                     f"{sum(a.gripper_s for a in actions):.2f} s)")
    if report is not None:
        worst, clearance = report.worst_limit, report.clearance
        lines.append(f"worst limit ratio: {worst.ratio:.2f} ({worst.name})")
        lines.append(f"minimum clearance: {_clearance_text(clearance.min_clearance)}")
        lines.append(f"in transit (margin {clearance.margin_m * 1000:.1f} mm): "
                     f"{_clearance_text(clearance.min_clearance_in_transit)}")
    searched = plan.settings.get("task_planner")
    if searched:
        rows = searched["transfers"]
        kept = sum(row["reference"].startswith("taken") for row in rows)
        free = sum(row["action"] == "rotate at a free site" for row in rows)
        lines.append(f"task planner: {len(rows)} transfers (cubes in the order "
                     f"{', '.join(searched['order'])}) in {searched['planning_s']:.2f} s; "
                     f"{free} rotated at a free site; the reference's stops kept for {kept}")
    if "optimiser" in plan.settings:
        from .optimised.report import OptimiserReport  # only for its plans: it loads CasADi

        optimiser = OptimiserReport.of(plan)
        assert optimiser is not None
        motions = optimiser.motions
        done = sum(m.status == "optimised" for m in motions)
        lines.append(f"optimised motions: {done} of {len(motions)}; fallbacks to "
                     f"baseline-scaled: {optimiser.fallbacks}")
        for m in motions:
            if m.status == "fallback":
                lines.append(f"  fallback {m.start} -> {m.end}: {m.reason}")
        for turned in optimiser.stops_turned:
            lines.append(f"  stop {turned['stop']!r} turned by {turned['pitch_change_rad']:+.2f} "
                         f"rad about its TCP (the task's pose touched "
                         f"{turned['reference_contact']})")
    lines.append(f"verdict: {'PASSED' if v.passed else 'FAILED'} ({v.summary})")
    return "\n".join(lines)
