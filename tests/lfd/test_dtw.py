"""Tests for ipd_drake.lfd.dtw: exact DTW against brute force, FastDTW against the package's
values."""

from __future__ import annotations

import math

import numpy as np
import pytest

import ipd_drake.lfd.dtw as mut


def _brute_force_dtw(a: np.ndarray, b: np.ndarray, metric: str) -> float:
    """Textbook O(NM) DTW with a per-cell Python loop (the reference)."""
    a = np.atleast_2d(np.asarray(a, dtype=float).reshape(len(a), -1))
    b = np.atleast_2d(np.asarray(b, dtype=float).reshape(len(b), -1))
    n, m = len(a), len(b)
    D = np.full((n + 1, m + 1), math.inf)
    D[0, 0] = 0.0
    for i in range(1, n + 1):
        for j in range(1, m + 1):
            diff = a[i - 1] - b[j - 1]
            c = np.abs(diff).sum() if metric == "l1" else math.sqrt(float(diff @ diff))
            D[i, j] = c + min(D[i - 1, j], D[i, j - 1], D[i - 1, j - 1])
    return float(D[n, m])


def _path_cost(a, b, path, metric) -> float:
    a = np.asarray(a, dtype=float).reshape(len(a), -1)
    b = np.asarray(b, dtype=float).reshape(len(b), -1)
    diff = a[path[:, 0]] - b[path[:, 1]]
    if metric == "l1":
        return float(np.abs(diff).sum())
    return float(np.sqrt((diff**2).sum(axis=1)).sum())


def _assert_valid_path(path: np.ndarray, n: int, m: int) -> None:
    assert path.ndim == 2 and path.shape[1] == 2
    assert np.issubdtype(path.dtype, np.integer)
    assert tuple(path[0]) == (0, 0)
    assert tuple(path[-1]) == (n - 1, m - 1)
    steps = np.diff(path, axis=0)
    assert np.all((steps == [1, 0]).all(axis=1) | (steps == [0, 1]).all(axis=1)
                  | (steps == [1, 1]).all(axis=1))


@pytest.mark.parametrize("metric", ["euclidean", "l1"])
@pytest.mark.parametrize("variant", ["compiled", "python"])
def test_exact_dtw_matches_brute_force(metric, variant):
    rng = np.random.default_rng(0)
    for _ in range(25):
        n, m = rng.integers(1, 12, size=2)
        d = int(rng.integers(1, 4))
        # Small integers make ties common, which exercises the tie-breaking.
        a = rng.integers(0, 4, size=(n, d)).astype(float)
        b = rng.integers(0, 4, size=(m, d)).astype(float)
        dut = mut.dtw(a, b, metric=metric, variant=variant)
        assert dut.distance == pytest.approx(_brute_force_dtw(a, b, metric), abs=1e-9)
        _assert_valid_path(dut.path, n, m)
        assert _path_cost(a, b, dut.path, metric) == pytest.approx(dut.distance, abs=1e-9)


def test_exact_dtw_continuous_inputs_and_1d():
    rng = np.random.default_rng(1)
    a = rng.normal(size=(30, 2))
    b = rng.normal(size=(17, 2))
    assert mut.dtw(a, b).distance == pytest.approx(_brute_force_dtw(a, b, "euclidean"), rel=1e-12)
    x = rng.normal(size=20)
    y = rng.normal(size=9)
    assert mut.dtw(x, y, metric="l1").distance == pytest.approx(_brute_force_dtw(x, y, "l1"))


def test_identical_series_have_zero_distance_and_diagonal_path():
    a = np.arange(10.0)[:, None] * [1.0, 2.0]
    for dut in (mut.dtw(a, a), mut.fastdtw(a, a)):
        assert dut.distance == 0.0
        np.testing.assert_array_equal(dut.path, np.stack([np.arange(10)] * 2, axis=1))


