import math

import numpy as np
import pytest

import ipd_drake.domains.planar.world as mut
from ipd_drake.manifolds.constraints import finite_difference_jacobian, is_satisfied


@pytest.fixture
def domain():
    return mut.PlanarDomain()


def test_screen_world_round_trip():
    s = np.array([[405.0, 105.0, 315.0], [1205.0, 500.0, 360.0], [10.0, 990.0, 90.0]])
    w = mut.screen_to_world(s)
    np.testing.assert_allclose(w[:, 1], 1000.0 - s[:, 1])
    assert np.all(w[:, 2] > -np.pi) and np.all(w[:, 2] <= np.pi)
    np.testing.assert_allclose(mut.world_to_screen(w)[:, :2], s[:, :2])
    np.testing.assert_allclose(np.mod(mut.world_to_screen(w)[:, 2], 360), np.mod(s[:, 2], 360))


def test_heading_convention_matches_the_published_formula(domain):
    # The authors: theta = 360 - atan2(ty - y, tx - x) in screen axes, degrees.
    x, y_screen = 600.0, 105.0
    theta_screen = 360 - math.degrees(math.atan2(500 - y_screen, 805 - x))
    q = mut.screen_to_world(np.array([x, y_screen, theta_screen]))
    assert abs(domain.heading.value(q)[0]) < 1e-12


def test_constraint_geometry_in_world_frame(domain):
    assert domain.c2_y_values == (895.0, 295.0)
    top = np.array([405.0, 895.0, domain.heading.heading(405.0, 895.0)])
    assert is_satisfied(domain.constraint_for_set((1, 2)), top)
    assert is_satisfied(domain.constraint_for_set((2, 3)),
                        np.array([1205.0, 895.0, domain.heading.heading(1205.0, 895.0)]))
    bottom_corner = np.array([1205.0, 295.0, domain.heading.heading(1205.0, 295.0)])
    assert not is_satisfied(domain.constraint_for_set((2, 3)), bottom_corner)
    assert is_satisfied(domain.constraint_for_set((3,)), domain.goal)


@pytest.mark.parametrize("ids", [(1,), (2,), (3,), (1, 2), (2, 3)])
def test_jacobians_match_finite_differences(domain, ids):
    c = domain.constraint_for_set(ids)
    gen = np.random.default_rng(7)
    for _ in range(30):
        q = gen.uniform([300.0, 150.0, -3.0], [1300.0, 950.0, 3.0])
        if abs(q[1] - 595.0) < 2:  # equidistant from both green lines: residual jumps
            continue
        J = c.jacobian(q)
        assert J.shape == (c.codim, 3)
        np.testing.assert_allclose(J, finite_difference_jacobian(c.value, q, h=1e-5), atol=1e-5)


def test_intersection_pieces(domain):
    pieces = domain.intersection_pieces((1, 2))
    assert [p.label for p in pieces] == ["top", "bottom"]
    assert pieces[0].xy_box == ((405.0, 405.0), (895.0, 895.0))
    assert all(p.heading for p in pieces)
    assert [p.label for p in domain.intersection_pieces((2, 3))] == ["top"]
    assert domain.intersection_pieces((1, 3)) == []
    with pytest.raises(ValueError, match="no constraint id"):
        domain.constraint_for_set((4,))


def test_steer_and_distance_wrap_heading(domain):
    a = np.array([0.0, 0.0, 3.1])
    b = np.array([0.0, 0.0, -3.1])
    d = domain.distance(a, b[None])[0]
    assert d == pytest.approx(domain.theta_weight_px_per_rad * (2 * np.pi - 6.2))
    mid = domain.steer(a, b, d / 2)
    assert abs(abs(mid[2]) - np.pi) < 1e-9
    assert np.array_equal(domain.steer(a, b, 10 * d), b)


def _reference_distance(domain, q, Q):
    # The distance as first written (np.atleast_2d, wrap_angle on the heading column).
    d = np.atleast_2d(Q) - q
    d[:, 2] = domain.theta_weight_px_per_rad * mut.wrap_angle(d[:, 2])
    return np.sqrt(np.einsum("ij,ij->i", d, d))


def test_fast_paths_give_the_same_numbers(domain):
    """The inner loops' inline forms (distance, wrap, constraint values and Jacobians, the
    batched values and bounds checks) agree bit for bit with their one-call definitions."""
    from ipd_drake.domains.planar.problem import PlanarProblem
    from ipd_drake.manifolds.constraints import band_residual, band_slope

    rng = np.random.default_rng(4)
    Q = np.column_stack([rng.uniform(-50, 1850, 300), rng.uniform(-50, 1050, 300),
                         rng.uniform(-7, 7, 300)])
    Q[:20, 2] = rng.uniform(-np.pi, np.pi, 20)
    for q in Q[:40]:
        assert np.array_equal(domain.distance(q, Q), _reference_distance(domain, q, Q))
        assert np.array_equal(domain.distance(q, Q[0]), _reference_distance(domain, q, Q[0]))
        assert domain.wrap(q)[2] == mut.wrap_angle(float(q[2]))
    assert np.array_equal(domain.wrap(Q), np.array([domain.wrap(q) for q in Q]))
    c1, c2 = domain.constraints[1], domain.constraints[2]
    for q in Q:
        assert np.array_equal(c1.value(q), [q[0] - c1.value_px,
                                            band_residual(q[1], c1.lo, c1.hi)])
        assert c1.jacobian(q)[1, 1] == band_slope(q[1], c1.lo, c1.hi)
        piece = int(np.argmin(np.abs(c2.y_values - q[1])))
        assert c2.nearest_piece(q) == piece
        expected = [q[1] - c2.y_values[piece], band_residual(q[0], c2.lo, c2.hi),
                    domain.heading.value(q)[0]]
        assert np.array_equal(c2.value(q), expected)
        assert np.array_equal(c2.jacobian(q)[2], domain.heading.jacobian(q)[0])
    for c in domain.constraints.values():
        assert np.array_equal(c.values_unchecked(Q), np.array([c.value(q) for q in Q]))
    problem = PlanarProblem(domain)
    assert problem.are_valid(Q).tolist() == [problem.is_valid(q) for q in Q]
