"""Tests for ipd_drake.manifolds.pose (TSR constraints over the Sawyer's joints, projection)."""

import logging
import math

import numpy as np
import pytest
from pydrake.math import RigidTransform, RollPitchYaw

import ipd_drake.manifolds.pose as mut
from ipd_drake.domains.pouring.scene import POURING_START_Q
from ipd_drake.manifolds.constraints import (
    ManifoldConstraint,
    finite_difference_jacobian,
    is_satisfied,
)
from ipd_drake.manifolds.projection import ProjectionOptions
from ipd_drake.manifolds.tsr import Tsr, TsrSet, rotation_from_quaternion_xyzw
from ipd_drake.robots import sawyer, scenes

INF = math.inf
FREE = (-INF, INF)
FREE_ANGLE = (-math.pi, math.pi)
# The pouring reference cup orientation (quaternion x, y, z, w).
R_REF = rotation_from_quaternion_xyzw([0.724142324757704, -0.011632070356660449,
                                       0.687893404040879, 0.047804321047140386])


@pytest.fixture(scope="module")
def kinematics():
    diagram = scenes.build_robot_diagram(scene_text=sawyer.SAWYER_ALONE_DIRECTIVES)
    return sawyer.SawyerKinematics(diagram.plant())


def upright_cup_tsr(bound_rad: float = 0.07) -> Tsr:
    """Roll/pitch within +-bound of the reference about world x/y, yaw and position free."""
    return Tsr(None, RigidTransform(R_REF),
               [FREE, FREE, FREE, (-bound_rad, bound_rad), (-bound_rad, bound_rad), FREE_ANGLE],
               name="upright")


def _tsr_around(kinematics, q, rng) -> Tsr:
    """A fully bounded TSR with non-identity X_WT and X_TE whose region lies near FK(q)."""
    X_WT = RigidTransform(RollPitchYaw(rng.uniform(-1, 1, 3)), rng.uniform(-0.5, 0.5, 3))
    X_TE = RigidTransform(RollPitchYaw(rng.uniform(-1, 1, 3)), rng.uniform(-0.15, 0.15, 3))
    # the displacement of FK(q) in the TSR, and bounds half of whose rows contain it
    d = Tsr(X_WT, X_TE).displaced_pose(kinematics.X_WE(q))
    centre = np.concatenate([d.translation(), RollPitchYaw(d.rotation()).vector()])
    half = np.array([0.05, 0.05, 0.05, 0.2, 0.2, 0.2])
    shift = rng.choice([-2.0, 0.0], size=6) * half  # rows shifted by 2 half-widths: violated
    return Tsr(X_WT, X_TE, np.column_stack([centre + shift - half, centre + shift + half]))


def test_value_is_the_displacement_on_the_bounded_rows(kinematics, rng):
    tsr = Tsr(RigidTransform([0.6, -0.3, 0.0]), None,
              [(-0.02, 0.02), (-0.02, 0.02), FREE, FREE_ANGLE, (-0.1, 0.1), FREE_ANGLE])
    c = mut.TsrConstraint(kinematics, tsr, tolerance=(2e-3, 5e-3))
    assert isinstance(c, ManifoldConstraint)
    assert isinstance(c.residuals[0], mut.PoseResidual)
    assert (c.ambient_dim, c.codim) == (7, 3)
    np.testing.assert_array_equal(c.tolerance, [2e-3, 2e-3, 5e-3])
    assert c.residuals[0].row_names == ("x", "y", "pitch")
    for _ in range(10):
        q = rng.uniform(kinematics.lower, kinematics.upper)
        np.testing.assert_allclose(c.value(q), tsr.displacement(kinematics.X_WE(q))[[0, 1, 4]],
                                   atol=1e-12)
    with pytest.raises(ValueError, match="shape"):
        c.value(np.zeros(6))
    with pytest.raises(ValueError, match="NaN"):
        c.jacobian(np.full(7, np.nan))
    with pytest.raises(ValueError, match="positive"):
        mut.TsrConstraint(kinematics, tsr, tolerance=(0.0, 1e-3))


