"""Tests for the band form (lower <= g(q) <= upper) of the pose residuals and constraints."""

import math

import numpy as np
import pytest
from pydrake.math import RigidTransform

import ipd_drake.manifolds.pose as mut
from ipd_drake.manifolds.constraints import (
    BandForm,
    StackedConstraint,
    Unconstrained,
    band_violation,
    finite_difference_jacobian,
    normalized_violation,
)
from ipd_drake.manifolds.tsr import Tsr, rotation_from_quaternion_xyzw
from ipd_drake.robots import sawyer, scenes

INF = math.inf
FREE = (-INF, INF)
FREE_ANGLE = (-math.pi, math.pi)
R_REF = rotation_from_quaternion_xyzw([0.724142324757704, -0.011632070356660449,
                                       0.687893404040879, 0.047804321047140386])
CUP_AXIS_E = R_REF.inverse().multiply(np.array([0.0, 0.0, 1.0]))


@pytest.fixture(scope="module")
def kinematics():
    diagram = scenes.build_robot_diagram(scene_text=sawyer.SAWYER_ALONE_DIRECTIVES)
    return sawyer.SawyerKinematics(diagram.plant())


def _constraints(kinematics):
    """One constraint per residual kind, and all of them on one frame (the pouring set)."""
    tilt = mut.TiltConeResidual(CUP_AXIS_E, 0.12, 1e-3)
    disc = mut.HorizontalDiscResidual((0.678, -0.336), 0.075, 1e-3)
    upright = mut.TsrResidual(Tsr(None, RigidTransform(R_REF),
                                  [FREE, FREE, FREE, (-0.12, 0.12), (-0.12, 0.12), FREE_ANGLE]))
    box = mut.TsrResidual(Tsr(RigidTransform([0.678, -0.336, 0.0]), None,
                              [(-0.02, 0.02), (-0.02, 0.02), (0.15, INF), FREE_ANGLE,
                               FREE_ANGLE, FREE_ANGLE]))
    frame = kinematics.frame_E
    return {name: mut.FrameConstraint(kinematics, frame, residuals, name=name)
            for name, residuals in (("cone", [tilt]), ("disc", [disc]),
                                    ("rpy_box", [upright]), ("box+height", [box]),
                                    ("all", [tilt, disc, box]))}


def _near_the_bands(kinematics, constraint, rng, count):
    """Configurations on both sides of the bands: random ones projected onto the constraint,
    then perturbed by about 0.03 rad or 0.001 rad (alternately)."""
    from ipd_drake.manifolds.projection import ProjectionOptions

    out = []
    while len(out) < count:
        q = rng.uniform(kinematics.lower, kinematics.upper)
        result = mut.project_to_tsr(q, constraint, kinematics,
                                    options=ProjectionOptions(max_iterations=100))
        if result.success:
            out.append(result.q + rng.normal(0.0, (0.03, 0.001)[len(out) % 2], 7))
    return out


def test_band_jacobians_match_finite_differences(kinematics, rng):
    for name, c in _constraints(kinematics).items():
        assert isinstance(c, BandForm)
        m = c.band_lower.size
        assert m == c.codim and c.band_upper.shape == c.band_tolerance.shape == (m,)
        assert np.all(c.band_lower < c.band_upper) and np.all(c.band_tolerance > 0)
        for q in _near_the_bands(kinematics, c, rng, 8):
            J = c.band_jacobian(q)
            np.testing.assert_allclose(J, finite_difference_jacobian(c.band_value, q),
                                       atol=1e-5, err_msg=name)
            # smooth: the Jacobian does not vanish inside the band (unlike the residual's)
            assert np.all(np.linalg.norm(J, axis=1) > 1e-6), name


def test_band_form_describes_the_residuals_set(kinematics, rng):
    inside = outside = near = 0
    for name, c in _constraints(kinematics).items():
        for q in _near_the_bands(kinematics, c, rng, 30):
            g = c.band_value(q)
            in_band = (g >= c.band_lower) & (g <= c.band_upper)
            np.testing.assert_array_equal(in_band, c.value(q) == 0.0, err_msg=name)
            # the converted tolerance is the residual's at the bound (to first order)
            violation = normalized_violation(c, q)
            if violation < 3.0:
                assert band_violation(c, q) == pytest.approx(violation, rel=0.05, abs=0.01), name
                near += 1
            inside += int(in_band.sum())
            outside += int((~in_band).sum())
    assert inside > 20 and outside > 20 and near > 20


def test_tolerances_are_the_residuals_at_the_bound():
    tilt = mut.TiltConeResidual(CUP_AXIS_E, 0.12, 1e-3)
    assert tilt.band_upper[0] + tilt.band_tolerance[0] == pytest.approx(1 - math.cos(0.121))
    disc = mut.HorizontalDiscResidual((0.0, 0.0), 0.075, 1e-3)
    assert disc.band_upper[0] + disc.band_tolerance[0] == pytest.approx(0.076 ** 2)


def test_tsr_band_value_is_the_displacement_coordinate(kinematics, rng):
    # an angle arc around pi: the band value stays continuous across the wrap
    tsr = Tsr(None, None, [(-0.1, 0.1), FREE, (0.2, INF), FREE_ANGLE, FREE_ANGLE,
                           (math.pi - 0.2, math.pi + 0.2)])
    c = mut.TsrConstraint(kinematics, tsr)
    assert c.codim == 3
    np.testing.assert_allclose(c.band_lower, [-0.1, 0.2, math.pi - 0.2])
    np.testing.assert_allclose(c.band_upper, [0.1, INF, math.pi + 0.2])
    for _ in range(20):
        q = rng.uniform(kinematics.lower, kinematics.upper)
        g = c.band_value(q)
        p = kinematics.X_WE(q).translation()
        np.testing.assert_allclose(g[:2], [p[0], p[2]], atol=1e-12)
        assert abs(g[2] - math.pi) <= math.pi + 1e-12
        np.testing.assert_allclose(c.band_jacobian(q),
                                   finite_difference_jacobian(c.band_value, q), atol=1e-5)


def test_equality_rows_keep_their_residual(kinematics, rng):
    tilt = mut.TiltConeResidual(CUP_AXIS_E, 0.0, 1e-3)
    tsr = mut.TsrResidual(Tsr(None, RigidTransform(R_REF),
                              [FREE, FREE, FREE, (0.0, 0.0), (0.0, 0.0), FREE_ANGLE]))
    for residual in (tilt, tsr):
        c = mut.FrameConstraint(kinematics, kinematics.frame_E, [residual])
        np.testing.assert_array_equal(c.band_lower, c.band_upper)
        q = rng.uniform(kinematics.lower, kinematics.upper)
        np.testing.assert_allclose(c.band_value(q) - c.band_lower, c.value(q), atol=1e-12)


def test_stacked_and_unconstrained_band_forms(kinematics, rng):
    cs = _constraints(kinematics)
    stacked = StackedConstraint([cs["cone"], cs["box+height"]])
    q = rng.uniform(kinematics.lower, kinematics.upper)
    np.testing.assert_array_equal(stacked.band_value(q), cs["all"].band_value(q)[[0, 2, 3, 4]])
    np.testing.assert_allclose(stacked.band_jacobian(q),
                               cs["all"].band_jacobian(q)[[0, 2, 3, 4]], atol=1e-12)
    free = Unconstrained(7)
    assert isinstance(free, BandForm)
    assert free.band_value(q).shape == (0,) and free.band_jacobian(q).shape == (0, 7)
    assert band_violation(free, q) == 0.0
