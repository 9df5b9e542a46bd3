"""The code keeps the project's lint rules (pyproject.toml's [tool.ruff]), as the test command
checks it."""

import subprocess
import sys

from .conftest import REPO


def test_ruff_finds_nothing():
    result = subprocess.run([sys.executable, "-m", "ruff", "check", "tenaci_opt", "tests",
                             "benchmarks", "tools"], cwd=REPO, capture_output=True, text=True)
    assert result.returncode == 0, result.stdout + result.stderr
