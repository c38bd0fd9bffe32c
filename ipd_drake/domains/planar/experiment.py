"""Trials and batch evaluation of IPD-Relaxation on the planar domain (the paper's Table II).

Conditions: sampling (biased / uniform) x intersection-point method (KF / CO / OO), per
participant (one keyframe model each). Metrics (rows: :class:`PlanarTrialRow`):

* success: the final xy within 50 px of the goal (the authors' definition);
* ``path_length``: px over xy; ``path_length_paper``: the authors' (x, y, theta-in-degrees)
  convention, wrap jumps included, for comparison with their table only;
* ``a2s``: FastDTW (radius 1, L1) over xy against the authors' gold demonstration (participant
  1, ``9c190ce8...``, every stored row), our path resampled to 2.5 px spacing;
* ``a2f``: share of the densely interpolated (5 px) trajectory within tolerance of its
  segment's constraints;
* ``planning_time_s``: all planning work, optimisation, smoothing, timing and re-validation
  included;
* the timed trajectory (:mod:`ipd_drake.trajectories`; 124 px/s per axis, 90 deg/s):
  ``trajectory_duration_s``, ``peak_speed_share``, ``timing``, ``fallback_segments``; a plan
  whose timed trajectory fails re-validation is not a success.

This module does not use ``from __future__ import annotations``: its config is loaded with
``yaml_load_typed``.
"""

import dataclasses
import logging
import math
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from ipd_drake.domains.planar import metrics as planar_metrics
from ipd_drake.domains.planar.problem import PlanarProblem, PlanarProblemOptions
from ipd_drake.domains.planar.synthetic import (
    PlanarDemonstratorOptions,
    generate_planar_demonstrations,
)
from ipd_drake.domains.planar.world import (
    CONFIGURATION_NAMES,
    DOMAIN_NAME,
    PlanarDomain,
    demonstration_rules,
    world_to_screen,
)
from ipd_drake.evaluation import metrics
from ipd_drake.evaluation.config import EvaluationConfig
from ipd_drake.evaluation.paths import saving_paths
from ipd_drake.evaluation.report import PublishedTable, ReportSpec, published_row
from ipd_drake.evaluation.trials import (
    IpdRelaxationTask,
    PlannedTrial,
    TrialKey,
    TrialRow,
    array_digest,
    trial_keys,
)
from ipd_drake.lfd.demonstrations import Demonstration
from ipd_drake.lfd.keyframes import KeyframeModel, KeyframeModelOptions, fit_keyframe_model
from ipd_drake.planning.cbirrt import CbirrtOptions
from ipd_drake.planning.segment import SmoothingOptions
from ipd_drake.sequencing.ipd_relaxation import SequencePlan, plan_ipd_relaxation
from ipd_drake.trajectories.executable import Execution, ExecutionOptions, execute_plan
from ipd_drake.trajectories.limits import planar_agent_limits
from ipd_drake.trajectories.timed import RobotJoints

_logger = logging.getLogger(__name__)

#: The published format of the authors' planar recordings.
PUBLISHED_FORMAT = "cairo_2d_sim"
#: The authors' gold demonstration for Adherence to Style (participant 1).
PLANAR_GOLD_DEMO_PREFIX = "9c190ce8"
#: The authors' per-segment planning time limit (s).
SEGMENT_TIME_LIMIT_S = 60.0
# A2S sums DTW costs over matched points, so it depends on point spacing: our paths are
# resampled to at most this xy spacing (px), about the authors' stored trajectories' 2.4 px.
A2S_RESAMPLE_STEP_PX = 2.5
# Spacing of the interpolation along which A2F is measured (px).
A2F_STEP_PX = 5.0
#: The planar agent's coordinates, as one robot (for stored paths and trajectories).
PLANAR_ROBOTS = (RobotJoints("planar_agent", tuple(CONFIGURATION_NAMES), (0, 1, 2)),)
# Seed offset of the synthetic demonstrators (so their streams differ from the trials').
_SYNTHETIC_STREAM = 7919


def planner_defaults(segment_time_limit_s: float = SEGMENT_TIME_LIMIT_S) -> CbirrtOptions:
    """CBiRRT2 on the planar domain: 10 px steps (the paper), 5000 iterations per segment."""
    return CbirrtOptions(step_size=10.0, max_iterations=5000, max_time_s=segment_time_limit_s,
                         connection_tolerance=5.0)


