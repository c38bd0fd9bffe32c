"""The paper's Domain I: time to find N constraint-compliant points vs the biased fraction.

Protocol (Sec. IV-A and Fig. 6 of the paper): candidates are drawn, a fraction ``bias_fraction``
from a gaussian KDE of demonstrated joint configurations and the rest uniformly in the joint
limits (:class:`ipd_drake.sampling.BiasedSampler`); each candidate is projected onto a TSR by
damped least squares (:func:`ipd_drake.tsr_constraint.project_to_tsr`), and the clock runs until
``points`` candidates became compliant. :func:`run_sampling_study` sweeps the fraction and returns
one row per level; :func:`plot_sampling_study` draws the Fig. 6 layout (it is the only function
here that needs matplotlib, imported inside it; nothing computational calls it).

**Scene and frames.** In the authors' Domain I simulation the robot base stands at z = 0.9 m
(:data:`ROBOT_BASE_HEIGHT_M`); the TSR poses below are **world** poses of that scene, and
:func:`build_domain1_kinematics` welds ``sawyer::base`` there, so forward kinematics X_WE is in the
same world frame (the recorded demonstration poses are in the base frame B, X_WB = (0, 0, 0.9)).

**The two tasks** (:func:`task_tsr`), with translation bounds along **world** axes (X_WT is a pure
translation) and the reference orientation in X_TE, as the authors' upright experiment wrote it
(T0_w = [0, 0, 0.9, 0, 0, 0], Tw_e = [0, 0, 0, pi/2, 0, pi/2]; Berenson et al.'s TSR semantics,
:mod:`ipd_drake.tsr`):

* ``"orientation"`` (upright cup): position free; roll and pitch of R_WE * R_ref^T within
  +-0.07 rad (the tilt about world x and y), yaw free (rotation about the world vertical). The
  authors' reference RPY(pi/2, 0, pi/2) is for their end-effector link (the orientation of
  ``right_l6``: x sideways, y up, z forward); for our E = ``right_hand`` (+90 deg about z from
  ``right_l6``) it is R_ref = RPY(pi/2, 0, pi/2) * Rz(pi/2): x up, y toward -world y, z (the
  approach axis) forward and level. The published upright demonstration holds that orientation
  approximately (25 % of its ticks inside the band, median 0.02 rad past it).
* ``"glue"`` (line tracing): the tool point P, 0.137 m along E's z (:data:`GLUE_TOOL_OFFSET_M`,
  the point the glue recordings log), at world x 0.7436 +- 0.02 m, y free (the traced line runs
  along world y), z in [0.7216, 0.7716] m (0..0.05 above the base pose), and R_WE * R_g^T within
  +-0.07 rad in roll, pitch and yaw, with R_g = RPY(-2.35393, -0.05158, -1.54997) (E's
  orientation in the recordings). The published glue recordings trace the line ~3.5-4 cm *below*
  that band (world z ~0.68-0.70 m) and meet every other row: they are near-compliant, which is
  all the KDE needs.

Both readings differ from a literal "T = the base pose, bounds in T's axes": with the rotated T
the translation rows of the glue TSR would bound directions diagonal to the line, and the
upright TSR would leave the rotation about the horizontal approach axis free instead of the
rotation about the vertical. See :func:`task_tsr`.

**Compliant** = the projection converged (every bounded displacement row within the
tolerance) inside the joint limits (``project_to_tsr`` clips each iterate to the limits, and the
result is checked again) and the point is collision-free: no self-collision of the capsule model,
no contact with the robot's head and pedestal (part of the Sawyer model), none with a ground slab
whose top is at z = 0. That is what the authors' sampler counted (their TSR-constrained state
space validated every candidate before projecting it and the projected point after), and what a
planner needs from a point. ``check_collisions=False`` counts converged projections only.

**Candidate checks** (``candidate_check``): a candidate in collision mostly projects into
collision, so checking it first saves its projection. 63 % of uniform draws collide (the head
and the pedestal are most of it), while KDE draws lie around collision-free demonstrations
(0.5 % collide), so by default only uniform candidates are checked first ("uniform"); "all" is
the authors' order, "none" checks only the projected points.

**Projection presets** (:data:`PROJECTION_PRESETS`): ``"protocol"`` is the paper's tolerance 0.1
(m or rad, per displacement row; the authors tested the 2-norm of the displacement against 0.1)
and at most 500 iterations; ``"default"`` is tolerance 1e-3 (1 mm / 1 mrad, what a constrained
planner needs) and at most 100 iterations; ``"paper"`` is the authors' sampler: the protocol's
numbers with their heavy damping, fractional step, travel limit, rejection at the joint limits
and a collision check of every candidate. With our efficient steps the upright constraint is
easy from uniform candidates (2-4 iterations, ~100 % converge); what makes uniform sampling
slow is that most uniform candidates, or their projections, collide. At bias fraction f the time
to N points cannot fall below what the (1 - f) uniform share costs alone: with a share p of
uniform candidates becoming compliant, the speed-up is at most 1 + f / ((1 - f) p).

**Timing**: wall-clock seconds (``time.perf_counter``) of drawing + projecting + checking, from
the first draw to the N-th compliant point; the KDE is fitted before the clock starts.
``cpu_seconds`` (``time.process_time``, what the authors reported) is recorded too. Every run
has its own generator, seeded from (seed, bias fraction, repeat), so a level's result does not
depend on which other levels run. Sub-second timings are sensitive to other load on the machine:
use ``repeats`` (median of interleaved runs) for measurements.
"""

