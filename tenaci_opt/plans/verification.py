"""A plan's verification: the verdict and the reports behind it, frozen values written into
the plan file by `to_dict` and read back by `from_dict`. The checks that make them are in
`verify`. The field names are the plan file's keys (docs/plan-format.md)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

from .report import Report

ORDERS = ("velocity", "acceleration", "jerk")


@dataclass(frozen=True)
class OrderCheck(Report):
    """One derivative against its limit: the worst ratio (<= 1 passes) and where it is."""

    ratio: float
    ratio_setpoints: float
    ratio_dense: float
    stage: int | None
    time: float | None
    joint: int | None
    passed: bool


@dataclass(frozen=True)
class PositionCheck(Report):
    excess_rad: float
    stage: int | None
    time: float | None
    joint: int | None
    passed: bool


@dataclass(frozen=True)
class JumpCheck(Report):
    """Steps between set-points that no servo could follow, and gaps between stages."""

    max_rad: float
    count: int
    threshold_rad: float
    stage_gap_rad: float
    stage: int | None
    time: float | None
    passed: bool


@dataclass(frozen=True)
class LimitsReport(Report):
    velocity: OrderCheck
    acceleration: OrderCheck
    jerk: OrderCheck
    position: PositionCheck
    jumps: JumpCheck

    def order(self, name: str) -> OrderCheck:
        return {"velocity": self.velocity, "acceleration": self.acceleration,
                "jerk": self.jerk}[name]

    @property
    def passed(self) -> bool:
        return all(self.order(name).passed for name in ORDERS) and self.position.passed \
            and self.jumps.passed


@dataclass(frozen=True)
class WorstLimit(Report):
    name: str
    ratio: float


@dataclass(frozen=True)
class Closest(Report):
    """The closest approach of the arm (or what it carries) to anything, and where."""

    clearance_m: float | None
    stage: int | None
    time: float | None
    body: str | None
    object: str | None


@dataclass(frozen=True)
class Contact(Report):
    """A pair in contact in one stage: found at set-points ("discrete"), between them
    ("continuous") or between the arm's own bodies ("self")."""

    OMITTED_WHEN_NONE: ClassVar[frozenset[str]] = frozenset({"distance_m"})

    kind: str
    stage: int
    time: float
    body: str
    object: str
    samples: int
    distance_m: float | None = None


@dataclass(frozen=True)
class ClosestSelf(Report):
    distance_m: float | None
    stage: int | None
    time: float | None
    bodies: tuple[str, ...] | None


@dataclass(frozen=True)
class SelfCollisionReport(Report):
    geometry: str
    tolerance_m: float
    closest: ClosestSelf
    contacts: tuple[Contact, ...]


@dataclass(frozen=True)
class EventRecord(Report):
    """A gripper event of the world's replay: what closed on or let go of what."""

    stage: int
    event: str  # "grasp", "release", "close on nothing"
    object: str


@dataclass(frozen=True)
class ReleaseFaultRecord(Report):
    """A release that does not put the object down, and why, in words."""

    stage: int
    object: str
    other: str
    kind: str  # "drop", "inside", "tilt", "overlap"
    value: float
    text: str


@dataclass(frozen=True)
class ClearanceReport(Report):
    passed: bool
    robot_geometry: str
    margin_m: float
    min_clearance: Closest
    min_clearance_in_transit: Closest
    self_collision: SelfCollisionReport
    n_collisions: int
    collisions: tuple[Contact, ...]  # the first MAX_LISTED
    events: tuple[EventRecord, ...]
    release_faults: tuple[ReleaseFaultRecord, ...]


@dataclass(frozen=True)
class GripperActionCheck(Report):
    """One gripper command: timed by the plan or not, its hold against the model's time."""

    OMITTED_WHEN_NONE: ClassVar[frozenset[str]] = frozenset(
        {"kind", "hold_s", "modelled_s", "problems"})

    stage: int
    timed: bool
    kind: str | None = None
    hold_s: float | None = None
    modelled_s: float | None = None
    problems: tuple[str, ...] | None = None


@dataclass(frozen=True)
class GripperReport(Report):
    passed: bool
    actions: tuple[GripperActionCheck, ...]
    problems: tuple[str, ...]
    period_s: float


@dataclass(frozen=True)
class CubeRecord(Report):
    """Where one cube ends up, and what is wrong with that (empty: as the task asks)."""

    cube: str
    field: str
    position: tuple[float, ...]
    red_face: str
    on: str
    done: bool
    problems: tuple[str, ...]


@dataclass(frozen=True)
class TaskReport(Report):
    passed: bool
    cubes: tuple[CubeRecord, ...]


@dataclass(frozen=True)
class Digests(Report):
    """What a verdict was reached on: the plan's content, and its task and scene files."""

    OMITTED_WHEN_NONE: ClassVar[frozenset[str]] = frozenset({"task", "scene"})

    plan: str
    task: str | None = None
    scene: str | None = None


@dataclass(frozen=True)
class VerificationReport(Report):
    """Everything the verification found, as the plan file's `verification` holds it."""

    limits: LimitsReport
    worst_limit: WorstLimit
    clearance: ClearanceReport
    gripper: GripperReport
    min_clearance_m: float | None
    min_clearance_in_transit_m: float | None
    task: TaskReport | None
    digests: Digests



@dataclass(frozen=True)
class Verification:
    """The verdict on a plan, and the report it rests on (None: not verified)."""

    passed: bool
    summary: str = ""
    report: VerificationReport | None = None

    @classmethod
    def unverified(cls) -> Verification:
        return cls(passed=False, summary="not verified")
