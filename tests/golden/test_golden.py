"""Golden trials: the evaluate commands give the stored trials.csv, bit for bit.

The files beside this test were written by ``evaluate planar --trials 2 --seed 0 --ip-method KF
OO`` (the three built-in synthetic participants) and ``evaluate pouring --participants synthetic_1
synthetic_2 --trials 1 --seed 0 --ip-method KF OO`` (both obstacle conditions). CO is left out: its
trials fail by running CBiRRT2 to its iteration limit, most of these tests' time, and its failure
is pinned by tests/sequencing/test_ipd_relaxation.py. The pouring file was last written when its
planner began to check the Sawyer's sphere model, its search's edges at 0.05 rad and Toppra's grid
at 4 points per bent interval (docs/performance.md), and its KF rows again when a kept edge at an
off-manifold root stopped failing a segment; the planar file is older. Every column but
the wall-clock ``planning_time_s`` must stay the same. The tests raise the per-
segment time limit (600 s): none of the stored trials stopped by the clock, and a limit a loaded
machine can hit would make a failure's reason ("timeout" instead of "max_iterations") depend on the
load. Regenerate the files only for a change that is meant to alter results, and say why in the
commit, and rewrite versions.txt with the versions they were written with: the files hold to the
bit only on those (a newer drake or numpy, or a CPU with other SIMD extensions, moves the last
digits, and a difference of 1e-9 in one projection can change a later shortcut); a failing
comparison names the versions that differ.
"""

from __future__ import annotations

import platform
from importlib.metadata import PackageNotFoundError, version
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from ipd_drake.cli import main

GOLDEN = Path(__file__).resolve().parent


#: Columns added after the golden files were written, and the value they must have there.
ADDED_COLUMNS = {"retries": 0}


def _numpy_simd() -> str:
    """numpy's SIMD extensions in use on this CPU (its kernels of sin, exp, ... differ in the
    last bits between them, so the golden files hold to the bit only on the same set)."""
    from numpy._core._multiarray_umath import __cpu_dispatch__, __cpu_features__

    return ",".join(f for f in __cpu_dispatch__ if __cpu_features__.get(f))


def _version_note() -> str:
    """The pinned versions (versions.txt) that differ from the installed ones, or ''."""
    changed = []
    for line in (GOLDEN / "versions.txt").read_text(encoding="utf-8").splitlines():
        if not line.strip() or line.startswith("#"):
            continue
        name, want = line.split("==")
        try:
            have = (platform.python_version() if name == "python" else _numpy_simd()
                    if name == "numpy-simd" else version(name))
        except PackageNotFoundError:
            have = "missing"
        if have != want:
            changed.append(f"{name} {have} (golden files: {want})")
    return ("; installed versions differ from tests/golden/versions.txt: " + ", ".join(changed)
            if changed else "")


def _compare(out: Path, name: str) -> None:
    try:
        _compare_columns(out, name)
    except AssertionError as error:
        note = _version_note()
        if note:
            raise AssertionError(f"{error}{note}") from None
        raise


def _compare_columns(out: Path, name: str) -> None:
    got = pd.read_csv(out / "trials.csv").drop(columns="planning_time_s")
    want = pd.read_csv(GOLDEN / f"{name}_trials.csv")
    for column, value in ADDED_COLUMNS.items():
        assert (got[column] == value).all(), column
    got = got.drop(columns=list(ADDED_COLUMNS))
    assert list(got.columns) == list(want.columns)
    assert len(got) == len(want)
    for column in want.columns:
        a, b = got[column], want[column]
        if pd.api.types.is_float_dtype(b):
            np.testing.assert_allclose(a.to_numpy(float), b.to_numpy(float), rtol=1e-12,
                                       atol=0.0, equal_nan=True, err_msg=column)
        else:
            assert a.fillna("").astype(str).tolist() == b.fillna("").astype(str).tolist(), column


@pytest.mark.slow
def test_evaluate_planar_matches_golden(tmp_path):
    out = tmp_path / "planar"
    assert main(["evaluate", "planar", "--trials", "2", "--seed", "0", "--ip-method", "KF", "OO",
                 "--workers", "2", "--segment-time-limit", "600", "--out", str(out)]) == 0
    _compare(out, "planar")


@pytest.mark.slow
def test_evaluate_pouring_matches_golden(tmp_path):
    out = tmp_path / "pouring"
    assert main(["evaluate", "pouring", "--participants", "synthetic_1", "synthetic_2",
                 "--trials", "1", "--seed", "0", "--ip-method", "KF", "OO", "--workers", "2",
                 "--segment-time-limit", "600", "--out", str(out)]) == 0
    _compare(out, "pouring")