from __future__ import annotations

import dataclasses
import gc
import json
import logging
import math
import os
import time
from collections.abc import Callable, Sequence
from pathlib import Path

import numpy as np
import pandas as pd
from pydrake.geometry import Box
from pydrake.math import RigidTransform, RollPitchYaw, RotationMatrix
from pydrake.multibody.parsing import LoadModelDirectivesFromString, ProcessModelDirectives
from pydrake.multibody.plant import CoulombFriction
from pydrake.planning import RobotDiagramBuilder

from ipd_drake import atomic, resources
from ipd_drake.constraints import ProjectionOptions
from ipd_drake.demonstrations import Demonstration
from ipd_drake.keyframes import ConfigurationKde
from ipd_drake.sampling import BiasedSampler, IdentityFeatureMap, UniformJointSampler
from ipd_drake.sawyer import SawyerKinematics, make_collision_checker, sawyer_alone_directives
from ipd_drake.tsr import Tsr
from ipd_drake.tsr_constraint import TsrConstraint, project_to_tsr

_logger = logging.getLogger(__name__)

#: Domain name of the demonstrations.
DOMAIN_NAME = "biased-sampling"
#: The study's tasks.
TASK_NAMES = ("orientation", "glue")
#: Height of the robot base above the world origin (and the ground) in Domain I (m).
ROBOT_BASE_HEIGHT_M = 0.9
#: The ground slab (top face at z = 0) of the collision checks: side and thickness (m).
GROUND_SIZE_M = 6.0
GROUND_THICKNESS_M = 0.2
#: The glue recordings' tool point P in E = right_hand (m): 0.137 m along E's z
#: (:func:`ipd_drake.importers_sawyer.estimate_recorded_point_offset` finds 0.1368-0.1374).
GLUE_TOOL_OFFSET_M = (0.0, 0.0, 0.137)
#: The authors' KDE bandwidth in Domain I (rad, on the raw joint angles).
PAPER_BANDWIDTH = 0.1
#: Column order of the study's table (the first six are the documented interface).
COLUMNS = ("task", "bias_fraction", "seconds", "compliant_points", "candidates",
           "mean_iterations", "cpu_seconds", "kde_candidates", "compliant_from_kde",
           "success_rate", "mean_iterations_compliant", "capped", "repeats", "seconds_min",
           "seconds_max", "seed", "tolerance", "max_iterations", "check_collisions",
           "candidate_check")

#: The scene: the Sawyer alone, its base welded at z = 0.9 m (a ground slab is added by
#: :func:`build_domain1_kinematics` for the collision checks).
DOMAIN1_SCENE_DIRECTIVES = sawyer_alone_directives(ROBOT_BASE_HEIGHT_M)


# --------------------------------------------------------------------------- tasks
def _upright_reference_rotation() -> RotationMatrix:
    # The authors' Tw_e rotation RPY(pi/2, 0, pi/2) is right_l6's orientation; right_hand is
    # right_l6 turned +90 deg about z.
    return (RotationMatrix(RollPitchYaw(math.pi / 2, 0.0, math.pi / 2))
            @ RotationMatrix.MakeZRotation(math.pi / 2))


def orientation_tsr() -> Tsr:
    """The upright TSR (see the module docstring): tilt +-0.07 rad about world x/y, rest free."""
    inf = math.inf
    bounds = [[-inf, inf], [-inf, inf], [-inf, inf],
              [-0.07, 0.07], [-0.07, 0.07], [-math.pi, math.pi]]
    return Tsr(RigidTransform([0.0, 0.0, ROBOT_BASE_HEIGHT_M]),
               RigidTransform(_upright_reference_rotation(), np.zeros(3)), bounds,
               name="orientation")