def test_jacobian_matches_finite_differences_inside_and_outside(kinematics, rng):
    rows_inside = rows_outside = 0
    worst = 0.0
    for trial in range(12):
        q0 = rng.uniform(kinematics.lower, kinematics.upper)
        c = mut.TsrConstraint(kinematics, _tsr_around(kinematics, q0, rng))
        assert c.codim == 6
        for _ in range(4):
            q = q0 + rng.normal(0.0, 0.02, 7)
            J = c.jacobian(q)
            J_fd = finite_difference_jacobian(c.value, q)
            np.testing.assert_allclose(J, J_fd, atol=1e-5, err_msg=f"trial {trial}, q={q}")
            np.testing.assert_allclose(c.jacobian(q), J)  # the same after other evaluations
            worst = max(worst, float(np.abs(J - J_fd).max()))
            r = c.value(q)
            rows_inside += int((r == 0).sum())
            rows_outside += int((r != 0).sum())
            assert not J[r == 0].any()  # satisfied rows have zero slope
    assert rows_inside > 50 and rows_outside > 50
    logging.getLogger(__name__).info(f"worst |J - J_fd| = {worst:.2e}")


def test_jacobian_of_a_tsr_set_and_value_and_jacobian(kinematics, rng):
    tsrs = TsrSet([upright_cup_tsr(0.05),
                   Tsr(RigidTransform([0.0, 0.0, 0.15]), None,
                       [FREE, FREE, (0.0, INF), FREE_ANGLE, FREE_ANGLE, FREE_ANGLE]),
                   Tsr(RigidTransform([0.678, -0.336, 0.0]), RigidTransform([0.0, 0.0, 0.1]),
                       [(-0.02, 0.02), (-0.02, 0.02), FREE, FREE_ANGLE, FREE_ANGLE,
                        FREE_ANGLE])])
    c = mut.TsrConstraint(kinematics, tsrs)
    assert c.codim == 2 + 1 + 2
    for _ in range(20):
        q = rng.uniform(kinematics.lower, kinematics.upper)
        np.testing.assert_allclose(c.jacobian(q), finite_difference_jacobian(c.value, q),
                                   atol=1e-5)
        value, J = c.value_and_jacobian(q)
        np.testing.assert_array_equal(value, c.value(q))
        np.testing.assert_allclose(J, c.jacobian(q))


def test_all_free_tsr_has_codim_zero(kinematics, caplog):
    tsr = Tsr(bounds=[FREE, FREE, FREE, FREE_ANGLE, FREE_ANGLE, FREE_ANGLE])
    with caplog.at_level(logging.WARNING):
        c = mut.TsrConstraint(kinematics, tsr)
    assert c.codim == 0 and "codim 0" in caplog.text
    q = POURING_START_Q
    assert c.value(q).shape == (0,) and c.jacobian(q).shape == (0, 7)
    assert mut.project_to_tsr(q, c, kinematics).success
    with pytest.raises(ValueError):
        mut.TsrConstraint(kinematics, [])


def test_projection_onto_an_upright_cup_tsr(kinematics, rng):
    c = mut.TsrConstraint(kinematics, upright_cup_tsr(0.07))
    assert c.codim == 2
    options = ProjectionOptions()
    starts = [rng.uniform(kinematics.lower, kinematics.upper) for _ in range(40)]
    results = [mut.project_to_tsr(q0, c, kinematics, options=options) for q0 in starts]
    solutions = [r.q for r in results if r.success]
    assert len(solutions) >= 34  # ~99 % measured over 400 starts
    for r in results:
        if r.success:
            assert is_satisfied(c, r.q, scale=options.tolerance_scale)
            assert kinematics.within_limits(r.q)
            assert r.violation <= options.tolerance_scale
        else:
            assert r.reason
    # near-manifold starts (solution + N(0, 0.3 rad)) converge in a few iterations
    near = [mut.project_to_tsr(s + rng.normal(0, 0.3, 7), c, kinematics, options=options)
            for s in solutions[:20]]
    assert all(r.success for r in near)
    assert np.median([r.iterations for r in near]) <= 5


