"""Timing of segments: Toppra within the limits, at rest at the boundaries, exact endpoints, and
the conservative fallback where Toppra fails (counted)."""

from __future__ import annotations

import math

import numpy as np
import pytest

import ipd_drake.trajectories.toppra as mut
from ipd_drake.trajectories.limits import JointLimits
from ipd_drake.trajectories.timed import RobotJoints
from ipd_drake.trajectories.toppra import (
    FALLBACK,
    TOPPRA,
    TimingOptions,
    split_edges,
    time_segment,
    time_segments,
)

LIMITS = JointLimits(("a", "b", "c"), [-5.0] * 3, [5.0] * 3, [1.0, 1.5, 2.0], [2.0, 3.0, 4.0])
ROBOTS = (RobotJoints("toy", ("a", "b", "c"), (0, 1, 2)),)


def arc(n: int = 40, radius: float = 1.0) -> np.ndarray:
    """Waypoints along a helix-like arc (a smooth curve through densified points)."""
    t = np.linspace(0.0, np.pi / 2, n)
    return np.column_stack([radius * np.cos(t), radius * np.sin(t), 0.5 * t])


def jagged(rng: np.random.Generator) -> np.ndarray:
    steps = rng.normal(size=(9, 3)) * rng.choice([1e-3, 0.05, 0.3], size=(9, 1))
    return np.vstack([np.zeros(3), np.cumsum(steps, axis=0)])


def assert_within_limits(times, positions, velocities, limits, rtol=1e-3):
    dt = np.diff(times)
    fd_velocity = np.diff(positions, axis=0) / dt[:, None]
    assert (np.abs(fd_velocity) <= limits.velocity * (1 + rtol)).all()
    assert (np.abs(velocities) <= limits.velocity * (1 + rtol)).all()
    # Accelerations by finite differences of the sampled velocities (a mean over each period).
    fd_acceleration = np.diff(velocities, axis=0) / dt[:, None]
    assert (np.abs(fd_acceleration) <= limits.acceleration * (1 + rtol)).all()
    # The stored velocities are the positions' derivative (central differences agree).
    mid = (velocities[1:] + velocities[:-1]) / 2
    np.testing.assert_allclose(fd_velocity, mid, atol=0.02 * limits.velocity.max())


def test_toppra_segment_within_limits_by_finite_differences():
    timing = time_segment(arc(), LIMITS)
    assert timing.method == TOPPRA and timing.reason == ""
    assert_within_limits(timing.times, timing.positions, timing.velocities, LIMITS)
    # Toppra moves close to a limit somewhere (time-optimal, within the 0.95 margin).
    share = np.abs(timing.velocities) / LIMITS.velocity
    assert 0.8 < share.max() <= 1.0


def test_segments_at_rest_at_every_boundary_endpoints_exact_fixed_rate():
    path = arc(60)
    first, second = path[:30], path[29:][::-1] * np.array([1.0, -1.0, 1.0])
    second = np.vstack([first[-1], second[1:] - second[1] + first[-1] + 0.05])
    result = time_segments([first, second], LIMITS, ROBOTS, TimingOptions(control_rate_hz=100.0))
    T = result.trajectory
    np.testing.assert_allclose(np.diff(T.times), 0.01, atol=1e-12)
    assert T.times[0] == 0.0 and T.timing == (TOPPRA, TOPPRA)
    for t in T.segment_times:
        i = int(np.flatnonzero(np.isclose(T.times, t))[0])
        np.testing.assert_array_equal(T.velocities[i], 0.0)
    start = int(np.flatnonzero(np.isclose(T.times, T.segment_times[1]))[0])
    np.testing.assert_array_equal(T.positions[0], first[0])
    np.testing.assert_array_equal(T.positions[start], first[-1])
    np.testing.assert_array_equal(T.positions[-1], second[-1])
    assert_within_limits(T.times, T.positions, T.velocities, LIMITS)


def test_segment_without_motion_is_a_rest():
    q = np.array([0.1, 0.2, 0.3])
    result = time_segments([arc(), np.vstack([arc()[-1]] * 3)], LIMITS, ROBOTS)
    assert result.trajectory.timing[1] == "rest"
    assert result.trajectory.segment_times[1] == result.trajectory.segment_times[2]
    assert time_segment(np.vstack([q, q]), LIMITS).duration_s == 0.0


