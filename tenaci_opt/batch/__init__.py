"""Batch planning: many task files (or generated layouts) planned on local worker processes or
a Dask cluster, one plan file and one summary row per problem."""

from .job import JobResult, plan_problem
from .layouts import KINDS, generate_layouts
from .rows import Row, read_summary, summary_table, write_summary
from .runner import BatchResult, SchedulerError, run_batch

__all__ = [
    "BatchResult",
    "generate_layouts",
    "JobResult",
    "KINDS",
    "plan_problem",
    "read_summary",
    "Row",
    "run_batch",
    "SchedulerError",
    "summary_table",
    "write_summary",
]
