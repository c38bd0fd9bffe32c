"""A hand under key presses on the Sawyer alone (a tiny scene): the commanded pose, the speed
limit, joint limits and self-collision refused with a reason."""

from __future__ import annotations

import numpy as np
import pytest

import ipd_drake.recording.arm_teleop as mut
from ipd_drake.domains.pouring.scene import POURING_START_Q
from ipd_drake.robots import sawyer
from ipd_drake.robots.scenes import build_robot_diagram, make_collision_checker


@pytest.fixture(scope="module")
def arm():
    checker = make_collision_checker(build_robot_diagram(scene_text=sawyer.SAWYER_ALONE_DIRECTIVES),
                                     model_instance_names=("sawyer",), edge_step_size=0.05)
    kinematics = sawyer.SawyerKinematics(checker.plant())
    teleop = mut.ArmTwistTeleop(kinematics, "sawyer::right_hand",
                                joint_names=sawyer.JOINT_NAMES)
    return checker, kinematics, teleop


def _run(arm, q, commands, ticks, dt_s=0.05, every_tick=False):
    checker, kinematics, teleop = arm
    results = []
    for k in range(ticks):
        displacement = mut.arm_twist(commands if k == 0 or every_tick else [], teleop.options)
        q, result = teleop.step(q, displacement, dt_s, checker=checker,
                                full_positions=kinematics.full_positions)
        results.append(result)
    return q, results


def test_twists_of_the_keys():
    options = mut.ArmTeleopOptions()
    np.testing.assert_allclose(mut.arm_twist(["x+", "x+", "turn_left"], options),
                               [0, 0, np.radians(2.0), 0.02, 0, 0])
    assert mut.arm_gamepad_twist([0, 0, 0, 0], [0] * 8, 0.05, options) is None
    np.testing.assert_allclose(mut.arm_gamepad_twist([0, -1.0], [], 0.05, options),
                               [0, 0, 0, 0.15 * 0.05, 0, 0])


def test_a_burst_is_carried_out_in_full_without_drift(arm):
    _, kinematics, teleop = arm
    teleop.reset()
    q0 = np.array(POURING_START_Q)
    X0 = kinematics.X_WE(q0)
    q, results = _run(arm, q0, ["y-"] * 20, ticks=12)
    assert all(r.refused is None for r in results)
    X1 = kinematics.X_WE(q)
    np.testing.assert_allclose(X1.translation() - X0.translation(), [0, -0.20, 0], atol=1e-3)
    assert X0.rotation().inverse().multiply(X1.rotation()).ToAngleAxis().angle() < 1e-3
    # At most 0.5 m/s at 20 Hz, 2.5 cm per tick: the 20 cm took 8 ticks or a few more (where a
    # joint's velocity limit binds), then the hand stood still.
    moved = [r.moved for r in results]
    assert 8 <= sum(moved) <= 10 and moved == sorted(moved, reverse=True)


def test_joint_limits_hold_and_are_named(arm):
    _, _, teleop = arm
    teleop.reset()
    # A held key: one press a tick, 800 deg about the vertical in all.
    q, results = _run(arm, np.array(POURING_START_Q), ["turn_left"], ticks=400, every_tick=True)
    assert teleop.within_limits(q)
    reasons = {r.refused for r in results if r.refused}
    assert any(reason.endswith("limit") for reason in reasons), reasons


def test_a_collision_names_the_bodies(arm, rng):
    checker, kinematics, teleop = arm
    for _ in range(200):
        q = rng.uniform(teleop.lower, teleop.upper)
        if not checker.CheckConfigCollisionFree(kinematics.full_positions(q)):
            break
    reason = mut.collision_reason(checker, kinematics.full_positions(q))
    assert reason.startswith("the arm's ") and " would touch " in reason
