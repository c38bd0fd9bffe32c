"""Re-validation of timed trajectories catches what a robot must not be sent: a velocity spike,
a sample off the manifold, a collision, a position outside the limits."""

from __future__ import annotations

import dataclasses

import numpy as np

import ipd_drake.trajectories.validate as mut
from ipd_drake.trajectories.limits import JointLimits
from ipd_drake.trajectories.timed import RobotJoints
from ipd_drake.trajectories.toppra import time_segments
from ipd_drake.trajectories.validate import SegmentCheck, ValidationOptions, validate_trajectory

LIMITS = JointLimits(("x", "y", "z"), [-2.0] * 3, [2.0] * 3, [1.0] * 3, [2.0] * 3)
ROBOTS = (RobotJoints("toy", ("x", "y", "z"), (0, 1, 2)),)


class Plane:
    """z = 0 within 1e-3: the manifold both segments stay on."""

    ambient_dim, codim = 3, 1
    tolerance = np.array([1e-3])

    def value(self, q):
        return np.array([q[2]])

    def jacobian(self, q):
        return np.array([[0.0, 0.0, 1.0]])


def free(q) -> bool:
    return True


def trajectory():
    """Two segments on the plane z = 0: along x, then along y."""
    s = np.linspace(0.0, 1.0, 21)[:, None]
    first = np.hstack([s, 0 * s, 0 * s])
    second = np.hstack([1 + 0 * s, s, 0 * s])
    return time_segments([first, second], LIMITS, ROBOTS).trajectory


def checks(is_valid=free):
    return [SegmentCheck(Plane(), is_valid), SegmentCheck(Plane(), is_valid)]


def test_planned_trajectory_passes():
    result = validate_trajectory(trajectory(), checks(), LIMITS)
    assert result.success, result.reason
    assert 0.5 < result.peak_speed_share <= 1.0
    assert result.max_constraint_violation <= 1.0
    assert result.collision_checks > 0


