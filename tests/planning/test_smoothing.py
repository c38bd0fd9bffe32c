"""Tests of ipd_drake.planning.smoothing on tiny 2-D toy problems with fixed seeds."""

import numpy as np
import pytest

import ipd_drake.planning.cbirrt as cbirrt
import ipd_drake.planning.smoothing as mut


def _project_circle(q):
    n = np.linalg.norm(q)
    return None if n < 1e-9 else q / n


def _circle_residual(q):
    return abs(np.linalg.norm(q) - 1.0)


def _circle_callables():
    return dict(distance_fn=cbirrt.euclidean_distance, steer_fn=cbirrt.euclidean_steer,
                project_fn=_project_circle, is_valid_fn=lambda q: True,
                is_edge_valid_fn=lambda q1, q2: True)


def _zig_zag_on_circle():
    """Back and forth along the arc from angle 0 to pi; each edge under 0.2."""
    angles = [0.0]
    while angles[-1] < np.pi - 0.15:
        angles += [angles[-1] + 0.15, angles[-1] + 0.05]
    angles = np.array(angles + [np.pi])
    path = np.stack([np.cos(angles), np.sin(angles)], axis=1)
    path[0] = [1.02, 0.0]  # a slightly off-manifold root, which must survive as is
    return path


def test_path_length():
    path = np.array([[0.0, 0.0], [3.0, 4.0], [3.0, 5.0]])
    assert mut.path_length(path, cbirrt.euclidean_distance) == pytest.approx(6.0)
    assert mut.path_length(path[:1], cbirrt.euclidean_distance) == 0.0


@pytest.mark.parametrize("seed", range(3))
def test_smoothing_shortens_zig_zag_on_circle(seed):
    path = _zig_zag_on_circle()
    result = mut.shortcut_smooth(
        path, **_circle_callables(), step_size=0.2, connection_tolerance=0.1,
        max_iterations=200, max_time_s=600.0, rng=np.random.default_rng(seed))
    assert np.array_equal(result.path[0], path[0])
    assert np.array_equal(result.path[-1], path[-1])
    assert result.length_before == pytest.approx(mut.path_length(path, cbirrt.euclidean_distance))
    assert result.length_after == pytest.approx(
        mut.path_length(result.path, cbirrt.euclidean_distance))
    assert result.length_after < 0.6 * result.length_before
    # Close to the arc length pi (chords are a little shorter; the root adds a little).
    assert result.length_after < np.pi + 0.1
    assert max(_circle_residual(q) for q in result.path[1:]) < 1e-6
    assert np.all(np.linalg.norm(np.diff(result.path, axis=0), axis=1) <= 0.2 + 0.1 + 1e-12)
    assert result.num_shortcuts >= 1 and 1 <= result.iterations <= 200
    assert result.time_s >= 0.0


def test_smoothing_keeps_edges_valid_around_obstacle():
    wall_lo, wall_hi = np.array([4.0, 0.0]), np.array([6.0, 7.0])

    def valid(q):
        return not (np.all(q >= wall_lo) and np.all(q <= wall_hi))

    def edge_valid(q1, q2):
        return all(valid(q) for q in np.linspace(q1, q2, 50))

    # A detour over the wall with zig-zags, every edge valid and at most 0.5 long.
    corners = np.array([[1.0, 1.0], [3.5, 8.0], [6.5, 8.0], [9.0, 1.0]])
    pieces = []
    for a, b in zip(corners[:-1], corners[1:]):
        n = int(np.ceil(np.linalg.norm(b - a) / 0.3)) + 1
        piece = np.linspace(a, b, n)
        piece[1:-1:2] += np.array([0.15, -0.15])
        pieces.append(piece[:-1])
    path = np.concatenate(pieces + [corners[-1:]])
    assert all(edge_valid(q1, q2) for q1, q2 in zip(path[:-1], path[1:]))
    result = mut.shortcut_smooth(
        path, distance_fn=cbirrt.euclidean_distance, steer_fn=cbirrt.euclidean_steer,
        project_fn=lambda q: q, is_valid_fn=valid, is_edge_valid_fn=edge_valid,
        step_size=0.5, connection_tolerance=0.25, max_iterations=100, max_time_s=600.0,
        rng=np.random.default_rng(0))
    assert np.array_equal(result.path[0], path[0]) and np.array_equal(result.path[-1], path[-1])
    assert result.length_after < result.length_before
    assert all(edge_valid(q1, q2) for q1, q2 in zip(result.path[:-1], result.path[1:]))


