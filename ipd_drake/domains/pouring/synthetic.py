"""Synthetic kinesthetic demonstrations of the Sawyer pouring task (the paper's Domain III).

ipd_drake's built-in data source for the pouring domain: :class:`~ipd_drake.lfd.demonstrations.
Demonstration` objects (right_j0..right_j6, rad, 20 Hz) in ``models/scenes/pouring.dmd.yaml``,
annotated ``() -> (1) -> (1,3) -> (1,2,3) -> (1,2) -> (2)`` with the ids of
:mod:`ipd_drake.domains.pouring.constraints`. The pour is scripted in task space (the route of
the nine recordings of participants 1-3) and turned into joints tick by tick by damped
least-squares IK with a null-space pull toward participant 1's postures; route parameters vary
with ``route_variation``, human-like imperfections (:mod:`ipd_drake.lfd.imperfections`) scale
with ``noise_level``; a misleading share turns the cup a quarter turn at the hover. The design,
the calibration and the measured validity are in ``docs/demonstrators.md`` ("Domain III").

Deterministic: one child seed per demonstration, a fixed number of draws per attempt.
"""

from __future__ import annotations

import dataclasses
import logging
import math

import numpy as np
from pydrake.common.eigen_geometry import AngleAxis
from pydrake.math import RigidTransform, RotationMatrix

from ipd_drake.checks import check_bool, check_fields, check_number
from ipd_drake.domains.pouring.constraints import (
    DOMAIN_NAME,
    MIN_HEIGHT_M,
    RECEPTACLE_XY_M,
    REFERENCE_QUATERNION_XYZW,
)
from ipd_drake.domains.pouring.scene import (
    POURING_SCENE_URL,
    POURING_START_Q,
    ROBOT_MODEL_INSTANCES,
)
from ipd_drake.lfd.demonstrations import Demonstration
from ipd_drake.lfd.imperfections import (
    SinusoidNoise,
    jitter_toggle_times,
    minimum_jerk,
    smoothstep,
)
from ipd_drake.lfd.synthetic import checked_demonstration, generate_seeded
from ipd_drake.manifolds.pose import TsrConstraint, project_to_tsr
from ipd_drake.manifolds.projection import ProjectionOptions
from ipd_drake.manifolds.tsr import Tsr, rotation_from_quaternion_xyzw
from ipd_drake.robots.sawyer import JOINT_NAMES, SawyerKinematics
from ipd_drake.robots.scenes import build_robot_diagram, make_collision_checker

_logger = logging.getLogger(__name__)

#: The constraint-set sequence every synthetic demonstration annotates.
INTENDED_SEQUENCE: tuple[tuple[int, ...], ...] = ((), (1,), (1, 3), (1, 2, 3), (1, 2), (2,))
#: The annotation toggles, in order; each one moves to the next set of INTENDED_SEQUENCE.
TOGGLE_EVENTS = ("1 on", "3 on", "2 on", "3 off", "1 off")
#: The scene the demonstrations are collision-free in.
SCENE_URL = POURING_SCENE_URL

# Sinusoids per smooth-noise channel (a fixed number, so the draws never depend on the options).
_NOISE_COMPONENTS = 12
# Smooth-noise channels: tilt about world x, tilt about world y, rotation about the vertical,
# position x, y, z.
_NOISE_CHANNELS = 6
# The moves of the scripted pour, in order.
_MOVES = ("lift", "traverse", "descent", "pour")
# Waits drawn per attempt (the script uses 9; one to spare).
_NUM_WAITS = 10
# Fourier terms of the smooth time warp of each move.
_WARP_TERMS = 3
# Grid of the arc-length estimate of the traverse curve.
_ARC_GRID = 101

#: Participant 1's joint postures (rad; mean of the three recordings) at the end of the lift,
#: at the hover, at the start of the pour and at the end: the null-space references of the IK.
#: (The recordings start from a different posture than POURING_START_Q; their right_hand path
#: is the one this module follows. Participants 2 and 3 held the elbow in other branches.)
REFERENCE_POSTURES = {
    "lift_end": (0.70, 0.07, -1.36, 0.96, 0.69, -0.34, -0.56),
    "hover": (-0.31, 0.15, -1.69, 1.16, 0.07, -1.54, 0.19),
    "pour_start": (-0.48, 0.82, -1.86, 1.12, 0.78, -1.57, -0.04),
    "pour_end": (-0.57, 0.93, -2.28, 1.21, 0.86, -1.47, -2.69),
}


