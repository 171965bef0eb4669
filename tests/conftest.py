from pathlib import Path

import pytest

from jumpopt import Robot, load_config
from jumpopt.jump.problem import JumpProblem

ROOT = Path(__file__).resolve().parents[1]
CONFIGS = ROOT / "configs"


@pytest.fixture(scope="session")
def cfg_a():
    return load_config(CONFIGS / "model_a.yaml")


@pytest.fixture(scope="session")
def cfg_b():
    return load_config(CONFIGS / "model_b.yaml")


@pytest.fixture(scope="session")
def robot_a(cfg_a):
    return Robot(cfg_a.robot)


@pytest.fixture(scope="session")
def robot_b(cfg_b):
    return Robot(cfg_b.robot)


@pytest.fixture(scope="session")
def robot_a_exact(cfg_a):
    return Robot(cfg_a.robot, spring_width=0.0)


#: a mesh coarse enough for quick solves, fine enough to pass the verification
COARSE = {"stance_intervals": 40, "flight_intervals": 20}


@pytest.fixture(scope="session")
def coarse_a(cfg_a):
    """Model A solved from the deep guess on the coarse mesh: (JumpProblem, JumpSolution)."""
    jp = JumpProblem(cfg_a, **COARSE)
    return jp, jp.solve("deep")
