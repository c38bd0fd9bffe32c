"""Tests of ipd_drake.planning.cbirrt on tiny 2-D toy problems with fixed seeds."""

import numpy as np
import pytest

import ipd_drake.planning.cbirrt as mut

SEEDS = range(10)

# ---- Toy 1: the box [0, 10]^2 with a wall [4, 6] x [0, 7] --------------------------------------

BOX_LO, BOX_HI = np.array([0.0, 0.0]), np.array([10.0, 10.0])
WALL_LO, WALL_HI = np.array([4.0, 0.0]), np.array([6.0, 7.0])


def _in_box(q, lo, hi):
    return bool(np.all(q >= lo) and np.all(q <= hi))


def _segment_hits_box(q1, q2, lo, hi):
    """Exact segment / axis-aligned box intersection (Liang-Barsky clipping)."""
    t0, t1 = 0.0, 1.0
    d = q2 - q1
    for k in range(q1.shape[0]):
        if d[k] == 0.0:
            if not lo[k] <= q1[k] <= hi[k]:
                return False
            continue
        ta, tb = (lo[k] - q1[k]) / d[k], (hi[k] - q1[k]) / d[k]
        t0, t1 = max(t0, min(ta, tb)), min(t1, max(ta, tb))
        if t0 > t1:
            return False
    return True


def _wall_valid(q):
    return _in_box(q, BOX_LO, BOX_HI) and not _in_box(q, WALL_LO, WALL_HI)


def _wall_edge_valid(q1, q2):
    return not _segment_hits_box(q1, q2, WALL_LO, WALL_HI)


def _dense_edge_valid(valid_fn, q1, q2, resolution=1e-3):
    n = max(2, int(np.ceil(np.linalg.norm(q2 - q1) / resolution)) + 1)
    return all(valid_fn(q) for q in np.linspace(q1, q2, n))


def _wall_problem(**option_overrides):
    options = mut.CbirrtOptions(step_size=0.5, max_iterations=2000, max_time_s=20.0)
    options = mut.CbirrtOptions(**{**options.__dict__, **option_overrides})
    return dict(
        sample_fn=lambda rng: rng.uniform(BOX_LO, BOX_HI),
        distance_fn=mut.euclidean_distance,
        steer_fn=mut.euclidean_steer,
        project_fn=lambda q: q,
        is_valid_fn=_wall_valid,
        is_edge_valid_fn=_wall_edge_valid,
        options=options,
    )


WALL_START, WALL_GOAL = np.array([1.0, 1.0]), np.array([9.0, 1.0])

# ---- Toy 2: the unit circle, with a blocked cap around (0, 1) --------------------------------

CAP_CENTER, CAP_RADIUS = np.array([0.0, 1.0]), 0.3


def _project_circle(q):
    n = np.linalg.norm(q)
    return None if n < 1e-9 else q / n


def _circle_residual(q):
    return abs(np.linalg.norm(q) - 1.0)


def _cap_valid(q):
    return bool(np.linalg.norm(q - CAP_CENTER) > CAP_RADIUS)


def _cap_edge_valid(q1, q2):
    """Exact: the segment's distance to the cap centre exceeds the cap radius."""
    d = q2 - q1
    dd = float(d @ d)
    t = 0.0 if dd == 0.0 else float(np.clip((CAP_CENTER - q1) @ d / dd, 0.0, 1.0))
    return bool(np.linalg.norm(q1 + t * d - CAP_CENTER) > CAP_RADIUS)


def _circle_problem(**option_overrides):
    options = mut.CbirrtOptions(step_size=0.2, max_iterations=2000, max_time_s=20.0)
    options = mut.CbirrtOptions(**{**options.__dict__, **option_overrides})
    return dict(
        sample_fn=lambda rng: rng.uniform(-1.5, 1.5, size=2),
        distance_fn=mut.euclidean_distance,
        steer_fn=mut.euclidean_steer,
        project_fn=_project_circle,
        is_valid_fn=_cap_valid,
        is_edge_valid_fn=_cap_edge_valid,
        options=options,
    )