@dataclasses.dataclass
class PouringDemonstratorOptions:
    """Options of the synthetic pouring demonstrator (see the module docstring).

    Imperfections are given at ``noise_level = 1`` and scaled by ``noise_level`` (standard
    deviations, extra waits, probabilities clipped to 1). Route spreads are scaled by
    ``route_variation`` instead. Base speeds and durations are properties of the demonstrator
    and are not scaled. Positions are right_hand's origin in the world frame (m).
    """

    # Dimensionless multiplier on all human-like imperfections (0 = an ideal demonstrator that
    # keeps the annotated constraints exactly and toggles the annotations on time).
    noise_level: float = 1.0
    # Dimensionless multiplier on the person-to-person route differences (0 = every
    # demonstration follows the nominal route). Not an imperfection: the constraints hold.
    route_variation: float = 1.0
    # Recording rate (Hz); ticks are evenly spaced, times start at 0 s.
    rate_hz: float = 20.0

    # ---------------------------------------------------------------- route (nominal +- spread)
    # End of the lift: cruise height (m, world z; recorded 0.25-0.44) and its spread (m).
    cruise_height_m: float = 0.36
    cruise_height_spread_m: float = 0.07
    # End of the lift: world x (m; recorded 0.77-0.93) and spread (m); world y (m; ~0.45).
    lift_x_m: float = 0.87
    lift_x_spread_m: float = 0.06
    lift_y_m: float = 0.45
    # Via point of the traverse, over the lower box (centre y -0.10): world x (m; recorded
    # ~0.76 for participant 1, ~1.0 for participants 2 and 3) and spread (m), world y (m), and
    # its rise above the straight line between lift end and hover (m).
    via_x_m: float = 0.86
    via_x_spread_m: float = 0.10
    via_y_m: float = -0.05
    via_rise_m: float = 0.02
    # Hover height over the receptacle (m; recorded 0.28-0.42) and spread (m).
    hover_height_m: float = 0.34
    hover_height_spread_m: float = 0.05
    # Pour height (m; recorded -0.08..0.05) and spread (m).
    pour_height_m: float = -0.02
    pour_height_spread_m: float = 0.04
    # Tilt of the cup at the end of the pour (deg; recorded 85-160) and spread (deg).
    pour_tilt_deg: float = 125.0
    pour_tilt_spread_deg: float = 30.0
    # Spread of the preferred rotation of the cup about the vertical (deg; recorded -14..+10
    # during the traverse); the cup turns to it during the lift.
    twist_spread_deg: float = 10.0
    # While descending beside the lower box the demonstrator moves this far away from it (world
    # -y), from the hover point or from the receptacle centre's y, whichever is farther from the
    # box (m; participants 1 and 3 poured ~0.03 m on that side). Within the planner-side
    # centring box (0.02 m), so the noise-free demonstrations stay centred.
    pour_clearance_shift_m: float = 0.015

    # ---------------------------------------------------------------- speeds and durations
    # Mean speeds of the minimum-jerk moves (m/s; peak 1.9 x mean): lift, traverse, descent.
    lift_speed_m_s: float = 0.12
    traverse_speed_m_s: float = 0.11
    descent_speed_m_s: float = 0.075
    # Mean tilt rate of the pour (deg/s).
    pour_rate_deg_s: float = 40.0
    # Idle time before the first annotation (s).
    start_idle_s: float = 0.5
    # Wait before and after every annotation toggle (s).
    toggle_lag_s: float = 0.3
    # Time centred at the hover height before the height is released (s; in (1,2,3)).
    hover_dwell_s: float = 1.0
    # Time the cup is held tilted at the end (s).
    pour_hold_s: float = 2.0

    # ---------------------------------------------------------------- imperfections (noise 1)
    # Std of the smooth tilt wobble about each horizontal world axis (deg; the tilt magnitude is
    # then Rayleigh distributed, mean 1.25 x this).
    tilt_wobble_deg: float = 4.5
    # Std of the person's constant tilt offset about each horizontal world axis (deg), clipped
    # at 2 std.
    tilt_bias_deg: float = 3.5
    # Std of the smooth wobble of the rotation about the vertical (deg).
    twist_wobble_deg: float = 3.0
    # Std of the smooth wobble of the hand position, per horizontal axis and vertically (m).
    position_wobble_m: float = 0.01
    height_wobble_m: float = 0.008
    # Std of the person's centring bias, per horizontal axis (m): where they think the centre is;
    # its length is clipped at 2 std. (The recorded hands stayed 0.035-0.05 m off centre.)
    centring_bias_m: float = 0.022
    # During the descent and the pour the position wobble toward the lower box (world +y) is
    # smoothly limited to this (m), as people keep clear of an obstacle beside the hand.
    box_side_wobble_limit_m: float = 0.01
    # Shortest and longest period of the wobble sinusoids (s).
    wobble_min_period_s: float = 2.5
    wobble_max_period_s: float = 20.0
    # Time over which the wobbles fade in after the start posture (s).
    wobble_fade_in_s: float = 1.5
    # Std of the log speed factor of each move (dimensionless).
    speed_std: float = 0.25
    # Amplitude of the smooth time warp within a move (dimensionless; times the noise level,
    # capped at 0.95 so that the warp stays monotonic at any level).
    speed_warp: float = 0.3
    # Probability of one pause inside each of the lift, traverse and descent.
    pause_probability: float = 0.3
    # Median duration of such a pause (s; log-normal, sigma 0.5).
    pause_duration_s: float = 0.8
    # Median extra idle time at the start (s; log-normal, sigma 0.7, clipped at 2 sigma).
    start_idle_extra_s: float = 1.5
    # Mean extra wait at every toggle, at the hover and after the pour (s; gamma, shape 2).
    wait_extra_s: float = 0.4
    # Std of the jitter of each toggle around its nominal time (s; negative = early), clipped at
    # 2.5 std.
    toggle_jitter_s: float = 0.3
    # Shortest time any constraint set stays annotated (s).
    min_segment_s: float = 0.1

    # ---------------------------------------------------------------- IK and validity
    # Gain of the per-tick null-space pull toward participant 1's postures
    # (:data:`REFERENCE_POSTURES`; fraction of the null-space error removed per tick; 0 = plain
    # successive projection). It keeps the elbow where a person put it and the wrist away from
    # its singularity (right_j5 = 0); it never moves the hand.
    posture_gain: float = 0.05
    # Tolerance of the per-tick pose projection: translation (m) and rotation (rad).
    ik_tolerance_m: float = 1e-4
    ik_tolerance_rad: float = 1e-4
    # Gauss-Newton iterations per tick.
    ik_max_iterations: int = 50
    # Largest joint change between two ticks (rad; 3 rad/s at 20 Hz, twice the fastest recorded
    # tick): a larger one (a fast wrist swing near its singularity) counts as a failed attempt.
    max_joint_step_rad: float = 0.15
    # Check every configuration for collisions in the pouring scene.
    check_collisions: bool = True
    # Attempts per demonstration before giving up.
    max_attempts: int = 5

    # ---------------------------------------------------------------- misleading demonstrations
    # Share in [0, 1] of the demonstrations of one call that mislead (the first
    # ``misleading_count`` of them, :func:`ipd_drake.lfd.synthetic.misleading_flags`):
    # dimensionless. A misleading demonstration hovers with the cup turned about the vertical by
    # ``misleading_twist_deg`` (see the module docstring); every other choice is the honest one.
    misleading_share: float = 0.0
    # The extra rotation of the cup about the world vertical at the hover of a misleading
    # demonstration (deg; negative = clockwise seen from above).
    misleading_twist_deg: float = -90.0

    def validate(self) -> None:
        """Raises ValueError naming the first out-of-range field."""
        where = "PouringDemonstratorOptions."
        positive = ("rate_hz", "lift_speed_m_s", "traverse_speed_m_s", "descent_speed_m_s",
                    "pour_rate_deg_s", "pour_tilt_deg", "wobble_min_period_s",
                    "wobble_max_period_s", "ik_tolerance_m", "ik_tolerance_rad",
                    "max_joint_step_rad")
        integers = {"ik_max_iterations": 1, "max_attempts": 1}
        unsigned = ("cruise_height_m", "lift_x_m", "lift_y_m", "via_x_m", "via_y_m",
                    "via_rise_m", "hover_height_m", "pour_height_m", "misleading_twist_deg")
        others = (*positive, *integers, *unsigned, "check_collisions", "misleading_share")
        check_bool(where + "check_collisions", self.check_collisions)
        check_fields(self, prefix=where, positive=positive, integers=integers,
                     fractions=("misleading_share",),
                     non_negative=[f.name for f in dataclasses.fields(self)
                                   if f.name not in others])
        for name in unsigned:
            check_number(where + name, getattr(self, name))
        if self.pour_tilt_deg <= self.pour_tilt_spread_deg * self.route_variation:
            raise ValueError("pour_tilt_deg must exceed pour_tilt_spread_deg * route_variation")
        if self.wobble_min_period_s > self.wobble_max_period_s:
            raise ValueError("wobble_min_period_s must not exceed wobble_max_period_s")
        if self.cruise_height_m - self.cruise_height_spread_m * self.route_variation \
                <= MIN_HEIGHT_M or self.hover_height_m - self.hover_height_spread_m \
                * self.route_variation <= MIN_HEIGHT_M:
            raise ValueError(f"cruise and hover heights must stay above the height constraint "
                             f"({MIN_HEIGHT_M} m) over their whole spread")


