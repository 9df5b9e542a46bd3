"""One exception root for everything tenaci-opt raises on bad input or impossible requests.

Messages name what is wrong (the file, the field, the value) and what is allowed, so a user
never has to read a traceback from deep inside numpy or CasADi.
"""

from __future__ import annotations


class TenaciError(Exception):
    """Root of every error tenaci-opt raises deliberately."""


class InvalidInputError(TenaciError, ValueError):
    """An argument has the wrong shape, type or value (non-finite numbers, wrong length...)."""


class ConfigFileError(TenaciError):
    """A user-supplied file (robot, scene, task) is missing, unparsable or has a bad field."""

    def __init__(self, path: object, field: str | None, message: str):
        self.path = str(path)
        self.field = field
        where = f"{self.path}: {field}" if field else self.path
        super().__init__(f"{where}: {message}")


class RobotFileError(ConfigFileError):
    """A robot description file is invalid."""


class PlanFileError(ConfigFileError):
    """A plan JSON file is foreign, damaged, or of another schema version."""


class UnreachableError(TenaciError):
    """A pose has no inverse-kinematics solution the arm can use.

    `reason` is one of "out of reach" or "joint limit" (then `joints` names the joints that
    every reachable branch violates).
    """

    def __init__(self, pose, reason: str, detail: str = "", name: str | None = None,
                 what: str = "waypoint"):
        self.pose = tuple(float(v) for v in pose)
        self.reason = reason
        self.name = name
        label = f"{what} {name!r} " if name else ""
        x, y, z, pitch = self.pose
        where = (f"at (x={x:.4f}, y={y:.4f})" if what == "cube" else
                 f"pose (x={x:.4f}, y={y:.4f}, z={z:.4f}, pitch={pitch:.4f})")
        text = f"{label}{where} is unreachable: {reason}"
        super().__init__(text + (f" ({detail})" if detail else ""))
