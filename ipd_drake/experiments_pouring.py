"""Trials and batch evaluation of IPD-Relaxation on the pouring task (the paper's Table III).

Conditions: obstacle (yes / no) x sampling (biased / uniform) x intersection-point method
(KF / CO / OO), per participant (one keyframe model each). Trials run through the batch engine
(:mod:`ipd_drake.batch`): seeds derive from the base seed and the trial key.

Metrics (pouring):

* success: every intersection point and every segment found (start and goal are exact);
* ``path_length``: joint-space length (rad) of the trajectory; ``path_length_task_m``: length of
  right_hand's path (m). (The authors' Table III labels a joint-space length "m".)
* ``a2s``: FastDTW (radius 1, L1) over right_hand's task-space trace [x, y, z, qx, qy, qz, qw]
  against one gold demonstration (participant 1's ``raw_demo_fde3b8ce`` when present, as the
  authors did; else the first demonstration), quaternions sign-aligned;
* ``a2f``: share of the trajectory, interpolated every 0.01 rad, within tolerance of its
  segment's constraint set (the strict tolerance by default);
* ``planning_time_s``: all planning work (optimisation, segments, smoothing, densification).
"""

from __future__ import annotations

import dataclasses
import hashlib
import logging
import math
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from ipd_drake import metrics
from ipd_drake.config import (  # noqa: F401  (re-exported)
    IP_METHODS,
    OBSTACLES,
    POURING_SEGMENT_TIME_LIMIT_S,
    SAMPLINGS,
    PouringEvaluationConfig,
)
from ipd_drake.demonstrations import Demonstration
from ipd_drake.domains.pouring import PAPER_EPSILON, PouringConstraintsConfig
from ipd_drake.domains.pouring_problem import PouringProblem, PouringProblemConfig
from ipd_drake.dtw import fastdtw
from ipd_drake.experiments import TrialKey, load_participants
from ipd_drake.keyframes import KeyframeModel, fit_keyframe_model
from ipd_drake.planning.cbirrt import CbirrtOptions
from ipd_drake.sequencing import SequencePlan, SequencingOptions, plan_ipd_relaxation

_logger = logging.getLogger(__name__)

DOMAIN_NAME = "pouring"
POURING_COLUMNS = ["domain", "participant", "sampling", "ip_method", "obstacle", "trial", "seed",
                   "success", "path_length", "path_length_task_m", "a2s", "a2f",
                   "planning_time_s", "failure_reason"]
# The authors' gold demonstration for A2S (participant 1).
POURING_GOLD_DEMO_PREFIX = "raw_demo_fde3b8ce"
# Spacing of the interpolation along which A2F is measured (rad).
A2F_STEP_RAD = 0.01
# Default wall-clock budget of one pouring trial in batch evaluation (s).
POURING_TRIAL_TIME_BUDGET_S = 900.0


def pouring_planner_options(segment_time_limit_s: float = POURING_SEGMENT_TIME_LIMIT_S, *,
                            paper: bool = False) -> SequencingOptions:
    """CBiRRT2 settings for the pouring arm.

    Ours (default): the paper's q-step 0.35 rad, trees connected within 0.05 rad, 5000
    iterations and ``segment_time_limit_s`` per segment, 90 % of samples from the demonstration
    KDE under biased sampling, 30 shortcut attempts per segment (stopped by count, the time
    budget is only a safety net), then projected densification to 0.05 rad.

    ``paper=True``: the authors' budget, 5 s of shortcut smoothing per segment (stopped by the
    clock, as theirs) and no densification; pair it with the loose tolerance of
    :func:`paper_problem_config`.
    """
    planner = CbirrtOptions(step_size=0.35, max_iterations=5000,
                            max_time_s=segment_time_limit_s, connection_tolerance=0.05)
    if paper:
        return SequencingOptions(planner=planner, uniform_fraction=0.1,
                                 smoothing_iterations=1_000_000, smoothing_time_s=5.0)
    return SequencingOptions(planner=planner, uniform_fraction=0.1, smoothing_iterations=30,
                             smoothing_time_s=30.0, densify_step=0.05)


def paper_problem_config(obstacle: bool) -> PouringProblemConfig:
    """The pouring problem with the authors' loose constraint tolerance (epsilon 0.15)."""
    return PouringProblemConfig(
        obstacle=obstacle,
        constraints=PouringConstraintsConfig.planner_side().with_tolerance(PAPER_EPSILON))


