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
        result = plan(setup, seed, method="OO", sampling=sampling)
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
    a = plan(setup, 11, method="OO", sampling="uniform")
    b = plan(setup, 11, method="OO", sampling="uniform")
    assert np.array_equal(a.path, b.path)
    assert [p.q.tobytes() for p in a.intersection_points] == [
        p.q.tobytes() for p in b.intersection_points]


def test_co_falls_into_the_trap_and_says_where(setup):
    failures = [plan(setup, s, method="CO", sampling="biased") for s in range(12)]
    failed = [r for r in failures if not r.success]
    assert failed, "CO should pick the bottom intersection in some trials"
    for r in failed:
        assert r.failure_reason.startswith("segment ")
        assert "max_iterations" in r.failure_reason


def test_kf_points_are_off_manifold_roots(setup):
    result = plan(setup, 3, method="KF", sampling="biased")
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
