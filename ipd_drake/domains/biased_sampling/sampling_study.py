"""The paper's Domain I: time to find N constraint-compliant points vs the biased fraction.

Protocol (Sec. IV-A and Fig. 6 of the paper): candidates are drawn, a fraction ``bias_fraction``
from a gaussian KDE of demonstrated joint configurations and the rest uniformly in the joint
limits (:class:`ipd_drake.lfd.samplers.BiasedSampler`); each candidate is projected onto a TSR by
damped least squares (:func:`ipd_drake.manifolds.pose.project_to_tsr`), and the clock runs until
``points`` candidates became compliant. :func:`run_sampling_study` sweeps the fraction and returns
one row per level; the Fig. 6 layout is drawn by
:func:`ipd_drake.domains.biased_sampling.plots.plot_sampling_study`.

The scene and the two tasks' TSRs are in :mod:`ipd_drake.domains.biased_sampling.scene`.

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

from ipd_drake import atomic
from ipd_drake.checks import check_choice, check_fields, check_number
from ipd_drake.domains.biased_sampling.scene import (  # noqa: F401  (re-exported)
    DOMAIN_NAME,
    TASK_NAMES,
    build_domain1_kinematics,
    demonstration_rules,
    make_domain1_collision_checker,
    normalize_task,
    task_tsr,
)
from ipd_drake.domains.biased_sampling.synthetic import generate_sawyer_pose_demonstrations
from ipd_drake.lfd.demonstrations import Demonstration
from ipd_drake.lfd.importers import load_demonstrations
from ipd_drake.lfd.keyframes import ConfigurationKde
from ipd_drake.lfd.samplers import BiasedSampler, IdentityFeatureMap, UniformJointSampler
from ipd_drake.manifolds.pose import TsrConstraint, project_batch_to_tsr, project_to_tsr
from ipd_drake.manifolds.projection import ProjectionOptions
from ipd_drake.robots.sawyer import SawyerKinematics
from ipd_drake.robots.scenes import penetration_prefilter

_logger = logging.getLogger(__name__)

#: ``np.all`` of a bool array without its Python wrappers (the study's loop).
_all = np.logical_and.reduce
#: The published format of the authors' Domain I recordings.
PUBLISHED_FORMAT = "cairo_sawyer"

#: The authors' KDE bandwidth in Domain I (rad, on the raw joint angles).
PAPER_BANDWIDTH = 0.1
#: Column order of the study's table (the first six are the documented interface).
COLUMNS = ("task", "bias_fraction", "seconds", "compliant_points", "candidates",
           "mean_iterations", "cpu_seconds", "kde_candidates", "compliant_from_kde",
           "success_rate", "mean_iterations_compliant", "capped", "repeats", "seconds_min",
           "seconds_max", "seed", "tolerance", "max_iterations", "check_collisions",
           "candidate_check")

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
        for name in ("max_step_rad", "max_travel_rad", "time_limit_s"):  # inf = no limit
            check_number(name, getattr(self, name), lowest=0.0, strict_low=True, finite=False)
        check_fields(self, positive=("tolerance", "bandwidth"),
                     non_negative=("damping",),
                     integers={"max_iterations": 1, "batch_size": 1, "max_candidates": 0})
        check_number("step_fraction", self.step_fraction, lowest=0.0, highest=1.0,
                     strict_low=True)
        check_choice("candidate_check", self.candidate_check, CANDIDATE_CHECKS)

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
    :func:`ipd_drake.domains.biased_sampling.synthetic.generate_sawyer_pose_demonstrations` with
    ``seed``.
    """
    task = normalize_task(task)
    # The domain's one validation, as in ``demos inspect``: refused here, at load time.
    from ipd_drake.lfd.validation import check_demonstrations

    rules = demonstration_rules()
    if path is not None and str(path) != "":
        return load_demonstrations(path, domain=DOMAIN_NAME, published_format=PUBLISHED_FORMAT,
                                   rules=rules)
    demos = generate_sawyer_pose_demonstrations(task, rng=np.random.default_rng(seed))
    check_demonstrations(demos, rules)
    return demos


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
    # Most uniform candidates collide: an exact cheap test first (robots.scenes).
    colliding = penetration_prefilter(checker) if checker is not None else None
    capped = False
    cpu0 = time.process_time()
    t0 = time.perf_counter()
    while compliant < points:
        Q, from_kde = sampler.sample_with_sources(rng, int(options.batch_size))
        biased_flags = from_kde.tolist()
        # The batch's candidate checks, then its projections together (the same results as
        # one at a time; only the batch that reaches the N-th point does work past it).
        passed = [not ((check_kde if biased else check_uniform)
                       and (colliding(q) or not checker.CheckConfigCollisionFree(q=q)))
                  for q, biased in zip(Q, biased_flags, strict=True)]
        projected = iter(project_batch_to_tsr([q for q, ok in zip(Q, passed, strict=True) if ok],
                                              constraint, kinematics, options=projection))
        before = compliant
        for biased, ok in zip(biased_flags, passed, strict=True):
            candidates += 1
            kde_candidates += biased
            if not ok:
                if candidates >= max_candidates:
                    capped = True
                    break
                continue
            result = next(projected)
            iterations += result.iterations
            # A projected point collides often (28 % at 0 % bias), and the checker's signed
            # distances cost ~5x the penetration test on a colliding point: the same verdict.
            ok = (result.success and bool(_all(result.q >= lower))
                  and bool(_all(result.q <= upper))
                  and (checker is None or not (colliding(result.q)
                                               or not checker.CheckConfigCollisionFree(
                                                   q=result.q))))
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


