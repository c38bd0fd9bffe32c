"""Synthetic teleoperated demonstrations of the cup hand-over (the paper's Domain IV).

ipd_drake's stand-in for the three unpublished teleoperated demonstrations: :class:`~ipd_drake.
lfd.demonstrations.Demonstration` objects of the 16 coordinates (arm 1, ``base_x``, ``base_y``,
arm 2; rad and m; 20 Hz) with named coordinate groups, annotated
``(1) -> (1,2) -> (1) -> (1,3) -> (1)``. A teleoperator drives one robot at a time along the
design study's route (minimum-jerk moves between key configurations, IK over the moving arm's
joints), with route variation and human-like imperfections (:mod:`ipd_drake.lfd.imperfections`);
a misleading share sets the cup down with the base in the pocket behind the stem. The design is
in ``docs/demonstrators.md`` ("Domain IV").

Deterministic: one child seed per demonstration, a fixed number of draws per attempt.
"""

from __future__ import annotations

import dataclasses
import logging
import math

import numpy as np

from ipd_drake.checks import check_bool, check_fields, check_int, check_number
from ipd_drake.domains.handover.constraints import DOMAIN_NAME, TILT_BOUND_RAD, spot_box_tsr
from ipd_drake.domains.handover.scene import (
    ARM_1,
    ARM_1_RETRACTED,
    ARM_2,
    BASE,
    BASE_VIA_AB,
    CONFIGURATION_NAMES,
    COORDINATE_GROUPS,
    CUP_SPOT,
    HAND_FRAMES,
    NQ,
    P_EG,
    ROUTE,
    STEM_X_M,
    TRAY,
    group_mask,
)
from ipd_drake.lfd.demonstrations import Demonstration
from ipd_drake.lfd.imperfections import SinusoidNoise, jitter_toggle_times, minimum_jerk
from ipd_drake.lfd.synthetic import checked_demonstration, generate_seeded
from ipd_drake.manifolds.constraints import MovingCoordinatesConstraint, combine
from ipd_drake.manifolds.pose import FrameConstraint, TiltConeResidual, TsrResidual
from ipd_drake.manifolds.projection import ProjectionOptions, project
from ipd_drake.robots.scenes import config_collision_free

_logger = logging.getLogger(__name__)

#: The constraint-set sequence every synthetic demonstration annotates.
INTENDED_SEQUENCE: tuple[tuple[int, ...], ...] = ((1,), (1, 2), (1,), (1, 3), (1,))
#: The annotation toggles, in order.
TOGGLE_EVENTS = ("2 on", "2 off", "3 on", "3 off")
#: The moves of the script: (name, driven robots, careful near the stand).
MOVES = (("lift_a", (ARM_1,), False), ("drive_a", (BASE,), False),
         ("carry_a", (ARM_1,), False), ("descend_a", (ARM_1,), True),
         ("settle_a", (ARM_1, BASE), True), ("retract_a", (ARM_1,), True),
         ("drive_b", (BASE,), False), ("approach_b", (ARM_2,), False),
         ("descend_b", (ARM_2,), True), ("grasp_b", (ARM_2, BASE), True),
         ("lift_b", (ARM_2,), True), ("carry_goal", (ARM_2,), False))
# After which move each toggle's wait comes.
_TOGGLE_AFTER = {"descend_a": "2 on", "settle_a": "2 off", "descend_b": "3 on",
                 "grasp_b": "3 off"}
# Sinusoids per smooth-noise channel (fixed: the draws never depend on the options).
_NOISE_COMPONENTS = 8
# Waits drawn per attempt (one after every move, one at the start).
_NUM_WAITS = len(MOVES) + 1
# Route draws per attempt.
_NUM_ROUTE = 16
# The wrist joint whose rotation tilts a side-held cup most (right_j5).
_WRIST = 5
# Half-width of the band around the stem's centreline (x) in which the base's body meets the
# stem (m: half the 0.40 m chassis, half the 0.06 m stem, 2 cm margin): a misleading
# demonstration's drives are not collision-checked there.
_STEM_BAND_HALF_WIDTH_M = 0.25