def test_fallback_used_and_counted_where_toppra_fails():
    """Seeded jagged paths (corners 1e-3 to 0.3 long) make Toppra's profile exceed the limits
    beyond repair or come out infinite; the fallback times them within the limits."""
    rng = np.random.default_rng(0)
    paths = []
    for _ in range(12):  # consecutive segments: each starts where the previous one ends
        start = paths[-1][-1] if paths else np.zeros(3)
        paths.append(start + jagged(rng))
    # One grid point per knot (the finer default grid times most of these with Toppra).
    result = time_segments(paths, LIMITS, ROBOTS, TimingOptions(grid_per_knot=1))
    T = result.trajectory
    fallbacks = [k for k, m in enumerate(T.timing) if m == FALLBACK]
    assert fallbacks, "expected Toppra to fail on at least one jagged path"
    assert result.fallback_count == len(fallbacks)
    assert all(result.reasons[k] for k in fallbacks)
    assert all(result.reasons[k] == "" for k in range(len(paths)) if k not in fallbacks)
    assert_within_limits(T.times, T.positions, T.velocities, LIMITS)


def test_requested_fallback_is_slower_than_toppra_and_within_limits():
    toppra = time_segment(arc(), LIMITS)
    fallback = time_segment(arc(), LIMITS, TimingOptions(method=FALLBACK))
    assert fallback.method == FALLBACK
    assert fallback.duration_s >= toppra.duration_s
    assert_within_limits(fallback.times, fallback.positions, fallback.velocities, LIMITS)


def _distance_to_polyline(q: np.ndarray, waypoints: np.ndarray) -> float:
    a, b = waypoints[:-1], waypoints[1:]
    d = b - a
    f = np.clip(((q - a) * d).sum(axis=1) / np.maximum((d * d).sum(axis=1), 1e-300), 0, 1)
    return float(np.abs(a + f[:, None] * d - q).max(axis=1).min())


def test_split_edges_keeps_the_waypoints_and_bounds_every_step():
    waypoints = np.array([[0.0, 0.0, 0.0], [0.35, 0.1, 0.0], [0.351, 0.1, 0.0], [0.0, 0.3, 0.2]])
    split = split_edges(waypoints, 0.01)
    assert np.abs(np.diff(split, axis=0)).max() <= 0.01 + 1e-12
    for q in waypoints:  # input rows kept bitwise
        assert (split == q).all(axis=1).any()
    assert max(_distance_to_polyline(q, waypoints) for q in split) < 1e-12


def test_timed_path_follows_the_straight_edges_when_they_are_split():
    """Long edges with sharp corners: a spline through the waypoints alone bows off the
    straight edges (the planner checked those); through the split edges it stays close."""
    waypoints = np.array([[0.0, 0.0, 0.0], [0.35, 0.0, 0.0], [0.35, 0.35, 0.0], [0.0, 0.35, 0.3],
                          [0.05, 0.0, 0.3]])
    deviation = {}
    for step in (None, 0.01):
        timing = time_segment(waypoints, LIMITS, TimingOptions(waypoint_step=step))
        assert_within_limits(timing.times, timing.positions, timing.velocities, LIMITS)
        deviation[step] = max(_distance_to_polyline(q, waypoints) for q in timing.positions)
    assert deviation[0.01] < 0.2 * deviation[None]
    assert deviation[0.01] < 0.01


def test_options_are_checked():
    with pytest.raises(ValueError, match="velocity_margin"):
        TimingOptions(velocity_margin=1.5).validate()
    with pytest.raises(ValueError, match="timing method"):
        TimingOptions(method="magic").validate()
    with pytest.raises(ValueError, match="waypoint_step"):
        TimingOptions(waypoint_step=0.0).validate()


def test_finer_grid_leaves_fewer_segments_to_the_fallback():
    """Toppra's limits hold at its grid points only: with several grid points per knot its
    profile stays within the limits where one per knot needs the conservative fallback."""
    rng = np.random.default_rng(0)
    paths = []
    for _ in range(12):
        start = paths[-1][-1] if paths else np.zeros(3)
        paths.append(start + jagged(rng))
    coarse = time_segments(paths, LIMITS, ROBOTS, TimingOptions(grid_per_knot=1))
    fine = time_segments(paths, LIMITS, ROBOTS)
    assert fine.fallback_count < coarse.fallback_count
    assert_within_limits(fine.trajectory.times, fine.trajectory.positions,
                         fine.trajectory.velocities, LIMITS)


