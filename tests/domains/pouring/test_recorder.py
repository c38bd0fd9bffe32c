"""The pouring recording driver: the hand's twist through differential IK, joint limits,
colliding steps refused with the bodies named."""

from __future__ import annotations

import math

import numpy as np
import pytest

import ipd_drake.domains.pouring.recorder as mut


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
    assert np.all(dut.q >= dut.teleop.lower) and np.all(dut.q <= dut.teleop.upper)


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
