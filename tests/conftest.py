"""Shared fixtures: the shared-data folder beside the repository, seeded generators; the
browser tests beside busy loops that keep every CPU busy; with ``IPD_DRAKE_TEST_CPU_HOG=N``
the whole session runs beside N busy-loop processes instead (``0``: none). Outcomes must not
depend on the machine's load."""

from __future__ import annotations

import os

import numpy as np
import pytest
from testing_paths import SHARED_DATA


def pytest_collection_modifyitems(config, items):
    """With pytest-xdist (``-n 2 --dist loadgroup``, the README's command), the tests that run
    beside a CPU hog (the browser tests, the batch engine's) and those that start clusters of
    processes run one after another on one worker, while the other worker runs the rest."""
    for item in items:
        path = str(item.path).replace(os.sep, "/")
        if item.get_closest_marker("browser") is not None or "/tests/evaluation/batch/" in path:
            item.add_marker(pytest.mark.xdist_group("loaded"))


@pytest.fixture(scope="session", autouse=True)
def _session_cpu_hog():
    n = os.environ.get("IPD_DRAKE_TEST_CPU_HOG", "")
    if not n.strip():
        yield
        return
    from batch_testing import cpu_hog

    with cpu_hog(int(n)):
        yield


@pytest.fixture(autouse=True)
def _browser_tests_on_a_loaded_machine(request):
    """Every browser test runs beside busy loops that keep every CPU busy (unless the whole
    session already does, or ``IPD_DRAKE_TEST_CPU_HOG=0``): their outcome must not depend on the
    machine's load, and this proves it on every run (the batch engine's isolation tests do the
    same, tests/evaluation/batch)."""
    setting = os.environ.get("IPD_DRAKE_TEST_CPU_HOG", "").strip()
    if request.node.get_closest_marker("browser") is None or setting:
        yield
        return
    from batch_testing import cpu_hog

    with cpu_hog():
        yield


@pytest.fixture
def rng() -> np.random.Generator:
    return np.random.default_rng(1234)


@pytest.fixture
def shared_data():
    """../shared/data beside the repository; the test is skipped when it is missing."""
    if not SHARED_DATA.is_dir():
        pytest.skip(f"needs the authors' published data at {SHARED_DATA} (not present)")
    return SHARED_DATA