def smoothing_defaults() -> SmoothingOptions:
    """Light smoothing: 10 shortcut attempts per segment (the segments are nearly straight).

    The time budget (1 s) is a safety net that smoothing never reaches, so that it stops by its
    count, not by the clock (same seed, same plan on a loaded machine).
    """
    return SmoothingOptions(iterations=10, time_s=1.0)


@dataclasses.dataclass
class PlanarEvaluationConfig(EvaluationConfig):
    """A batch evaluation on the planar domain (``ipd-drake evaluate planar``).

    Defaults: 20 trials, the paper's 10 px step and 60 s per segment.
    """

    # CBiRRT2 (px in the planar metric; max_time_s is per segment).
    planner: CbirrtOptions = dataclasses.field(default_factory=planner_defaults)
    # Shortcut smoothing of every segment.
    smoothing: SmoothingOptions = dataclasses.field(default_factory=smoothing_defaults)
    # The planar problem's projection settings.
    problem: PlanarProblemOptions = dataclasses.field(default_factory=PlanarProblemOptions)
    out: str = "out/evaluate_planar"


@dataclasses.dataclass
class PlanarTrialRow(TrialRow):
    """A planar trial's row: the common columns plus the authors' path-length convention."""

    # Path length in the authors' (x px, y px, theta deg) convention, wrap jumps included.
    path_length_paper: float = math.nan


def fit_planar_model(demos: Sequence[Demonstration], domain: PlanarDomain,
                     options: KeyframeModelOptions | None = None) -> KeyframeModel:
    """The keyframe model of one participant's demonstrations (the domain is its feature map)."""
    return fit_keyframe_model(demos, feature_map=domain, options=options)


def planar_a2f(plan: SequencePlan, problem: PlanarProblem, *,
               step_px: float = A2F_STEP_PX) -> float:
    """Share of points of the densely interpolated trajectory within tolerance of their set."""
    domain = problem.domain
    points, constraints = [], []
    for seg in plan.segments:
        c = problem.segment(plan.constraint_sequence, seg.index).constraint
        dense, _ = metrics.densify(
            seg.path, step_px, interpolate_fn=domain.interpolate,
            distance_fn=lambda a, b: float(domain.distance(a, b[None])[0]))
        points.append(dense)
        constraints += [c] * len(dense)
    return metrics.a2f(np.vstack(points), constraints)


def score_plan(plan: SequencePlan, problem: PlanarProblem,
               reference: np.ndarray | None) -> dict:
    """The metric values of one plan (the row's fields from ``success`` on); NaN where not
    defined."""
    domain = problem.domain
    success = bool(plan.success and domain.is_success(plan.path[-1]))
    values = dict(success=success, planning_time_s=plan.planning_time_s,
                  failure_reason=plan.failure_reason, retries=len(plan.retries))
    if not plan.success:
        return values
    if not success:
        values["failure_reason"] = "final point farther than the goal tolerance from the goal"
    values["path_length"] = metrics.path_length_xy(plan.path)
    values["path_length_paper"] = planar_metrics.path_length_paper_planar(
        world_to_screen(plan.path))
    if reference is not None:
        dense, _ = metrics.densify(plan.path, A2S_RESAMPLE_STEP_PX,
                                   interpolate_fn=domain.interpolate)
        values["a2s"] = metrics.a2s(dense, reference)
    values["a2f"] = planar_a2f(plan, problem)
    return values


#: Resolution of the re-validation's bounds checks between samples (px; the planner's step is
#: 10 px).
COLLISION_STEP_PX = 1.0


def unwrapped_segment_paths(plan: SequencePlan) -> list[np.ndarray]:
    """The plan's segments with the heading unwrapped, continuous across segments (a timed
    heading turns the short way and never jumps by 2 pi)."""
    paths, last = [], None
    for seg in plan.segments:
        path = np.array(seg.path, dtype=float)
        theta = np.unwrap(path[:, 2])
        if last is not None:
            theta += 2.0 * math.pi * round((last - theta[0]) / (2.0 * math.pi))
        path[:, 2] = theta
        last = float(theta[-1])
        paths.append(path)
    return paths