@dataclasses.dataclass
class HandoverDemonstratorOptions:
    """Options of the synthetic hand-over demonstrator (see the module docstring).

    Imperfections are given at ``noise_level = 1`` and scaled by it; route spreads by
    ``route_variation``. Positions are in the world frame (m) unless stated.
    """

    # Dimensionless multiplier on every human-like imperfection (0 = an ideal demonstrator).
    noise_level: float = 1.0
    # Dimensionless multiplier on the demonstration-to-demonstration route differences.
    route_variation: float = 1.0
    # Recording rate (Hz).
    rate_hz: float = 20.0

    # ---------------------------------------------------------------- route (nominal +- spread)
    # The base at transfer A (on the start side of region A) and its spread (m).
    transfer_a_base_xy_m: tuple[float, float] = (-0.73, -0.53)
    transfer_a_base_spread_m: tuple[float, float] = (0.04, 0.05)
    # The base at transfer B (in region B) and its spread (m).
    transfer_b_base_xy_m: tuple[float, float] = (0.80, 0.55)
    transfer_b_base_spread_m: tuple[float, float] = (0.12, 0.08)
    # The grasp point's x, y offset from the cup spot at the transfers: spread (m).
    grasp_offset_spread_m: float = 0.006
    # Height of the grasp point above cup_spot on arrival and after the set-down / grasp (m;
    # the transfer box is 0.066..0.078).
    arrival_height_m: float = 0.074
    settled_height_m: float = 0.070
    # Height of the hover above the transfer box before coming down (m above the arrival).
    hover_height_m: float = 0.08
    hover_height_spread_m: float = 0.02
    # Lift of the cup off its start and after arm 2's grasp (m) and spread (m).
    lift_height_m: float = 0.14
    lift_height_spread_m: float = 0.03
    # Spread of the drives' via points (m, each axis).
    via_spread_m: float = 0.03
    # Spread of the cup's final position over table 2 (m, x and y).
    goal_spread_m: float = 0.05

    # ---------------------------------------------------------------- speeds and durations
    # Mean joint-space speed of an arm's free moves (rad/s, L2 over its 7 joints) and of its
    # careful moves near the stand.
    arm_speed_rad_s: float = 0.6
    careful_speed_rad_s: float = 0.15
    # Mean speed of the base along a leg (m/s), and of its nudges.
    base_speed_m_s: float = 0.22
    # Shortest move (s).
    min_move_s: float = 0.8
    # Idle time before the first move (s), the wait after every move (s), and the extra dwell
    # at a toggle's wait (s).
    start_idle_s: float = 0.5
    move_gap_s: float = 0.2
    toggle_lag_s: float = 0.4
    # Time held at the end (s).
    end_hold_s: float = 1.0

    # ---------------------------------------------------------------- imperfections (noise 1)
    # Std of the smooth wobble of a driven arm's joints (rad) and of its wrist joint right_j5
    # (rad; it tilts the cup), and of the base's coordinates (m).
    joint_wobble_rad: float = 0.008
    wrist_wobble_rad: float = 0.04
    base_wobble_m: float = 0.006
    # Wobble factor of careful moves near the stand (dimensionless; not scaled by noise).
    careful_wobble_scale: float = 0.2
    # Time over which the wobble fades in and out at the ends of a move (s).
    wobble_fade_s: float = 0.5
    # Shortest and longest period of the wobble sinusoids (s).
    wobble_min_period_s: float = 1.5
    wobble_max_period_s: float = 10.0
    # Std of the log speed factor of each move (dimensionless).
    speed_std: float = 0.25
    # Probability of one pause inside each move, and its median duration (s; log-normal, sigma
    # 0.5).
    pause_probability: float = 0.25
    pause_duration_s: float = 0.7
    # Median extra idle at the start (s; log-normal, sigma 0.7) and mean extra wait at a toggle
    # (s; gamma, shape 2).
    start_idle_extra_s: float = 1.0
    wait_extra_s: float = 0.4
    # Std of each toggle's jitter around its nominal time (s; negative = early), clipped at 2.5
    # std.
    toggle_jitter_s: float = 0.4
    # Shortest time any constraint set stays annotated (s).
    min_segment_s: float = 0.25

    # ---------------------------------------------------------------- IK and validity
    # Cone (rad) the cup's axis is projected into while an arm holds it or approaches it.
    upright_target_rad: float = 0.02
    # Tolerance of the key configurations' IK (m and rad).
    ik_tolerance: float = 1e-4
    # Largest coordinate change between two ticks (rad or m).
    max_joint_step: float = 0.15
    # Check every configuration for collisions.
    check_collisions: bool = True
    # Attempts per demonstration before giving up.
    max_attempts: int = 8

    # ---------------------------------------------------------------- misleading demonstrations
    # Share in [0, 1] of the demonstrations of one call that mislead (the first
    # ``misleading_count`` of them, :func:`ipd_drake.lfd.synthetic.misleading_flags`):
    # dimensionless. A misleading demonstration sets the cup down with the base in the pocket
    # (see the module docstring); every other choice is the honest one.
    misleading_share: float = 0.0
    # The base at transfer A of a misleading demonstration (in region A's pocket side, behind
    # the stem) and its spread (m).
    misleading_base_xy_m: tuple[float, float] = (0.03, -0.53)
    misleading_base_spread_m: tuple[float, float] = (0.08, 0.05)
    # How far arm 1's hand rises straight up after the release in a misleading demonstration
    # before it retracts (m).
    misleading_raise_m: float = 0.30

    def validate(self) -> None:
        """Raises ValueError naming the first out-of-range field."""
        where = "HandoverDemonstratorOptions."
        check_bool(where + "check_collisions", self.check_collisions)
        check_int(where + "max_attempts", self.max_attempts, 1)
        for f in dataclasses.fields(self):
            if f.name in ("check_collisions", "max_attempts"):
                continue
            value = getattr(self, f.name)
            for v in value if isinstance(value, (tuple, list)) else (value,):
                check_number(where + f.name, v,
                             lowest=None if f.name.endswith("_xy_m") else 0.0)
        check_fields(self, prefix=where, fractions=("misleading_share",),
                     positive=("rate_hz", "arm_speed_rad_s", "careful_speed_rad_s",
                               "base_speed_m_s", "min_move_s", "wobble_min_period_s",
                               "ik_tolerance", "max_joint_step", "upright_target_rad"))
        if self.wobble_min_period_s > self.wobble_max_period_s:
            raise ValueError("wobble_min_period_s must not exceed wobble_max_period_s")
        if self.upright_target_rad >= TILT_BOUND_RAD:
            raise ValueError(f"upright_target_rad must be below the constraint's "
                             f"{TILT_BOUND_RAD} rad")


