import os

os.environ.setdefault("MUJOCO_GL", "egl")

import numpy as np  # noqa: E402
import pytest  # noqa: E402

from dyngrasp.config import CellConfig  # noqa: E402
from robots.model import RobotModel  # noqa: E402


@pytest.fixture(scope="session")
def cfg() -> CellConfig:
    return CellConfig()


@pytest.fixture(scope="session")
def robot(cfg) -> RobotModel:
    return RobotModel(cfg.robot)


@pytest.fixture
def rng() -> np.random.Generator:
    return np.random.default_rng(1234)