def test_velocity_spike_is_caught():
    T = trajectory()
    velocities = T.velocities.copy()
    velocities[len(velocities) // 3, 0] = 3.0  # three times the limit, one sample
    result = validate_trajectory(dataclasses.replace(T, velocities=velocities), checks(), LIMITS)
    assert not result.success and result.reason.startswith("velocity of x")


def test_position_jump_is_caught_by_finite_differences():
    T = trajectory()
    positions = T.positions.copy()
    positions[len(positions) // 3:, 0] += 0.05  # a 5 cm jump in one 10 ms period
    result = validate_trajectory(dataclasses.replace(T, positions=positions), checks(), LIMITS)
    assert not result.success and "finite-difference velocity" in result.reason


def test_sample_off_the_manifold_is_caught_with_its_segment():
    T = trajectory()
    positions = T.positions.copy()
    k = len(positions) - 5  # in the second segment
    positions[k, 2] = 0.005  # 5 x the tolerance, a step small enough for the velocity limit
    result = validate_trajectory(dataclasses.replace(T, positions=positions), checks(), LIMITS)
    assert not result.success
    assert result.reason.startswith("segment 1:") and "tolerance" in result.reason


def test_collision_between_samples_is_caught():
    """An obstacle thinner than one sample period's travel at full speed is still found."""
    def outside_slab(q) -> bool:
        return not (0.500 < q[0] < 0.503)

    T = trajectory()
    step = np.abs(np.diff(T.positions[:, 0])).max()
    assert step > 0.003  # the slab fits between two samples
    result = validate_trajectory(T, checks(outside_slab), LIMITS,
                                 ValidationOptions(collision_step=0.001))
    assert not result.success and result.reason.startswith("segment 0: in collision")


def test_position_outside_limits_is_caught():
    tight = dataclasses.replace(LIMITS, upper=np.array([0.9, 2.0, 2.0]))
    result = validate_trajectory(trajectory(), checks(), tight)
    assert not result.success and result.reason.startswith("position of x")


def test_off_manifold_intersection_point_checked_from_the_manifold_on_unless_strict():
    """A KF intersection point off the manifold (the planner steps onto it from there): the
    segment is checked from its first sample within tolerance on, every sample when strict;
    a sample off the manifold after that still fails, and collisions are checked everywhere."""
    s = np.linspace(0.0, 1.0, 21)[:, None]
    first = np.hstack([s, 0 * s, 0.004 * np.clip(1 - 10 * s, 0, 1)])  # starts 4 x tol above
    second = np.hstack([1 + 0 * s, s, 0 * s])
    T = time_segments([first, second], LIMITS, ROBOTS).trajectory
    assert validate_trajectory(T, checks(), LIMITS).success
    strict = validate_trajectory(T, checks(), LIMITS,
                                 ValidationOptions(constraint_from_manifold=False))
    assert not strict.success and strict.reason.startswith("segment 0:")
    positions = T.positions.copy()
    positions[len(positions) // 4, 2] = 0.005  # later in segment 0, after reaching the plane
    later = validate_trajectory(dataclasses.replace(T, positions=positions), checks(), LIMITS)
    assert not later.success and later.reason.startswith("segment 0:")
    in_collision = validate_trajectory(T, checks(lambda q: q[2] < 0.003), LIMITS)
    assert not in_collision.success and "collision" in in_collision.reason


def test_batched_collision_checks_give_the_one_at_a_time_result():
    """A segment check with are_valid_fn (one batch per segment) reports the same first
    collision, time and count of checks as is_valid_fn one configuration at a time."""
    def outside_slab(q) -> bool:
        return not (0.500 < q[0] < 0.503)

    def outside_slab_rows(Q):
        return np.array([outside_slab(q) for q in Q])

    T = trajectory()
    options = ValidationOptions(collision_step=0.001)
    batched = [SegmentCheck(Plane(), outside_slab, outside_slab_rows) for _ in range(2)]
    for is_valid, are_valid in ((free, None), (outside_slab, outside_slab_rows)):
        one = validate_trajectory(T, checks(is_valid), LIMITS, options)
        many = validate_trajectory(T, [SegmentCheck(Plane(), is_valid, are_valid)] * 2,
                                   LIMITS, options)
        assert dataclasses.asdict(one) == dataclasses.asdict(many)
    result = validate_trajectory(T, batched, LIMITS, options)
    assert not result.success and result.reason.startswith("segment 0: in collision")
    assert 0 < result.collision_checks < validate_trajectory(T, checks(), LIMITS,
                                                             options).collision_checks


def _reference_choice(candidates, owner, step):
    # The greedy scan as first written: numpy windows of 16 candidates.
    M, chosen, j = len(candidates), [], 0
    while j < M:
        chosen.append(j)
        if j == M - 1:
            break
        nxt, lo = -1, j + 1
        while nxt < 0 and lo < M:
            hi = min(M, lo + 16)
            far = ((np.abs(candidates[lo:hi] - candidates[j]).max(axis=1) >= step)
                   | (owner[lo:hi] != owner[j]))
            hits = np.flatnonzero(far)
            if hits.size:
                nxt = lo + int(hits[0])
            lo = hi
        j = nxt if nxt >= 0 else M - 1
    return chosen


def test_collision_configurations_are_the_greedy_choice():
    """The float scan picks the configurations the array scan picked (slow and fast motion,
    segment boundaries)."""
    rng = np.random.default_rng(3)
    for step in (0.01, 0.05, 1.0):
        Q = np.cumsum(rng.normal(0.0, 0.02, (400, 3)) * rng.uniform(0.0, 3.0, (400, 1)),
                      axis=0)
        times = np.arange(400) * 0.01
        segment = np.repeat([0, 1, 2], [150, 100, 150])
        rows, _, owner = mut._collision_configurations(Q, times, segment, step)
        N = len(Q)
        pieces = np.maximum(1, np.ceil(np.abs(np.diff(Q, axis=0)).max(axis=1) / step)
                            ).astype(np.int64)
        edge = np.repeat(np.arange(N - 1), pieces)
        piece = np.arange(edge.size) - np.repeat(np.cumsum(pieces) - pieces, pieces)
        all_rows = np.column_stack([np.concatenate([edge, [N - 1]]),
                                    np.concatenate([piece, [0]]),
                                    np.concatenate([pieces[edge], [1]])])
        all_owner = np.concatenate([segment[edge + 1], segment[N - 1:]])
        expected = _reference_choice(mut._interpolated(Q, all_rows), all_owner, step)
        assert np.array_equal(rows, all_rows[expected])
        assert np.array_equal(owner, all_owner[expected])
