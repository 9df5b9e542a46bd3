"""tenaci-opt: trajectory planning for the ROBOTIS OpenMANIPULATOR-X.

The names a user needs, from their stages' modules. All but the arm and the error root load
on first use, so that `import tenaci_opt` (and every command line start) stays quick.
"""

from .core.errors import TenaciError
from .core.lazy_exports import lazy_exports
from .robot.arm import HOME_POSE, Arm

_LAZY = {
    "load_robot": "robot.robot_file",
    "load_scene": "world.scene",
    "load_task": "program.task_file",
    "plan_task": "pipeline",
    "get_planner": "planners",
    "verify_plan": "verify",
    "load_plan": "plans.plan_file",
    "save_plan": "plans.plan_file",
    "stream_plan": "servo.streaming",
}

__all__ = ["Arm", "HOME_POSE", "TenaciError", *_LAZY]
__getattr__, __dir__ = lazy_exports(__name__, globals(), _LAZY)