def glue_tsr() -> Tsr:
    """The line-tracing TSR on the glue tool point (see the module docstring)."""
    inf = math.inf
    R_g = RotationMatrix(RollPitchYaw(-2.35393, -0.05158, -1.54997))
    p_EP = np.asarray(GLUE_TOOL_OFFSET_M)
    # X_TE = X_TP * X_PE with X_TP = (R_g, 0) and X_PE = (I, -p_EP): E' = P, and the displacement
    # is (R_WE R_g^T, p_WP - p_WT), translation along world axes.
    X_TE = RigidTransform(R_g, R_g.multiply(-p_EP))
    bounds = [[-0.02, 0.02], [-inf, inf], [0.0, 0.05],
              [-0.07, 0.07], [-0.07, 0.07], [-0.07, 0.07]]
    return Tsr(RigidTransform([0.74360, 0.01433, 0.72160]), X_TE, bounds, name="glue")


def task_tsr(task: str) -> Tsr:
    """The TSR of ``task`` ("orientation" or "glue"; "glue_application" is accepted).

    Raises:
        ValueError: unknown task.
    """
    key = normalize_task(task)
    return orientation_tsr() if key == "orientation" else glue_tsr()


def normalize_task(task: str) -> str:
    """"orientation" or "glue" ("glue_application", the data folder's name, maps to "glue")."""
    key = str(task).strip().lower().replace("-", "_")
    if key == "glue_application":
        key = "glue"
    if key not in TASK_NAMES:
        raise ValueError(f"unknown Domain I task {task!r}; known: {', '.join(TASK_NAMES)}")
    return key


# --------------------------------------------------------------------------- scene
class Domain1Kinematics(SawyerKinematics):
    """:class:`SawyerKinematics` that owns its :class:`RobotDiagram` (keeps the plant alive).

    Attributes:
        diagram: the RobotDiagram whose plant the kinematics evaluates.
    """

    def __init__(self, diagram):
        super().__init__(diagram.plant())
        self.diagram = diagram


def build_domain1_kinematics(*, with_ground: bool = True) -> Domain1Kinematics:
    """The Domain I robot: base at z = 0.9 m, optional ground slab with its top at z = 0.

    Returns:
        The kinematics (``.diagram`` is the finalized RobotDiagram). The ground only matters to
        a collision checker built on that diagram (which then owns it: build a second one for
        the kinematics, as :func:`run_sampling_study` does).
    """
    builder = RobotDiagramBuilder(time_step=0.0)
    resources.configure_parser(builder.parser())
    ProcessModelDirectives(LoadModelDirectivesFromString(DOMAIN1_SCENE_DIRECTIVES),
                           builder.parser())
    plant = builder.plant()
    if with_ground:
        # A thick slab rather than a HalfSpace: Drake has no capsule-halfspace distance query.
        plant.RegisterCollisionGeometry(
            plant.world_body(), RigidTransform([0.0, 0.0, -0.5 * GROUND_THICKNESS_M]),
            Box(GROUND_SIZE_M, GROUND_SIZE_M, GROUND_THICKNESS_M), "ground",
            CoulombFriction(1.0, 1.0))
    plant.Finalize()
    return Domain1Kinematics(builder.Build())


def make_domain1_collision_checker():
    """A collision checker of the Domain I scene (self-collision and the ground), own diagram."""
    return make_collision_checker(build_domain1_kinematics(with_ground=True).diagram)


# --------------------------------------------------------------------------- options
#: Which candidates are checked for collisions before they are projected (see
#: :class:`SamplingStudyOptions`).
CANDIDATE_CHECKS = ("none", "uniform", "all")


@dataclasses.dataclass(frozen=True)
class ProjectionPreset:
    """Settings of the projection protocol (fields as in :class:`SamplingStudyOptions`)."""

    # Per bounded displacement row: |row| <= tolerance (m for x/y/z, rad for roll/pitch/yaw).
    tolerance: float
    # Damped-least-squares iterations before giving up.
    max_iterations: int
    # Damping lambda of the step (residual units squared).
    damping: float = 1e-6
    # Largest joint step per iteration (rad, 2-norm).
    max_step_rad: float = 1.0
    # Fraction of the damped step taken per iteration (dimensionless, in (0, 1]).
    step_fraction: float = 1.0
    # Give up when the iterate is farther than this from the candidate (rad, 2-norm).
    max_travel_rad: float = math.inf
    # Give up when an iterate leaves the joint limits (the authors did) instead of clipping.
    reject_at_limits: bool = False
    # Candidates checked for collisions before projection: "none", "uniform" or "all".
    candidate_check: str = "uniform"