class HandoverDemonstrationSetup:
    """The kinematics and collision checkers shared by the demonstrations of one call.

    Built from a :class:`~ipd_drake.domains.handover.problem.HandoverProblem` (its scene
    variants: one checker per holder and per hand-over).
    """

    def __init__(self, problem=None):
        if problem is None:
            from ipd_drake.domains.handover.problem import HandoverProblem

            problem = HandoverProblem()
        self.problem = problem
        self.kinematics = problem.variant((ARM_1,)).kinematics
        self.lower = problem.lower
        self.upper = problem.upper


def generate_handover_demonstrations(num_demos: int, *, rng: np.random.Generator,
                                     options: HandoverDemonstratorOptions | None = None,
                                     participant: str = "synthetic",
                                     setup: HandoverDemonstrationSetup | None = None,
                                     ) -> list[Demonstration]:
    """Generates teleoperation-like demonstrations of the hand-over.

    Args:
        num_demos: number of demonstrations (>= 0; the paper's demonstrator gave 3).
        rng: the only source of randomness (one child seed per demonstration, drawn up front).
        options: demonstrator options (defaults when None).
        participant: the ``participant`` field of every demonstration.
        setup: the scene's kinematics and checkers (built when None, ~3 s).

    Returns:
        ``num_demos`` demonstrations of domain "handover": (N, 16) configurations starting at
        the route's start, annotated with :data:`INTENDED_SEQUENCE`, with coordinate groups.
        ``metadata`` records the options, the seed, the attempts, the route draws, the nominal
        and actual toggle times and the physical release and grasp times.

    Raises:
        ValueError: invalid options or ``num_demos``.
        RuntimeError: a demonstration failed ``options.max_attempts`` times.
    """
    options = options or HandoverDemonstratorOptions()
    options.validate()
    return generate_seeded(
        num_demos, rng=rng, misleading_share=options.misleading_share,
        make_setup=lambda: setup or HandoverDemonstrationSetup(),
        generate_one=lambda r, shared, misleading, metadata:
        generate_handover_demonstration(rng=r, options=options, participant=participant,
                                     setup=shared, misleading=misleading, metadata=metadata),
        what="hand-over", noise_level=options.noise_level)