CIRCLE_START, CIRCLE_GOAL = np.array([1.0, 0.0]), np.array([-1.0, 0.0])


def _assert_path_properties(result, start, goal, problem):
    assert result.success, result.reason
    assert result.reason == ""
    path = result.path
    assert path.ndim == 2 and path.shape[1] == start.shape[0] and path.shape[0] >= 2
    assert np.array_equal(path[0], start)
    assert np.array_equal(path[-1], goal)
    options = problem["options"]
    max_edge = options.step_size + options.resolved_connection_tolerance()
    steps = np.linalg.norm(np.diff(path, axis=0), axis=1)
    assert np.all(steps <= max_edge + 1e-12), steps.max()
    assert all(problem["is_valid_fn"](q) for q in path)
    assert all(problem["is_edge_valid_fn"](q1, q2) for q1, q2 in zip(path[:-1], path[1:]))


@pytest.mark.parametrize("seed", SEEDS)
def test_wall_toy_succeeds(seed):
    problem = _wall_problem()
    result = mut.cbirrt(WALL_START, WALL_GOAL, **problem, rng=np.random.default_rng(seed))
    _assert_path_properties(result, WALL_START, WALL_GOAL, problem)
    # Dense check, independent of the exact edge test the planner used.
    for q1, q2 in zip(result.path[:-1], result.path[1:]):
        assert _dense_edge_valid(_wall_valid, q1, q2)
    assert result.num_iterations >= 1
    assert result.tree_sizes[0] >= 1 and result.tree_sizes[1] >= 1
    start_tree, goal_tree = result.trees
    assert start_tree.vertices.shape[0] == result.tree_sizes[0]
    assert np.array_equal(start_tree.vertices[0], WALL_START) and start_tree.parents[0] == -1
    assert np.array_equal(goal_tree.vertices[0], WALL_GOAL) and goal_tree.parents[0] == -1
    assert np.all(goal_tree.parents[1:] < np.arange(1, goal_tree.parents.shape[0]))


@pytest.mark.parametrize("seed", SEEDS)
def test_circle_toy_stays_on_manifold(seed):
    problem = _circle_problem()
    result = mut.cbirrt(CIRCLE_START, CIRCLE_GOAL, **problem, rng=np.random.default_rng(seed))
    _assert_path_properties(result, CIRCLE_START, CIRCLE_GOAL, problem)
    assert max(_circle_residual(q) for q in result.path) < 1e-6
    # The cap around (0, 1) is blocked, so the path goes through the lower half.
    assert result.path[:, 1].min() < -0.9


def test_disjoint_manifold_fails_with_max_iterations():
    def project_to_nearer_line(q):
        return np.array([q[0], 0.0 if q[1] < 0.5 else 1.0])

    options = mut.CbirrtOptions(step_size=0.2, max_iterations=200, max_time_s=20.0)
    result = mut.cbirrt(
        np.array([-1.0, 0.0]), np.array([1.0, 1.0]),
        sample_fn=lambda rng: rng.uniform([-2.0, -0.5], [2.0, 1.5]),
        distance_fn=mut.euclidean_distance, steer_fn=mut.euclidean_steer,
        project_fn=project_to_nearer_line,
        is_valid_fn=lambda q: bool(abs(q[0]) <= 2.0), is_edge_valid_fn=lambda q1, q2: True,
        options=options, rng=np.random.default_rng(0))
    assert not result.success
    assert result.reason == "max_iterations"
    assert result.num_iterations == 200
    assert result.path.shape == (0, 2)
    start_tree, goal_tree = result.trees
    assert np.all(start_tree.vertices[:, 1] == 0.0)
    assert np.all(goal_tree.vertices[:, 1] == 1.0)