#: Named projection presets.
#:
#: * ``"default"``: tolerance 1e-3 (1 mm / 1 mrad), at most 100 iterations, nearly undamped
#:   Gauss-Newton steps of at most 1 rad: what a constrained planner needs, efficiently.
#:   Uniform candidates in collision are rejected before projection.
#: * ``"protocol"``: the paper's protocol numbers, tolerance 0.1 and at most 500 iterations,
#:   with our default step.
#: * ``"paper"``: the authors' Domain I sampler as closely as :class:`ProjectionOptions`
#:   expresses it (their ``project_config`` called from their TSR-constrained state space):
#:   tolerance 0.1, 500 iterations, their damping delta = 0.75 (lambda = 0.5625) and fractional
#:   step (0.25 of the damped step), their rejection of iterates that leave the joint limits or
#:   move more than 4 x q_step (q_step 3 rad there: 12 rad) from the candidate, and their
#:   collision check of every candidate before projecting it. Its iteration count grows with
#:   the candidate's distance from the manifold, as theirs does. Not reproduced: their test of
#:   the 2-norm of the displacement (ours bounds every row).
PROJECTION_PRESETS = {
    "default": ProjectionPreset(tolerance=1e-3, max_iterations=100),
    "protocol": ProjectionPreset(tolerance=0.1, max_iterations=500),
    "paper": ProjectionPreset(tolerance=0.1, max_iterations=500, damping=0.5625,
                              max_step_rad=math.inf, step_fraction=0.25, max_travel_rad=12.0,
                              reject_at_limits=True, candidate_check="all"),
}


@dataclasses.dataclass
class SamplingStudyOptions:
    """Options of :func:`run_sampling_study` (defaults: the "default" projection preset)."""

    # Projection tolerance per bounded TSR row (m / rad); see PROJECTION_PRESETS.
    tolerance: float = PROJECTION_PRESETS["default"].tolerance
    # Projection iterations before a candidate is given up.
    max_iterations: int = PROJECTION_PRESETS["default"].max_iterations
    # Damping lambda of the damped-least-squares step (residual units squared).
    damping: float = PROJECTION_PRESETS["default"].damping
    # Largest joint step per projection iteration (rad, 2-norm); inf = none.
    max_step_rad: float = PROJECTION_PRESETS["default"].max_step_rad
    # Fraction of the damped step taken per projection iteration (in (0, 1]).
    step_fraction: float = PROJECTION_PRESETS["default"].step_fraction
    # Give up a candidate whose iterate moves farther than this from it (rad); inf = never.
    max_travel_rad: float = PROJECTION_PRESETS["default"].max_travel_rad
    # Give up a candidate whose iterate leaves the joint limits (True) instead of clipping it.
    reject_at_limits: bool = PROJECTION_PRESETS["default"].reject_at_limits
    # KDE bandwidth on the joint angles (rad); the authors used 0.1 here.
    bandwidth: float = PAPER_BANDWIDTH
    # Candidates drawn per batch (draws are vectorised; the count of projected candidates stops
    # exactly at the N-th compliant point, so results do not depend on it beyond the draws).
    batch_size: int = 64
    # Require collision-free points (the robot with its head and pedestal, and the ground), as
    # the authors' sampler did; False counts every converged projection.
    check_collisions: bool = True
    # With check_collisions, which candidates are checked before they are projected (those in
    # collision are given up unprojected): "none" (only the projected point is checked),
    # "uniform" (the uniform draws, 63 % of which collide; KDE draws lie around collision-free
    # demonstrations, so checking them costs more than it saves) or "all" (the authors' sampler).
    candidate_check: str = PROJECTION_PRESETS["default"].candidate_check
    # Stop a level after this many seconds (the paper capped at 1000 s); inf = never.
    time_limit_s: float = math.inf
    # Stop a level after this many candidates; 0 = no limit.
    max_candidates: int = 0

    @classmethod
    def from_preset(cls, name: str, **overrides) -> SamplingStudyOptions:
        """Options with the tolerance and iteration limit of ``PROJECTION_PRESETS[name]``."""
        if name not in PROJECTION_PRESETS:
            raise ValueError(f"unknown projection preset {name!r}; known: "
                             f"{', '.join(PROJECTION_PRESETS)}")
        return cls(**{**dataclasses.asdict(PROJECTION_PRESETS[name]), **overrides})

    def validate(self) -> None:
        """Raises ValueError naming the first invalid field."""
        for name in ("tolerance", "bandwidth", "max_step_rad", "max_travel_rad",
                     "time_limit_s"):
            value = getattr(self, name)
            if not (isinstance(value, (int, float)) and value > 0 and not math.isnan(value)):
                raise ValueError(f"{name} must be a positive number; got {value!r}")
        if not (self.damping >= 0 and math.isfinite(self.damping)):
            raise ValueError(f"damping must be >= 0; got {self.damping!r}")
        if not (isinstance(self.step_fraction, (int, float)) and 0 < self.step_fraction <= 1):
            raise ValueError(f"step_fraction must be in (0, 1]; got {self.step_fraction!r}")
        if self.candidate_check not in CANDIDATE_CHECKS:
            raise ValueError(f"candidate_check must be one of {', '.join(CANDIDATE_CHECKS)}; "
                             f"got {self.candidate_check!r}")
        for name, lowest in (("max_iterations", 1), ("batch_size", 1), ("max_candidates", 0)):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, (int, np.integer)) \
                    or value < lowest:
                raise ValueError(f"{name} must be an integer >= {lowest}; got {value!r}")

    def projection_options(self) -> ProjectionOptions:
        """The :class:`ProjectionOptions` (tolerance_scale 1: the constraint has the tolerance)."""
        return ProjectionOptions(tolerance_scale=1.0, max_iterations=int(self.max_iterations),
                                 damping=float(self.damping), max_step=float(self.max_step_rad),
                                 step_fraction=float(self.step_fraction),
                                 max_travel=float(self.max_travel_rad),
                                 reject_outside_box=bool(self.reject_at_limits))


