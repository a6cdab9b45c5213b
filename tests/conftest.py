"""Shared fixtures: the robots every property test runs on."""

from __future__ import annotations

import numpy as np
import pytest

from stickslip import Robot

# The project's robots and arms of example-robot-data with 2, 6, 7 and 9 joints.
ROBOT_NAMES = ["cai_song_2link", "slider_1dof", "pendulum_1dof", "ur5", "panda", "talos_arm",
               "kinova"]

_cache: dict[str, Robot] = {}


def load_robot(name: str) -> Robot:
    if name not in _cache:
        _cache[name] = Robot.load(name)
    return _cache[name]


@pytest.fixture(params=ROBOT_NAMES)
def robot(request) -> Robot:
    return load_robot(request.param)


@pytest.fixture
def rng() -> np.random.Generator:
    return np.random.default_rng(20261213)
