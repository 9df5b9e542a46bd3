"""Studies built on the planners: the report's squares, the drawing's accuracy-time
trade-off over the servo model's band, and the lower bound of a motion's time."""

from .drawing_tradeoff import (
    VISIBLE,
    TrackingBound,
    TrackingBoundError,
    TradeoffPoint,
    baseline_point,
    coursework_band,
    coursework_params,
    coursework_scale,
    drawing_band,
    drawing_params,
    fastest_within,
    on_band,
    optimised_point,
    own_model_point,
    simulated_drawing,
)
from .squares import TracedSquare, trace_all_squares
from .time_bound import MotionBound, motion_bound, reach_speed, toppra_duration

__all__ = [
    "VISIBLE",
    "MotionBound",
    "motion_bound",
    "reach_speed",
    "toppra_duration",
    "coursework_band",
    "coursework_params",
    "coursework_scale",
    "baseline_point",
    "drawing_band",
    "drawing_params",
    "fastest_within",
    "on_band",
    "optimised_point",
    "own_model_point",
    "simulated_drawing",
    "trace_all_squares",
    "TracedSquare",
    "TrackingBound",
    "TrackingBoundError",
    "TradeoffPoint",
]
