"""Planners: strategies that turn waypoints into a Plan, behind one interface."""

from .base import Planner, PlanningProblem, get_planner, planner_names

__all__ = ["PlanningProblem", "Planner", "get_planner", "planner_names"]
