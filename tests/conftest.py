import numpy as np
import pytest

from kite_env import load_design

DESIGNS = ("deep_green", "ncsu_fullscale", "flying_square")


@pytest.fixture(scope="session")
def designs():
    return {name: load_design(name) for name in DESIGNS}


@pytest.fixture
def rng():
    return np.random.default_rng(12345)