def test_seeded_runs_are_deterministic():
    problem = _circle_problem()
    paths = [mut.cbirrt(CIRCLE_START, CIRCLE_GOAL, **problem,
                        rng=np.random.default_rng(seed)).path for seed in (7, 7, 8, 9)]
    assert np.array_equal(paths[0], paths[1])
    assert any(not np.array_equal(paths[0], other) for other in paths[2:])
    wall = _wall_problem()
    first = mut.cbirrt(WALL_START, WALL_GOAL, **wall, rng=np.random.default_rng(3))
    second = mut.cbirrt(WALL_START, WALL_GOAL, **wall, rng=np.random.default_rng(3))
    assert np.array_equal(first.path, second.path)
    assert first.num_iterations == second.num_iterations
    assert first.tree_sizes == second.tree_sizes


@pytest.mark.parametrize("seed", range(5))
def test_off_manifold_roots_are_kept(seed):
    start = np.array([1.05, 0.0])  # 0.05 off the circle; connection tolerance 0.1
    goal = np.array([0.0, -0.97])  # 0.03 inside
    problem = _circle_problem()
    result = mut.cbirrt(start, goal, **problem, rng=np.random.default_rng(seed))
    _assert_path_properties(result, start, goal, problem)
    assert max(_circle_residual(q) for q in result.path[1:-1]) < 1e-6


def test_root_farther_off_than_tolerance_is_still_kept():
    """A root's own tree grows from it, so its offset may exceed the connection tolerance."""
    start = np.array([1.3, 0.0])  # 0.3 off the circle; connection tolerance 0.1
    problem = _circle_problem()
    for seed in range(3):
        result = mut.cbirrt(start, CIRCLE_GOAL, **problem, rng=np.random.default_rng(seed))
        assert result.success
        assert np.array_equal(result.path[0], start)
        assert max(_circle_residual(q) for q in result.path[1:]) < 1e-6


def test_trivial_connection():
    problem = _wall_problem()
    goal = WALL_START + np.array([0.1, 0.0])
    result = mut.cbirrt(WALL_START, goal, **problem, rng=np.random.default_rng(0))
    assert result.success
    assert result.num_iterations == 0
    assert result.path.shape == (2, 2)
    assert np.array_equal(result.path[0], WALL_START) and np.array_equal(result.path[1], goal)


def test_trivial_connection_through_wall_is_not_taken():
    problem = _wall_problem(connection_tolerance=3.0, step_size=3.0)
    start, goal = np.array([3.5, 1.0]), np.array([6.5, 1.0])
    result = mut.cbirrt(start, goal, **problem, rng=np.random.default_rng(0))
    assert result.success and result.num_iterations > 0
    assert all(_wall_edge_valid(q1, q2) for q1, q2 in zip(result.path[:-1], result.path[1:]))


def test_invalid_roots_fail_with_reason():
    problem = _wall_problem()
    inside_wall = np.array([5.0, 1.0])
    result = mut.cbirrt(inside_wall, WALL_GOAL, **problem, rng=np.random.default_rng(0))
    assert not result.success and result.reason == "start invalid"
    assert result.path.shape == (0, 2)
    result = mut.cbirrt(WALL_START, inside_wall, **problem, rng=np.random.default_rng(0))
    assert not result.success and result.reason == "goal invalid"


def test_timeout():
    problem = _wall_problem(max_time_s=0.0)
    result = mut.cbirrt(WALL_START, WALL_GOAL, **problem, rng=np.random.default_rng(0))
    assert not result.success and result.reason == "timeout"


def test_bad_input_raises():
    problem = _wall_problem()
    rng = np.random.default_rng(0)
    with pytest.raises(ValueError, match="same shape"):
        mut.cbirrt(WALL_START, np.array([9.0, 1.0, 0.0]), **problem, rng=rng)
    with pytest.raises(ValueError, match="finite"):
        mut.cbirrt(np.array([np.nan, 1.0]), WALL_GOAL, **problem, rng=rng)
    with pytest.raises(ValueError, match="shape"):
        mut.cbirrt(np.zeros((2, 2)), WALL_GOAL, **problem, rng=rng)
    with pytest.raises(ValueError, match="step_size"):
        mut.cbirrt(WALL_START, WALL_GOAL, **_wall_problem(step_size=0.0), rng=rng)
    with pytest.raises(ValueError, match="random_vertex_fraction"):
        mut.cbirrt(WALL_START, WALL_GOAL, **_wall_problem(random_vertex_fraction=1.5), rng=rng)
    with pytest.raises(TypeError, match="Generator"):
        mut.cbirrt(WALL_START, WALL_GOAL, **problem, rng=np.random.RandomState(0))