def format_table(table: pd.DataFrame) -> str:
    """A plain-text table of the main columns."""
    cols = ["task", "bias_fraction", "seconds", "compliant_points", "candidates",
            "mean_iterations", "success_rate"]
    if "repeats" in table.columns and (table["repeats"] > 1).any():
        cols[3:3] = ["seconds_min", "seconds_max"]
    return table[cols].to_string(index=False, float_format=lambda v: f"{v:.3f}")


@dataclasses.dataclass
class StudyOutput:
    """What :func:`evaluate_biased_sampling` produced."""

    # The study's table (one row per bias fraction).
    table: pd.DataFrame
    # The demonstrations whose configurations formed the KDE.
    demos: list[Demonstration]
    # sampling.csv and sampling.png.
    csv: Path
    png: Path


def evaluate_biased_sampling(task: str, *, demos_path: str | os.PathLike | None, out_dir,
                             points: int = 1000, bias_fractions: Sequence[float] = (
                                 0.0, 0.2, 0.5, 1.0), seed: int = 0, repeats: int = 3,
                             options: SamplingStudyOptions | None = None,
                             progress: Callable[[int], None] | None = None) -> StudyOutput:
    """Runs the Domain I study and writes ``sampling.csv`` and the Fig. 6-style ``sampling.png``.

    The demonstrations come from ``demos_path`` (synthetic ones when None or ""); a
    ``published_results.json`` beside them is drawn as the authors' curves.
    """
    from ipd_drake.domains.biased_sampling.plots import plot_sampling_study

    task = normalize_task(task)
    demos = load_domain1_demonstrations(task, demos_path, seed=seed)
    table = run_sampling_study(task, demos, points=points, bias_fractions=bias_fractions,
                               seed=seed, repeats=repeats, options=options, progress=progress)
    out = Path(out_dir)
    csv = atomic.write_csv(table, out / "sampling.csv")
    published = None
    source = f"synthetic (seed {seed})"
    if demos_path:
        source = Path(demos_path).name
        results = Path(demos_path) / "published_results.json"
        if results.is_file():
            published = {task: load_published_results(results)}
    png = plot_sampling_study(table, out / "sampling.png", published=published,
                              title=f"Domain I, {task}: {points} compliant points; "
                                    f"demonstrations: {source}")
    return StudyOutput(table, list(demos), csv, png)
