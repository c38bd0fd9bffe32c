"""Tests of ipd_drake.planning.segment.plan_segment's post-processing on a 2-D circle."""

import dataclasses

import numpy as np
import pytest

import ipd_drake.planning.cbirrt as cbirrt
import ipd_drake.planning.segment as mut
import ipd_drake.planning.smoothing as smoothing


def _callables():
    def project(q):
        n = np.linalg.norm(q)
        return None if n < 1e-9 else q / n

    return mut.SegmentCallables(
        sample_fn=lambda rng: rng.uniform(-1.5, 1.5, size=2),
        distance_fn=cbirrt.euclidean_distance, steer_fn=cbirrt.euclidean_steer,
        project_fn=project, is_valid_fn=lambda q: True, is_edge_valid_fn=lambda a, b: True)


def _plan(smoothing=None, seed=3):
    planner = mut.CbirrtPlanner(cbirrt.CbirrtOptions(step_size=0.2, max_iterations=2000,
                                                     connection_tolerance=0.05))
    return mut.plan_segment(np.array([1.0, 0.0]), np.array([-1.0, 0.0]), _callables(),
                            planner=planner, smoothing=smoothing,
                            rng=np.random.default_rng(seed))


def test_default_post_processing_is_counted_and_densified():
    options = mut.default_smoothing(mut.CbirrtPlanner(cbirrt.CbirrtOptions(
        step_size=0.2, connection_tolerance=0.05)))
    assert options.iterations > 0 and options.densify_step == pytest.approx(0.05)
    outcome = _plan()
    assert outcome.success
    path = outcome.path
    assert np.array_equal(path[0], [1.0, 0.0]) and np.array_equal(path[-1], [-1.0, 0.0])
    # Densified: projection may stretch an interpolated step a little on the curve.
    assert np.all(np.linalg.norm(np.diff(path, axis=0), axis=1) <= 1.25 * 0.05)
    assert np.max(np.abs(np.linalg.norm(path, axis=1) - 1.0)) < 1e-9
    # Never longer than the planner's path (densifying a circle's chords adds a little).
    length = float(np.sum(np.linalg.norm(np.diff(path, axis=0), axis=1)))
    planned = float(np.sum(np.linalg.norm(np.diff(outcome.result.path, axis=0), axis=1)))
    assert length <= planned * 1.01


def test_the_budget_does_not_change_the_plan():
    outcomes = [_plan(mut.SmoothingOptions(iterations=budget)) for budget in (0, 5, 100)]
    for outcome in outcomes[1:]:
        assert np.array_equal(outcome.result.path, outcomes[0].result.path)
    lengths = [float(np.sum(np.linalg.norm(np.diff(o.path, axis=0), axis=1)))
               for o in outcomes]
    assert lengths[2] <= lengths[1] <= lengths[0]


def test_smoothing_options_reject_bad_counts():
    with pytest.raises(ValueError, match="shortening_passes"):
        mut.SmoothingOptions(shortening_passes=-1).validate()
    with pytest.raises(ValueError, match="iterations"):
        mut.SmoothingOptions(iterations=1.5).validate()


def test_an_edge_densification_cannot_put_on_the_manifold_fails_the_segment():
    """Two short arcs of the circle are blocked; the planner's chords (0.2 long) step over them
    inside the circle, but no motion along the circle passes: densification has to keep such an
    edge, and the segment fails (unless fail_on_kept_edges is off)."""
    def valid(q):
        angle = abs(float(np.arctan2(q[1], q[0])))
        return not (np.linalg.norm(q) > 0.9999 and abs(angle - np.pi / 2) < 0.03)

    def edge_valid(a, b):
        return all(valid(a + f * (b - a)) for f in np.linspace(0.0, 1.0, 21))

    callables = dataclasses.replace(_callables(), is_valid_fn=valid, is_edge_valid_fn=edge_valid)
    planner = mut.CbirrtPlanner(cbirrt.CbirrtOptions(step_size=0.2, max_iterations=2000,
                                                     connection_tolerance=0.05))
    outcomes = {}
    for fail in (True, False):
        smoothing = dataclasses.replace(mut.default_smoothing(planner), fail_on_kept_edges=fail)
        outcomes[fail] = mut.plan_segment(np.array([1.0, 0.0]), np.array([-1.0, 0.0]),
                                          callables, planner=planner, smoothing=smoothing,
                                          rng=np.random.default_rng(3))
    assert outcomes[False].success
    kept = np.linalg.norm(np.diff(outcomes[False].path, axis=0), axis=1).max()
    assert kept > 0.1
    assert not outcomes[True].success
    assert "densification kept an edge" in outcomes[True].result.reason