class PouringDemonstrationSetup:
    """The kinematics and collision checker shared by the demonstrations of one call.

    Build one to generate several batches without rebuilding the scene.

    Attributes:
        kinematics: right_hand FK and Jacobian of the pouring scene's plant.
        checker: a SceneGraphCollisionChecker over ("sawyer", "cup"), or None.
    """

    def __init__(self, *, check_collisions: bool = True):
        """Builds the pouring scene.

        Args:
            check_collisions: build the collision checker (else only the kinematics).
        """
        diagram = build_robot_diagram(scene=SCENE_URL)
        if check_collisions:
            self.checker = make_collision_checker(
                diagram, model_instance_names=ROBOT_MODEL_INSTANCES)
            plant = self.checker.plant()
        else:
            self.checker = None
            self._diagram = diagram  # keeps the plant alive
            plant = diagram.plant()
        self.kinematics = SawyerKinematics(plant)
        #: right_hand's pose at POURING_START_Q.
        self.X_WE_start = self.kinematics.X_WE(POURING_START_Q)


def generate_pouring_demonstrations(num_demos: int, *, rng: np.random.Generator,
                                    options: PouringDemonstratorOptions | None = None,
                                    participant: str = "synthetic",
                                    setup: PouringDemonstrationSetup | None = None,
                                    ) -> list[Demonstration]:
    """Generates human-like kinesthetic demonstrations of the pouring task.

    Args:
        num_demos: number of demonstrations (>= 0).
        rng: the only source of randomness; one child seed per demonstration is drawn from it
            up front, so the same generator state gives bitwise-identical output.
        options: demonstrator options (defaults when None).
        participant: the ``participant`` field of every demonstration.
        setup: the scene's kinematics and collision checker (built when None; it needs a
            checker when ``options.check_collisions``).

    Returns:
        ``num_demos`` demonstrations of domain "pouring": (N, 7) joint angles right_j0..right_j6
        (rad) starting at POURING_START_Q, times from 0 s at ``options.rate_hz``, annotated with
        :data:`INTENDED_SEQUENCE`. ``metadata`` records the options, the noise level, the
        demonstration's seed, the attempts it took, the route parameters and the nominal and
        actual toggle times.

    Raises:
        ValueError: invalid options or ``num_demos``.
        ValueError: a demonstration failed ``options.max_attempts`` times.
    """
    options = options or PouringDemonstratorOptions()
    options.validate()
    return generate_seeded(
        num_demos, rng=rng, misleading_share=options.misleading_share,
        make_setup=lambda: setup or PouringDemonstrationSetup(
            check_collisions=options.check_collisions),
        generate_one=lambda r, shared, misleading, metadata:
        generate_pouring_demonstration(rng=r, options=options, participant=participant,
                                     setup=shared, misleading=misleading, metadata=metadata),
        what="pouring", noise_level=options.noise_level)


