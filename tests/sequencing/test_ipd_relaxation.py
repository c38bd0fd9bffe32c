import dataclasses

import numpy as np
import pytest

import ipd_drake.sequencing.ipd_relaxation as mut
from ipd_drake.domains.planar.experiment import PlanarEvaluationConfig
from ipd_drake.domains.planar.problem import PlanarProblem
from ipd_drake.domains.planar.synthetic import generate_planar_demonstrations
from ipd_drake.domains.planar.world import PlanarDomain
from ipd_drake.lfd.keyframes import fit_keyframe_model
from ipd_drake.manifolds.constraints import is_satisfied


@pytest.fixture(scope="module")
def setup():
    domain = PlanarDomain()
    demos = generate_planar_demonstrations(3, rng=np.random.default_rng(5))
    model = fit_keyframe_model(demos, feature_map=domain)
    return PlanarProblem(domain), model


def plan(setup, seed, **changes):
    problem, model = setup
    options = dataclasses.replace(PlanarEvaluationConfig().sequencing_options(), **changes)
    return mut.plan_ipd_relaxation(problem, model, problem.goal, options=options,
                                   rng=np.random.default_rng(seed))


@pytest.mark.parametrize("sampling", ["biased", "uniform"])
def test_oo_plan_invariants(setup, sampling):
    problem, model = setup
    for seed in range(3):
        result = plan(setup, seed, ip_method="OO", sampling=sampling)
        assert result.success, result.failure_reason
        assert np.array_equal(result.path[0], problem.start)
        assert np.array_equal(result.path[-1], problem.goal)
        assert len(result.intersection_points) == len(model.constraint_sequence) - 1
        assert result.intersection_points[1].piece == "top"
        # Every waypoint lies within tolerance of its segment's constraint set.
        for q, k in zip(result.path, result.segment_of_waypoint, strict=True):
            c = problem.constraint_for_set(result.constraint_sequence[k])
            assert is_satisfied(c, q), (k, q)
        # Segment ends are the intersection points, exactly.
        for seg, ip in zip(result.segments[:-1], result.intersection_points, strict=True):
            assert np.array_equal(seg.path[-1], ip.q)


def test_same_seed_same_plan(setup):
    a = plan(setup, 11, ip_method="OO", sampling="uniform")
    b = plan(setup, 11, ip_method="OO", sampling="uniform")
    assert np.array_equal(a.path, b.path)
    assert [p.q.tobytes() for p in a.intersection_points] == [
        p.q.tobytes() for p in b.intersection_points]


def test_co_falls_into_the_trap_and_says_where(setup):
    failures = [plan(setup, s, ip_method="CO", sampling="biased") for s in range(12)]
    failed = [r for r in failures if not r.success]
    assert failed, "CO should pick the bottom intersection in some trials"
    for r in failed:
        assert r.failure_reason.startswith("segment ")
        assert "max_iterations" in r.failure_reason


def test_kf_points_are_off_manifold_roots(setup):
    result = plan(setup, 3, ip_method="KF", sampling="biased")
    assert result.success, result.failure_reason
    assert any(p.violation > 1 for p in result.intersection_points)


def test_unreachable_intersection_is_reported(setup):
    """A domain whose blue segment misses both green lines has no (2, 3) intersection."""
    from ipd_drake.domains.planar.world import PlanarDomainConfig

    _, model = setup
    problem = PlanarProblem(PlanarDomain(PlanarDomainConfig(c3_y_screen_range=[300.0, 505.0])))
    result = mut.plan_ipd_relaxation(problem, model, problem.goal,
                                     options=PlanarEvaluationConfig().sequencing_options(),
                                     rng=np.random.default_rng(0))
    assert not result.success
    assert result.failure_reason.startswith("intersection 3 (2, 3)")
    assert "no feasible point" in result.failure_reason