def execute_planar_plan(plan: SequencePlan, problem: PlanarProblem,
                        options: ExecutionOptions | None = None) -> Execution:
    """The plan timed under the planar agent's limits (124 px/s, see
    :mod:`ipd_drake.trajectories.limits`) and re-validated, the heading wrapped for the checks."""
    domain = problem.domain
    lower = [float(domain.lower[0]), float(domain.lower[1]), -math.inf]
    upper = [float(domain.upper[0]), float(domain.upper[1]), math.inf]
    paths = unwrapped_segment_paths(plan) if plan.success else None
    options = options or ExecutionOptions()
    options = dataclasses.replace(options, validation=dataclasses.replace(
        options.validation, collision_step=COLLISION_STEP_PX))
    return execute_plan(plan, problem, planar_agent_limits(lower, upper), PLANAR_ROBOTS, options,
                        paths=paths, wrap_fn=_BatchWrap(domain))


class _BatchWrap:
    """The domain's heading wrap of one sample, with ``batch`` for a (M, 3) array (the
    re-validation's: the vectorised wrap_angle, the same numbers as row by row)."""

    def __init__(self, domain: PlanarDomain):
        self._wrap = domain.wrap
        self.batch = domain.wrap

    def __call__(self, q: np.ndarray) -> np.ndarray:
        return self._wrap(q)


def find_reference_demo(demos_by_participant: dict[str, list[Demonstration]],
                        prefix: str = PLANAR_GOLD_DEMO_PREFIX) -> np.ndarray:
    """The A2S reference: (M, 3) world-frame rows of one demonstration.

    The authors' gold demo (found by its file-name prefix) is read with every stored row,
    repeated timestamps included, exactly as they compared against it; otherwise the first
    demonstration of the first participant is used.
    """
    for demos in demos_by_participant.values():
        for d in demos:
            if Path(d.source_file).name.startswith(prefix) and Path(d.source_file).exists():
                if "planar" in str(d.metadata.get("source_format", "")):
                    return planar_metrics.read_planar_reference(d.source_file, frame="world")
                return d.configurations
    first = next(iter(demos_by_participant.values()))
    return first[0].configurations


@dataclasses.dataclass
class PlanarTask(IpdRelaxationTask):
    """The planar trials for the batch engine; :meth:`setup` fits one model per participant."""

    # (M, >= 2) A2S reference rows.
    reference: np.ndarray = dataclasses.field(default_factory=lambda: np.zeros((0, 3)))
    # The problem's projection settings.
    problem: PlanarProblemOptions = dataclasses.field(default_factory=PlanarProblemOptions)
    # The keyframe model's options.
    keyframes: KeyframeModelOptions = dataclasses.field(default_factory=KeyframeModelOptions)

    domain = DOMAIN_NAME
    row_type = PlanarTrialRow

    def problem_options(self) -> dict:
        return {"problem": self.problem, "keyframes": self.keyframes}

    def fingerprint_extra(self) -> dict:
        return {"reference": array_digest(self.reference)}

    def setup(self) -> dict:
        domain = PlanarDomain()
        return {"problem": PlanarProblem(domain, self.problem),
                "models": {p: fit_planar_model(d, domain, self.keyframes)
                           for p, d in self.demos_by_participant.items()}}

    def plan_trial(self, state, key, *, seed, rng, options) -> PlannedTrial:
        problem = state["problem"]
        plan = plan_ipd_relaxation(problem, state["models"][key.participant], problem.goal,
                                   options=options, rng=rng)
        execution = execute_planar_plan(plan, problem, self.execution_for(options))
        row = PlanarTrialRow.for_key(
            key, seed, **execution.apply(score_plan(plan, problem, self.reference)))
        return PlannedTrial(row, plan, problem.start, problem.goal, robots=PLANAR_ROBOTS,
                            trajectory=execution.trajectory)


def build_task(config: PlanarEvaluationConfig,
               demos_by_participant: dict[str, list[Demonstration]]
               ) -> tuple[PlanarTask, list[TrialKey]]:
    """The batch task and its trial keys for a config and its demonstrations (with
    ``save_paths``, the task wrapped to store each trial's plan:
    :class:`~ipd_drake.evaluation.paths.SavingPathsTask`)."""
    task = PlanarTask(dict(demos_by_participant), config.sequencing_options(),
                      base_seed=config.seed,
                      reference=np.asarray(find_reference_demo(demos_by_participant), float),
                      problem=config.problem, keyframes=config.keyframes)
    keys = trial_keys(DOMAIN_NAME, list(demos_by_participant), samplings=config.samplings,
                      ip_methods=config.ip_methods, trials=config.trials)
    return saving_paths(task, config.save_paths), keys


