"""Figures and animations of the arm and of plans (matplotlib, headless Agg unless the caller
chose a backend)."""

from .arm_plots import (
    animate_fk_sweep,
    animate_squares,
    plot_configuration,
    plot_run,
    plot_squares,
    plot_tradeoff,
)
from .plan_plots import animate_plan, show_plan

__all__ = [
    "animate_fk_sweep",
    "animate_plan",
    "animate_squares",
    "plot_configuration",
    "plot_run",
    "plot_squares",
    "plot_tradeoff",
    "show_plan",
]
