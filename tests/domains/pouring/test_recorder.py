"""The pouring recording driver: the hand's twist through differential IK, joint limits,
colliding steps refused with the bodies named."""

from __future__ import annotations

import math

import numpy as np
import pytest

import ipd_drake.domains.pouring.recorder as mut
from ipd_drake.domains.pouring.scene import POURING_START_Q


@pytest.fixture(scope="module")
def dut():
    return mut.PouringDriver()


def _press(dut, command, n, dt_s=0.05):
    results = [dut.apply([command], motion=None, dt_s=dt_s, active=frozenset())
               for _ in range(n)]
    return results


def test_translation_keys_move_the_hand_and_keep_its_orientation(dut):
    dut.reset()
    X0 = dut.kinematics.X_WE(dut.q)
    results = _press(dut, "z+", 10)
    assert all(r.moved and r.refused is None for r in results)
    X1 = dut.kinematics.X_WE(dut.q)
    np.testing.assert_allclose(X1.translation() - X0.translation(), [0, 0, 0.10], atol=2e-3)
    angle = X0.rotation().inverse().multiply(X1.rotation()).ToAngleAxis().angle()
    assert angle < math.radians(0.5)
    assert np.all(dut.q >= dut.lower) and np.all(dut.q <= dut.upper)


def test_turning_about_the_vertical_keeps_the_cup_upright(dut):
    dut.reset()
    tilt0 = dut.constraints.tilt_rad(dut.q)
    _press(dut, "turn_left", 10)
    assert abs(dut.constraints.tilt_rad(dut.q) - tilt0) < math.radians(0.5)
    _press(dut, "tilt_forward", 10)
    assert dut.constraints.tilt_rad(dut.q) > tilt0 + math.radians(10)
    assert dut.kept(frozenset({1})) == {1: False}  # the 15 deg cone is left


def test_a_step_into_the_table_is_refused_and_the_arm_stays(dut):
    dut.reset()
    results = _press(dut, "z-", 30)
    refused = [r.refused for r in results if r.refused]
    assert refused, "the hand went through the table"
    assert "would touch" in refused[-1] and "table_top" in refused[-1]
    q = dut.q
    again = dut.apply(["z-"], motion=None, dt_s=0.05, active=frozenset())
    assert again.refused and np.array_equal(dut.q, q)


def test_steps_never_leave_the_joint_limits(dut):
    dut.reset()
    dut._q = np.array(POURING_START_Q, dtype=float)
    # Turning about the vertical for long winds right_j0 / right_j6 toward their limits.
    results = _press(dut, "turn_left", 400, dt_s=0.05)
    assert np.all(dut.q >= dut.lower - 1e-12) and np.all(dut.q <= dut.upper + 1e-12)
    reasons = {r.refused for r in results if r.refused}
    assert reasons, "400 turns of 2 deg never met a limit or an obstacle"


def test_a_burst_of_presses_is_carried_out_in_full_at_the_speed_limit(dut):
    dut.reset()
    p0 = dut.kinematics.p_WE(dut.q)
    dut.apply(["z+"] * 30, motion=None, dt_s=0.05, active=frozenset())
    p1 = dut.kinematics.p_WE(dut.q)
    # At most 0.5 m/s for one tick (less where a joint's velocity limit binds).
    assert 0.5 * 0.025 < p1[2] - p0[2] <= 0.5 * 0.05 + 1e-6
    for _ in range(20):
        dut.apply([], motion=None, dt_s=0.05, active=frozenset())
    np.testing.assert_allclose(dut.kinematics.p_WE(dut.q) - p0, [0, 0, 0.30], atol=1e-3)
