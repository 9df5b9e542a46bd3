import subprocess
import sys

import tenaci_opt

from .conftest import REPO


def test_all_names_exist():
    for name in tenaci_opt.__all__:
        assert hasattr(tenaci_opt, name), name


def test_core_import_does_not_pull_in_matplotlib_or_casadi():
    code = (
        "import sys, tenaci_opt, tenaci_opt.staging; "
        "print('matplotlib' in sys.modules, 'casadi' in sys.modules)"
    )
    out = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, check=True
    ).stdout.split()
    assert out == ["False", "False"]


def test_ruff_is_clean():
    result = subprocess.run(
        [sys.executable, "-m", "ruff", "check", str(REPO)], capture_output=True, text=True
    )
    assert result.returncode == 0, result.stdout + result.stderr
