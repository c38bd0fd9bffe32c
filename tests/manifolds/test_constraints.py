import numpy as np
import pytest

import ipd_drake.manifolds.constraints as mut
import ipd_drake.manifolds.projection as projection


class Circle:
    """|q| = 1 in 2-D."""

    ambient_dim = 2
    codim = 1
    tolerance = np.array([1e-3])

    def value(self, q):
        return np.array([np.hypot(*q) - 1.0])

    def jacobian(self, q):
        return (q / np.hypot(*q))[None, :]


def test_protocol_and_projection():
    c = Circle()
    assert isinstance(c, mut.ManifoldConstraint)
    r = projection.project(np.array([2.0, 1.0]), c)
    assert r.success and abs(np.hypot(*r.q) - 1.0) <= 0.01 * 1e-3
    assert mut.is_satisfied(c, r.q)


def test_step_fraction_takes_that_share_of_the_step():
    c = Circle()
    one = projection.project(np.array([3.0, 0.0]), c,
                      options=projection.ProjectionOptions(max_iterations=1, step_fraction=0.25))
    # One Gauss-Newton step from (3, 0) lands on (1, 0); a quarter of it on (2.5, 0).
    np.testing.assert_allclose(one.q, [2.5, 0.0], atol=1e-6)
    full = projection.project(np.array([3.0, 0.0]), c)
    quarter = projection.project(np.array([3.0, 0.0]), c,
                          options=projection.ProjectionOptions(step_fraction=0.25))
    assert full.success and quarter.success and quarter.iterations > full.iterations


def test_projection_respects_box_and_reports_failure():
    c = Circle()
    r = projection.project(np.array([2.0, 0.0]), c, lower=np.array([1.5, -1.0]),
                    upper=np.array([3.0, 1.0]))
    assert not r.success and r.reason
    assert np.all(r.q >= [1.5, -1.0])


def test_stacked_and_unconstrained():
    u = mut.Unconstrained(2)
    assert mut.combine([], 2).codim == 0
    assert mut.combine([Circle()], 2).codim == 1
    s = mut.combine([Circle(), Circle()], 2)
    assert s.codim == 2 and s.tolerance.shape == (2,)
    assert u.value(np.zeros(2)).shape == (0,)
    assert projection.project(np.ones(2), u).success
    with pytest.raises(ValueError):
        mut.StackedConstraint([])


def test_band_residual_and_slope():
    g = np.array([-1.0, 0.5, 3.0])
    np.testing.assert_allclose(mut.band_residual(g, 0.0, 1.0), [-1.0, 0.0, 2.0])
    np.testing.assert_allclose(mut.band_slope(g, 0.0, 1.0), [1.0, 0.0, 1.0])
    assert mut.band_residual(2.0, 0.0, 1.0) == 1.0 and mut.band_slope(0.5, 0.0, 1.0) == 0.0


class Plane3:
    """q0 + q1 + q2 = 1 in 3-D."""

    ambient_dim = 3
    codim = 1
    tolerance = np.array([1e-3])

    def value(self, q):
        return np.array([q.sum() - 1.0])

    def jacobian(self, q):
        return np.ones((1, 3))


def test_moving_coordinates_projection_leaves_fixed_coordinates_bitwise_unchanged():
    moving = np.array([True, False, True])
    dut = mut.MovingCoordinatesConstraint(Plane3(), moving)
    assert isinstance(dut, mut.ManifoldConstraint)
    assert dut.codim == 1 and dut.ambient_dim == 3
    q0 = np.array([0.3, 0.123456789, 2.0])
    np.testing.assert_array_equal(dut.jacobian(q0), [[1.0, 0.0, 1.0]])
    np.testing.assert_array_equal(dut.value(q0), Plane3().value(q0))
    r = projection.project(q0, dut)
    assert r.success and abs(r.q.sum() - 1.0) <= 1e-5
    assert r.q[1] == q0[1]  # bitwise
    # The minimum-norm step over the moving coordinates splits the correction evenly.
    assert r.q[0] - q0[0] == pytest.approx(r.q[2] - q0[2])


def test_moving_coordinates_cannot_satisfy_a_residual_of_fixed_coordinates():
    dut = mut.MovingCoordinatesConstraint(Plane3(), np.array([False, False, False]))
    r = projection.project(np.array([1.0, 1.0, 1.0]), dut)
    assert not r.success
    np.testing.assert_array_equal(r.q, [1.0, 1.0, 1.0])


def test_moving_coordinates_mask_is_checked():
    with pytest.raises(ValueError, match="bool mask"):
        mut.MovingCoordinatesConstraint(Plane3(), np.array([1, 0, 1]))
    with pytest.raises(ValueError, match="bool mask"):
        mut.MovingCoordinatesConstraint(Plane3(), np.array([True, False]))


def test_solve_is_numpys_solve_bit_for_bit():
    from ipd_drake.manifolds.projection import _solve

    rng = np.random.default_rng(3)
    for n in (1, 2, 3, 4, 6):
        for _ in range(200):
            J = rng.normal(size=(n, 7))
            A = J @ J.T
            A.flat[:: n + 1] += 1e-6
            r = rng.normal(size=n)
            assert np.array_equal(_solve(A, r), np.linalg.solve(A, r))
    singular = np.zeros((2, 2))
    np.testing.assert_allclose(_solve(singular, np.ones(2)), np.zeros(2))


def test_clip_ufunc_is_np_clip():
    from ipd_drake.manifolds.constraints import clip_ufunc

    rng = np.random.default_rng(4)
    lo, hi = -np.ones(5), np.ones(5)
    for _ in range(50):
        q = rng.normal(0.0, 2.0, 5)
        assert np.array_equal(clip_ufunc(q, lo, hi), np.clip(q, lo, hi))