def task_space_trace(problem: PouringProblem, path: np.ndarray) -> np.ndarray:
    """(M, 7) right_hand [x, y, z, qx, qy, qz, qw] along a joint path, quaternion signs
    continuous (and the first with qw >= 0)."""
    rows = []
    for q in np.atleast_2d(path):
        X = problem.kinematics.X_WE(q)
        wxyz = X.rotation().ToQuaternion().wxyz()
        rows.append([*X.translation(), wxyz[1], wxyz[2], wxyz[3], wxyz[0]])
    return align_quaternion_signs(np.array(rows))


def align_quaternion_signs(trace: np.ndarray) -> np.ndarray:
    """Flips quaternions (columns 3..6, xyzw) so consecutive ones have a positive dot product."""
    out = np.array(trace, dtype=float)
    if len(out) and out[0, 6] < 0:
        out[0, 3:] *= -1
    for k in range(1, len(out)):
        if out[k, 3:] @ out[k - 1, 3:] < 0:
            out[k, 3:] *= -1
    return out


def find_pouring_reference(demos_by_participant: dict[str, list[Demonstration]],
                           problem: PouringProblem,
                           prefix: str = POURING_GOLD_DEMO_PREFIX) -> np.ndarray:
    """The A2S reference trace (M, 7): the gold demonstration when present, else the first."""
    chosen = None
    for demos in demos_by_participant.values():
        for d in demos:
            if Path(d.source_file).name.startswith(prefix):
                chosen = d
    if chosen is None:
        chosen = next(iter(demos_by_participant.values()))[0]
    return task_space_trace(problem, chosen.configurations)


def pouring_a2f(plan: SequencePlan, problem: PouringProblem, *,
                step_rad: float = A2F_STEP_RAD) -> float:
    """Share of the trajectory interpolated every ``step_rad`` within tolerance of its set."""
    points, constraints = [], []
    for seg in plan.segments:
        c = problem.constraint_for_set(seg.constraint_set)
        dense, _ = metrics.densify(seg.path, step_rad)
        points.append(dense)
        constraints += [c] * len(dense)
    return metrics.a2f(np.vstack(points), constraints)


def evaluate_pouring_plan(plan: SequencePlan, problem: PouringProblem,
                          reference: np.ndarray | None) -> dict:
    """Metrics of one plan; NaN where not defined (failed plans)."""
    row = dict(success=bool(plan.success), path_length=math.nan,
               path_length_task_m=math.nan, a2s=math.nan, a2f=math.nan,
               planning_time_s=plan.planning_time_s, failure_reason=plan.failure_reason)
    if not plan.success:
        return row
    trace = task_space_trace(problem, plan.path)
    row["path_length"] = metrics.path_length(plan.path)
    row["path_length_task_m"] = metrics.path_length(trace[:, :3])
    if reference is not None:
        row["a2s"] = fastdtw(trace, reference, radius=1, metric="l1").distance
    row["a2f"] = pouring_a2f(plan, problem)
    return row


def fit_pouring_model(demos: Sequence[Demonstration], problem: PouringProblem) -> KeyframeModel:
    return fit_keyframe_model(demos, feature_map=problem)


def pouring_goal(problem: PouringProblem, demos: Sequence[Demonstration],
                 model: KeyframeModel) -> np.ndarray:
    finals = np.array([d.configurations[-1] for d in demos])
    return problem.goal_from_demonstrations(finals, model.constraint_sequence[-1])


def run_pouring_trial(key: TrialKey, *, base_seed: int, problem: PouringProblem,
                      model: KeyframeModel, goal: np.ndarray, reference: np.ndarray | None,
                      options: SequencingOptions) -> dict:
    """Plans one trial and returns its row (the POURING_COLUMNS)."""
    seed = key.seed(base_seed)
    rng = np.random.default_rng(seed)
    problem.goal = goal
    opts = dataclasses.replace(options, method=key.ip_method, sampling=key.sampling)
    plan = plan_ipd_relaxation(problem, model, options=opts, rng=rng)
    row = dict(dataclasses.asdict(key), seed=seed)
    row.update(evaluate_pouring_plan(plan, problem, reference))
    return {c: row[c] for c in POURING_COLUMNS}