def test_a_kept_edge_at_an_off_manifold_root_does_not_fail_the_segment():
    """An edge into a root off the circle (a KF point) leaves the manifold by necessity: no
    replan changes that, so densification's keeping it does not count; kept edges elsewhere,
    or at roots on the manifold, still do."""
    def dense(kept):
        return smoothing.DensifyResult(np.zeros((4, 2)), 0, 0, len(kept), 0, tuple(kept))

    on = lambda q: abs(np.linalg.norm(q) - 1.0) < 1e-6  # noqa: E731
    callables = dataclasses.replace(_callables(), within_fn=on)
    path = np.array([[1.0, 0.0], [0.0, 1.0], [-1.0, 0.0], [-1.3, 0.0]])  # goal off the circle
    assert mut.counted_kept_edges(dense([2]), path, callables) == 0
    assert mut.counted_kept_edges(dense([0, 2]), path, callables) == 1
    assert mut.counted_kept_edges(dense([1]), path, callables) == 1
    on_path = path.copy()
    on_path[-1] = [0.0, -1.0]
    assert mut.counted_kept_edges(dense([2]), on_path, callables) == 1
    start_off = path[::-1]
    assert mut.counted_kept_edges(dense([0]), start_off, callables) == 0
    one_edge = np.array([[1.0, 0.0], [-1.3, 0.0]])
    assert mut.counted_kept_edges(dense([0]), one_edge, callables) == 0
    no_within = _callables()
    assert mut.counted_kept_edges(dense([2]), path, no_within) == 1


def _length(path):
    return float(np.sum(np.linalg.norm(np.diff(path, axis=0), axis=1)))


def test_a_detour_is_planned_again_and_the_shortest_plan_kept():
    """Every plan of the half circle is longer than the threshold (1 x the distance, no
    slack), so all replans run: the kept plan is the shortest of them, the same for any
    budget, and the first plan is the one without replans."""
    planner = mut.CbirrtPlanner(cbirrt.CbirrtOptions(step_size=0.2, max_iterations=2000,
                                                     connection_tolerance=0.05))
    base = dataclasses.replace(mut.default_smoothing(planner), detour_ratio=1.0,
                               detour_slack=0.0)
    outcomes = {(replans, budget): _plan(dataclasses.replace(base, detour_replans=replans,
                                                             iterations=budget))
                for replans in (0, 3) for budget in (0, 100)}
    assert all(o.success for o in outcomes.values())
    assert np.array_equal(outcomes[3, 0].result.path, outcomes[3, 100].result.path)
    assert _length(outcomes[3, 0].result.path) <= _length(outcomes[0, 0].result.path)
    again = _plan(dataclasses.replace(base, detour_replans=3))
    assert np.array_equal(again.path, outcomes[3, 100].path)
    # A threshold every plan meets: one plan, as without replans.
    loose = _plan(dataclasses.replace(base, detour_replans=3, detour_ratio=10.0))
    assert np.array_equal(loose.path, _plan(base).path)