@pytest.mark.parametrize("metric", ["euclidean", "l1"])
@pytest.mark.parametrize("variant", ["compiled", "python"])
def test_fastdtw_with_large_radius_is_exact(metric, variant):
    rng = np.random.default_rng(2)
    for _ in range(10):
        n, m = rng.integers(5, 40, size=2)
        a = rng.integers(0, 5, size=(n, 2)).astype(float)
        b = rng.integers(0, 5, size=(m, 2)).astype(float)
        exact = mut.dtw(a, b, metric=metric, variant=variant)
        dut = mut.fastdtw(a, b, radius=int(max(n, m)), metric=metric, variant=variant)
        assert dut.distance == pytest.approx(exact.distance, abs=1e-9)
        np.testing.assert_array_equal(dut.path, exact.path)


@pytest.mark.parametrize("variant", ["compiled", "python"])
@pytest.mark.parametrize("radius", [0, 1, 2])
def test_fastdtw_is_an_upper_bound_with_a_valid_path(variant, radius):
    rng = np.random.default_rng(3)
    for _ in range(10):
        n, m = rng.integers(2, 80, size=2)
        a = np.cumsum(rng.normal(size=(n, 2)), axis=0)
        b = np.cumsum(rng.normal(size=(m, 2)), axis=0)
        dut = mut.fastdtw(a, b, radius=radius, variant=variant)
        _assert_valid_path(dut.path, n, m)
        assert _path_cost(a, b, dut.path, "l1") == pytest.approx(dut.distance, rel=1e-12)
        assert dut.distance >= mut.dtw(a, b, metric="l1").distance - 1e-9


def test_fastdtw_matches_package_values():
    """Values produced by fastdtw 0.3.4 (compiled extension and pure-Python module)."""
    # The package docstring example (both implementations).
    for variant in ("compiled", "python"):
        dut = mut.fastdtw([1.0, 2, 3, 4, 5], [2.0, 3, 4], variant=variant)
        assert dut.distance == 2.0
        assert dut.path.tolist() == [[0, 0], [1, 0], [2, 1], [3, 2], [4, 2]]
    # A case where the two implementations disagree: the compiled one refuses the diagonal into
    # (4, 4), just past row 3's window.
    a = np.array([0, 0, 0, 3, 3, 3, 1, 3, 3.0])[:, None]
    b = np.array([3, 2, 0, 1, 3.0])[:, None]
    compiled = mut.fastdtw(a, b, radius=1, metric="l1", variant="compiled")
    assert compiled.distance == 11.0
    assert compiled.path.tolist() == [[0, 0], [1, 0], [2, 0], [3, 0], [4, 0], [5, 1], [6, 2],
                                      [6, 3], [7, 4], [8, 4]]
    python = mut.fastdtw(a, b, radius=1, metric="l1", variant="python")
    assert python.distance == 9.0
    assert python.path.tolist() == [[0, 0], [0, 1], [0, 2], [1, 2], [2, 2], [3, 3], [4, 4],
                                    [5, 4], [6, 4], [7, 4], [8, 4]]
    assert mut.dtw(a, b, metric="l1").distance == 8.0


def test_large_inputs_run():
    """Speed sanity (not timed): exact 600 x 900 and FastDTW 3000 x 5000 finish quickly."""
    rng = np.random.default_rng(4)
    a = np.cumsum(rng.normal(size=(3000, 2)), axis=0)
    b = np.cumsum(rng.normal(size=(5000, 2)), axis=0)
    fast = mut.fastdtw(a, b)
    _assert_valid_path(fast.path, 3000, 5000)
    exact = mut.dtw(a[::5], b[::5], metric="l1")
    _assert_valid_path(exact.path, 600, 1000)
    assert exact.distance <= mut.fastdtw(a[::5], b[::5]).distance + 1e-9


def test_invalid_inputs_raise():
    with pytest.raises(ValueError, match="metric"):
        mut.dtw([1.0], [1.0], metric="cosine")
    with pytest.raises(ValueError, match="dimension"):
        mut.dtw(np.zeros((3, 2)), np.zeros((3, 3)))
    with pytest.raises(ValueError, match="non-empty"):
        mut.fastdtw(np.zeros((0, 2)), np.zeros((3, 2)))
    with pytest.raises(ValueError, match="radius"):
        mut.fastdtw([1.0, 2.0], [1.0], radius=-1)
    with pytest.raises(ValueError, match="variant"):
        mut.fastdtw([1.0, 2.0], [1.0], variant="cython")
