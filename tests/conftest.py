"""Shared fixtures: the shared-data folder beside the repository, seeded generators."""

from __future__ import annotations

import numpy as np
import pytest
from testing_paths import SHARED_DATA


@pytest.fixture
def rng() -> np.random.Generator:
    return np.random.default_rng(1234)


@pytest.fixture
def shared_data():
    """../shared/data beside the repository; the test is skipped when it is missing."""
    if not SHARED_DATA.is_dir():
        pytest.skip(f"needs the authors' published data at {SHARED_DATA} (not present)")
    return SHARED_DATA