def test_smoothing_a_planned_path_is_deterministic():
    options = cbirrt.CbirrtOptions(step_size=0.2, max_iterations=2000)
    start, goal = np.array([1.0, 0.0]), np.array([-1.0, 0.0])
    plan = cbirrt.cbirrt(start, goal, sample_fn=lambda rng: rng.uniform(-1.5, 1.5, size=2),
                         **_circle_callables(), options=options, rng=np.random.default_rng(1))
    assert plan.success
    results = [mut.shortcut_smooth(plan.path, **_circle_callables(), step_size=0.2,
                                   connection_tolerance=0.1, max_iterations=50, max_time_s=600.0,
                                   rng=np.random.default_rng(5)) for _ in range(2)]
    assert np.array_equal(results[0].path, results[1].path)
    assert results[0].length_after <= results[0].length_before
    assert np.array_equal(results[0].path[0], start) and np.array_equal(results[0].path[-1], goal)
    assert max(_circle_residual(q) for q in results[0].path) < 1e-6


def test_short_paths_are_returned_unchanged():
    path = np.array([[0.0, 0.0], [1.0, 0.0]])
    result = mut.shortcut_smooth(
        path, distance_fn=cbirrt.euclidean_distance, steer_fn=cbirrt.euclidean_steer,
        project_fn=lambda q: q, is_valid_fn=lambda q: True, is_edge_valid_fn=lambda a, b: True,
        step_size=0.5, connection_tolerance=0.25, max_iterations=10, max_time_s=600.0,
        rng=np.random.default_rng(0))
    assert np.array_equal(result.path, path) and result.iterations == 0


def test_bad_path_raises():
    with pytest.raises(ValueError, match="shape"):
        mut.shortcut_smooth(
            np.zeros(3), distance_fn=cbirrt.euclidean_distance, steer_fn=cbirrt.euclidean_steer,
            project_fn=lambda q: q, is_valid_fn=lambda q: True,
            is_edge_valid_fn=lambda a, b: True, step_size=0.5, connection_tolerance=0.25,
            max_iterations=10, max_time_s=600.0, rng=np.random.default_rng(0))


def _smooth_circle(path, seed, **kwargs):
    options = dict(step_size=0.2, connection_tolerance=0.1, max_iterations=100,
                   shortening_passes=10)
    options.update(kwargs)
    return mut.shortcut_smooth(path, **_circle_callables(), rng=np.random.default_rng(seed),
                               **options)


@pytest.mark.parametrize("seed", range(3))
def test_smoothing_with_shortening_stays_on_the_circle_and_never_lengthens(seed):
    path = _zig_zag_on_circle()
    result = _smooth_circle(path, seed)
    assert np.array_equal(result.path[0], path[0]) and np.array_equal(result.path[-1], path[-1])
    assert max(_circle_residual(q) for q in result.path[1:]) < 1e-6
    assert result.length_after <= result.length_before
    assert result.length_after < np.pi + 0.1
    # The edges stay at most a planner step long (the last one of a shortcut may add the reach).
    assert np.all(np.linalg.norm(np.diff(result.path, axis=0), axis=1) <= 0.2 + 0.1 + 1e-12)


def test_smoothing_is_deterministic_and_ignores_the_clock(monkeypatch):
    path = _zig_zag_on_circle()
    first = _smooth_circle(path, 7)
    # A clock that jumps an hour per reading: counted budgets must not notice.
    clock = iter(range(0, 10**9, 3600))
    monkeypatch.setattr(mut.time, "perf_counter", lambda: float(next(clock)))
    second = _smooth_circle(path, 7)
    assert np.array_equal(first.path, second.path)
    assert (first.iterations, first.num_shortcuts) == (second.iterations, second.num_shortcuts)


