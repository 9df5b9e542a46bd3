"""The first optimised plan on a machine solves with CasADi's own functions, and a warm-up in
the background compiles them for the next run."""

import json
import os
import shlex
import subprocess
import sys
import time

import numpy as np
import pytest

from tenaci_opt.planners.optimised import compiled, first_run

from ...conftest import REPO
from .test_compiled import needs_compiler

MOVE = 'kind = "move"\n[[cubes]]\nstart = [0.1, 0.15]\nfinish = [-0.1, 0.15]\n'
FIRST = "compiled for the next run"


def plan(task, out, environment):
    run = subprocess.run([sys.executable, "-m", "tenaci_opt.cli", "plan", str(task),
                          "--planner", "optimised", "--out", str(out)],
                         env=environment, capture_output=True, text=True)
    assert run.returncode == 0, run.stdout + run.stderr
    return run.stdout


def ccache_hits(environment, cache) -> int:
    ccache = shlex.split(compiled.compiler())[-2]
    stats = subprocess.run([ccache, "--print-stats"], capture_output=True, text=True,
                           env={**environment, "CCACHE_DIR": str(cache / "ccache")},
                           check=True).stdout
    return int(dict(line.split("\t") for line in stats.splitlines() if "\t" in line)
               ["direct_cache_hit"])


@needs_compiler
def test_the_first_plan_solves_uncompiled_and_the_next_finds_it_compiled(tmp_path):
    if "ccache" not in compiled.compiler():
        pytest.skip("no ccache beside this Python")
    cache = tmp_path / "cache"
    environment = {**os.environ, "TENACI_OPT_CACHE": str(cache)}
    environment.pop(first_run.OFF, None)
    task = tmp_path / "move.toml"
    task.write_text(f'scene = "{REPO / "scenes" / "coursework.toml"}"\n' + MOVE)

    said = plan(task, tmp_path / "first.json", environment)
    assert FIRST in said and "compiling in the background" in said and "PASSED" in said
    assert not list(cache.glob("compiled-*"))  # nothing compiled by the first run itself
    deadline = time.monotonic() + 600
    while not list(cache.glob("compiled-*")):
        assert time.monotonic() < deadline, (cache / "warm-up.log").read_text()
        time.sleep(0.5)
    hits_before = ccache_hits(environment, cache)

    said = plan(task, tmp_path / "next.json", environment)
    assert FIRST not in said and "PASSED" in said
    assert ccache_hits(environment, cache) > hits_before  # the warm-up's objects, used
    plans = [json.loads((tmp_path / f"{name}.json").read_text()) for name in ("first", "next")]
    for one, other in zip(*(p["stages"] for p in plans), strict=True):
        np.testing.assert_allclose(one["q"], other["q"], atol=1e-6)
        np.testing.assert_allclose(one["t"], other["t"], atol=1e-9)


def test_a_user_s_choice_and_a_warm_cache_keep_compiling_as_it_is(tmp_path, monkeypatch):
    monkeypatch.setenv("TENACI_OPT_CACHE", str(tmp_path))
    monkeypatch.setenv(first_run.OFF, "1")
    assert first_run.solve_uncompiled_until_warm() is False
    monkeypatch.delenv(first_run.OFF)
    monkeypatch.setattr(compiled, "compiler", lambda: "cc")
    first_run.marker().write_text("warm\n")
    assert first_run.solve_uncompiled_until_warm() is False
    assert first_run.OFF not in os.environ