# --------------------------------------------------------------------------- demonstrations
def demonstration_configurations(demos: Sequence[Demonstration]) -> np.ndarray:
    """(N, 7) all ticks of all demonstrations, stacked (the KDE's kernel centres).

    Raises:
        ValueError: no demonstrations, or one that is not 7-DoF.
    """
    demos = list(demos)
    if not demos:
        raise ValueError("the sampling study needs at least one demonstration")
    for d in demos:
        if d.nq != 7:
            raise ValueError(f"{d.source_file or 'demonstration'}: {d.nq} coordinates, the "
                             f"Sawyer study needs 7 joint angles")
    return np.concatenate([np.asarray(d.configurations, dtype=float) for d in demos])


def make_biased_sampler(demos: Sequence[Demonstration], kinematics: SawyerKinematics,
                        bias_fraction: float, *, bandwidth: float = PAPER_BANDWIDTH
                        ) -> BiasedSampler:
    """A :class:`BiasedSampler` over the kinematics' joint limits and a KDE of ``demos``."""
    kde = ConfigurationKde(demonstration_configurations(demos), IdentityFeatureMap(),
                           float(bandwidth))
    return BiasedSampler(kde, UniformJointSampler(kinematics.lower, kinematics.upper),
                         bias_fraction)


def load_domain1_demonstrations(task: str, path: str | os.PathLike | None = None, *,
                                seed: int = 0) -> list[Demonstration]:
    """Demonstrations of ``task``: from ``path`` (a file or folder), else synthetic.

    The synthetic default is
    :func:`ipd_drake.synthetic.sawyer_poses.generate_sawyer_pose_demonstrations` with ``seed``.
    """
    task = normalize_task(task)
    if path is not None and str(path) != "":
        from ipd_drake.importers import load_demonstrations

        return load_demonstrations(path, domain=DOMAIN_NAME)
    from ipd_drake.synthetic.sawyer_poses import generate_sawyer_pose_demonstrations

    return generate_sawyer_pose_demonstrations(task, rng=np.random.default_rng(seed))


# --------------------------------------------------------------------------- the study
def level_rng(seed: int, bias_fraction: float, repeat: int = 0) -> np.random.Generator:
    """The generator of one run: seeded from (seed, round(1e6 * bias_fraction), repeat)."""
    return np.random.default_rng([int(seed), int(round(1e6 * float(bias_fraction))),
                                  int(repeat)])


def _combine_runs(runs: list[dict]) -> dict:
    """One row from the repeats of a level: median seconds, means of the counts."""
    if len(runs) == 1:
        row = dict(runs[0])
        row.update(repeats=1, seconds_min=row["seconds"], seconds_max=row["seconds"])
        return row
    n = len(runs)
    seconds = [r["seconds"] for r in runs]
    candidates = sum(r["candidates"] for r in runs)
    compliant = sum(r["compliant_points"] for r in runs)
    iterations = sum(r["mean_iterations"] * r["candidates"] for r in runs if r["candidates"])
    compliant_iterations = sum(r["mean_iterations_compliant"] * r["compliant_points"]
                               for r in runs if r["compliant_points"])
    return {
        "task": runs[0]["task"],
        "bias_fraction": runs[0]["bias_fraction"],
        "seconds": float(np.median(seconds)),
        "compliant_points": compliant / n,
        "candidates": candidates / n,
        "mean_iterations": iterations / candidates if candidates else math.nan,
        "cpu_seconds": float(np.median([r["cpu_seconds"] for r in runs])),
        "kde_candidates": sum(r["kde_candidates"] for r in runs) / n,
        "compliant_from_kde": sum(r["compliant_from_kde"] for r in runs) / n,
        "success_rate": compliant / candidates if candidates else math.nan,
        "mean_iterations_compliant": (compliant_iterations / compliant if compliant
                                      else math.nan),
        "capped": any(r["capped"] for r in runs),
        "repeats": n,
        "seconds_min": float(min(seconds)),
        "seconds_max": float(max(seconds)),
    }