def test_grid_is_dense_where_the_split_path_bends_and_sparse_where_it_is_straight():
    """Toppra's grid (its cost is per point): grid_per_knot points inside every interval where
    the spline bends, grid_per_straight_knot where it is straight, the path's ends included and
    no knot inside (knots in the grid give infinite durations at sharp corners)."""
    from ipd_drake.trajectories.toppra import _derivatives, _gridpoints, path_spline

    corner = np.array([[0.0, 0.0, 0.0], [0.2, 0.0, 0.0], [0.2, 0.2, 0.0]])
    spline, length = path_spline(split_edges(corner, 0.01))
    options = TimingOptions(grid_per_knot=3, grid_per_straight_knot=1)  # the counts checked below
    grid = _gridpoints(_derivatives(spline), options)
    knots = np.asarray(spline.get_segment_times())
    assert grid[0] == knots[0] and grid[-1] == knots[-1] and (np.diff(grid) > 0).all()
    inside = grid[1:-1]
    assert not np.isin(inside, knots).any()
    per_interval = np.bincount(np.searchsorted(knots, inside) - 1, minlength=len(knots) - 1)
    # The corner bends the two intervals beside it; the 38 others are straight.
    assert sorted(per_interval.tolist()) == [1] * (len(knots) - 3) + [3, 3]
    # A straight path with few knots: grid_min_points evenly spaced points.
    spline, length = path_spline(corner[:2])
    grid = _gridpoints(_derivatives(spline), options)
    np.testing.assert_allclose(grid, np.linspace(0.0, length, options.grid_min_points))


def test_points_near_the_corners_keep_the_spline_on_the_straight_edges():
    """split_near_corners: 3 knots per long edge; the spline through them is straight between
    the inserted points and stays in the box of each piece beside a waypoint, as through the
    evenly split edges."""
    from ipd_drake.trajectories.toppra import path_spline, split_near_corners

    rng = np.random.default_rng(5)
    Q = np.cumsum(rng.normal(0.0, 0.3, (6, 3)), axis=0)
    split = split_near_corners(Q, 0.01)
    assert len(split) == 1 + 3 * (len(Q) - 1)
    assert np.array_equal(split[::3], Q)  # the waypoints, bitwise
    spline, _ = path_spline(split)
    knots = np.asarray(spline.get_segment_times())
    for k in range(len(knots) - 1):
        s = np.linspace(knots[k], knots[k + 1], 50)
        points = spline.vector_values(s).T
        a, b = split[k], split[k + 1]
        if k % 3 == 1:  # between the two inserted points: on the straight edge
            f = (s - knots[k]) / (knots[k + 1] - knots[k])
            np.testing.assert_allclose(points, a + f[:, None] * (b - a), atol=1e-9)
        else:  # beside a waypoint: inside the piece's box, at most 0.01 from its ends
            assert np.abs(b - a).max() <= 0.01 + 1e-12
            assert (points >= np.minimum(a, b) - 1e-12).all()
            assert (points <= np.maximum(a, b) + 1e-12).all()


def test_still_coordinates_are_left_out_of_the_timing():
    """A coordinate that does not move in a segment stays bitwise at its value, at rest; the
    others are timed as if it were not there (Toppra's time grows with the coordinates)."""
    moving = arc()[:, :2]
    still = np.column_stack([moving, np.full(len(moving), 0.7)])
    two = JointLimits(("a", "b"), [-5.0] * 2, [5.0] * 2, [1.0, 1.5], [2.0, 3.0])
    alone = time_segment(moving, two)
    with_still = time_segment(still, LIMITS)
    assert with_still.method == alone.method == TOPPRA
    assert np.array_equal(with_still.times, alone.times)
    assert np.array_equal(with_still.positions[:, :2], alone.positions)
    assert (with_still.positions[:, 2] == 0.7).all()
    assert not with_still.velocities[:, 2].any() and not with_still.accelerations[:, 2].any()


def _reference_split_near_corners(Q, step):
    # The edge-by-edge form it was first written in.
    rows = [Q[:1]]
    for a, b in zip(Q[:-1], Q[1:], strict=True):
        n = max(1, math.ceil(float(np.abs(b - a).max()) / step - 1e-9))
        if n >= 3:
            rows.append(a + np.array([[1.0 / n], [1.0 - 1.0 / n]]) * (b - a))
        elif n == 2:
            rows.append((a + 0.5 * (b - a))[None, :])
        rows.append(b[None, :])
    return np.vstack(rows)


def test_split_near_corners_is_the_edge_by_edge_split_bit_for_bit():
    rng = np.random.default_rng(2)
    for _ in range(100):
        M, nq = int(rng.integers(2, 30)), int(rng.integers(1, 8))
        Q = np.cumsum(rng.normal(0.0, 1.0, (M, nq))
                      * rng.choice([1e-3, 0.05, 1.0, 20.0], size=(M, 1)), axis=0)
        Q[M // 2] = Q[M // 2 - 1]  # a zero-length edge
        for step in (0.01, 0.5, 1.0, 10.0):
            assert mut.split_near_corners(Q, step).tobytes() == \
                _reference_split_near_corners(Q, step).tobytes()
