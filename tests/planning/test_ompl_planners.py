"""Tests for ipd_drake.planning.ompl_planners on tiny numpy band constraints (needs ompl)."""

import numpy as np
import pytest

import ipd_drake.planning.ompl_planners as mut
from ipd_drake.manifolds.constraints import (
    band_residual,
    band_slope,
    finite_difference_jacobian,
    normalized_violation,
)
from ipd_drake.manifolds.projection import project
from ipd_drake.planning.cbirrt import CbirrtOptions, euclidean_distance, euclidean_steer
from ipd_drake.planning.segment import SegmentCallables, make_segment_planner

SPACES = ("projected", "atlas", "tangent-bundle")


class BandConstraint:
    """lower <= g(q) <= upper for a numpy g with its gradient: residual and band form."""

    def __init__(self, nq, g, dg, lower, upper, tolerance=1e-3):
        self.ambient_dim, self.codim = nq, 1
        self._g, self._dg = g, dg
        self.band_lower, self.band_upper = np.array([lower]), np.array([upper])
        self.tolerance = self.band_tolerance = np.array([tolerance])

    def value(self, q):
        return np.array([band_residual(self._g(q), self.band_lower[0], self.band_upper[0])])

    def jacobian(self, q):
        slope = band_slope(self._g(q), self.band_lower[0], self.band_upper[0])
        return slope * self._dg(q)[None, :]

    def band_value(self, q):
        return np.array([self._g(q)])

    def band_jacobian(self, q):
        return self._dg(q)[None, :]


def annulus(r_in=0.8, r_out=1.2):
    """r_in^2 <= |q|^2 <= r_out^2 in the plane: the straight line through the hole is out."""
    return BandConstraint(2, lambda q: float(q @ q), lambda q: 2.0 * q, r_in**2, r_out**2)


def slab(half_width=0.05):
    """|q_z| <= half_width in a 3-D box."""
    return BandConstraint(3, lambda q: float(q[2]), lambda q: np.array([0.0, 0.0, 1.0]),
                          -half_width, half_width)


def make_callables(constraint, lower, upper, is_free=lambda q: True):
    lower, upper = np.asarray(lower, float), np.asarray(upper, float)

    def is_valid(q):
        return bool(np.all(q >= lower) and np.all(q <= upper) and is_free(q))

    def is_edge_valid(q1, q2):
        # checked every 0.05 (OMPL's delta), as a Sawyer's edges are (both 0.05 rad)
        n = max(2, int(np.ceil(np.linalg.norm(q2 - q1) / 0.05)) + 1)
        return all(is_valid(q1 + t * (q2 - q1)) for t in np.linspace(0.0, 1.0, n))

    def project_fn(q):
        result = project(q, constraint, lower=lower, upper=upper)
        return result.q if result.success else None

    return SegmentCallables(
        sample_fn=lambda rng: rng.uniform(lower, upper), distance_fn=euclidean_distance,
        steer_fn=euclidean_steer, project_fn=project_fn, is_valid_fn=is_valid,
        is_edge_valid_fn=is_edge_valid, constraint=constraint, lower=lower, upper=upper)


def planner(space, **kwargs):
    return mut.OmplPlanner(space=space, step_size=0.3, connection_tolerance=0.05,
                           max_time_s=5.0, delta=0.05, **kwargs)


def pillar(q):
    """Free outside a round pillar of radius 0.4 around (x, y) = (0, 0.5) (a round obstacle:
    OMPL checks states every delta and our edges may not cut a corner between two)."""
    return bool(q[0] ** 2 + (q[1] - 0.5) ** 2 > 0.4 ** 2)


@pytest.fixture(autouse=True)
def _needs_ompl():
    if not mut.ompl_available():
        pytest.skip("needs the optional ompl package (pip install 'ompl==2.0.1', the [bench] "
                    "extra)")


def assert_valid_path(path, start, goal, callables, *, exempt_ends=False):
    np.testing.assert_array_equal(path[0], start)
    np.testing.assert_array_equal(path[-1], goal)
    inner = path[1:-1] if exempt_ends else path
    assert max(normalized_violation(callables.constraint, q) for q in inner) <= 1.0 + 1e-6
    assert all(callables.is_valid_fn(q) for q in path)
    assert all(callables.is_edge_valid_fn(a, b) for a, b in zip(path[:-1], path[1:]))


@pytest.mark.parametrize("space", SPACES)
def test_plans_around_an_annulus_same_seed_same_path(space):
    c = annulus()
    callables = make_callables(c, [-1.5, -1.5], [1.5, 1.5])
    start, goal = np.array([1.0, 0.0]), np.array([-1.0, 0.0])
    result = planner(space).plan(start, goal, callables, rng=np.random.default_rng(3))
    assert result.success, result.reason
    assert_valid_path(result.path, start, goal, callables)
    radii = np.linalg.norm(result.path, axis=1)
    assert radii.min() >= 0.8 - 1e-3 and radii.max() <= 1.2 + 1e-3
    # consecutive waypoints are OMPL's geodesic interpolation (about delta apart)
    assert np.linalg.norm(np.diff(result.path, axis=0), axis=1).max() < 0.15
    again = planner(space).plan(start, goal, callables, rng=np.random.default_rng(3))
    np.testing.assert_array_equal(again.path, result.path)


