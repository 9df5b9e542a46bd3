"""The world-aware task planner of the optimised planner: cube tasks' grasps and releases
searched against the world (docs/task-planner.md)."""

from .end_checks import Screens
from .estimate import rest_to_rest
from .search import TaskInfeasibleError, TaskStops, choose_stops
from .waypoints import stops_waypoints

__all__ = ["choose_stops", "rest_to_rest", "Screens", "stops_waypoints", "TaskInfeasibleError",
           "TaskStops"]