def generate_handover_demonstration(*, rng: np.random.Generator,
                                    options: HandoverDemonstratorOptions | None = None,
                                    participant: str = "synthetic",
                                    setup: HandoverDemonstrationSetup | None = None,
                                    misleading: bool = False,
                                    metadata: dict | None = None) -> Demonstration:
    """One synthetic hand-over demonstration (see :func:`generate_handover_demonstrations`).

    ``misleading``: set the cup down with the base in the pocket behind the stem (the
    misleading choice of the module docstring) instead of on the start side.

    Raises:
        RuntimeError: every one of ``options.max_attempts`` attempts failed.
    """
    options = options or HandoverDemonstratorOptions()
    options.validate()
    setup = setup or HandoverDemonstrationSetup()
    reasons = []
    for attempt in range(1, options.max_attempts + 1):
        script = _Script(options, rng, setup, misleading=misleading)
        q, reason = script.run()
        if q is not None:
            if attempt > 1:
                _logger.debug(f"synthetic hand-over demo needed {attempt} attempts: {reasons}")
            return script.demonstration(q, participant, {"attempts": attempt,
                                                         "misleading": bool(misleading),
                                                         **(metadata or {})})
        reasons.append(reason)
    raise RuntimeError(f"no valid synthetic hand-over demonstration in {options.max_attempts} "
                       f"attempts: {reasons}")


# ===================================================================================== internals
@dataclasses.dataclass
class _Leg:
    """A minimum-jerk motion of the configuration from q_from to q_to over [t0, t0 + d]."""

    t0: float
    duration: float
    q_from: np.ndarray
    q_to: np.ndarray
    move: int


