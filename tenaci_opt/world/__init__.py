"""The arm's world: scenes, the FCL collision world, self-collision on the meshes, the world
state, and the replay of a plan's gripper events."""

from .collision import ALWAYS_ALLOWED, Attachment, Clearance, CollisionWorld, fcl_transform
from .replay import GripperEvent, Replay, replay
from .scene import CUBE_SIZE, Scene, SceneFileError, SceneObject, load_scene
from .self_collision import SELF_PAIRS, SelfCollision, elbow_fold_limit, link_surfaces
from .world_state import WorldState

__all__ = [
    "ALWAYS_ALLOWED",
    "Attachment",
    "Clearance",
    "CollisionWorld",
    "CUBE_SIZE",
    "elbow_fold_limit",
    "fcl_transform",
    "GripperEvent",
    "link_surfaces",
    "load_scene",
    "Replay",
    "replay",
    "Scene",
    "SceneFileError",
    "SceneObject",
    "SELF_PAIRS",
    "SelfCollision",
    "WorldState",
]