def test_default_connection_tolerance_is_half_a_step():
    assert mut.CbirrtOptions(step_size=10.0).resolved_connection_tolerance() == 5.0
    with pytest.raises(TypeError):
        mut.CbirrtOptions()  # the step depends on the metric: no default
    assert mut.CbirrtOptions(step_size=0.35).resolved_connection_tolerance() == 0.175
    assert mut.CbirrtOptions(step_size=1.0, connection_tolerance=0.05
                             ).resolved_connection_tolerance() == 0.05


def test_constrained_extend_stops_and_reports():
    kwargs = dict(distance_fn=mut.euclidean_distance, steer_fn=mut.euclidean_steer,
                  step_size=0.5, connection_tolerance=0.25, max_steps=100)
    free = dict(project_fn=lambda q: q, is_valid_fn=lambda q: True,
                is_edge_valid_fn=lambda q1, q2: True)
    q_from, q_to = np.zeros(2), np.array([3.0, 0.0])
    # Reaches the target: six steps of 0.5, the last landing on it.
    result = mut.constrained_extend(q_from, q_to, **kwargs, **free)
    assert result.reached and result.stop_reason == mut.REACHED
    assert result.configurations.shape == (6, 2)
    np.testing.assert_allclose(result.step_lengths, 0.5)
    assert result.gap == 0.0 and np.array_equal(result.configurations[-1], q_to)
    # Blocked at x > 1.2: stops after two steps.
    blocked = dict(free, is_valid_fn=lambda q: bool(q[0] <= 1.2))
    result = mut.constrained_extend(q_from, q_to, **kwargs, **blocked)
    assert not result.reached and result.stop_reason == mut.INVALID_CONFIGURATION
    assert result.configurations.shape == (2, 2)
    # Projection failure.
    result = mut.constrained_extend(q_from, q_to, **kwargs, **dict(free, project_fn=lambda q: None))
    assert result.stop_reason == mut.PROJECTION_FAILED and result.configurations.shape == (0, 2)
    # No progress: the projection pins x.
    pinned = dict(free, project_fn=lambda q: np.array([0.0, q[1]]))
    result = mut.constrained_extend(q_from, q_to, **kwargs, **pinned)
    assert result.stop_reason == mut.NO_PROGRESS and result.configurations.shape == (0, 2)
    # Step cap, and length cap.
    result = mut.constrained_extend(q_from, q_to, **dict(kwargs, max_steps=3), **free)
    assert result.stop_reason == mut.MAX_STEPS and result.configurations.shape == (3, 2)
    result = mut.constrained_extend(q_from, q_to, **kwargs, **free, max_length=2.9)
    assert result.stop_reason == mut.MAX_LENGTH and not result.reached
    # Within tolerance but the closing edge is invalid.
    result = mut.constrained_extend(q_from, np.array([0.2, 0.0]), **kwargs,
                                    **dict(free, is_edge_valid_fn=lambda q1, q2: False))
    assert result.stop_reason == mut.CONNECTION_EDGE_INVALID and not result.reached


def test_planar_segment_connects_in_few_iterations():
    """A free 80-step straight segment connects almost at once (speed lives in scripts/)."""
    start, goal = np.array([0.0, 0.0]), np.array([800.0, 0.0])
    options = mut.CbirrtOptions(step_size=10.0, max_iterations=100, random_vertex_fraction=0.1)
    kwargs = dict(sample_fn=lambda rng: rng.uniform([0.0, -500.0], [1800.0, 500.0]),
                  distance_fn=mut.euclidean_distance, steer_fn=mut.euclidean_steer,
                  project_fn=lambda q: np.array([q[0], 0.0]),
                  is_valid_fn=lambda q: True, is_edge_valid_fn=lambda q1, q2: True,
                  options=options)
    for seed in range(5):
        result = mut.cbirrt(start, goal, **kwargs, rng=np.random.default_rng(seed))
        assert result.success
        assert result.num_iterations <= 5


