"""Every benchmark script runs in its --test smoke mode (as a user would, in a subprocess)."""

from __future__ import annotations

import importlib.util
import subprocess
import sys

import pytest
from testing_paths import REPO

SCRIPTS = REPO / "scripts"
NEEDS = {"bench_segment_planner.py": "ompl"}


@pytest.mark.slow
@pytest.mark.parametrize("script", sorted(p.name for p in SCRIPTS.glob("*.py")))
def test_script_smoke_mode(script):
    module = NEEDS.get(script)
    if module and importlib.util.find_spec(module) is None:
        pytest.skip(f"{script} needs the optional '{module}' package (pip install .[bench])")
    done = subprocess.run([sys.executable, str(SCRIPTS / script), "--test"],
                          capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stderr[-3000:]
    assert done.stdout.strip(), "a benchmark prints its figures"