def _digest(a: np.ndarray) -> str:
    a = np.ascontiguousarray(a)
    return hashlib.sha256(f"{a.dtype.str}{a.shape}".encode() + a.tobytes()).hexdigest()


@dataclasses.dataclass
class PouringBatchTask:
    """The pouring trials for the batch engine (a :class:`ipd_drake.batch.BatchTask`).

    :meth:`setup` builds one problem per obstacle condition and fits one keyframe model per
    participant, once per worker process.
    """

    # Demonstrations per participant id.
    demos_by_participant: dict[str, list[Demonstration]]
    # Planner settings (method and sampling are set per trial from its key).
    options: SequencingOptions
    # The batch seed; every trial's seed derives from it and the trial key.
    base_seed: int = 0
    # Constraint definitions of the problems.
    constraints: PouringConstraintsConfig = dataclasses.field(
        default_factory=PouringConstraintsConfig.planner_side)

    columns = tuple(POURING_COLUMNS)

    def problem_config(self, obstacle: str) -> PouringProblemConfig:
        return PouringProblemConfig(obstacle=obstacle == "yes", constraints=self.constraints)

    def fingerprint(self) -> dict:
        return {"domain": DOMAIN_NAME, "base_seed": self.base_seed,
                "options": dataclasses.asdict(self.options),
                "constraints": dataclasses.asdict(self.constraints),
                "demos": {p: [_digest(d.configurations) for d in demos]
                          for p, demos in sorted(self.demos_by_participant.items())}}

    def setup(self) -> dict:
        problems = {o: PouringProblem(self.problem_config(o)) for o in OBSTACLES}
        any_problem = problems["no"]
        models = {p: fit_pouring_model(d, any_problem)
                  for p, d in self.demos_by_participant.items()}
        goals = {(p, o): pouring_goal(problems[o], self.demos_by_participant[p], models[p])
                 for p in models for o in OBSTACLES}
        reference = find_pouring_reference(self.demos_by_participant, any_problem)
        return {"problems": problems, "models": models, "goals": goals, "reference": reference}

    def run_trial(self, state: dict, key: TrialKey) -> dict:
        return run_pouring_trial(key, base_seed=self.base_seed,
                                 problem=state["problems"][key.obstacle],
                                 model=state["models"][key.participant],
                                 goal=state["goals"][(key.participant, key.obstacle)],
                                 reference=state["reference"], options=self.options)

    def failure_row(self, key: TrialKey, reason: str) -> dict:
        row = dict(dataclasses.asdict(key), seed=key.seed(self.base_seed), success=False,
                   path_length=math.nan, path_length_task_m=math.nan, a2s=math.nan,
                   a2f=math.nan, planning_time_s=math.inf, failure_reason=reason)
        return {c: row[c] for c in POURING_COLUMNS}


def pouring_trial_keys(participants: Sequence[str], *, obstacles: Sequence[str] = OBSTACLES,
                       samplings: Sequence[str] = SAMPLINGS,
                       ip_methods: Sequence[str] = IP_METHODS, trials: int = 10
                       ) -> list[TrialKey]:
    return [TrialKey(DOMAIN_NAME, p, s, m, o, t) for p in participants for o in obstacles
            for s in samplings for m in ip_methods for t in range(trials)]


def synthetic_pouring_participants(config: PouringEvaluationConfig
                                   ) -> dict[str, list[Demonstration]]:
    """Built-in synthetic pouring demonstrators, one seeded generator per participant."""
    from ipd_drake.synthetic.pouring import (
        PouringDemonstratorOptions,
        generate_pouring_demonstrations,
    )
    found = {}
    for k in range(config.synthetic_participants):
        name = f"synthetic_{k + 1}"
        rng = np.random.default_rng(np.random.SeedSequence([config.seed, 104729, k]))
        found[name] = generate_pouring_demonstrations(
            config.synthetic_demos_per_participant, rng=rng, participant=name,
            options=PouringDemonstratorOptions(noise_level=config.synthetic_noise_level))
    return found


def load_pouring_participants(config: PouringEvaluationConfig
                              ) -> dict[str, list[Demonstration]]:
    """Demonstrations per participant from config.demos (or the synthetic default)."""
    return load_participants(config.demos, config.participants, domain=DOMAIN_NAME,
                             synthetic=lambda: synthetic_pouring_participants(config))