def test_project_to_tsr_clips_the_start_into_the_joint_limits(kinematics):
    c = mut.TsrConstraint(kinematics, upright_cup_tsr(0.07))
    q0 = np.array(kinematics.upper) + 0.5
    r = mut.project_to_tsr(q0, c, kinematics)
    assert kinematics.within_limits(r.q)


# --------------------------------------------------------------------------- inner loops


def _mixed_constraint(kinematics, rng):
    """A FrameConstraint of the three residual kinds, some rows violated at random q."""
    residuals = [mut.TiltConeResidual([0.0, 0.0, 1.0], 0.3, 1e-3),
                 mut.TsrResidual(_tsr_around(kinematics, sawyer.NEUTRAL_Q, rng)),
                 mut.HorizontalDiscResidual([0.5, -0.2], 0.1, 1e-3)]
    return mut.FrameConstraint(kinematics, kinematics.frame_E, residuals)


def test_unchecked_value_and_jacobian_are_the_checked_ones_bit_for_bit(kinematics, rng):
    c = _mixed_constraint(kinematics, rng)
    stacked = mut.FrameConstraint(kinematics, kinematics.frame_E, c.residuals)
    for _ in range(20):
        q = np.clip(sawyer.NEUTRAL_Q + rng.normal(0.0, 0.5, 7), kinematics.lower,
                    kinematics.upper)
        value = np.concatenate([r.value(kinematics.X_WE(q).GetAsMatrix4())
                                for r in c.residuals])
        rate = np.vstack([r.value_and_rate(kinematics.X_WE(q).GetAsMatrix4())[1]
                          for r in c.residuals])
        assert np.array_equal(c.value_unchecked(q), value)
        assert np.array_equal(c.jacobian_unchecked(q), rate @ kinematics.jacobian(q))
        assert np.array_equal(stacked.value(q), value)  # the public path, validated
        np.testing.assert_allclose(c.jacobian_unchecked(q),
                                   finite_difference_jacobian(c.value, q), atol=1e-5)


def test_residual_rows_are_their_arrays(kinematics, rng):
    c = _mixed_constraint(kinematics, rng)
    for _ in range(20):
        M = kinematics.X_WE(np.clip(sawyer.NEUTRAL_Q + rng.normal(0.0, 0.5, 7),
                                    kinematics.lower, kinematics.upper)).GetAsMatrix4()
        for r in c.residuals:
            value, rate = r.value_and_rate(M)
            assert np.array_equal(np.array(r.value_rows(M)), r.value(M))
            assert np.array_equal(np.array(r.value_rows(M)), value)
            assert np.array_equal(np.array(r.rate_rows(M)).reshape(r.codim, 6), rate)


def test_unchecked_kinematics_are_the_checked_ones(kinematics, rng):
    for _ in range(10):
        q = rng.uniform(kinematics.lower, kinematics.upper)
        assert np.array_equal(kinematics.pose_matrix_unchecked(kinematics.frame_E, None, q),
                              kinematics.X_WE(q).GetAsMatrix4())
        assert np.array_equal(
            kinematics.pose_matrix_unchecked(kinematics.frame_E, kinematics.frame_B, q),
            kinematics.X_BE(q).GetAsMatrix4())
        assert np.array_equal(kinematics.jacobian_unchecked(kinematics.frame_E, None, q),
                              kinematics.jacobian(q))


def test_projection_validates_its_start_once(kinematics, rng):
    c = _mixed_constraint(kinematics, rng)
    from ipd_drake.manifolds.projection import project

    with pytest.raises(ValueError, match="shape"):
        project(np.zeros(6), c)
    with pytest.raises(ValueError, match="NaN"):
        project(np.full(7, np.nan), c)
    result = project(sawyer.NEUTRAL_Q, c, lower=kinematics.lower, upper=kinematics.upper)
    assert result.q.shape == (7,) and np.isfinite(result.q).all()


