"""The ground every stage stands on: the error root, argument checks, TOML fields, atomic
files, solid shapes and small geometric helpers."""

from .atomic_io import OutputError, write_bytes_atomic, write_text_atomic
from .box_overlap import penetration, separated
from .errors import (
    ConfigFileError,
    InvalidInputError,
    PlanFileError,
    RobotFileError,
    TenaciError,
    UnreachableError,
)
from .polylines import nearest_on_segments
from .shapes import Primitive, rot_x, rot_z, transform, translation, world_aabb
from .toml_fields import TomlTable
from .validation import finite_array, positive_float, require_increasing

__all__ = [
    "ConfigFileError",
    "finite_array",
    "InvalidInputError",
    "nearest_on_segments",
    "OutputError",
    "penetration",
    "PlanFileError",
    "positive_float",
    "Primitive",
    "require_increasing",
    "RobotFileError",
    "rot_x",
    "rot_z",
    "separated",
    "TenaciError",
    "TomlTable",
    "transform",
    "translation",
    "UnreachableError",
    "world_aabb",
    "write_bytes_atomic",
    "write_text_atomic",
]