class _Script:
    """One attempt: the draws, the key configurations, the timeline and the annotations."""

    def __init__(self, options: HandoverDemonstratorOptions, rng: np.random.Generator,
                 setup: HandoverDemonstrationSetup, *, misleading: bool = False):
        o = self.opt = options
        self.setup = setup
        self.misleading = bool(misleading)
        self.kin = setup.kinematics
        noise = self.noise = float(options.noise_level)
        self.var = float(options.route_variation)
        # ---- every draw of the attempt, in a fixed order and number
        self.u_route = rng.uniform(-1.0, 1.0, size=_NUM_ROUTE)
        z_speed = rng.standard_normal(len(MOVES))
        u_pause = rng.uniform(size=(len(MOVES), 2))
        z_pause = rng.standard_normal(len(MOVES))
        z_idle = rng.standard_normal()
        g_wait = rng.standard_gamma(2.0, size=_NUM_WAITS)
        z_jitter = rng.standard_normal(len(TOGGLE_EVENTS))
        u_noise = rng.uniform(size=(NQ, 2, _NOISE_COMPONENTS))
        self.failure = ""
        self.keys = self._key_configurations()
        if self.keys is None:
            return
        # ---- timeline: legs of every move, waits, toggles
        self.legs: list[_Leg] = []
        self.move_spans: dict[str, tuple[float, float]] = {}
        nominal_toggles: dict[str, float] = {}
        t = o.start_idle_s + noise * o.start_idle_extra_s * math.exp(
            0.7 * float(np.clip(z_idle, -2.0, 2.0)))
        waits = iter(g_wait[1:])
        for index, (name, groups, careful) in enumerate(MOVES):
            start = t
            speed = math.exp(noise * o.speed_std * float(np.clip(z_speed[index], -2, 2)))
            pause = u_pause[index, 0] < min(1.0, noise * o.pause_probability)
            pause_s = o.pause_duration_s * math.exp(0.5 * float(np.clip(z_pause[index], -2, 2)))
            for q_from, q_to in self._move_legs(name):
                d = self._duration(q_from, q_to, groups, careful) * speed
                if pause:  # stop once, somewhere in the middle of the first leg
                    split = 0.25 + 0.5 * float(u_pause[index, 1])
                    q_mid = q_from + split * (q_to - q_from)
                    self.legs.append(_Leg(t, d * split, q_from, q_mid, index))
                    t += d * split + pause_s
                    self.legs.append(_Leg(t, d * (1 - split), q_mid, q_to, index))
                    t += d * (1 - split)
                    pause = False
                else:
                    self.legs.append(_Leg(t, d, q_from, q_to, index))
                    t += d
            self.move_spans[name] = (start, t)
            t += o.move_gap_s
            if name in _TOGGLE_AFTER:
                extra = noise * o.wait_extra_s * float(next(waits)) / 2.0
                nominal_toggles[_TOGGLE_AFTER[name]] = t + 0.5 * (o.toggle_lag_s + extra)
                t += o.toggle_lag_s + extra
        t += o.end_hold_s
        self.times = np.arange(int(math.floor(t * o.rate_hz + 1e-9)) + 1) / o.rate_hz
        self.nominal_toggles = [nominal_toggles[e] for e in TOGGLE_EVENTS]
        self.toggles = self._jitter(self.nominal_toggles, z_jitter)
        # Physical hand-overs: the release ends the set-down, the grasp ends arm 2's closing.
        self.release_s = self.move_spans["settle_a"][1]
        self.grasp_s = self.move_spans["grasp_b"][1]
        # ---- smooth wobble channels
        stds = np.full(NQ, noise * o.joint_wobble_rad)
        for arm in (ARM_1, ARM_2):
            stds[COORDINATE_GROUPS[arm][_WRIST]] = noise * o.wrist_wobble_rad
        stds[list(COORDINATE_GROUPS[BASE])] = noise * o.base_wobble_m
        self.wobble = [SinusoidNoise(u_noise[i, 0], u_noise[i, 1], stds[i],
                                    o.wobble_min_period_s, o.wobble_max_period_s)
                       for i in range(NQ)]

    # ------------------------------------------------------------------ key configurations
    def _route(self, k: int, spread: float) -> float:
        return self.var * spread * float(self.u_route[k])

    def _ik(self, q_seed: np.ndarray, arm: str, p_target, *, measured_in=None) -> np.ndarray:
        """The arm's joints with its grasp point at p_target (in ``measured_in``) and the cup
        upright, from q_seed (other coordinates unchanged); raises on failure."""
        o = self.opt
        p = np.asarray(p_target, dtype=float)
        box = spot_box_tsr(p - 0.25 * o.ik_tolerance, p + 0.25 * o.ik_tolerance)
        tol = (o.ik_tolerance, o.ik_tolerance)
        parts = [FrameConstraint(self.kin, HAND_FRAMES[arm], [TsrResidual(box, tolerance=tol)],
                                 measured_in=measured_in),
                 FrameConstraint(self.kin, HAND_FRAMES[arm],
                                 [TiltConeResidual((1.0, 0.0, 0.0), o.upright_target_rad,
                                                   o.ik_tolerance)])]
        constraint = MovingCoordinatesConstraint(combine(parts, NQ), group_mask(arm))
        result = project(q_seed, constraint, options=ProjectionOptions(
            max_iterations=200, tolerance_scale=1.0, damping=1e-8),
            lower=self.setup.lower, upper=self.setup.upper)
        if not result.success:
            raise _AttemptFailed(f"IK of {arm} to {np.round(p, 3).tolist()} failed "
                                 f"({result.reason})")
        return result.q

    def _grasp_world(self, arm: str, q: np.ndarray) -> np.ndarray:
        return self.kin.frame_pose(HAND_FRAMES[arm], q).multiply(P_EG)

    def _key_configurations(self) -> dict[str, np.ndarray] | None:
        o = self.opt
        R = ROUTE
        r = self._route
        # The one choice a misleading demonstration changes (same draws, other nominal).
        nominal_a, spread_a = ((o.misleading_base_xy_m, o.misleading_base_spread_m)
                               if self.misleading else
                               (o.transfer_a_base_xy_m, o.transfer_a_base_spread_m))
        base_a = np.array(nominal_a) + [r(0, spread_a[0]), r(1, spread_a[1])]
        base_b = np.array(o.transfer_b_base_xy_m) + [r(2, o.transfer_b_base_spread_m[0]),
                                                     r(3, o.transfer_b_base_spread_m[1])]
        offset_a = np.array([r(4, o.grasp_offset_spread_m), r(5, o.grasp_offset_spread_m)])
        offset_b = np.array([r(6, o.grasp_offset_spread_m), r(7, o.grasp_offset_spread_m)])
        hover = o.hover_height_m + r(8, o.hover_height_spread_m)
        lift_a = o.lift_height_m + r(9, o.lift_height_spread_m)
        lift_b = o.lift_height_m + r(10, o.lift_height_spread_m)
        goal_dxy = np.array([r(11, o.goal_spread_m), r(12, o.goal_spread_m)])
        self.via_a = np.array([[-1.10, 0.20], [-1.10, -0.40]]) + self._via_offsets(13)
        self.via_b = np.array(BASE_VIA_AB) + self._via_offsets(14)
        nudge = np.array([0.01, 0.015]) * (1.0 + 0.5 * float(self.u_route[15]))
        arm1, arm2 = list(COORDINATE_GROUPS[ARM_1]), list(COORDINATE_GROUPS[ARM_2])
        base = list(COORDINATE_GROUPS[BASE])
        self.route_draws = {"transfer_a_base_xy_m": base_a.tolist(),
                            "transfer_b_base_xy_m": base_b.tolist(),
                            "grasp_offset_a_m": offset_a.tolist(),
                            "grasp_offset_b_m": offset_b.tolist(), "hover_height_m": hover,
                            "lift_heights_m": [lift_a, lift_b],
                            "goal_offset_m": goal_dxy.tolist(), "via_a_m": self.via_a.tolist(),
                            "via_b_m": self.via_b.tolist(), "nudge_m": nudge.tolist()}
        try:
            keys: dict[str, np.ndarray] = {}
            q = np.array(R["start"])
            keys["start"] = q.copy()
            q = self._ik(q, ARM_1, self._grasp_world(ARM_1, q) + [0, 0, lift_a])
            keys["lifted_a"] = q.copy()
            q[base] = base_a
            keys["at_a"] = q.copy()
            spot = np.r_[offset_a, o.arrival_height_m]
            seed = q.copy()
            seed[arm1] = R["transfer_A_point"][arm1]
            keys["hover_a"] = self._ik(seed, ARM_1, spot + [0, 0, hover], measured_in=CUP_SPOT)
            keys["arrive_a"] = self._ik(keys["hover_a"], ARM_1, spot, measured_in=CUP_SPOT)
            q = keys["arrive_a"].copy()
            q[base] = base_a + nudge
            keys["release_a"] = self._ik(q, ARM_1, np.r_[offset_a, o.settled_height_m],
                                         measured_in=CUP_SPOT)
            if self.misleading:
                # From the pocket side a joint-space retraction sweeps the wrist over the stem:
                # the hand first rises straight up.
                q = keys["release_a"]
                keys["raised_a"] = self._ik(q, ARM_1, self._grasp_world(ARM_1, q)
                                            + [0, 0, o.misleading_raise_m])
            q = keys["release_a"].copy()
            q[arm1] = ARM_1_RETRACTED
            keys["retracted_a"] = q.copy()
            q[base] = base_b
            keys["at_b"] = q.copy()
            spot = np.r_[offset_b, o.arrival_height_m]
            seed = q.copy()
            seed[arm2] = R["transfer_B_point"][arm2]
            keys["hover_b"] = self._ik(seed, ARM_2, spot + [0, 0, hover], measured_in=CUP_SPOT)
            keys["arrive_b"] = self._ik(keys["hover_b"], ARM_2, spot, measured_in=CUP_SPOT)
            q = keys["arrive_b"].copy()
            q[base] = base_b + nudge
            keys["grasp_b"] = self._ik(q, ARM_2, np.r_[offset_b, o.settled_height_m],
                                       measured_in=CUP_SPOT)
            q = keys["grasp_b"]
            keys["lifted_b"] = self._ik(q, ARM_2, self._grasp_world(ARM_2, q) + [0, 0, lift_b])
            seed = keys["lifted_b"].copy()
            seed[arm2] = R["goal"][arm2]
            target = self._grasp_world(ARM_2, R["goal"]) + np.r_[goal_dxy, 0.0]
            keys["goal"] = self._ik(seed, ARM_2, target)
        except _AttemptFailed as e:
            self.failure = str(e)
            return None
        return keys

    def _via_offsets(self, k: int) -> np.ndarray:
        # One draw per drive: shift both via points by the same small amount along x and y
        # (the draw's sign picks the direction), keeping the corridor x < -0.95.
        d = self._route(k, self.opt.via_spread_m)
        return np.array([[-abs(d), d], [-abs(d), -d]])

    def _move_legs(self, name: str) -> list[tuple[np.ndarray, np.ndarray]]:
        k = self.keys
        base = list(COORDINATE_GROUPS[BASE])

        def with_base(q, xy):
            q = q.copy()
            q[base] = xy
            return q

        if name == "lift_a":
            return [(k["start"], k["lifted_a"])]
        if name == "drive_a":
            points = [k["lifted_a"]] + [with_base(k["lifted_a"], v) for v in self.via_a] \
                + [k["at_a"]]
            return list(zip(points[:-1], points[1:], strict=True))
        if name == "carry_a":
            return [(k["at_a"], k["hover_a"])]
        if name == "descend_a":
            return [(k["hover_a"], k["arrive_a"])]
        if name == "settle_a":
            return [(k["arrive_a"], k["release_a"])]
        if name == "retract_a":
            if "raised_a" in k:
                return [(k["release_a"], k["raised_a"]), (k["raised_a"], k["retracted_a"])]
            return [(k["release_a"], k["retracted_a"])]
        if name == "drive_b":
            points = [k["retracted_a"]] + [with_base(k["retracted_a"], v) for v in self.via_b] \
                + [k["at_b"]]
            return list(zip(points[:-1], points[1:], strict=True))
        if name == "approach_b":
            return [(k["at_b"], k["hover_b"])]
        if name == "descend_b":
            return [(k["hover_b"], k["arrive_b"])]
        if name == "grasp_b":
            return [(k["arrive_b"], k["grasp_b"])]
        if name == "lift_b":
            return [(k["grasp_b"], k["lifted_b"])]
        if name == "carry_goal":
            return [(k["lifted_b"], k["goal"])]
        raise ValueError(name)

    def _duration(self, q_from, q_to, groups, careful: bool) -> float:
        o = self.opt
        d = 0.0
        for g in groups:
            cols = list(COORDINATE_GROUPS[g])
            dist = float(np.linalg.norm(q_to[cols] - q_from[cols]))
            if g == BASE:
                speed = o.base_speed_m_s * (0.25 if careful else 1.0)
            else:
                speed = o.careful_speed_rad_s if careful else o.arm_speed_rad_s
            d = max(d, dist / speed)
        return max(d, o.min_move_s)

    def _jitter(self, nominal: list[float], z: np.ndarray) -> list[float]:
        """Early or late toggles, kept in order with a minimum time in every set."""
        o = self.opt
        gap = max(o.min_segment_s, 2.0 / o.rate_hz)
        return jitter_toggle_times(nominal, z, std_s=self.noise * o.toggle_jitter_s, gap_s=gap,
                                   end_s=self.times[-1], after_s=gap)

    # ------------------------------------------------------------------ the trajectory
    def run(self) -> tuple[np.ndarray | None, str]:
        """(q (N, 16), "") or (None, why the attempt failed)."""
        if self.keys is None:
            return None, self.failure
        o = self.opt
        t = self.times
        q = np.tile(self.keys["start"], (t.size, 1))
        driven = np.zeros((t.size, NQ))       # wobble envelope per coordinate
        upright_arm = np.full(t.size, "", dtype=object)
        for leg in self.legs:
            inside = (t >= leg.t0) & (t <= leg.t0 + leg.duration)
            after = t > leg.t0 + leg.duration
            lam = minimum_jerk((t[inside] - leg.t0) / leg.duration)
            q[inside] = leg.q_from + np.outer(lam, leg.q_to - leg.q_from)
            q[after] = leg.q_to
        for index, (name, groups, careful) in enumerate(MOVES):
            start, end = self.move_spans[name]
            fade = max(o.wobble_fade_s, 1e-9)
            env = np.clip(np.minimum(t - start, end - t) / fade, 0.0, 1.0)
            env = env * env * (3.0 - 2.0 * env)
            if careful:
                env = env * o.careful_wobble_scale
            cols = [c for g in groups for c in COORDINATE_GROUPS[g]]
            driven[:, cols] = np.maximum(driven[:, cols], env[:, None])
            # Arm 1 holds the cup until the release (moves 0-4); arm 2 turns its hand upright
            # on the way down (approach_b) and keeps it so from its hover on (moves 8-11).
            arm = ARM_1 if ARM_1 in groups and index <= 4 else (
                ARM_2 if ARM_2 in groups and index >= 8 else "")
            if arm:
                upright_arm[(t >= start) & (t <= end)] = arm
        wobble = np.column_stack([channel(t) for channel in self.wobble])
        projection = ProjectionOptions(max_iterations=50, tolerance_scale=1.0, damping=1e-8)
        cones = {arm: MovingCoordinatesConstraint(combine([FrameConstraint(
            self.kin, HAND_FRAMES[arm], [TiltConeResidual((1.0, 0.0, 0.0), o.upright_target_rad,
                                                          o.ik_tolerance)])], NQ),
            group_mask(arm)) for arm in (ARM_1, ARM_2)}
        lower, upper = self.setup.lower, self.setup.upper
        out = np.empty_like(q)
        for i in range(t.size):
            qi = q[i]
            arm = upright_arm[i]
            if arm:
                result = project(qi, cones[arm], options=projection, lower=lower, upper=upper)
                if not result.success:
                    return None, f"upright projection failed at t = {t[i]:.2f} s"
                qi = result.q
            out[i] = np.clip(qi + driven[i] * wobble[i], lower, upper)
        steps = np.abs(np.diff(out, axis=0)).max(axis=1)
        if steps.size and steps.max() > o.max_joint_step:
            k = int(np.argmax(steps))
            return None, f"a coordinate jumps {steps[k]:.2f} at t = {t[k + 1]:.2f} s"
        if o.check_collisions:
            reason = self._check_collisions(out)
            if reason:
                return None, reason
        return out, ""

    def holders_at(self, t: np.ndarray) -> list[tuple[str, ...]]:
        """The cup's physical holder(s) at each time: both during the set-down and the grasp."""
        a0, a1 = self.move_spans["settle_a"]
        b0, b1 = self.move_spans["grasp_b"]
        out = []
        for s in t:
            if s < a0:
                out.append((ARM_1,))
            elif s <= a1 + 1e-9:
                out.append((ARM_1, TRAY))
            elif s < b0:
                out.append((TRAY,))
            elif s <= b1 + 1e-9:
                out.append((TRAY, ARM_2))
            else:
                out.append((ARM_2,))
        return out

    def _through_the_stem(self) -> np.ndarray:
        """Per tick, whether a misleading demonstration's base is driving through the stem's
        band (the part of drive_a and drive_b that no real base could drive)."""
        through = np.zeros(self.times.size, dtype=bool)
        if not self.misleading:
            return through
        for name in ("drive_a", "drive_b"):
            start, end = self.move_spans[name]
            through |= (self.times >= start) & (self.times <= end)
        return through

    def _check_collisions(self, Q: np.ndarray) -> str:
        problem = self.setup.problem
        x = Q[:, COORDINATE_GROUPS[BASE][0]]
        skip = self._through_the_stem() & (np.abs(x - STEM_X_M) < _STEM_BAND_HALF_WIDTH_M)
        for i, holders in enumerate(self.holders_at(self.times)):
            if skip[i]:
                continue
            if not config_collision_free(problem.variant(holders).checker, Q[i]):
                return f"collision at t = {self.times[i]:.2f} s (cup on {'+'.join(holders)})"
        return ""

    # ------------------------------------------------------------------ output
    def annotations(self) -> tuple[tuple[int, ...], ...]:
        a_on, a_off, b_on, b_off = self.toggles
        t = self.times
        c2 = (t >= a_on) & (t < a_off)
        c3 = (t >= b_on) & (t < b_off)
        return tuple((1, 2) if x else ((1, 3) if y else (1,)) for x, y in zip(c2, c3,
                                                                               strict=True))

    def demonstration(self, q: np.ndarray, participant: str, extra: dict) -> Demonstration:
        o = self.opt
        demo = Demonstration(
            times=self.times, configurations=q, active_constraints=self.annotations(),
            domain=DOMAIN_NAME, participant=participant, source_file="",
            configuration_names=CONFIGURATION_NAMES,
            coordinate_groups={k: list(v) for k, v in COORDINATE_GROUPS.items()},
            metadata={
                "generator": f"{__name__}.generate_handover_demonstrations",
                "noise_level": self.noise,
                "route_variation": float(o.route_variation),
                "options": dataclasses.asdict(o),
                "route": self.route_draws,
                "move_times_s": {k: [float(a), float(b)] for k, (a, b) in
                                 self.move_spans.items()},
                "nominal_toggle_times_s": [float(v) for v in self.nominal_toggles],
                "toggle_times_s": [float(v) for v in self.toggles],
                "toggle_events": list(TOGGLE_EVENTS),
                "release_time_s": float(self.release_s),
                "grasp_time_s": float(self.grasp_s),
                **extra,
            })
        return checked_demonstration(demo, INTENDED_SEQUENCE, what="hand-over",
                                     toggles=self.toggles)


class _AttemptFailed(Exception):
    """An attempt's key configurations could not be built (redrawn by the caller)."""

