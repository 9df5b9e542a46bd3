"""Plan files: JSON with a schema version, written atomically, checked when read.

The format is documented in docs/plan-format.md.
"""

from __future__ import annotations

import json
from pathlib import Path

from ..core.atomic_io import write_text_atomic
from ..core.errors import InvalidInputError, PlanFileError
from ..robot.limits import JointLimits
from .plan import GripperAction, Plan, Stage
from .verification import Verification, VerificationReport
from .waypoint import Waypoint

PLAN_SCHEMA = 1
_TOP_KEYS = {"schema", "planner", "limits", "waypoints", "stages", "verification", "settings"}


def content_digest(plan: Plan) -> str:
    """A digest of what the servos would be given: the limits, waypoints and stages (as the
    plan file holds them), not its verdict or settings."""
    import hashlib

    data = plan_to_dict(plan)
    content = {key: data[key] for key in ("planner", "limits", "waypoints", "stages")}
    return hashlib.sha256(json.dumps(content, sort_keys=True).encode()).hexdigest()


def file_digest(path: str | Path) -> str:
    import hashlib

    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


def plan_to_dict(plan: Plan) -> dict:
    return {
        "schema": PLAN_SCHEMA,
        "planner": plan.planner,
        "limits": plan.limits.to_dict(),
        "waypoints": [w.to_dict() for w in plan.waypoints],
        "stages": [
            {
                "name": s.name,
                "interpolation": s.interpolation,
                "waypoint": s.waypoint,
                "t": s.t.tolist(),
                "q": s.q.tolist(),
                "gripper": s.gripper,
                **({"gripper_action": s.gripper_action.to_dict()}
                   if s.gripper_action is not None else {}),
            }
            for s in plan.stages
        ],
        "verification": {
            "passed": plan.verification.passed,
            "summary": plan.verification.summary,
            **(plan.verification.report.to_dict() if plan.verification.report else {}),
        },
        "settings": dict(plan.settings),
    }


def save_plan(plan: Plan, path: str | Path) -> Path:
    """Write `plan` to `path` as JSON, atomically."""
    text = json.dumps(plan_to_dict(plan), indent=1, allow_nan=False)
    return write_text_atomic(path, text + "\n")


def _require(data: dict, key: str, kind: type | tuple, path: Path, where: str = ""):
    if key not in data:
        raise PlanFileError(path, f"{where}{key}", "missing")
    value = data[key]
    if not isinstance(value, kind):
        raise PlanFileError(path, f"{where}{key}", f"has the wrong type ({type(value).__name__})")
    return value


def _waypoint_index(value, count: int, path: Path, stage: int) -> int:
    if isinstance(value, bool) or not isinstance(value, int) or not -1 <= value < count:
        raise PlanFileError(path, f"stages[{stage}].waypoint",
                            f"{value!r}: must be the index of a waypoint (0..{count - 1}) or -1")
    return value


def plan_from_dict(data: dict, path: Path) -> Plan:
    if not isinstance(data, dict) or "schema" not in data:
        raise PlanFileError(path, None, "not a tenaci-opt plan (no 'schema' field)")
    schema = data["schema"]
    if schema != PLAN_SCHEMA:
        raise PlanFileError(
            path,
            "schema",
            f"version {schema!r} is not supported; this tenaci-opt reads {PLAN_SCHEMA}",
        )
    unknown = sorted(set(data) - _TOP_KEYS)
    if unknown:
        raise PlanFileError(path, unknown[0], f"unknown key; allowed: {sorted(_TOP_KEYS)}")
    try:
        limits_data = _require(data, "limits", dict, path)
        limits = JointLimits(
            **{k: limits_data[k] for k in ("lower", "upper", "velocity", "acceleration", "jerk")}
        )
    except (KeyError, TypeError, InvalidInputError) as exc:
        raise PlanFileError(path, "limits", f"invalid: {exc}") from None
    waypoints = []
    for i, item in enumerate(_require(data, "waypoints", list, path)):
        try:
            waypoints.append(Waypoint(**item))
        except (TypeError, InvalidInputError) as exc:
            raise PlanFileError(path, f"waypoints[{i}]", f"invalid: {exc}") from None
    stages = []
    for i, item in enumerate(_require(data, "stages", list, path)):
        if not isinstance(item, dict):
            raise PlanFileError(path, f"stages[{i}]", "must be an object")
        action = None
        if item.get("gripper_action") is not None:
            try:
                action = GripperAction.from_dict(item["gripper_action"])
            except (TypeError, InvalidInputError) as exc:
                raise PlanFileError(path, f"stages[{i}].gripper_action",
                                    f"invalid: {exc}") from None
        try:
            stages.append(
                Stage(
                    t=item["t"],
                    q=item["q"],
                    gripper=item["gripper"],
                    interpolation=item.get("interpolation", "task"),
                    name=item.get("name", ""),
                    waypoint=_waypoint_index(item.get("waypoint", -1), len(waypoints), path,
                                             i),
                    gripper_action=action,
                )
            )
        except (KeyError, TypeError, ValueError, InvalidInputError) as exc:
            raise PlanFileError(path, f"stages[{i}]", f"invalid: {exc}") from None
    verification = dict(_require(data, "verification", dict, path))
    passed = verification.pop("passed", None)
    if not isinstance(passed, bool):
        raise PlanFileError(path, "verification.passed", "must be true or false")
    summary = verification.pop("summary", "")
    report = None
    if verification:  # a plan never verified has the verdict alone
        try:
            report = VerificationReport.from_dict(verification)
        except (KeyError, TypeError, ValueError) as exc:
            raise PlanFileError(path, "verification", f"not a verification report: {exc}"
                                ) from None
    return Plan(
        planner=_require(data, "planner", str, path),
        limits=limits,
        waypoints=tuple(waypoints),
        stages=tuple(stages),
        verification=Verification(passed=passed, summary=str(summary), report=report),
        settings=dict(data.get("settings", {})),
    )


def load_plan(path: str | Path) -> Plan:
    """Read a plan file; a foreign, damaged or other-version file raises PlanFileError."""
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except OSError as exc:
        raise PlanFileError(path, None, f"cannot read the file ({exc.strerror})") from None
    try:
        data = json.loads(text)
    except json.JSONDecodeError as exc:
        raise PlanFileError(path, None, f"not valid JSON (damaged?): {exc}") from None
    return plan_from_dict(data, path)