def generate_pouring_demonstration(*, rng: np.random.Generator,
                                   options: PouringDemonstratorOptions | None = None,
                                   participant: str = "synthetic",
                                   setup: PouringDemonstrationSetup | None = None,
                                   misleading: bool = False,
                                   metadata: dict | None = None) -> Demonstration:
    """One synthetic pouring demonstration (see :func:`generate_pouring_demonstrations`).

    Args:
        rng: source of randomness (consumed).
        options: demonstrator options (defaults when None).
        participant: the ``participant`` field.
        setup: kinematics and collision checker (built when None).
        misleading: hover with the cup turned by ``options.misleading_twist_deg`` (the
            misleading choice of the module docstring) instead of the honest twist.
        metadata: extra entries merged into the demonstration's metadata.

    Raises:
        ValueError: every one of ``options.max_attempts`` attempts failed.
    """
    options = options or PouringDemonstratorOptions()
    options.validate()
    setup = setup or PouringDemonstrationSetup(check_collisions=options.check_collisions)
    if options.check_collisions and setup.checker is None:
        raise ValueError("options.check_collisions needs a setup with a collision checker")
    reasons = []
    for attempt in range(1, options.max_attempts + 1):
        script = _Script(options, rng, setup.X_WE_start, misleading=misleading)
        q, reason = _solve_ik(script, setup, options)
        if q is not None:
            if attempt > 1:
                _logger.debug(f"synthetic pouring demo needed {attempt} attempts: {reasons}")
            return script.demonstration(q, participant, {"attempts": attempt,
                                                         "misleading": bool(misleading),
                                                         **(metadata or {})})
        reasons.append(reason)
    raise ValueError(f"no valid synthetic pouring demonstration in {options.max_attempts} "
                     f"attempts at noise level {options.noise_level:g} (the arm cannot follow "
                     f"so noisy a demonstrator above level ~2): {'; '.join(reasons[:3])}")