def synthetic_participants(config: EvaluationConfig) -> dict[str, list[Demonstration]]:
    """Built-in synthetic demonstrators, one seeded generator per participant."""
    options = PlanarDemonstratorOptions(noise_level=config.synthetic_noise_level,
                                        misleading_share=config.synthetic_misleading_share)

    def generate(name: str, rng: np.random.Generator) -> list[Demonstration]:
        return generate_planar_demonstrations(config.synthetic_demos_per_participant, rng=rng,
                                              participant=name, options=options)

    return config.synthetic_demonstrators(generate, stream=_SYNTHETIC_STREAM)


def load_planar_participants(config: EvaluationConfig) -> dict[str, list[Demonstration]]:
    """Demonstrations per participant from config.demos (or the synthetic default), checked
    with the domain's rules as they load."""
    return config.load_demonstrations(domain=DOMAIN_NAME, published_format=PUBLISHED_FORMAT,
                                      rules=demonstration_rules(),
                                      synthetic=synthetic_participants)


@dataclasses.dataclass
class PlanarDemoRun:
    """One IPD-Relaxation run on the planar domain (what ``ipd-drake demo planar`` shows)."""

    participant: str
    demos: list[Demonstration]
    problem: PlanarProblem
    model: KeyframeModel
    plan: SequencePlan
    # The row's metric values (see :func:`score_plan`), the timed trajectory's included.
    scores: dict
    # The timed trajectory and its re-validation.
    execution: Execution | None = None


def run_planar_demo(config: PlanarEvaluationConfig, *, ip_method: str = "OO",
                    sampling: str = "biased", seed: int = 0) -> PlanarDemoRun:
    """Fits the first participant's model and plans one run (the demo command and notebook).

    Args:
        config: demonstrations (``demos``, ``participants``; synthetic ones when empty),
            keyframe, planner and smoothing options.
        ip_method, sampling: the condition.
        seed: the run's seed.
    """
    by_participant = load_planar_participants(config)
    participant, demos = next(iter(by_participant.items()))
    problem = PlanarProblem(PlanarDomain(), config.problem)
    model = fit_planar_model(demos, problem.domain, config.keyframes)
    options = dataclasses.replace(config.sequencing_options(), ip_method=ip_method,
                                  sampling=sampling)
    options.validate()
    plan = plan_ipd_relaxation(problem, model, problem.goal, options=options,
                               rng=np.random.default_rng(seed))
    scores = score_plan(plan, problem, find_reference_demo(by_participant))
    execution = execute_planar_plan(plan, problem)
    return PlanarDemoRun(participant, demos, problem, model, plan, execution.apply(scores),
                         execution)


#: The paper's Table II (250 trials per row) and our report's units.
REPORT_SPEC = ReportSpec(
    length_units="px (xy)",
    published=PublishedTable(
        name="Table II",
        rows=(
            published_row("biased", "KF", 100, (13758, 1602), (21958, 5643), 91.0, (0.58, 1.80)),
            published_row("biased", "CO", 18.4, (16223, 3928), (50391, 34198), 95.0,
                          (2.05, 2.48)),
            published_row("biased", "OO", 100, (13400, 1629), (18242, 3855), 93.3, (0.68, 0.89)),
            published_row("uniform", "KF", 100, (14388, 1481), (21938, 5255), 94.2,
                          (0.59, 1.40)),
            published_row("uniform", "CO", 30.0, (16683, 4108), (82590, 51391), 96.0,
                          (5.67, 8.40)),
            published_row("uniform", "OO", 100, (13694, 1473), (19794, 4003), 96.2,
                          (0.92, 1.84)),
        ),
        path_length_column="path_length_paper",
        path_length_label="px + deg, the authors' convention",
        note="250 trials per row (5 participants x 50); metrics over successful trials; the "
             "planning-time std of biased OO is 0.89 (the paper's 0.09 is a typo). Path "
             "lengths compare in the authors' convention (x, y px and heading in degrees, wrap "
             "jumps included)."))
