"""Synthetic task-agnostic Sawyer demonstrations for the paper's Domain I (biased sampling).

In Domain I (Sec. IV-A) demonstrators moved the Sawyer around kinesthetically while keeping one
constraint (a cup upright; a glue bottle on a line with its orientation held), with no task
beyond that; a KDE of the recorded joint angles then biases the candidates of a projection. This
module is ipd_drake's built-in stand-in for those recordings (the default of
``ipd-drake evaluate biased-sampling`` without ``--demos``): :class:`Demonstration` objects of
domain ``"biased-sampling"`` in the Domain I scene (base at z = 0.9 m), with no constraint
annotations (the published Domain I files have none either).

How a demonstration is made (all in joint space, rad):

1. **Start posture.** The Sawyer's neutral posture plus gaussian noise (``start_spread_rad``),
   projected onto the task's TSR (:func:`ipd_drake.domains.biased_sampling.scene.task_tsr`) to
   1e-4; retried until the projection converges inside the joint limits and, with
   ``avoid_collisions``, collision-free (self-collision and the ground).
2. **Clean path on the manifold.** A person moves the arm smoothly and keeps the constraint: the
   joint velocity direction is an Ornstein-Uhlenbeck process (correlation time
   ``direction_correlation_s``), scaled to ``speed_rad_s``, with a weak pull back toward the start
   posture (``posture_return_rate_hz``: people stay in a comfortable region); every step is
   projected back onto the TSR (a near start: one to three iterations). A step that fails (no
   convergence, a joint limit, a collision) is retried with the direction reversed; if that also
   fails the arm holds still for the tick.
3. **Human imperfection.** The recorded configuration is the clean one plus smooth tremor/drift:
   an independent Ornstein-Uhlenbeck process per joint with stationary std ``tremor_rad`` and
   correlation time ``tremor_correlation_s``. At the default 0.02 rad the recorded upright
   orientation leaves the +-0.07 rad band by a few hundredths of a radian on part of the ticks,
   like the published upright recording (median 0.02 rad past the band). The tremor is not
   collision-checked.

Determinism: one child seed per demonstration is drawn from the caller's generator up front; each
demonstration draws only from its own child generator, so the same generator state gives
bitwise-identical demonstrations and the first k of n demonstrations do not depend on n.
"""

from __future__ import annotations

import dataclasses
import logging

import numpy as np

from ipd_drake.checks import check_fields
from ipd_drake.domains.biased_sampling.scene import (
    DOMAIN_NAME,
    build_domain1_kinematics,
    make_domain1_collision_checker,
    normalize_task,
    task_tsr,
)
from ipd_drake.lfd.demonstrations import Demonstration
from ipd_drake.lfd.imperfections import ou_step
from ipd_drake.manifolds.pose import TsrConstraint, project_to_tsr
from ipd_drake.manifolds.projection import ProjectionOptions
from ipd_drake.robots.sawyer import JOINT_NAMES, NEUTRAL_Q, SawyerKinematics

_logger = logging.getLogger(__name__)



@dataclasses.dataclass
class SawyerPoseDemonstratorOptions:
    """Options of the synthetic Domain I demonstrator (see the module docstring)."""

    # Demonstrations per call when the caller does not say (the published subject 1 gave one
    # upright and two glue recordings).
    num_demos: int = 2
    # Duration of each demonstration (s) and recording rate (Hz).
    duration_s: float = 30.0
    rate_hz: float = 20.0
    # Std of the gaussian offset of the start posture from NEUTRAL_Q before projection (rad).
    start_spread_rad: float = 0.5
    # Joint-space speed of the clean motion (rad/s, 2-norm over the 7 joints).
    speed_rad_s: float = 0.35
    # Correlation time of the motion direction (s).
    direction_correlation_s: float = 1.5
    # Rate of the pull back toward the start posture (1/s; 0 = a free random walk).
    posture_return_rate_hz: float = 0.05
    # Stationary std (rad, per joint) and correlation time (s) of the recorded tremor/drift.
    tremor_rad: float = 0.02
    tremor_correlation_s: float = 0.5
    # Keep the clean path free of self-collision and ground contact (needs a collision checker,
    # built once per call).
    avoid_collisions: bool = True
    # Start postures tried before giving up.
    max_start_attempts: int = 200

    def validate(self) -> None:
        """Raises ValueError naming the first invalid field."""
        check_fields(self, positive=("duration_s", "rate_hz", "speed_rad_s",
                                     "direction_correlation_s", "tremor_correlation_s"),
                     non_negative=("start_spread_rad", "posture_return_rate_hz", "tremor_rad"),
                     integers={"num_demos": 0, "max_start_attempts": 1})
        if self.duration_s * self.rate_hz < 2:
            raise ValueError("a demonstration needs at least 2 ticks (duration_s * rate_hz)")


class _Setup:
    """The kinematics, constraint and optional collision checker shared by one call."""

    def __init__(self, task: str, kinematics: SawyerKinematics | None, avoid_collisions: bool):
        if kinematics is None:
            kinematics = build_domain1_kinematics()
        self.kinematics = kinematics
        self.tsr = task_tsr(task)
        self.constraint = TsrConstraint(kinematics, self.tsr, tolerance=(1e-4, 1e-4))
        self.options = ProjectionOptions(tolerance_scale=1.0, max_iterations=60, damping=1e-6,
                                         max_step=0.5)
        self.checker = None
        if avoid_collisions:
            self.checker = make_domain1_collision_checker()

    def project(self, q: np.ndarray) -> np.ndarray | None:
        result = project_to_tsr(q, self.constraint, self.kinematics, options=self.options)
        if not result.success or not self.kinematics.within_limits(result.q):
            return None
        if self.checker is not None and not self.checker.CheckConfigCollisionFree(q=result.q):
            return None
        return result.q