def test_smoothing_stops_early_when_nothing_can_pay():
    path = np.linspace([0.0, 0.0], [2.0, 0.0], 11)  # already straight
    result = mut.shortcut_smooth(
        path, distance_fn=cbirrt.euclidean_distance, steer_fn=cbirrt.euclidean_steer,
        project_fn=lambda q: q, is_valid_fn=lambda q: True, is_edge_valid_fn=lambda a, b: True,
        step_size=0.5, connection_tolerance=0.25, max_iterations=1000, shortening_passes=5,
        rng=np.random.default_rng(0))
    assert result.iterations == 0
    assert result.length_after == pytest.approx(2.0)


def test_elastic_shortening_pulls_a_bent_path_taut_on_the_circle():
    angles = np.linspace(0.0, np.pi / 2, 9)
    path = np.stack([np.cos(angles), np.sin(angles)], axis=1)
    path[1:-1] *= 1.0 + 0.3 * (np.arange(1, 8) % 2)[:, None]  # every other point off, outside
    path[1:-1] = path[1:-1] / np.linalg.norm(path[1:-1], axis=1)[:, None]  # back on, bunched
    path[3] = [np.cos(1.2), np.sin(1.2)]  # a backward jump along the arc
    before = mut.path_length(path, cbirrt.euclidean_distance)
    result = mut.elastic_shorten(path, **_circle_callables(), step_size=0.05, max_passes=50)
    assert np.array_equal(result.path[0], path[0]) and np.array_equal(result.path[-1], path[-1])
    assert max(_circle_residual(q) for q in result.path) < 1e-6
    after = mut.path_length(result.path, cbirrt.euclidean_distance)
    assert after < before
    assert after < np.pi / 2 + 1e-3   # the arc length, up to the chords' shortfall
    assert result.num_moved > 0


def test_elastic_shortening_does_not_retry_a_waypoint_that_could_not_move():
    """A waypoint whose moves all failed is not tried again while it and its neighbours stay
    as they are: the same path as trying it every pass, with fewer projections."""
    def valid(q):
        return np.linalg.norm(q - np.array([1.0, 0.0])) > 0.5

    def edge_valid(a, b):
        return all(valid(q) for q in np.linspace(a, b, 20))

    calls = []

    def project(q):
        calls.append(np.array(q))
        return q

    path = np.array([[0.0, 0.0], [0.3, 0.45], [0.6, 0.9], [1.0, 0.95], [1.4, 0.9],
                     [1.7, 0.45], [2.0, 0.0]])
    kwargs = dict(distance_fn=cbirrt.euclidean_distance, steer_fn=cbirrt.euclidean_steer,
                  is_valid_fn=valid, is_edge_valid_fn=edge_valid, step_size=0.3, max_passes=30)
    result = mut.elastic_shorten(path, project_fn=project, **kwargs)
    assert result.passes >= 2
    assert len({q.tobytes() for q in calls}) == len(calls)  # no candidate projected twice
    assert all(edge_valid(a, b) for a, b in zip(result.path[:-1], result.path[1:]))


def test_elastic_shortening_keeps_clear_of_an_obstacle():
    def valid(q):
        return np.linalg.norm(q - np.array([1.0, 0.0])) > 0.5

    def edge_valid(a, b):
        return all(valid(q) for q in np.linspace(a, b, 20))

    path = np.array([[0.0, 0.0], [0.6, 0.9], [1.4, 0.9], [2.0, 0.0]])
    result = mut.elastic_shorten(
        path, distance_fn=cbirrt.euclidean_distance, steer_fn=cbirrt.euclidean_steer,
        project_fn=lambda q: q, is_valid_fn=valid, is_edge_valid_fn=edge_valid, step_size=0.3,
        max_passes=30)
    after = mut.path_length(result.path, cbirrt.euclidean_distance)
    assert after < mut.path_length(path, cbirrt.euclidean_distance)
    assert all(edge_valid(a, b) for a, b in zip(result.path[:-1], result.path[1:]))


