"""Fixtures of the dense RGB-D odometry tests: one real freiburg1_xyz frame and its camera."""

from __future__ import annotations

import numpy as np
import pytest

from drone_link.datasets.tum import TUM_INTRINSICS, load_sequence


@pytest.fixture(scope="session")
def fr1_sequence(shared_data):
    return load_sequence(shared_data / "tum_fr1_xyz_first10")


@pytest.fixture(scope="session")
def fr1_frame(fr1_sequence):
    """``(gray, depth_m, intrinsics)`` of the first real fr1_xyz frame."""
    return fr1_sequence.read_gray(0), fr1_sequence.read_depth(0), TUM_INTRINSICS["fr1"]


@pytest.fixture(scope="session")
def rng_seed() -> int:
    return 20130506


@pytest.fixture
def rng(rng_seed) -> np.random.Generator:
    return np.random.default_rng(rng_seed)
