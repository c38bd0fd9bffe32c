"""Shared hand-over fixtures: one problem (its five scene variants) and one set of synthetic
demonstrations per test session (building them takes a few seconds)."""

from __future__ import annotations

import numpy as np
import pytest

from ipd_drake.domains.handover.problem import HandoverProblem
from ipd_drake.domains.handover.synthetic import (
    HandoverDemonstrationSetup,
    generate_handover_demonstrations,
)


@pytest.fixture(scope="session")
def problem() -> HandoverProblem:
    return HandoverProblem()


@pytest.fixture(scope="session")
def demo_setup(problem) -> HandoverDemonstrationSetup:
    return HandoverDemonstrationSetup(problem)


@pytest.fixture(scope="session")
def demos(demo_setup):
    """Three demonstrations at the default noise level, seed 7."""
    return generate_handover_demonstrations(3, rng=np.random.default_rng(7), setup=demo_setup)
