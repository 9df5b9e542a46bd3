"""The knot functions compiled to C: the same values and derivatives as CasADi's own, nothing
written where the user works, and a second process served from the compiler cache."""

import os
import shlex
import subprocess
import sys

import casadi as ca
import numpy as np
import pytest

from tenaci_opt import Arm
from tenaci_opt.planners.optimised import compiled
from tenaci_opt.planners.optimised.knot_functions import (
    GLOBALS,
    PhaseAtKnot,
    dynamics_function,
    pairs_function,
    path_function,
    spheres_function,
)

needs_compiler = pytest.mark.skipif(compiled.compiler() is None, reason="no C compiler here")


def _plain(monkeypatch, build, *args):
    """What `build` makes with compilation turned off."""
    monkeypatch.setattr(compiled, "compiler", lambda: None)
    try:
        return build.__wrapped__(*args)
    finally:
        monkeypatch.undo()


@needs_compiler
@pytest.mark.parametrize("which", ["dynamics", "path", "spheres", "pairs"])
def test_compiled_functions_match_casadi_s_own(which, monkeypatch):
    arm, rng = Arm.default(), np.random.default_rng(3)
    build, args = {
        "dynamics": (dynamics_function, (True, True, True)),
        "path": (path_function, (arm, PhaseAtKnot("segment", False, False))),
        "spheres": (spheres_function, (arm, 8)),
        "pairs": (pairs_function, (arm, 8)),
    }[which]
    fast, plain = build(*args), _plain(monkeypatch, build, *args)
    fast = getattr(fast, "function", fast)
    plain = getattr(plain, "function", plain)
    inputs = [rng.uniform(-1, 1, fast.size1_in(i)) for i in range(fast.n_in())]
    for mine, theirs in zip(fast.call(inputs), plain.call(inputs), strict=True):
        np.testing.assert_allclose(np.array(mine), np.array(theirs), rtol=1e-12, atol=1e-12)
    # first and second derivatives too (the solvers' Jacobians and Hessians)
    x = ca.MX.sym("x", fast.size1_in(0))
    rest = [ca.DM(v) for v in inputs[1:]]
    weights = None
    derivatives = []
    for f in (fast, plain):
        out = ca.vertcat(*f.call([x, *rest]))
        if weights is None:
            weights = ca.DM(rng.uniform(-1, 1, out.shape[0]))
        with compiled.compiling():  # the derivatives are compiled as they are made
            hessian = ca.hessian(ca.dot(weights, out), x)[0]
            d = ca.Function("d", [x], [ca.jacobian(out, x), hessian])
        derivatives.append(d(inputs[0]))
    for mine, theirs in zip(*derivatives, strict=True):
        assert np.abs(np.array(mine)).max() > 0  # something to compare
        np.testing.assert_allclose(np.array(mine), np.array(theirs), rtol=1e-9, atol=1e-9)


@needs_compiler
def test_compiling_writes_nothing_where_the_user_works(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    q = ca.SX.sym("q", 3)
    f = compiled.function("left_behind_check", [q], [ca.sin(q) * q[0]])
    np.testing.assert_allclose(np.array(f([1.0, 2.0, 3.0])).ravel(),
                               np.sin([1.0, 2.0, 3.0]) * 1.0)
    assert os.getcwd() == str(tmp_path)
    assert list(tmp_path.iterdir()) == []


CHILD = """
from tenaci_opt import Arm
from tenaci_opt.planners.optimised.knot_functions import pairs_function
import numpy as np
f = pairs_function(Arm.default(), 8)
print(float(np.array(f([0.1, 0.2, 0.3, 0.4], *[np.ones(f.size_in(i)) for i in range(1, 8)])).sum()))
"""


@needs_compiler
def test_a_second_process_finds_what_the_first_compiled(tmp_path):
    env = {**os.environ, "TENACI_OPT_CACHE": str(tmp_path)}
    outputs = [subprocess.run([sys.executable, "-c", CHILD], env=env, capture_output=True,
                              text=True, check=True).stdout for _ in range(2)]
    assert outputs[0] == outputs[1]
    command = compiled.compiler()
    if "ccache" not in command:
        pytest.skip("no ccache beside this Python")
    ccache = shlex.split(command)[-2]
    stats = subprocess.run([ccache, "--print-stats"], capture_output=True, text=True,
                           env={**env, "CCACHE_DIR": str(tmp_path / "ccache")},
                           check=True).stdout
    counts = dict(line.split("\t") for line in stats.splitlines() if "\t" in line)
    assert int(counts["direct_cache_hit"]) > 0  # the second process compiled nothing anew
    assert int(counts["direct_cache_hit"]) == int(counts["cache_miss"])


def test_knot_functions_are_built_without_a_compiler(monkeypatch):
    """No compiler: the same functions, interpreted by CasADi."""
    monkeypatch.setattr(compiled, "compiler", lambda: None)
    f = dynamics_function.__wrapped__(True, False, True)
    z = np.linspace(0.1, 1.0, 18)
    after, constraints, halfway, cost = f.function(z, np.ones(GLOBALS))
    assert after.shape == (13, 1) and halfway.shape == (4, 1) and float(cost) > 0
    assert constraints.shape[0] == f.lbg.size == f.ubg.size


KNOT_FUNCTIONS = (dynamics_function, path_function, spheres_function, pairs_function)


@pytest.fixture
def uncompiled(monkeypatch):
    """Everything built afresh with compilation off, and afresh again after (compiled)."""
    from tenaci_opt.planners.optimised.knot_functions import links_function
    from tenaci_opt.planners.optimised.transcription import build_nlp

    caches = (*KNOT_FUNCTIONS, links_function, build_nlp)
    for cached in caches:
        cached.cache_clear()
    monkeypatch.setattr(compiled, "compiler", lambda: None)
    yield
    monkeypatch.undo()
    for cached in caches:
        cached.cache_clear()


def _free_motion(arm):
    from tenaci_opt.planners.optimised.solve import solve_unobstructed

    return solve_unobstructed(arm, np.array([-0.6, -0.3, 0.4, 0.9]),
                              np.array([0.7, 0.2, -0.3, 0.5]), 16)


@needs_compiler
def test_without_a_compiler_a_motion_solves_the_same(request):
    arm = Arm.default()
    fast = _free_motion(arm)
    request.getfixturevalue("uncompiled")
    plain = _free_motion(arm)
    assert fast.success and plain.success
    assert plain.duration == pytest.approx(fast.duration, rel=1e-6)
    np.testing.assert_allclose(plain.knots_q, fast.knots_q, atol=1e-6)


def test_a_compiler_that_fails_leaves_the_function_uncompiled_and_says_so(tmp_path):
    env = {**os.environ, "TENACI_OPT_CACHE": str(tmp_path), "CC": "false",
           "TENACI_OPT_COMPILE": "1"}
    run = subprocess.run([sys.executable, "-W", "always", "-c", CHILD], env=env,
                         capture_output=True, text=True, check=True)
    assert "compiling pairs8 with" in run.stderr and "stays uncompiled" in run.stderr
    plain = subprocess.run([sys.executable, "-c", CHILD], capture_output=True, text=True,
                           env={**os.environ, "TENACI_OPT_COMPILE": "0"}, check=True)
    assert float(run.stdout) == pytest.approx(float(plain.stdout), rel=1e-12)