@pytest.mark.parametrize("space", SPACES)
def test_bounds_are_enforced_by_the_validity_check(space):
    # y <= 0.3 closes the upper half of the annulus: the path must go through y < 0
    c = annulus()
    callables = make_callables(c, [-1.5, -1.5], [1.5, 0.3])
    start, goal = np.array([1.0, 0.2]), np.array([-1.0, 0.2])
    for seed in range(3):
        result = planner(space).plan(start, goal, callables, rng=np.random.default_rng(seed))
        assert result.success, result.reason
        assert result.path[:, 1].max() <= 0.3
        assert_valid_path(result.path, start, goal, callables)


@pytest.mark.parametrize("space", SPACES)
def test_plans_in_a_slab_around_a_pillar_with_ends_outside_the_band(space):
    c = slab(0.05)
    callables = make_callables(c, [-1.0, -1.0, -1.0], [1.0, 1.0, 1.0], is_free=pillar)
    # both ends 10 tolerances above the band (like IPD-Relaxation's roots on narrowed bands)
    start, goal = np.array([-0.6, 0.5, 0.06]), np.array([0.6, 0.5, -0.06])
    result = planner(space).plan(start, goal, callables, rng=np.random.default_rng(0))
    assert result.success, result.reason
    assert_valid_path(result.path, start, goal, callables, exempt_ends=True)
    assert np.abs(result.path[:, 1] - 0.5).max() > 0.35  # around the pillar
    # the projected ends are next to the given ones
    assert np.linalg.norm(result.path[1] - start) < 0.02
    assert np.linalg.norm(result.path[-2] - goal) < 0.02


def test_formulations_by_space():
    assert planner("projected").formulation == "residual"
    assert planner("atlas").formulation == planner("tangent-bundle").formulation == "slack"
    c = annulus()
    callables = make_callables(c, [-1.5, -1.5], [1.5, 1.5])
    start, goal = np.array([1.0, 0.0]), np.array([-1.0, 0.0])
    result = planner("projected", formulation="slack").plan(
        start, goal, callables, rng=np.random.default_rng(1))
    assert result.success, result.reason
    assert_valid_path(result.path, start, goal, callables)


@pytest.mark.parametrize("space", SPACES)
def test_unconstrained_segment_and_failures(space):
    from ipd_drake.manifolds.constraints import Unconstrained

    callables = make_callables(Unconstrained(3), [-1.0] * 3, [1.0] * 3, is_free=pillar)
    start, goal = np.array([-0.6, 0.5, 0.0]), np.array([0.6, 0.5, 0.0])
    result = planner(space).plan(start, goal, callables, rng=np.random.default_rng(0))
    assert result.success, result.reason
    assert_valid_path(result.path, start, goal, callables)
    inside_pillar = np.array([0.0, 0.5, 0.0])
    failed = planner(space).plan(start, inside_pillar, callables, rng=np.random.default_rng(0))
    assert not failed.success and failed.reason == "goal invalid"
    with pytest.raises(ValueError, match="constraint and bounds"):
        planner(space).plan(start, goal, make_callables(None, [-1] * 3, [1] * 3),
                            rng=np.random.default_rng(0))


def test_slack_form_rows_jacobian_and_lift():
    c = slab(0.05)
    form = mut.SlackForm(c, slack_span=0.5)
    assert (form.ambient_dim, form.codim) == (4, 1)
    q = np.array([0.1, 0.2, 0.3])  # outside the band: s is clipped to its upper bound
    x = form.lift(q)
    assert form.slack(x)[0] == pytest.approx(0.05)
    assert form.value(x)[0] == pytest.approx((0.3 - 0.05) / 1e-3)
    assert form.slack_inside(x) and not form.on_manifold(x)
    assert form.on_manifold(form.lift(np.array([0.1, 0.2, 0.02])))
    x = np.array([0.1, 0.2, 0.01, 0.3])
    np.testing.assert_allclose(form.jacobian(x), finite_difference_jacobian(form.value, x),
                               atol=1e-6)
    # one-sided band: the sampling range extends past the ends' values
    one_sided = BandConstraint(2, lambda q: float(q[1]), lambda q: np.array([0.0, 1.0]),
                               0.2, np.inf)
    form = mut.SlackForm(one_sided, ends=[np.array([0.0, 0.5]), np.array([0.0, 0.9])],
                         open_band_extent=0.25)
    assert (form.s_lower[0], form.s_upper[0]) == (0.2, pytest.approx(1.15))
    x = form.lift(np.array([0.0, 3.0]))  # beyond the sampling range, still inside the band
    assert form.slack_inside(x) and form.on_manifold(x)
    # without a band form (or formulation="residual"), the residual is the equality
    residual = mut.SlackForm(c, formulation="residual")
    assert residual.ambient_dim == 3 and not residual.uses_band_form
    with pytest.raises(ValueError, match="formulation"):
        mut.SlackForm(c, formulation="soft")


def test_make_segment_planner_builds_the_ompl_adapters():
    options = CbirrtOptions(step_size=0.35, max_time_s=7.0, connection_tolerance=0.05)
    for name, space in mut.SPACES.items():
        p = make_segment_planner(name, options)
        assert isinstance(p, mut.OmplPlanner) and p.space == space and p.name == name
        assert (p.step_size, p.max_time_s, p.delta) == (0.35, 7.0, 0.05)
    with pytest.raises(ValueError, match="unknown"):
        mut.OmplPlanner(space="sphere", step_size=1, connection_tolerance=1, max_time_s=1,
                        delta=1)