def _blocked_near_the_top(q):
    """Invalid on a short arc of the unit circle (and just outside it) around angle pi / 2."""
    angle = float(np.arctan2(q[1], q[0]))
    return not (np.linalg.norm(q) > 0.9999 and abs(angle - np.pi / 2) < 0.03)


def _densify_over_the_blocked_arc(within_fn):
    """One chord from angle pi/2 - 0.1 to pi/2 + 0.1 (valid: it passes inside the circle),
    densified every 0.05: the middle point's projection is on the blocked arc."""
    angles = np.array([np.pi / 2 - 0.1, np.pi / 2 + 0.1])
    path = np.stack([np.cos(angles), np.sin(angles)], axis=1)

    def edge_valid(a, b):
        return all(_blocked_near_the_top(a + f * (b - a)) for f in np.linspace(0.0, 1.0, 41))

    return path, mut.densify_on_manifold(
        path, distance_fn=cbirrt.euclidean_distance, steer_fn=cbirrt.euclidean_steer,
        project_fn=_project_circle, is_edge_valid_fn=edge_valid,
        is_valid_fn=_blocked_near_the_top, max_step=0.05, within_fn=within_fn)


def test_densification_keeps_an_edge_whose_projection_collides_without_within_fn():
    path, result = _densify_over_the_blocked_arc(None)
    assert result.num_edges_kept == 1 and result.num_chord_points == 0
    assert np.array_equal(result.path, path)


def test_densification_takes_a_point_toward_the_chord_within_the_real_constraint():
    """The segment's own constraint is a band of half-width 0.003 around the circle: the
    chord's middle point (radius cos 0.1 = 0.995) is outside it, the point half-way to its
    projection (on the blocked arc) is inside and collision-free, and is taken: the edge is
    not kept. With a band of 0.001 none of them is within, and the edge is kept."""
    def within(band):
        return lambda q: abs(float(np.linalg.norm(q)) - 1.0) <= band

    path, result = _densify_over_the_blocked_arc(within(0.003))
    assert result.num_edges_kept == 0 and result.num_chord_points == 1
    assert result.path.shape[0] == 5
    assert np.array_equal(result.path[0], path[0]) and np.array_equal(result.path[-1], path[-1])
    assert all(within(0.003)(q) and _blocked_near_the_top(q) for q in result.path)
    radii = np.linalg.norm(result.path, axis=1)
    assert np.sum(np.abs(radii - 1.0) < 1e-12) == 4  # the others are projected
    assert radii[2] == pytest.approx(0.5 * (1.0 + np.cos(0.1)), abs=1e-12)
    _, narrow = _densify_over_the_blocked_arc(within(0.001))
    assert narrow.num_edges_kept == 1 and narrow.num_chord_points == 0


def test_densification_checks_short_edges_when_asked():
    """An edge no point is inserted into (shorter than max_step) is taken as it is, unless
    check_every_edge: then it is checked, and one in collision is re-stepped around the
    blocked arc's neighbourhood or kept (counted)."""
    angles = np.array([np.pi / 2 - 0.02, np.pi / 2 + 0.02])
    path = np.stack([np.cos(angles), np.sin(angles)], axis=1)

    def edge_valid(a, b):
        return all(_blocked_near_the_top(a + f * (b - a)) for f in np.linspace(0.0, 1.0, 41))

    kwargs = dict(distance_fn=cbirrt.euclidean_distance, steer_fn=cbirrt.euclidean_steer,
                  project_fn=_project_circle, is_edge_valid_fn=edge_valid,
                  is_valid_fn=_blocked_near_the_top, max_step=0.05)
    assert mut.densify_on_manifold(path, **kwargs).num_edges_kept == 0
    checked = mut.densify_on_manifold(path, **kwargs, check_every_edge=True)
    assert checked.num_edges_kept == 1 and np.array_equal(checked.path, path)
    free = np.stack([np.cos(angles + 1.0), np.sin(angles + 1.0)], axis=1)
    assert np.array_equal(mut.densify_on_manifold(free, **kwargs, check_every_edge=True).path,
                          free)
