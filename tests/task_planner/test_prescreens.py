"""The prescreen's misses kept for the process: keyed by what they depend on, shared between
tasks without changing any task's stops, and bounded."""

from concurrent.futures import ThreadPoolExecutor

import numpy as np

import tenaci_opt.task_planner.checks as checks
from tenaci_opt.program.task_file import load_task
from tenaci_opt.task_planner.end_checks import Screens, prescreen
from tenaci_opt.task_planner.grip import GripTable
from tenaci_opt.task_planner.search import choose_stops

from ..conftest import REPO


def _table(pitch):
    pitch = np.asarray(pitch, float)
    return GripTable(pitch, np.full(len(pitch), 0.01), np.zeros(len(pitch)),
                     np.full(len(pitch), 0.5))


def test_grip_tables_with_equal_contents_share_a_key_and_others_do_not():
    assert _table([0.1, 0.2]).key == _table([0.1, 0.2]).key
    assert _table([0.1, 0.2]).key != _table([0.1, 0.2000001]).key
    assert _table([0.1, 0.2]).key != _table([0.2, 0.1]).key


def _stops(result):
    return [(c.pitch_pick, c.pitch_place, c.grip, tuple(c.q_pick), tuple(c.q_place))
            for c in result.chosen], result.estimate, result.order


class _Checked(Screens):
    """The store, each answer compared with the prescreen measured afresh."""

    served = 0  # rows answered from what another task kept

    def of(self, end_checks, table, added_pitch, rows, legs):
        known = {key: dict(kept) for key, kept in self.kept.items()}
        answer = super().of(end_checks, table, added_pitch, rows, legs)
        key = (end_checks.world.world.arm, end_checks.held_shape, table.key,
               round(added_pitch, 9))
        self.served += sum(int(row) in known.get(key, {}) for row in rows)
        assert [_rounded(m) for m in answer] == [_rounded(m) for m in prescreen(end_checks,
                                                                               legs)]
        return answer


def _rounded(miss):
    """A miss to the nanometre, as the store's key places the held solids. In a holder both
    fingers can be equally deep, and either is the miss: so "a finger"."""
    if miss is None:
        return None
    body = "a finger" if miss.body.startswith("finger_") else miss.body
    return body, miss.obj, round(miss.distance, 9), miss.required, miss.where


def test_what_the_store_serves_is_what_the_prescreen_measures(arm):
    store = _Checked()
    for name in ("hard-rotate-21-1", "hard-stack-34-48", "hard-rotate-35-19"):
        choose_stops(load_task(REPO / "tests" / "data" / f"{name}.toml"), arm,
                     prescreens=store)
    assert store.served > 1000


def _stops(result):
    return [(c.pitch_pick, c.pitch_place, c.grip, tuple(c.q_pick), tuple(c.q_place))
            for c in result.chosen], result.estimate, result.order


def test_a_task_planned_after_others_takes_the_stops_it_takes_alone(arm):
    warm = Screens()
    for name in ("hard-rotate-21-1", "hard-stack-34-48"):
        choose_stops(load_task(REPO / "tests" / "data" / f"{name}.toml"), arm, prescreens=warm)
    task = load_task(REPO / "tests" / "data" / "hard-rotate-35-19.toml")
    after_others = choose_stops(task, arm, prescreens=warm)
    assert _stops(after_others) == _stops(choose_stops(task, arm, prescreens=Screens()))


def test_by_default_the_tasks_of_a_process_share_one_store(arm, monkeypatch):
    store = Screens()
    monkeypatch.setattr(checks, "PRESCREENS", store)
    choose_stops(load_task(REPO / "tests" / "data" / "hard-rotate-21-1.toml"), arm)
    assert store.kept


def test_the_store_lets_the_least_recently_used_keys_go(arm):
    store = Screens(most=3)
    choose_stops(load_task(REPO / "tests" / "data" / "hard-rotate-21-1.toml"), arm,
                 prescreens=store)
    assert len(store.kept) == 3
    newest = list(store.kept)[-1]
    choose_stops(load_task(REPO / "tests" / "data" / "hard-stack-34-48.toml"), arm,
                 prescreens=store)
    assert len(store.kept) == 3
    assert newest not in store.kept  # the other task's holders and supports took its place
    assert len(store.named) == 3  # the built misses go with their keys


def test_tasks_planned_in_threads_on_one_small_store_take_the_stops_they_take_alone(arm):
    tasks = [load_task(REPO / "tests" / "data" / f"{name}.toml")
             for name in ("hard-rotate-21-1", "hard-stack-34-48", "hard-rotate-35-19")]
    alone = [_stops(choose_stops(task, arm, prescreens=Screens())) for task in tasks]
    store = Screens(most=4)  # keys come and go while the threads use them
    with ThreadPoolExecutor(3) as pool:
        together = list(pool.map(
            lambda task: _stops(choose_stops(task, arm, prescreens=store)), tasks * 2))
    assert together == alone * 2
