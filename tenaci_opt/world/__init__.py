"""The arm's world: scenes, the FCL collision world, self-collision on the meshes, the world
state, and the replay of a plan's gripper events.

Self-collision (scipy) loads on first use."""

from typing import TYPE_CHECKING

from ..core.lazy_exports import lazy_exports
from .collision import ALWAYS_ALLOWED, Attachment, Clearance, CollisionWorld, fcl_transform
from .replay import GripperEvent, Replay, replay
from .scene import CUBE_SIZE, Scene, SceneFileError, SceneObject, load_scene
from .world_state import WorldState

if TYPE_CHECKING:
    from .self_collision import SELF_PAIRS, SelfCollision, elbow_fold_limit, link_surfaces

_LAZY = dict.fromkeys(("SELF_PAIRS", "SelfCollision", "elbow_fold_limit", "link_surfaces"),
                      "self_collision")

__all__ = [
    "ALWAYS_ALLOWED",
    "Attachment",
    "Clearance",
    "CollisionWorld",
    "CUBE_SIZE",
    "fcl_transform",
    "GripperEvent",
    "load_scene",
    "Replay",
    "replay",
    "Scene",
    "SceneFileError",
    "SceneObject",
    "WorldState",
    # on first use
    "elbow_fold_limit",
    "link_surfaces",
    "SELF_PAIRS",
    "SelfCollision",
]
__getattr__, __dir__ = lazy_exports(__name__, globals(), _LAZY)