def test_stall_stops_are_off_by_default_and_stop_a_blocked_root():
    """A goal that no step can leave (every projection near it fails): with a stall limit the
    planner gives up early ("stalled"), by counts; without one it runs to max_iterations."""
    goal = np.array([9.0, 9.0])

    def project(q):
        return None if np.linalg.norm(q - goal) < 3.0 else q

    kwargs = _wall_problem(max_iterations=300, try_direct_connection=False)
    kwargs["project_fn"] = project
    default = mut.cbirrt(WALL_START, goal, **kwargs, rng=np.random.default_rng(0))
    assert not default.success and default.reason == "max_iterations"
    assert default.longest_stalls[1] == 300  # the goal tree never grew
    base = kwargs["options"].__dict__
    kwargs["options"] = mut.CbirrtOptions(**{**base, "one_tree_stall_iterations": 50})
    stalled = mut.cbirrt(WALL_START, goal, **kwargs, rng=np.random.default_rng(0))
    assert not stalled.success and stalled.reason == "stalled"
    assert stalled.num_iterations == 50
    # The start tree keeps growing: "both trees stopped" does not apply.
    kwargs["options"] = mut.CbirrtOptions(**{**base, "stall_iterations": 50})
    both = mut.cbirrt(WALL_START, goal, **kwargs, rng=np.random.default_rng(0))
    assert both.reason == "max_iterations" and both.longest_stalls[2] < 50


def test_approach_stop_ends_trees_that_grow_apart_and_leaves_others_bitwise():
    """A wall across the whole box: both trees keep growing (no growth stall) but can never
    come closer than the wall's width; the approach stop ends that by counts. A plan that
    connects before the stop fires is bitwise the plan without it."""
    full_lo, full_hi = np.array([4.0, -1.0]), np.array([6.0, 11.0])
    kwargs = _wall_problem(max_iterations=400, try_direct_connection=False)
    kwargs["is_valid_fn"] = lambda q: _in_box(q, BOX_LO, BOX_HI) and not _in_box(
        q, full_lo, full_hi)
    kwargs["is_edge_valid_fn"] = lambda a, b: not _segment_hits_box(a, b, full_lo, full_hi)
    goal = np.array([9.0, 5.0])
    default = mut.cbirrt(WALL_START, goal, **kwargs, rng=np.random.default_rng(0))
    assert default.reason == "max_iterations" and default.longest_stalls[2] < 50
    assert default.longest_approach_stall > 100
    base = kwargs["options"].__dict__
    kwargs["options"] = mut.CbirrtOptions(**{**base, "approach_stall_iterations": 100})
    stopped = mut.cbirrt(WALL_START, goal, **kwargs, rng=np.random.default_rng(0))
    assert stopped.reason == "stalled" and stopped.num_iterations < 400
    # The wall with its gap: plans connect, and an approach stop longer than their longest
    # run without coming closer changes nothing.
    for seed in range(3):
        free = _wall_problem(try_direct_connection=False)
        plain = mut.cbirrt(WALL_START, WALL_GOAL, **free, rng=np.random.default_rng(seed))
        assert plain.success
        free["options"] = mut.CbirrtOptions(**{**free["options"].__dict__,
                                               "approach_stall_iterations":
                                                   plain.longest_approach_stall + 1})
        again = mut.cbirrt(WALL_START, WALL_GOAL, **free, rng=np.random.default_rng(seed))
        assert again.success and np.array_equal(again.path, plain.path)


def test_stall_options_are_validated():
    for field, value in (("stall_iterations", -1), ("one_tree_stall_iterations", 1.5),
                         ("approach_stall_iterations", -3), ("approach_gain", 0.0),
                         ("approach_gain", 1.5)):
        with pytest.raises(ValueError, match=field):
            mut.CbirrtOptions(step_size=1.0, **{field: value}).validate()
