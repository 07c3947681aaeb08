"""Shared fixtures: the paper robot is built once per session."""

from __future__ import annotations

import numpy as np
import pytest

import swmr


@pytest.fixture(scope="session")
def paper_robot():
    return swmr.build_robot(swmr.PAPER)


@pytest.fixture
def rng():
    return np.random.default_rng(20081)