# ===================================================================================== internals
def _softplus(x: np.ndarray, width: float) -> np.ndarray:
    """A smooth max(x, 0) (equal to it where |x| >> width)."""
    return width * np.logaddexp(0.0, np.asarray(x) / width)


def _clip_norm(v: np.ndarray, max_norm: float) -> np.ndarray:
    """v scaled down to length max_norm if it is longer."""
    n = float(np.linalg.norm(v))
    return v * (max_norm / n) if n > max_norm else np.asarray(v, dtype=float)


class _Move:
    """A minimum-jerk progress profile lambda(t) from 0 to 1, optionally with a pause.

    Sub-moves (t_start, duration, lambda_from, lambda_to) are each a minimum-jerk profile whose
    normalised time is smoothly warped: u -> u + a * sum_k c_k sin(k pi u) / (k pi) with
    sum |c_k| <= 1 and a < 1, which keeps u(0) = 0, u(1) = 1 and the profile monotonic.
    """

    def __init__(self, warp_amplitude: float, warp_coefficients: np.ndarray):
        self.pieces: list[tuple[float, float, float, float]] = []
        c = np.asarray(warp_coefficients, dtype=float)
        norm = float(np.abs(c).sum())
        self.c = c / norm if norm > 1.0 else c
        self.a = float(warp_amplitude)
        self.k = np.arange(1, len(self.c) + 1) * math.pi

    def add(self, t_start: float, duration: float, lam_from: float, lam_to: float) -> None:
        self.pieces.append((float(t_start), float(duration), float(lam_from), float(lam_to)))

    def _warp(self, u: np.ndarray) -> np.ndarray:
        if self.a == 0.0:
            return u
        return u + self.a * (np.sin(np.outer(u, self.k)) / self.k) @ self.c

    def __call__(self, t: np.ndarray) -> np.ndarray:
        lam = np.zeros_like(t)
        for t0, d, a, b in self.pieces:
            u = np.clip((t - t0) / d, 0.0, 1.0)
            inside = t >= t0
            lam = np.where(inside, a + (b - a) * minimum_jerk(self._warp(u)), lam)
        return lam