def test_normalized_violations_of_rows_are_the_one_at_a_time_ones(kinematics, rng):
    """The re-validation's batch (validated once, unchecked values) gives normalized_violation
    of every row, bit for bit; a non-finite row is refused."""
    from ipd_drake.manifolds.constraints import normalized_violation, normalized_violations

    c = _mixed_constraint(kinematics, rng)
    Q = np.clip(sawyer.NEUTRAL_Q + rng.normal(0.0, 0.5, (25, 7)), kinematics.lower,
                kinematics.upper)
    expected = [normalized_violation(c, q) for q in Q]
    assert normalized_violations(c, Q).tolist() == expected
    assert max(expected) > 1.0  # some rows off the constraint
    Q[3, 2] = np.nan
    with pytest.raises(ValueError):
        normalized_violations(c, Q)


def test_batch_rows_are_the_value_and_jacobian_factors(kinematics, rng):
    """One FK per q for value and Jacobian; the stacked TSR arithmetic is the single one."""
    for c in (_mixed_constraint(kinematics, rng),
              mut.TsrConstraint(kinematics, [upright_cup_tsr(),
                                             _tsr_around(kinematics, sawyer.NEUTRAL_Q, rng)])):
        Q = np.clip(sawyer.NEUTRAL_Q + rng.normal(0.0, 0.5, (12, 7)), kinematics.lower,
                    kinematics.upper)
        values, rates_of, jacobians = c.batch_rows_unchecked(list(Q))
        for i, (q, v, J) in enumerate(zip(Q, values, jacobians, strict=True)):
            assert np.array_equal(np.array(v), c.value_unchecked(q))
            assert np.array_equal(np.array(rates_of(i)).reshape(c.codim, 6) @ J,
                                  c.jacobian_unchecked(q))


@pytest.mark.parametrize("preset", ["default", "paper"])
def test_batched_projection_is_the_one_at_a_time_one_bit_for_bit(kinematics, rng, preset):
    """project_batch_to_tsr: every result (success, iterate, iterations, violation, reason) is
    project_to_tsr's, for converging, failing, box-rejected and travel-limited starts."""
    options = {"default": ProjectionOptions(tolerance_scale=1.0, max_iterations=25),
               "paper": ProjectionOptions(tolerance_scale=1.0, max_iterations=60, damping=0.5625,
                                          max_step=math.inf, step_fraction=0.25, max_travel=3.0,
                                          reject_outside_box=True)}[preset]
    reasons = set()
    for c in (mut.TsrConstraint(kinematics, upright_cup_tsr(), tolerance=(1e-3, 1e-3)),
              mut.TsrConstraint(kinematics, _tsr_around(kinematics, sawyer.NEUTRAL_Q, rng)),
              _mixed_constraint(kinematics, rng)):
        starts = rng.uniform(kinematics.lower - 0.2, kinematics.upper + 0.2, (30, 7))
        single = [mut.project_to_tsr(q, c, kinematics, options=options) for q in starts]
        batch = mut.project_batch_to_tsr(starts, c, kinematics, options=options)
        assert len(batch) == len(single)
        for a, b in zip(single, batch, strict=True):
            assert (a.success, a.iterations, a.violation, a.reason) == (
                b.success, b.iterations, b.violation, b.reason)
            assert a.q.tobytes() == b.q.tobytes()
        reasons |= {r.reason for r in single}
        assert mut.project_batch_to_tsr(starts[:0], c, kinematics, options=options) == []
    assert "" in reasons and len(reasons) >= 2  # converged and failed starts both seen


def test_batched_projection_of_other_constraints_goes_start_by_start(kinematics, rng):
    from ipd_drake.manifolds.constraints import StackedConstraint
    from ipd_drake.manifolds.projection import project_batch_unchecked, project_unchecked

    c = StackedConstraint([mut.TsrConstraint(kinematics, upright_cup_tsr()),
                           _mixed_constraint(kinematics, rng)])
    starts = [np.clip(sawyer.NEUTRAL_Q + rng.normal(0.0, 0.3, 7), kinematics.lower,
                      kinematics.upper) for _ in range(5)]
    batch = project_batch_unchecked(starts, c, lower=kinematics.lower, upper=kinematics.upper)
    for q, b in zip(starts, batch, strict=True):
        a = project_unchecked(q, c, lower=kinematics.lower, upper=kinematics.upper)
        assert a.q.tobytes() == b.q.tobytes() and a.iterations == b.iterations