def generate_sawyer_pose_demonstration(task: str, *, rng: np.random.Generator,
                                       options: SawyerPoseDemonstratorOptions | None = None,
                                       kinematics: SawyerKinematics | None = None,
                                       participant: str = "synthetic",
                                       metadata: dict | None = None,
                                       _setup: _Setup | None = None) -> Demonstration:
    """One synthetic Domain I demonstration of ``task`` (see the module docstring).

    Raises:
        RuntimeError: no start posture was found in ``max_start_attempts`` tries.
    """
    options = options or SawyerPoseDemonstratorOptions()
    options.validate()
    setup = _setup or _Setup(task, kinematics, options.avoid_collisions)
    kin = setup.kinematics
    num_ticks = int(round(options.duration_s * options.rate_hz))
    dt = 1.0 / options.rate_hz
    # Fixed draw order: start attempts, then per tick (direction, tremor).
    q = None
    for _attempt in range(options.max_start_attempts):
        guess = np.clip(NEUTRAL_Q + options.start_spread_rad * rng.standard_normal(7),
                        kin.lower, kin.upper)
        q = setup.project(guess)
        if q is not None:
            break
    if q is None:
        raise RuntimeError(f"no {task} start posture found in {options.max_start_attempts} "
                           f"attempts")
    q_home = q.copy()
    direction = rng.standard_normal(7)
    tremor = options.tremor_rad * rng.standard_normal(7)
    clean = np.empty((num_ticks, 7))
    recorded = np.empty((num_ticks, 7))
    held = 0
    for t in range(num_ticks):
        clean[t] = q
        recorded[t] = np.clip(q + tremor, kin.lower, kin.upper)
        direction = ou_step(direction, rng.standard_normal(direction.shape), dt=dt,
                            correlation=options.direction_correlation_s, std=1.0)
        tremor = ou_step(tremor, rng.standard_normal(tremor.shape), dt=dt,
                         correlation=options.tremor_correlation_s, std=options.tremor_rad)
        norm = float(np.linalg.norm(direction))
        if norm < 1e-12:
            continue
        step = (options.speed_rad_s * dt / norm) * direction
        pull = -options.posture_return_rate_hz * dt * (q - q_home)
        moved = None
        for sign in (1.0, -1.0):
            moved = setup.project(np.clip(q + sign * step + pull, kin.lower, kin.upper))
            if moved is not None:
                if sign < 0:
                    direction = -direction
                break
        if moved is None:
            held += 1
        else:
            q = moved
    times = np.arange(num_ticks) * dt
    meta = {
        "generator": f"{__name__}.generate_sawyer_pose_demonstrations",
        "task": task,
        "options": dataclasses.asdict(options),
        "held_ticks": held,
        "clean_configurations": clean.tolist(),
        **(metadata or {}),
    }
    if held:
        _logger.debug(f"synthetic {task} demonstration: held still on {held} of {num_ticks} "
                      f"ticks (blocked steps)")
    return Demonstration(times=times, configurations=recorded,
                         active_constraints=tuple(() for _ in range(num_ticks)),
                         domain=DOMAIN_NAME, participant=participant, source_file="",
                         configuration_names=JOINT_NAMES, metadata=meta)


def generate_sawyer_pose_demonstrations(task: str, *, rng: np.random.Generator,
                                        num_demos: int | None = None,
                                        options: SawyerPoseDemonstratorOptions | None = None,
                                        kinematics: SawyerKinematics | None = None,
                                        participant: str = "synthetic") -> list[Demonstration]:
    """Synthetic human-like demonstrations of a Domain I task.

    Args:
        task: "orientation" or "glue" (see
        :func:`ipd_drake.domains.biased_sampling.scene.task_tsr`). rng: the only source of
        randomness (one child seed per demonstration, drawn up front). num_demos: how many (default
        ``options.num_demos``). options: demonstrator options (defaults when None).
        kinematics: the Domain I kinematics (base at z = 0.9; built when None).
        participant: the ``participant`` of every demonstration.

    Returns:
        Demonstrations with (N, 7) joint angles right_j0..right_j6 (rad), times from 0 s at
        ``options.rate_hz``, empty constraint annotations, domain "biased-sampling";
        ``metadata`` holds the options, the demonstration's seed and its clean (noise-free,
        constraint-compliant) configurations.

    Raises:
        ValueError: unknown task or invalid options.
        RuntimeError: a start posture could not be found.
    """
    task = normalize_task(task)
    options = options or SawyerPoseDemonstratorOptions()
    options.validate()
    count = options.num_demos if num_demos is None else int(num_demos)
    if count < 0:
        raise ValueError(f"num_demos must be >= 0; got {num_demos!r}")
    if not isinstance(rng, np.random.Generator):
        raise TypeError(f"rng must be a numpy.random.Generator; got {type(rng).__name__}")
    seeds = rng.integers(0, 2**63 - 1, size=count, dtype=np.int64)
    if count == 0:
        return []
    setup = _Setup(task, kinematics, options.avoid_collisions)
    demos = [generate_sawyer_pose_demonstration(
        task, rng=np.random.default_rng(int(seed)), options=options, participant=participant,
        metadata={"demo_index": k, "demo_seed": int(seed)}, _setup=setup)
        for k, seed in enumerate(seeds)]
    _logger.info(f"generated {count} synthetic {task} demonstration(s), "
                 f"{demos[0].num_ticks} ticks each")
    return demos