def run_bias_level(task: str, sampler: BiasedSampler, constraint: TsrConstraint,
                   kinematics: SawyerKinematics, *, points: int, rng: np.random.Generator,
                   options: SamplingStudyOptions, checker=None,
                   progress: Callable[[int], None] | None = None) -> dict:
    """Draws and projects candidates until ``points`` are compliant; one row of the table.

    Args:
        task: the task name (copied into the row).
        sampler: the candidate sampler (its ``bias_fraction`` is the level).
        constraint: the TSR constraint (its tolerance is the convergence test).
        kinematics: joint limits and forward kinematics.
        points: compliant points wanted.
        rng: the level's generator.
        options: the study options (limits, batch size).
        checker: a collision checker, or None to skip collision checks.
        progress: called with the number of new compliant points after each batch.

    Returns:
        A dict with the keys of :data:`COLUMNS`.
    """
    projection = options.projection_options()
    lower, upper = kinematics.lower, kinematics.upper
    limit_s = float(options.time_limit_s)
    max_candidates = int(options.max_candidates) or math.inf
    compliant = candidates = iterations = compliant_iterations = 0
    kde_candidates = compliant_from_kde = 0
    check_uniform = checker is not None and options.candidate_check in ("uniform", "all")
    check_kde = checker is not None and options.candidate_check == "all"
    capped = False
    cpu0 = time.process_time()
    t0 = time.perf_counter()
    while compliant < points:
        Q, from_kde = sampler.sample_with_sources(rng, int(options.batch_size))
        before = compliant
        for q, biased in zip(Q, from_kde.tolist(), strict=True):
            candidates += 1
            kde_candidates += biased
            if (check_kde if biased else check_uniform) \
                    and not checker.CheckConfigCollisionFree(q=q):
                if candidates >= max_candidates:
                    capped = True
                    break
                continue
            result = project_to_tsr(q, constraint, kinematics, options=projection)
            iterations += result.iterations
            ok = (result.success and bool(np.all(result.q >= lower))
                  and bool(np.all(result.q <= upper))
                  and (checker is None or checker.CheckConfigCollisionFree(q=result.q)))
            if ok:
                compliant += 1
                compliant_from_kde += biased
                compliant_iterations += result.iterations
                if compliant == points:
                    break
            if candidates >= max_candidates:
                capped = True
                break
        if progress is not None and compliant > before:
            progress(compliant - before)
        if capped or compliant >= points:
            break
        if time.perf_counter() - t0 > limit_s:
            capped = True
            break
    seconds = time.perf_counter() - t0
    cpu_seconds = time.process_time() - cpu0
    row = {
        "task": task,
        "bias_fraction": float(sampler.bias_fraction),
        "seconds": seconds,
        "compliant_points": compliant,
        "candidates": candidates,
        "mean_iterations": iterations / candidates if candidates else math.nan,
        "cpu_seconds": cpu_seconds,
        "kde_candidates": kde_candidates,
        "compliant_from_kde": compliant_from_kde,
        "success_rate": compliant / candidates if candidates else math.nan,
        "mean_iterations_compliant": (compliant_iterations / compliant if compliant
                                      else math.nan),
        "capped": capped,
    }
    _logger.info(f"{task} bias {row['bias_fraction']:.2f}: {compliant} compliant of "
                 f"{candidates} candidates in {seconds:.2f} s "
                 f"({row['mean_iterations']:.1f} iterations per candidate)"
                 + (" (capped)" if capped else ""))
    return row