class _Script:
    """One attempt: the random draws, the timeline, the task-space targets and annotations."""

    def __init__(self, options: PouringDemonstratorOptions, rng: np.random.Generator,
                 X_WE_start: RigidTransform, *, misleading: bool = False):
        o = self.opt = options
        self.misleading = bool(misleading)
        noise = self.noise = float(options.noise_level)
        var = float(options.route_variation)
        # ---- every draw of the attempt, in a fixed order and number
        u_route = rng.uniform(-1.0, 1.0, size=7)
        z_bias = rng.standard_normal(2)
        z_tilt_bias = rng.standard_normal(2)
        z_speed = rng.standard_normal(len(_MOVES))
        warp_c = rng.uniform(-1.0, 1.0, size=(len(_MOVES), _WARP_TERMS))
        u_pause = rng.uniform(size=(len(_MOVES), 2))
        z_pause = rng.standard_normal(len(_MOVES))
        z_idle = rng.standard_normal()
        g_wait = rng.standard_gamma(2.0, size=_NUM_WAITS)
        z_jitter = rng.standard_normal(len(TOGGLE_EVENTS))
        u_noise = rng.uniform(size=(_NOISE_CHANNELS, 2, _NOISE_COMPONENTS))

        # ---- route
        self.R_ref = rotation_from_quaternion_xyzw(REFERENCE_QUATERNION_XYZW)
        self.route = {
            "cruise_height_m": o.cruise_height_m + var * o.cruise_height_spread_m * u_route[0],
            "lift_x_m": o.lift_x_m + var * o.lift_x_spread_m * u_route[1],
            "via_x_m": o.via_x_m + var * o.via_x_spread_m * u_route[2],
            "hover_height_m": o.hover_height_m + var * o.hover_height_spread_m * u_route[3],
            "pour_height_m": o.pour_height_m + var * o.pour_height_spread_m * u_route[4],
            "pour_tilt_deg": o.pour_tilt_deg + var * o.pour_tilt_spread_deg * u_route[5],
            "twist_deg": var * o.twist_spread_deg * u_route[6],
            "centring_bias_m": (noise * o.centring_bias_m * _clip_norm(z_bias, 2.0)).tolist(),
            "tilt_bias_deg": (noise * o.tilt_bias_deg * _clip_norm(z_tilt_bias, 2.0)).tolist(),
        }
        r = self.route
        self._build_path(r, X_WE_start)

        # ---- timeline
        self._wait_draws = iter(g_wait)
        speeds = {"lift": o.lift_speed_m_s, "traverse": o.traverse_speed_m_s,
                  "descent": o.descent_speed_m_s}
        lengths = {"lift": float(np.linalg.norm(self.P1 - self.P0)),
                   "traverse": self.traverse_length_m,
                   "descent": float(np.linalg.norm(self.P3 - self.P2))}
        self.moves: dict[str, _Move] = {}
        nominal: list[float] = []
        t = o.start_idle_s + noise * o.start_idle_extra_s * math.exp(
            0.7 * float(np.clip(z_idle, -2.0, 2.0)))
        nominal.append(t)                                      # 1 on
        t += self._wait()
        self.move_start_s = {}
        for index, name in enumerate(_MOVES):
            if name == "pour":
                base = r["pour_tilt_deg"] / o.pour_rate_deg_s
            else:
                base = lengths[name] / speeds[name]
            # Slower with the noise without bound, faster at most as at level 1 (a person who
            # is noisier is not quicker; a much faster move would outrun the arm's joints).
            duration = max(base, 1.0 / o.rate_hz) * math.exp(max(
                noise * o.speed_std * float(np.clip(z_speed[index], -2, 2)), -2 * o.speed_std))
            move = _Move(min(noise * o.speed_warp, 0.95), warp_c[index])
            self.move_start_s[name] = t
            pause = name != "pour" and u_pause[index, 0] < min(1.0, noise * o.pause_probability)
            if pause:
                split = 0.25 + 0.5 * float(u_pause[index, 1])
                move.add(t, duration * split, 0.0, split)
                t += duration * split + o.pause_duration_s * math.exp(
                    0.5 * float(np.clip(z_pause[index], -2, 2)))
                move.add(t, duration * (1.0 - split), split, 1.0)
                t += duration * (1.0 - split)
            else:
                move.add(t, duration, 0.0, 1.0)
                t += duration
            self.moves[name] = move
            if name == "lift":
                t += self._wait()
                nominal.append(t)                              # 3 on
                t += self._wait()
            elif name == "traverse":
                t += self._wait()
                nominal.append(t)                              # 2 on
                t += o.hover_dwell_s + self._wait()
                nominal.append(t)                              # 3 off
                t += self._wait()
            elif name == "descent":
                t += self._wait()
                nominal.append(t)                              # 1 off
                t += self._wait()
        t += o.pour_hold_s + self._wait()
        rate = o.rate_hz
        self.times = np.arange(int(math.floor(t * rate + 1e-9)) + 1) / rate
        self.nominal_toggles = nominal
        self.toggles = self._jitter(nominal, z_jitter)

        # ---- smooth noise channels
        n = noise
        stds = [n * math.radians(o.tilt_wobble_deg), n * math.radians(o.tilt_wobble_deg),
                n * math.radians(o.twist_wobble_deg), n * o.position_wobble_m,
                n * o.position_wobble_m, n * o.height_wobble_m]
        self.wobble = [SinusoidNoise(u_noise[i, 0], u_noise[i, 1], stds[i],
                                    o.wobble_min_period_s, o.wobble_max_period_s)
                       for i in range(_NOISE_CHANNELS)]

    # ------------------------------------------------------------------ route geometry
    def _build_path(self, r: dict, start: RigidTransform) -> None:
        o = self.opt
        self.P0 = start.translation().copy()
        # The start orientation as swing * twist(psi0) * R_ref, swing about a horizontal axis.
        M = start.rotation().multiply(self.R_ref.inverse())
        quat = M.ToQuaternion()
        self.psi0 = 2.0 * math.atan2(quat.z(), quat.w())
        swing = AngleAxis(M.multiply(RotationMatrix.MakeZRotation(self.psi0).inverse())
                          .matrix())
        self.swing0_axis = np.array(swing.axis())
        self.swing0_angle = float(swing.angle())
        bias = np.array(r["centring_bias_m"])
        centre = np.array(RECEPTACLE_XY_M) + bias
        self.P1 = np.array([r["lift_x_m"], o.lift_y_m, r["cruise_height_m"]])
        self.P2 = np.array([centre[0], centre[1], r["hover_height_m"]])
        pour_y = min(centre[1], RECEPTACLE_XY_M[1]) - o.pour_clearance_shift_m
        self.P3 = np.array([centre[0], pour_y, r["pour_height_m"]])
        # Quadratic Bezier P1 -> P2 through the via point at parameter 1/2.
        s_via = (o.via_y_m - self.P1[1]) / (self.P2[1] - self.P1[1])
        z_line = self.P1[2] + s_via * (self.P2[2] - self.P1[2])
        via = np.array([r["via_x_m"], o.via_y_m, z_line + o.via_rise_m])
        self.C = 2.0 * via - 0.5 * (self.P1 + self.P2)
        s = np.linspace(0.0, 1.0, _ARC_GRID)
        curve = self._bezier(s)
        self.traverse_length_m = float(np.linalg.norm(np.diff(curve, axis=0), axis=1).sum())
        self.route_points = {"lift_end": self.P1.tolist(), "via": via.tolist(),
                             "hover": self.P2.tolist(), "pour": self.P3.tolist()}

    def _bezier(self, s: np.ndarray) -> np.ndarray:
        s = s[:, None]
        return (1 - s) ** 2 * self.P1 + 2 * s * (1 - s) * self.C + s * s * self.P2

    # ------------------------------------------------------------------ timing helpers
    def _wait(self) -> float:
        """A wait around a toggle (s): the base lag plus a noise-scaled gamma extra."""
        g = float(next(self._wait_draws))
        return self.opt.toggle_lag_s + self.noise * self.opt.wait_extra_s * g / 2.0

    def _jitter(self, nominal: list[float], z: np.ndarray) -> list[float]:
        """Early or late toggles, kept in order with a minimum time in every set."""
        o = self.opt
        gap = max(o.min_segment_s, 2.0 / o.rate_hz)
        return jitter_toggle_times(nominal, z, std_s=self.noise * o.toggle_jitter_s, gap_s=gap,
                                   end_s=self.times[-1], after_s=gap)

    # ------------------------------------------------------------------ targets
    def postures(self) -> np.ndarray:
        """(N, 7) the null-space reference posture of every tick (rad)."""
        lam = {name: move(self.times) for name, move in self.moves.items()}
        keys = [np.asarray(POURING_START_Q)] + [np.asarray(REFERENCE_POSTURES[k]) for k in
                                                  ("lift_end", "hover", "pour_start", "pour_end")]
        q = np.tile(keys[0], (self.times.size, 1))
        for index, name in enumerate(_MOVES):
            started = lam[name] > 0
            q[started] = keys[index] + np.outer(lam[name][started], keys[index + 1] - keys[index])
        return q

    def targets(self) -> list[RigidTransform]:
        """The target pose X_WE of every tick."""
        t = self.times
        lam = {name: move(t) for name, move in self.moves.items()}
        fade_in = smoothstep((t - self.move_start_s["lift"]) / max(self.opt.wobble_fade_in_s,
                                                                     1e-9))
        w = [channel(t) * fade_in for channel in self.wobble]
        # Position: lift, then the traverse curve, then the descent.
        p = self.P0 + np.outer(lam["lift"], self.P1 - self.P0)
        on_curve = lam["traverse"] > 0
        p[on_curve] = self._bezier(lam["traverse"][on_curve])
        descending = lam["descent"] > 0
        lam_down = lam["descent"][descending]
        # Down linearly in the descent's progress; sideways (away from the lower box) in its
        # first half, while still above the box top.
        p[descending] = self.P2 + np.outer(lam_down, self.P3 - self.P2)
        p[descending, :2] = self.P2[:2] + np.outer(smoothstep(2.0 * lam_down),
                                                   self.P3[:2] - self.P2[:2])
        wobble_y = w[4]
        if descending.any() and self.wobble[4].amplitude > 0.0:
            # Smoothly limit the wobble toward the box (+y) while beside it.
            limit = self.opt.box_side_wobble_limit_m
            near_box = smoothstep(2.0 * lam["descent"])
            wobble_y = wobble_y - near_box * _softplus(wobble_y - limit, 0.002)
        p = p + np.column_stack([w[3], wobble_y, w[5]])
        # Orientation: tilt wobble * swing (fades out during the lift) * twist * R_ref * pour.
        straighten = 1.0 - lam["lift"]
        psi = (self.psi0 + (math.radians(self.route["twist_deg"]) - self.psi0) * lam["lift"]
               + w[2])
        if self.misleading:
            # The misleading choice: turned about the vertical during the traverse, back to the
            # honest twist during the descent.
            psi = psi + math.radians(self.opt.misleading_twist_deg) * (
                lam["traverse"] - lam["descent"])
        pour = -math.radians(self.route["pour_tilt_deg"]) * lam["pour"]
        tilt_bias = np.radians(self.route["tilt_bias_deg"])
        tilt_x = w[0] + tilt_bias[0] * fade_in
        tilt_y = w[1] + tilt_bias[1] * fade_in
        out = []
        for i in range(t.size):
            R = RotationMatrix(AngleAxis(self.swing0_angle * straighten[i], self.swing0_axis))
            wobble = np.array([tilt_x[i], tilt_y[i], 0.0])
            angle = float(np.linalg.norm(wobble))
            if angle > 0.0:
                R = RotationMatrix(AngleAxis(angle, wobble / angle)).multiply(R)
            R = R.multiply(RotationMatrix.MakeZRotation(psi[i])).multiply(self.R_ref)
            if pour[i] != 0.0:
                R = R.multiply(RotationMatrix.MakeZRotation(pour[i]))
            out.append(RigidTransform(R, p[i]))
        if not np.array_equal(out[0].translation(), self.P0):
            raise RuntimeError("internal error: the first target is not the start pose")
        return out

    # ------------------------------------------------------------------ output
    def annotations(self) -> tuple[tuple[int, ...], ...]:
        one_on, three_on, two_on, three_off, one_off = self.toggles
        t = self.times
        c1 = (t >= one_on) & (t < one_off)
        c2 = t >= two_on
        c3 = (t >= three_on) & (t < three_off)
        return tuple(tuple(i for i, on in ((1, a), (2, b), (3, c)) if on)
                     for a, b, c in zip(c1, c2, c3, strict=True))

    def demonstration(self, q: np.ndarray, participant: str, extra: dict) -> Demonstration:
        o = self.opt
        demo = Demonstration(
            times=self.times, configurations=q, active_constraints=self.annotations(),
            domain=DOMAIN_NAME, participant=participant, source_file="",
            configuration_names=JOINT_NAMES,
            metadata={
                "generator": f"{__name__}.generate_pouring_demonstrations",
                "noise_level": self.noise,
                "route_variation": float(o.route_variation),
                "options": dataclasses.asdict(o),
                "scene": SCENE_URL,
                "route": {k: (float(v) if not isinstance(v, list) else v)
                          for k, v in self.route.items()},
                "route_points_m": self.route_points,
                "move_start_times_s": {k: float(v) for k, v in self.move_start_s.items()},
                "nominal_toggle_times_s": [float(v) for v in self.nominal_toggles],
                "toggle_times_s": [float(v) for v in self.toggles],
                "toggle_events": list(TOGGLE_EVENTS),
                **extra,
            })
        return checked_demonstration(demo, INTENDED_SEQUENCE, what="pouring",
                                     toggles=self.toggles)


