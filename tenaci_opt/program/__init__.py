"""Task programs: task files, and the LEGO action graph that turns a task into waypoints."""

from .faces import rotations_between
from .goals import CubeGoal, task_goals
from .params import BaselineParams
from .task_file import CubeTask, Task, TaskFileError, load_task
from .tasks import Program, build_program, task_scene

__all__ = [
    "BaselineParams",
    "build_program",
    "CubeGoal",
    "CubeTask",
    "load_task",
    "Program",
    "rotations_between",
    "Task",
    "task_goals",
    "task_scene",
    "TaskFileError",
]