def run_sampling_study(task: str, demos: Sequence[Demonstration], *, points: int = 1000,
                       bias_fractions: Sequence[float] = (0.0, 0.2, 0.5, 1.0), seed: int = 0,
                       repeats: int = 1, options: SamplingStudyOptions | None = None,
                       kinematics: SawyerKinematics | None = None,
                       progress: Callable[[int], None] | None = None) -> pd.DataFrame:
    """Time to ``points`` compliant points for each bias fraction (the paper's Fig. 6).

    Args:
        task: "orientation" or "glue".
        demos: the demonstrations whose joint configurations (all ticks) form the KDE.
        points: compliant points per level (the paper: 1000).
        bias_fractions: fractions of candidates drawn from the KDE, each in [0, 1].
        seed: base seed; run r of level f uses :func:`level_rng` (seed, f, r).
        repeats: runs per level, interleaved (all levels, then again), to even out machine
            load; the row reports the median seconds (and min, max) and mean counts.
        options: projection and loop options (default :class:`SamplingStudyOptions()`).
        kinematics: the Domain I kinematics (built when None; a collision checker always builds
            its own diagram).
        progress: called with the number of new compliant points as they come (e.g. a tqdm
            bar's ``update``).

    Returns:
        A DataFrame with the columns of :data:`COLUMNS`, one row per bias fraction, in the given
        order. ``capped`` rows stopped at ``time_limit_s`` or ``max_candidates`` with fewer
        points. With ``repeats`` 1 the counts are integers.

    Raises:
        ValueError: unknown task, invalid options, points < 1, a fraction outside [0, 1], no or
            non-7-DoF demonstrations.
    """
    task = normalize_task(task)
    options = options if options is not None else SamplingStudyOptions()
    options.validate()
    for name, value in (("points", points), ("repeats", repeats)):
        if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < 1:
            raise ValueError(f"{name} must be an integer >= 1; got {value!r}")
    fractions = [float(f) for f in bias_fractions]
    if not fractions:
        raise ValueError("bias_fractions is empty")
    for f in fractions:
        if not 0.0 <= f <= 1.0:
            raise ValueError(f"bias fractions must be in [0, 1]; got {f!r}")
    if kinematics is None:
        kinematics = build_domain1_kinematics()
    checker = make_domain1_collision_checker() if options.check_collisions else None
    tsr = task_tsr(task)
    constraint = TsrConstraint(kinematics, tsr, tolerance=(options.tolerance, options.tolerance))
    configurations = demonstration_configurations(demos)
    kde = ConfigurationKde(configurations, IdentityFeatureMap(), float(options.bandwidth))
    uniform = UniformJointSampler(kinematics.lower, kinematics.upper)
    # Warm-up outside the clock (first calls into Drake allocate caches).
    project_to_tsr(kde.samples[0], constraint, kinematics, options=options.projection_options())
    _logger.info(f"sampling study {task}: {len(configurations)} demonstrated configurations, "
                 f"{points} points per level, fractions {fractions}, tolerance "
                 f"{options.tolerance:g}, at most {options.max_iterations} iterations")
    runs: list[list[dict]] = [[] for _ in fractions]
    for r in range(int(repeats)):
        for k, f in enumerate(fractions):
            gc.collect()  # start every timed run with the same (empty) garbage
            sampler = BiasedSampler(kde, uniform, f)
            runs[k].append(run_bias_level(
                task, sampler, constraint, kinematics, points=int(points),
                rng=level_rng(seed, f, r), options=options, checker=checker,
                progress=progress))
    rows = []
    for level_runs in runs:
        row = _combine_runs(level_runs)
        row.update(seed=int(seed), tolerance=float(options.tolerance),
                   max_iterations=int(options.max_iterations),
                   check_collisions=bool(options.check_collisions),
                   candidate_check=(options.candidate_check if options.check_collisions
                                    else "none"))
        rows.append(row)
    return pd.DataFrame(rows, columns=list(COLUMNS))


def speedup_ratios(table: pd.DataFrame, *, baseline: float = 0.0) -> dict[float, float]:
    """seconds(baseline fraction) / seconds(f) for every other fraction f of one task.

    Returns:
        {fraction: ratio}; empty when the baseline level is missing.
    """
    if table["task"].nunique() > 1:
        raise ValueError("speedup_ratios expects the rows of one task")
    base = table.loc[np.isclose(table["bias_fraction"], baseline), "seconds"]
    if base.empty:
        return {}
    t0 = float(base.iloc[0])
    return {float(f): t0 / float(s) for f, s in zip(table["bias_fraction"], table["seconds"],
                                                     strict=True)
            if not math.isclose(float(f), baseline) and s > 0}


