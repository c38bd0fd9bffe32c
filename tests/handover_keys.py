"""The hand-over task as a person would key it into ``ipd-drake record handover``, for tests.

:func:`handover_take_plan` computes the key presses from the workcell's forward kinematics at
the recorder's start pose (the commanded poses of the hands and the base are exact sums of
presses, so nothing needs simulating): (1) annotated, R; the base to region A with the arrow
keys; arm 1 lifts the cup, swings it over the wall's stem in an arc (a step or two of x / y and
a turn J per tick, so the hand keeps clear of the arm's own base), and sets it in the transfer
box; 2 on, G (the tray takes the cup), 2 off; arm 1 lifts away; T to the base, W S A D around
the crossbar's end into region B; 3 on, T to arm 2, which tilts upright and comes down to the
cup; G (arm 2 takes it), 3 off; arm 2 lifts; P. The recorded sequence is the domain's
``(1) -> (1,2) -> (1) -> (1,3) -> (1)``.

A plan is a list of :class:`Step`: the commands of one tick (recorder commands: the driver's
and ``toggle:N``, ``start``, ``stop``), then how long the robots need to follow them.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
from pydrake.common.eigen_geometry import AngleAxis
from pydrake.math import RotationMatrix

from ipd_drake.domains.handover.scene import (
    ARM_1,
    ARM_2,
    CUP_SPOT,
    HAND_FRAMES,
    P_EG,
    ROUTE,
)

#: The recorded constraint-set sequence of the plan.
HANDOVER_SEQUENCE = [(1,), (1, 2), (1,), (1, 3), (1,)]
#: Recorder command -> the key a person presses (selenium: characters, or Keys values).
KEYS = {"x+": "w", "x-": "s", "y+": "a", "y-": "d", "z+": "q", "z-": "e",
        "tilt_forward": "i", "tilt_back": "k", "tilt_left": "u", "tilt_right": "o",
        "turn_left": "j", "turn_right": "l", "switch": "t", "hand_over": "g", "start": "r",
        "stop": "p", "toggle:1": "1", "toggle:2": "2", "toggle:3": "3"}
# Hand speed and turn rate the recorder follows the keys at (ArmTeleopOptions), the base's.
_HAND_M_S, _TURN_DEG_S, _BASE_M_S = 0.5, 90.0, 0.5
_STEP_M, _TURN_DEG, _BASE_STEP_M = 0.01, 2.0, 0.02
# Where the grasp point is put in the transfer box (cup_spot frame, m): its middle.
_BOX_MIDDLE_Z_M = 0.072


@dataclasses.dataclass(frozen=True)
class Step:
    """One tick of commands, then ``settle_s`` seconds for the robots to follow them."""

    commands: tuple[str, ...]
    settle_s: float = 0.0


def _presses(delta: float, plus: str, minus: str, step: float) -> list[str]:
    n = int(round(delta / step))
    return [plus] * n if n > 0 else [minus] * (-n)


def _rot(axis, deg: float) -> RotationMatrix:
    return RotationMatrix(AngleAxis(math.radians(deg), np.asarray(axis, dtype=float)))


def handover_take_plan(kinematics, *, arc_ticks: int = 14) -> list[Step]:
    """The plan from the recorder's ``start`` pose (see the module docstring).

    Args:
        kinematics: FrameKinematics over the hand-over's 16 coordinates (e.g.
            :func:`~ipd_drake.domains.handover.problem.bare_kinematics`).
        arc_ticks: ticks of arm 1's swing from table 1 to the tray.
    """
    q = np.array(ROUTE["start"])
    base_a = np.array(ROUTE["transfer_A_point"][7:9])
    steps = [Step(("toggle:1",)), Step(("start",))]

    def drive(delta_xy, arrows: bool, order=(0, 1)) -> list[Step]:
        """The base along one axis, then the other (keys while it moves along one would
        take it diagonally toward the sum of the presses)."""
        keys = (("base_x+", "base_x-", "base_y+", "base_y-") if arrows
                else ("x+", "x-", "y+", "y-"))
        out = []
        for k in order:
            presses = _presses(delta_xy[k], keys[2 * k], keys[2 * k + 1], _BASE_STEP_M)
            if presses:
                out.append(Step(tuple(presses), len(presses) * _BASE_STEP_M / _BASE_M_S + 0.3))
        return out

    # ---- the base to region A (arrow keys, arm 1 selected), then arm 1 up
    steps += drive(base_a - q[7:9], arrows=True, order=(1, 0))  # past the crossbar's end
    q[7:9] = base_a
    X_E = kinematics.frame_pose(HAND_FRAMES[ARM_1], q)
    E, R = np.array(X_E.translation()), X_E.rotation()
    lift = 25
    steps.append(Step(("z+",) * lift, lift * _STEP_M / _HAND_M_S + 0.3))
    E[2] += lift * _STEP_M
    # ---- the swing over the stem: an arc about arm 1's base, turning the hand with it
    X_target = kinematics.frame_pose(HAND_FRAMES[ARM_1], ROUTE["transfer_A_point"])
    E1 = np.array(X_target.translation())
    centre = np.array(kinematics.frame_pose(f"{ARM_1}::base", q).translation()[:2])
    phi0, r0 = (math.atan2(E[1] - centre[1], E[0] - centre[0]),
                float(np.hypot(*(E[:2] - centre))))
    phi1, r1 = (math.atan2(E1[1] - centre[1], E1[0] - centre[0]),
                float(np.hypot(*(E1[:2] - centre))))
    yaw = X_target.rotation().multiply(R.inverse()).ToAngleAxis()  # about the world z
    turn_deg = math.degrees(yaw.angle()) * float(np.sign(yaw.axis()[2]))
    turns = 0
    for i in range(1, arc_ticks + 1):
        s = i / arc_ticks
        phi, r = phi0 + s * (phi1 - phi0), r0 + s * (r1 - r0)
        P = centre + r * np.array([math.cos(phi), math.sin(phi)])
        keys = (_presses(P[0] - E[0], "x+", "x-", _STEP_M)
                + _presses(P[1] - E[1], "y+", "y-", _STEP_M))
        for k in keys:
            E[{"x+": 0, "x-": 0, "y+": 1, "y-": 1}[k]] += _STEP_M if k[-1] == "+" else -_STEP_M
        want = int(round(s * turn_deg / _TURN_DEG))
        turned = abs(want - turns)
        while turns != want:
            keys.append("turn_left" if want > turns else "turn_right")
            turns += 1 if want > turns else -1
        moved = _STEP_M * sum(k in ("x+", "x-", "y+", "y-") for k in keys) / math.sqrt(2)
        steps.append(Step(tuple(keys), max(moved / _HAND_M_S,
                                           turned * _TURN_DEG / _TURN_DEG_S) + 0.02))
    steps[-1] = Step(steps[-1].commands, 0.5)
    R = _rot((0, 0, 1), turns * _TURN_DEG).multiply(R)
    # ---- down into the transfer box
    spot = kinematics.frame_pose(CUP_SPOT, q)
    G = E + R.multiply(P_EG)
    goal = spot.multiply([0.0, 0.0, _BOX_MIDDLE_Z_M])
    keys = (_presses(goal[0] - G[0], "x+", "x-", _STEP_M)
            + _presses(goal[1] - G[1], "y+", "y-", _STEP_M)
            + _presses(goal[2] - G[2], "z+", "z-", _STEP_M))
    steps.append(Step(tuple(keys), len(keys) * _STEP_M / _HAND_M_S + 0.5))
    # ---- transfer A: 2 on, G, 2 off; arm 1 lifts away
    steps += [Step(("toggle:2",)), Step(("hand_over",)), Step(("toggle:2",))]
    steps.append(Step(("z+",) * 30, 30 * _STEP_M / _HAND_M_S + 0.3))
    # ---- T: the base around the crossbar's left end into region B (W S A D)
    base_b = np.array(ROUTE["transfer_B_point"][7:9])
    steps.append(Step(("switch",)))
    xy = base_a.copy()
    for via in ([-1.10, base_a[1]], [-1.10, 0.31], [base_b[0], 0.31], base_b):
        delta = np.asarray(via, dtype=float) - xy
        steps += drive(delta, arrows=False)
        xy = xy + np.round(delta / _BASE_STEP_M) * _BASE_STEP_M
    q[7:9] = xy
    # ---- transfer B: 3 on; T to arm 2: upright, then down to the cup
    steps += [Step(("toggle:3",)), Step(("switch",))]
    X_E = kinematics.frame_pose(HAND_FRAMES[ARM_2], q)
    E, R = np.array(X_E.translation()), X_E.rotation()
    a = R.matrix()[:, 0]
    w = np.cross(a, [0.0, 0.0, 1.0])
    w *= math.atan2(np.linalg.norm(w), a[2]) / np.linalg.norm(w)
    tilts = (_presses(math.degrees(w[0]), "tilt_right", "tilt_left", _TURN_DEG)
             + _presses(math.degrees(w[1]), "tilt_forward", "tilt_back", _TURN_DEG))
    axes = {"tilt_right": (1, 0, 0), "tilt_left": (-1, 0, 0), "tilt_forward": (0, 1, 0),
            "tilt_back": (0, -1, 0)}
    # One burst: the presses of a tick add up to one rotation vector.
    steps.append(Step(tuple(tilts), len(tilts) * _TURN_DEG / _TURN_DEG_S + 0.5))
    w_pressed = sum(np.asarray(axes[k], dtype=float) for k in tilts) * math.radians(_TURN_DEG)
    R = RotationMatrix(AngleAxis(np.linalg.norm(w_pressed),
                                 w_pressed / np.linalg.norm(w_pressed))).multiply(R)
    G = E + R.multiply(P_EG)
    goal = kinematics.frame_pose(CUP_SPOT, q).multiply([0.0, 0.0, _BOX_MIDDLE_Z_M])
    keys = (_presses(goal[0] - G[0], "x+", "x-", _STEP_M)
            + _presses(goal[1] - G[1], "y+", "y-", _STEP_M))
    steps.append(Step(tuple(keys), len(keys) * _STEP_M / _HAND_M_S + 0.3))
    keys = _presses(goal[2] - G[2], "z+", "z-", _STEP_M)
    steps.append(Step(tuple(keys), len(keys) * _STEP_M / _HAND_M_S + 0.5))
    steps += [Step(("hand_over",)), Step(("toggle:3",))]
    steps.append(Step(("z+",) * 20, 20 * _STEP_M / _HAND_M_S + 0.3))
    steps.append(Step(("stop",)))
    return steps


def plan_ticks(plan: list[Step], rate_hz: float) -> list[list[str]]:
    """The plan as the session's queued ticks (each step's commands, then empty ticks while
    the robots follow)."""
    ticks = []
    for step in plan:
        ticks.append(list(step.commands))
        ticks += [[]] * int(math.ceil(step.settle_s * rate_hz))
    return ticks
