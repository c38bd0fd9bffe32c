"""Every benchmark script runs in its --test smoke mode (as a user would, in a subprocess)."""

from __future__ import annotations

import importlib.util
import subprocess
import sys

import pytest
from testing_paths import REPO

SCRIPTS = REPO / "scripts"
NEEDS = {"bench_segment_planner.py": "ompl"}
#: Extra arguments of a script's smoke run: the profiler's machinery on the planar domain's
#: trial (a few seconds) rather than its default pouring trial.
EXTRA = {"profile_trial.py": ["--domain", "planar"]}


@pytest.mark.slow
@pytest.mark.parametrize("script", sorted(p.name for p in SCRIPTS.glob("*.py")))
def test_script_smoke_mode(script):
    module = NEEDS.get(script)
    if module and importlib.util.find_spec(module) is None:
        pytest.skip(f"{script} needs the optional '{module}' package (pip install .[bench])")
    done = subprocess.run([sys.executable, str(SCRIPTS / script), "--test",
                           *EXTRA.get(script, [])], capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stderr[-3000:]
    assert done.stdout.strip(), "a benchmark prints its figures"


@pytest.mark.parametrize("script", ["bench_speed.py", "profile_trial.py", "bench_protocol.py",
                                    "bench_segment_planner.py"])
def test_an_unknown_baseline_is_one_error_line(script):
    """``--baseline REV`` of a revision git does not know: one ``error:`` line, exit code 2."""
    done = subprocess.run([sys.executable, str(SCRIPTS / script), "--baseline",
                           "no-such-revision"], capture_output=True, text=True, timeout=300)
    assert done.returncode == 2, done.stderr[-3000:]
    assert "Traceback" not in done.stderr
    errors = [line for line in done.stderr.splitlines() if line.startswith("error:")]
    assert len(errors) == 1 and "--baseline no-such-revision" in errors[0], done.stderr