# --------------------------------------------------------------------------- published results
def load_published_results(path: str | os.PathLike) -> pd.DataFrame:
    """The authors' per-subject timings (``published_results.json``) as a long table.

    Returns:
        Columns ``subject`` (str), ``bias_fraction``, ``seconds``. The files list pairs
        (fraction, seconds) per subject; their script names the fraction "fraction_uniform",
        but the paper's Fig. 6 and text (orientation: 70 s at 0 % bias, 31 s at 100 %) match it
        read as the **biased** fraction, which is how it is returned.
    """
    with open(path, encoding="utf-8") as f:
        data = json.load(f)
    rows = []
    for subject, pairs in data.items():
        for fraction, seconds in pairs:
            rows.append({"subject": str(subject), "bias_fraction": float(fraction),
                         "seconds": float(seconds)})
    return pd.DataFrame(rows, columns=["subject", "bias_fraction", "seconds"])


# --------------------------------------------------------------------------- output
def write_table_atomically(table: pd.DataFrame, path: str | os.PathLike) -> Path:
    """Writes a CSV through a temporary file in the same folder and a rename."""
    return atomic.write_csv(table, path)


def format_table(table: pd.DataFrame) -> str:
    """A plain-text table of the main columns."""
    cols = ["task", "bias_fraction", "seconds", "compliant_points", "candidates",
            "mean_iterations", "success_rate"]
    if "repeats" in table.columns and (table["repeats"] > 1).any():
        cols[3:3] = ["seconds_min", "seconds_max"]
    return table[cols].to_string(index=False, float_format=lambda v: f"{v:.3f}")


def plot_sampling_study(tables: pd.DataFrame | Sequence[pd.DataFrame], path: str | os.PathLike,
                        *, published: dict[str, pd.DataFrame] | None = None,
                        title: str = "") -> Path:
    """Writes a PNG in the layout of the paper's Fig. 6: seconds to N points vs bias fraction.

    One panel per task; our measurements (one line per table, or per label when the tables
    carry a ``label`` column; the min-max band of the repeats when there are several) on the
    left axis; the authors' per-subject curves, when given in
    ``published`` ({task: :func:`load_published_results` table}), dashed on a right axis (their
    hardware and implementation differ by orders of magnitude).
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    if isinstance(tables, pd.DataFrame):
        tables = [tables]
    table = pd.concat(list(tables), ignore_index=True)
    if "label" not in table.columns:
        table = table.assign(label="ipd_drake")
    tasks = list(dict.fromkeys(table["task"]))
    fig, axes = plt.subplots(1, len(tasks), figsize=(6.2 * len(tasks), 4.6), dpi=110,
                             squeeze=False)
    for ax, task in zip(axes[0], tasks, strict=True):
        rows = table[table["task"] == task]
        points = int(rows["compliant_points"].max()) if len(rows) else 0
        for label, group in rows.groupby("label", sort=False):
            group = group.sort_values("bias_fraction")
            lines = ax.plot(group["bias_fraction"], group["seconds"], "o-", lw=2.5,
                            label=str(label))
            if "repeats" in group.columns and (group["repeats"] > 1).any():
                ax.fill_between(group["bias_fraction"], group["seconds_min"],
                                group["seconds_max"], color=lines[0].get_color(), alpha=0.2,
                                lw=0, label=f"{label}: min-max of repeats")
            capped = group[group["capped"].astype(bool)]
            if len(capped):
                ax.plot(capped["bias_fraction"], capped["seconds"], "kx", ms=10,
                        label="capped")
        ax.set_xlabel("fraction of candidates from the demonstration KDE")
        ax.set_ylabel(f"seconds to {points} compliant points (this machine)")
        ax.set_ylim(bottom=0)
        ax.set_xlim(-0.02, 1.02)
        ax.grid(alpha=0.3)
        name = {"orientation": "Upright orientation constraint",
                "glue": "Glue application constraint"}.get(task, task)
        ax.set_title(name)
        handles, labels = ax.get_legend_handles_labels()
        if published and task in published:
            ax2 = ax.twinx()
            for subject, group in published[task].groupby("subject", sort=False):
                group = group.sort_values("bias_fraction")
                ax2.plot(group["bias_fraction"], group["seconds"], "--", lw=1.2, alpha=0.7,
                         label=f"paper, {subject}")
            ax2.set_ylabel("paper's seconds to 1000 points (their hardware)")
            ax2.set_ylim(bottom=0)
            h2, l2 = ax2.get_legend_handles_labels()
            handles, labels = handles + h2, labels + l2
        ax.legend(handles, labels, fontsize=8, loc="upper right")
    fig.suptitle(title or "Domain I: time to sample constraint-compliant points vs. bias "
                          "(paper Fig. 6 layout)", fontsize=10)
    fig.tight_layout()
    try:
        with atomic.replacing(path) as tmp:
            fig.savefig(tmp, format="png")
    finally:
        plt.close(fig)
    return Path(path)