def _solve_ik(script: _Script, setup: PouringDemonstrationSetup,
              options: PouringDemonstratorOptions) -> tuple[np.ndarray | None, str]:
    """Successive projection onto the per-tick target poses; (q (N, 7), "") or (None, reason)."""
    kin = setup.kinematics
    targets = script.targets()
    tolerance = (options.ik_tolerance_m, options.ik_tolerance_rad)
    projection = ProjectionOptions(tolerance_scale=1.0, max_iterations=options.ik_max_iterations,
                                   damping=1e-8)
    postures = script.postures() if options.posture_gain > 0 else None
    q = np.empty((len(targets), 7))
    q_previous = POURING_START_Q.copy()
    for i, X_WE in enumerate(targets):
        constraint = TsrConstraint(kin, Tsr(X_WE), tolerance=tolerance)
        seed = q_previous
        if postures is not None and i > 0:
            # A step toward the reference posture within the null space of the hand's pose.
            J = kin.jacobian(q_previous)
            error = postures[i] - q_previous
            null_step = error - np.linalg.pinv(J, rcond=1e-6) @ (J @ error)
            seed = q_previous + options.posture_gain * null_step
        result = project_to_tsr(seed, constraint, kin, options=projection)
        if not result.success:
            return None, f"IK failed at t = {script.times[i]:.2f} s ({result.reason})"
        step = float(np.abs(result.q - q_previous).max())
        if step > options.max_joint_step_rad:
            return None, f"joint jump of {step:.2f} rad at t = {script.times[i]:.2f} s"
        q[i] = result.q
        q_previous = result.q
    if options.check_collisions and setup.checker is not None:
        for i in range(len(targets)):
            if not setup.checker.CheckConfigCollisionFree(q=q[i]):
                return None, f"collision at t = {script.times[i]:.2f} s"
    return q, ""
