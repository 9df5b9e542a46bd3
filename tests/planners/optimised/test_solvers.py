"""fatrop and IPOPT: the same motions, the hand-over between them, answers checked."""

from dataclasses import replace

import numpy as np

from tenaci_opt.planners import PlanningProblem
from tenaci_opt.planners.optimised import OptimiserReport
from tenaci_opt.planners.optimised.motions import split_motions
from tenaci_opt.planners.optimised.planner import OptimisedPlanner
from tenaci_opt.planners.optimised.solve import OptimiserSettings
from tenaci_opt.program.tasks import task_scene
from tenaci_opt.verify import verify_plan

from ...conftest import REPO
from ...verify.test_verify import task
from .test_optimised_plans import searched_waypoints

TASK_2A = REPO / "tasks" / "2a-demo-day.toml"
MOVE = 'kind = "move"\n[[cubes]]\nstart = [0.1, 0.15]\nfinish = [-0.1, 0.15]\n'


class _Recorded:
    """A solver that keeps what it was given and what it returned."""

    def __init__(self, solver, calls):
        self.solver, self.calls = solver, calls

    def __call__(self, **arguments):
        result = self.solver(**arguments)
        self.calls.append((arguments, result))
        return result

    def stats(self):
        return self.solver.stats()


def _plan_move(tmp_path, arm, settings):
    t = task(tmp_path, MOVE)
    scene = task_scene(t)
    plan = OptimisedPlanner(settings).plan(PlanningProblem(
        arm, searched_waypoints(t, arm), 0.01, scene=scene, stops_searched=True))
    return plan, verify_plan(plan, arm, scene)


def test_fatrop_and_ipopt_find_the_same_motions(tmp_path, arm):
    """The stage-ordered NLP solved by either solver: the same durations, both clean."""
    durations = {}
    for solver in ("fatrop", "ipopt"):
        plan, verification = _plan_move(tmp_path, arm, OptimiserSettings(solver=solver))
        motions = OptimiserReport.of(plan).motions
        assert verification.passed, verification.summary
        assert {m.solver for m in motions if m.status == "optimised"} == {solver}
        durations[solver] = np.array([m.duration for m in motions])
    np.testing.assert_allclose(durations["fatrop"], durations["ipopt"], rtol=0.01)


def test_a_motion_fatrop_fails_is_solved_by_ipopt(tmp_path, arm, monkeypatch):
    from tenaci_opt.planners.optimised import transcription

    transcription.build_nlp.cache_clear()  # solvers built with the crippled options only here
    monkeypatch.setitem(transcription.FATROP_OPTIONS, "max_iter", 3)
    try:
        plan, verification = _plan_move(tmp_path, arm, OptimiserSettings())
    finally:
        transcription.build_nlp.cache_clear()
    report = OptimiserReport.of(plan)
    assert report.fallbacks == 0 and verification.passed, verification.summary
    optimised = [m for m in report.motions if m.status == "optimised"]
    assert {m.solver for m in optimised} == {"ipopt"}
    # the report counts both solvers' iterations
    assert all(m.iterations["fatrop"] >= 3 and m.iterations["ipopt"] > 0 for m in optimised)


def test_ipopt_goes_on_from_where_fatrop_stopped(arm, monkeypatch):
    """Far from its start fatrop can stall at its iteration limit; IPOPT then starts from
    fatrop's last point, not the seed (on 50 generated layouts: 35 iterations instead of
    214, to the same durations)."""
    from tenaci_opt.planners.optimised import solve, transcription

    calls = []

    def recording(arm_, structure, name="fatrop"):
        nlp = transcription.build_nlp(arm_, structure, name)
        return replace(nlp, solver=_Recorded(nlp.solver, calls))

    transcription.build_nlp.cache_clear()  # solvers built with the crippled options only here
    monkeypatch.setitem(transcription.FATROP_OPTIONS, "max_iter", 5)
    monkeypatch.setattr(solve, "build_nlp", recording)
    try:
        solution = solve.solve_unobstructed(arm, np.array([0.3, -0.5, 0.4, 0.9]),
                                            np.array([-1.2, 0.3, -0.2, 0.4]), 16)
    finally:
        transcription.build_nlp.cache_clear()
    assert solution.success and [name for name, _ in solution.iterations] == ["fatrop", "ipopt"]
    assert solution.iterations[0][1] >= 5
    (fatrop_in, fatrop_out), (ipopt_in, _) = calls
    stopped = np.clip(np.array(fatrop_out["x"]).ravel(), np.array(ipopt_in["lbx"]).ravel(),
                      np.array(ipopt_in["ubx"]).ravel())
    np.testing.assert_allclose(np.array(ipopt_in["x0"]).ravel(), stopped, rtol=1e-12, atol=1e-12)
    assert not np.allclose(np.array(ipopt_in["x0"]), np.array(fatrop_in["x0"]))


def test_an_answer_is_not_taken_on_the_solver_s_word_alone():
    """fatrop says success at its iteration limit; any solver's 'success' with a constraint
    off is refused too."""
    from types import SimpleNamespace

    from tenaci_opt.planners.optimised.solve import _outcome

    def nlp(iterations, limit=300):
        stats = {"success": True, "return_status": 0, "iter_count": iterations,
                 "unified_return_status": "SOLVER_RET_SUCCESS"}
        return SimpleNamespace(solver=SimpleNamespace(stats=lambda: stats), max_iterations=limit,
                               lbg=np.zeros(2), ubg=np.array([0.0, np.inf]), x_unit=np.ones(2))

    bounds = (np.zeros(2), np.ones(2))
    x = np.array([0.5, 0.5])
    assert _outcome(nlp(20), {"g": np.array([0.0, 3.0])}, x, *bounds) == (
        "SOLVER_RET_SUCCESS", True)
    status, ok = _outcome(nlp(300), {"g": np.array([0.0, 3.0])}, x, *bounds)
    assert not ok and "iteration limit (300)" in status
    status, ok = _outcome(nlp(20), {"g": np.array([1e-3, 3.0])}, x, *bounds)
    assert not ok and "constraint off by 1.0e-03" in status
    status, ok = _outcome(nlp(20), {"g": np.zeros(2)}, np.array([0.5, 1.01]), *bounds)
    assert not ok and "off by 1.0e-02" in status


def test_narrow_strokes_and_a_casadi_without_fatrop_go_to_ipopt(monkeypatch, planned):
    from tenaci_opt.planners.optimised import solve

    motions = split_motions(list(planned(REPO / "tasks" / "3-demo-day.toml").program.waypoints))
    stroke = next(m for m in motions if all(p.kind == "segment" for p in m.phases))
    transfer = next(m for m in motions if any(p.kind == "free" for p in m.phases))
    settings = OptimiserSettings()
    assert solve._solvers(stroke, settings) == ("fatrop", "ipopt")
    narrow = replace(settings, tolerance_xy=0.0001)
    assert solve._solvers(stroke, narrow) == ("ipopt",)
    assert solve._solvers(transfer, narrow) == ("fatrop", "ipopt")
    assert solve._solvers(transfer, settings) == ("fatrop", "ipopt")
    assert solve._solvers(transfer, replace(settings, solver="ipopt")) == ("ipopt",)
    monkeypatch.setattr(solve, "has_fatrop", lambda: False)
    assert solve._solvers(transfer, settings) == ("ipopt",)