def test_a_stall_stop_for_detour_replans_only_drops_replans():
    """The detour replans' stall stop never touches the first plan: one that never fires
    (longer than any replan's iterations) changes nothing bitwise, and with the shortest stop
    the segment still succeeds, no longer than its first plan (a stalled replan is dropped)."""
    planner = mut.CbirrtPlanner(cbirrt.CbirrtOptions(step_size=0.2, max_iterations=2000,
                                                     connection_tolerance=0.05,
                                                     try_direct_connection=False))
    base = dataclasses.replace(mut.default_smoothing(planner), detour_ratio=1.0,
                               detour_slack=0.0, detour_replans=3)
    plain = mut.plan_segment(np.array([1.0, 0.0]), np.array([-1.0, 0.0]), _callables(),
                             planner=planner, smoothing=base, rng=np.random.default_rng(3))
    never = mut.plan_segment(np.array([1.0, 0.0]), np.array([-1.0, 0.0]), _callables(),
                             planner=planner, smoothing=dataclasses.replace(
                                 base, detour_replan_stall=10_000),
                             rng=np.random.default_rng(3))
    assert np.array_equal(never.path, plain.path)
    first = mut.plan_segment(np.array([1.0, 0.0]), np.array([-1.0, 0.0]), _callables(),
                             planner=planner, smoothing=dataclasses.replace(
                                 base, detour_replans=0), rng=np.random.default_rng(3))
    at_once = mut.plan_segment(np.array([1.0, 0.0]), np.array([-1.0, 0.0]), _callables(),
                               planner=planner, smoothing=dataclasses.replace(
                                   base, detour_replan_stall=1), rng=np.random.default_rng(3))
    assert at_once.success
    assert _length(at_once.result.path) <= _length(first.result.path)


def test_smoothing_options_reject_bad_detour_settings():
    with pytest.raises(ValueError, match="detour_replans"):
        mut.SmoothingOptions(detour_replans=-1).validate()
    with pytest.raises(ValueError, match="detour_ratio"):
        mut.SmoothingOptions(detour_ratio=-0.5).validate()
    with pytest.raises(ValueError, match="detour_replan_stall"):
        mut.SmoothingOptions(detour_replan_stall=-1).validate()


def test_a_failed_plan_is_started_again():
    """The top of the circle is blocked, so the path goes round the bottom; with 2 iterations
    the planner fails for seed 2, and succeeds with the next draws when started again. A
    first plan that succeeds is what failure_replans leaves alone."""
    def valid(q):
        return not abs(float(np.arctan2(q[1], q[0])) - np.pi / 2) < 0.5

    def edge_valid(a, b):
        return all(valid(a + f * (b - a)) for f in np.linspace(0.0, 1.0, 21))

    callables = dataclasses.replace(_callables(), is_valid_fn=valid, is_edge_valid_fn=edge_valid)
    planner = mut.CbirrtPlanner(cbirrt.CbirrtOptions(step_size=0.2, max_iterations=2,
                                                     connection_tolerance=0.05))

    def plan(seed, replans):
        smoothing = dataclasses.replace(mut.default_smoothing(planner), failure_replans=replans)
        return mut.plan_segment(np.array([1.0, 0.0]), np.array([-1.0, 0.0]), callables,
                                planner=planner, smoothing=smoothing,
                                rng=np.random.default_rng(seed))

    assert not plan(2, 0).success and plan(2, 0).result.reason == "max_iterations"
    again = plan(2, 10)
    assert again.success and all(valid(q) for q in again.path)
    assert np.array_equal(plan(0, 0).path, plan(0, 10).path)


def test_the_search_uses_the_search_edge_check_and_the_result_is_checked_finely():
    """With search_edge_valid_fn, CBiRRT2's steps use it; the post-processing checks every
    edge of the final path with is_edge_valid_fn."""
    calls = {"search": 0, "fine": []}

    def search(a, b):
        calls["search"] += 1
        return True

    def fine(a, b):
        calls["fine"].append((np.array(a), np.array(b)))
        return True

    callables = dataclasses.replace(_callables(), is_edge_valid_fn=fine,
                                    search_edge_valid_fn=search)
    planner = mut.CbirrtPlanner(cbirrt.CbirrtOptions(step_size=0.2, max_iterations=2000,
                                                     connection_tolerance=0.05))
    outcome = mut.plan_segment(np.array([1.0, 0.0]), np.array([-1.0, 0.0]), callables,
                               planner=planner, rng=np.random.default_rng(3))
    assert outcome.success and calls["search"] > 0
    checked = {(a.tobytes(), b.tobytes()) for a, b in calls["fine"]}
    path = outcome.path
    assert all((a.tobytes(), b.tobytes()) in checked for a, b in zip(path[:-1], path[1:]))
