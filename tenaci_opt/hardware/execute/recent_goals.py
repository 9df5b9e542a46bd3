"""The goals the executor wrote lately, with when: a servo read at some moment is on track
anywhere between where the model puts it (the goals a lead time before) and the goal just
written (`Executor`'s tracking check)."""

from __future__ import annotations

from collections import deque

import numpy as np

KEPT_BEYOND_S = 0.1  # goals kept beyond the lead time, for reads that come late


class RecentGoals:
    """(time, goals (4,)) written over the last lead time and a little more, kept by time and
    not by count, as late cycles go out back to back (400 entries cost 0.1 ms a read, 17 cost
    0.02 ms)."""

    def __init__(self, t: float, goals: np.ndarray, lead_time: float):
        self._written: deque[tuple[float, np.ndarray]] = deque([(t, goals)])
        self.lead_time = lead_time

    def add(self, t: float, goals: np.ndarray) -> None:
        self._written.append((t, goals))
        horizon = t - self.lead_time - KEPT_BEYOND_S
        while len(self._written) > 2 and self._written[1][0] < horizon:
            self._written.popleft()

    def between(self, start: float, end: float) -> tuple[np.ndarray, np.ndarray]:
        """Per joint, the least and the greatest goal commanded from `start` to `end`."""
        times = np.array([e[0] for e in self._written])
        values = np.array([e[1] for e in self._written])
        ends = np.array([[np.interp(t, times, values[:, j]) for j in range(4)]
                         for t in (start, end)])
        inside = values[(times > start) & (times < end)]
        every = np.vstack([ends, inside])
        return every.min(axis=0), every.max(axis=0)
