import json
from pathlib import Path

import matplotlib
import pytest

matplotlib.use("Agg")

from tenaci_opt import Arm  # noqa: E402

DATA = Path(__file__).parent / "data"
REPO = Path(__file__).parent.parent


@pytest.fixture(scope="session")
def arm() -> Arm:
    return Arm.default()


@pytest.fixture(scope="session")
def vectors() -> dict:
    return json.loads((DATA / "vectors.json").read_text())