# ----------------------------------------------------------------------------- the remedy
@pytest.fixture(scope="module")
def misled():
    """A model of three demonstrations that all take the bottom green line."""
    from ipd_drake.domains.planar.synthetic import PlanarDemonstratorOptions

    domain = PlanarDomain()
    demos = generate_planar_demonstrations(
        3, rng=np.random.default_rng(5), options=PlanarDemonstratorOptions(misleading_share=1))
    return PlanarProblem(domain), fit_keyframe_model(demos, feature_map=domain)


def remedy(**changes):
    return mut.RemedyOptions(enabled=True, **changes)


def test_misleading_model_dooms_oo_and_the_remedy_recovers(misled):
    problem, _ = misled
    without = plan(misled, 0, ip_method="OO")
    assert not without.success and without.failure_reason.startswith("segment ")
    assert without.intersection_points[1].piece == "bottom"
    fixed = plan(misled, 0, ip_method="OO", remedy=remedy())
    assert fixed.success, fixed.failure_reason
    assert fixed.retries and all(r.startswith(f"retry {k + 1}: ")
                                 for k, r in enumerate(fixed.retries))
    assert fixed.intersection_points[1].piece == "top"
    assert np.array_equal(fixed.path[0], problem.start)
    assert np.array_equal(fixed.path[-1], problem.goal)
    again = plan(misled, 0, ip_method="OO", remedy=remedy())
    assert again.retries == fixed.retries and np.array_equal(again.path, fixed.path)


def test_remedy_changes_nothing_when_the_first_attempt_succeeds(setup):
    a = plan(setup, 4, ip_method="OO")
    b = plan(setup, 4, ip_method="OO", remedy=remedy())
    assert a.success and b.success and not b.retries
    assert np.array_equal(a.path, b.path)


def test_remedy_is_bounded_by_its_retries_and_its_budget(misled):
    capped = plan(misled, 1, ip_method="OO", remedy=remedy(max_retries=1))
    assert not capped.success and len(capped.retries) == 1
    assert "1 retries used up" in capped.failure_reason
    assert "[retry 1: segment " in capped.failure_reason
    # Retries without a count limit, so only the budget can end it. Seed 1 recovers after 5
    # retries (1.5-2.3 s here), so any budget a fast machine could fit them in would make the
    # outcome depend on its speed: a budget below any real work is used up on every machine.
    budget = 1e-9
    timed = plan(misled, 1, ip_method="OO",
                 remedy=remedy(time_budget_s=budget, max_retries=10**9))
    assert not timed.success and f"time budget of {budget:g} s used up" in timed.failure_reason
    # The budget is checked before each segment and each retry: it ends the plan before any
    # segment is planned and before any retry (counts, not the clock's reading).
    assert not timed.retries and timed.failure_reason.startswith("segment 0 ")


def test_remedy_redrawing_the_start_first_is_worse_here(misled):
    """The issue's literal reading (the failed segment's start first) excludes the good top
    corner when the end was the bad pick; the default redraws the end first."""
    start_first = plan(misled, 0, ip_method="OO", remedy=remedy(redraw_first="start"))
    assert not start_first.success


def test_strict_intersection_points_fail_kf_and_leave_oo_alone(setup):
    kf = plan(setup, 3, ip_method="KF", strict_intersection_points=True)
    assert not kf.success
    assert "off the manifold" in kf.failure_reason and "strict" in kf.failure_reason
    a = plan(setup, 3, ip_method="OO")
    b = plan(setup, 3, ip_method="OO", strict_intersection_points=True)
    assert b.success and np.array_equal(a.path, b.path)


def test_bad_remedy_options_are_named():
    with pytest.raises(ValueError, match="remedy.max_retries"):
        mut.RemedyOptions(max_retries=-1).validate()
    with pytest.raises(ValueError, match="remedy.redraw_first"):
        mut.RemedyOptions(redraw_first="middle").validate()
    with pytest.raises(ValueError, match="remedy.time_budget_s"):
        mut.RemedyOptions(time_budget_s=-1.0).validate()  # no clock: a value check
