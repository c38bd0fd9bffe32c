"""The planar recording driver: steps, the world's edge, the gamepad, what "kept" means."""

from __future__ import annotations

import math

import numpy as np
import pytest

import ipd_drake.domains.planar.recorder as mut
from ipd_drake.domains.planar.world import PlanarDomain


@pytest.fixture
def dut():
    return mut.PlanarDriver()


def test_keys_step_and_turn_from_the_start(dut):
    np.testing.assert_array_equal(dut.q, PlanarDomain().start)
    result = dut.apply(["right", "right", "up", "turn_left"], motion=None, dt_s=0.02,
                       active=frozenset())
    assert result.moved and result.refused is None
    np.testing.assert_allclose(dut.q, [110.0, 505.0, math.radians(2.5)])
    dut.apply(["turn_left"] * 72, motion=None, dt_s=0.02, active=frozenset())
    assert -math.pi < dut.q[2] <= math.pi  # wrapped
    np.testing.assert_allclose(dut.q[2], math.radians(2.5 * 73 - 360.0))
    np.testing.assert_array_equal(dut.reset(), PlanarDomain().start)


def test_every_constraint_line_is_on_the_step_grid(dut):
    """61 steps right reach the red line, 79 up the top green line, as a person counts."""
    dut.apply(["right"] * 61, motion=None, dt_s=0.02, active=frozenset())
    assert dut.kept(frozenset({1})) == {1: True}
    dut.apply(["up"] * 79 + ["turn_right"] * 18, motion=None, dt_s=0.02, active=frozenset())
    assert dut.kept(frozenset({1, 2})) == {1: True, 2: True}
    dut.apply(["right"], motion=None, dt_s=0.02, active=frozenset())
    assert dut.kept(frozenset({1})) == {1: True}  # 5 px off: within the tolerance
    dut.apply(["right"], motion=None, dt_s=0.02, active=frozenset())
    assert dut.kept(frozenset({1, 2})) == {1: False, 2: True}


def test_a_step_off_the_world_is_refused(dut):
    result = dut.apply(["left"] * 25, motion=None, dt_s=0.02, active=frozenset())
    assert result.refused == "the world's left edge"
    assert dut.q[0] == 0.0  # 20 steps made it, the rest were refused


def test_gamepad_sticks_move_at_the_speed(dut):
    motion = dut.gamepad_motion([1.0, -0.5, 0.0, 0.0], [], 0.02)
    np.testing.assert_allclose(motion, [124.0 * 0.02, 62.0 * 0.02, 0.0])
    assert dut.gamepad_motion([0.0, 0.0], [], 0.02) is None
    dut.apply([], motion=motion, dt_s=0.02, active=frozenset())
    np.testing.assert_allclose(dut.q[:2], [102.48, 501.24])
