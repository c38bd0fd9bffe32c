"""Trials and batch evaluation of IPD-Relaxation on the planar domain (the paper's Table II).

A trial is identified by its key (domain, participant, sampling, ip_method, obstacle, trial
index); its seed is derived from the base seed and the key with numpy's ``SeedSequence``, so a
trial's result does not depend on which other trials run, or in which order.
"""

from __future__ import annotations

import dataclasses
import hashlib
import logging
import math
import zlib
from collections.abc import Callable, Sequence
from pathlib import Path

import numpy as np
import pandas as pd

from ipd_drake import batch, metrics
from ipd_drake.config import (  # noqa: F401  (re-exported)
    IP_METHODS,
    PLANAR_SEGMENT_TIME_LIMIT_S,
    SAMPLINGS,
    PlanarEvaluationConfig,
)
from ipd_drake.demonstrations import Demonstration
from ipd_drake.domains.planar import PlanarDomain, world_to_screen
from ipd_drake.domains.planar_problem import PlanarProblem
from ipd_drake.keyframes import KeyframeModel, KeyframeModelOptions, fit_keyframe_model
from ipd_drake.planning.cbirrt import CbirrtOptions
from ipd_drake.sequencing import SequencePlan, SequencingOptions, plan_ipd_relaxation

_logger = logging.getLogger(__name__)

TRIAL_COLUMNS = ["domain", "participant", "sampling", "ip_method", "obstacle", "trial", "seed",
                 "success", "path_length", "path_length_paper", "a2s", "a2f",
                 "planning_time_s", "failure_reason"]
# The authors' gold demonstration for Adherence to Style (participant 1).
PLANAR_GOLD_DEMO_PREFIX = "9c190ce8"
# Smoothing budget per segment (s). The 10 shortcut attempts take ~2 ms (up to ~16 ms seen on
# an idle machine): a tighter budget (it was 20 ms) is hit on a loaded machine, stopping
# smoothing by the clock and making a seed's plan, and trials.csv, depend on the load.
PLANAR_SMOOTHING_TIME_LIMIT_S = 1.0
# A2S sums DTW costs over matched points, so it depends on point spacing: our paths are
# resampled to at most this xy spacing (px), about the authors' stored trajectories' 2.4 px.
A2S_RESAMPLE_STEP_PX = 2.5


@dataclasses.dataclass(frozen=True)
class TrialKey:
    """Identifies one trial."""

    domain: str
    participant: str
    sampling: str
    ip_method: str
    obstacle: str
    trial: int

    def seed(self, base_seed: int) -> int:
        """A 63-bit seed from SeedSequence(base_seed, stable hash of the key)."""
        words = [zlib.crc32(s.encode()) for s in (self.domain, self.participant, self.sampling,
                                                   self.ip_method, self.obstacle)]
        ss = np.random.SeedSequence([int(base_seed), *words, int(self.trial)])
        return int(ss.generate_state(1, dtype=np.uint64)[0] >> np.uint64(1))


def planar_planner_options(segment_time_limit_s: float = PLANAR_SEGMENT_TIME_LIMIT_S, *,
                           smoothing_time_s: float = PLANAR_SMOOTHING_TIME_LIMIT_S
                           ) -> SequencingOptions:
    """Planner settings for Domain II: 10 px steps (the paper), 5000 iterations per segment.

    Smoothing is light (10 shortcut attempts, at most ``smoothing_time_s`` per segment): the
    planar segments are nearly straight already. The default budget is generous so that
    smoothing stops by its iteration count, not by the clock (same seed, same plan).
    """
    return SequencingOptions(
        planner=CbirrtOptions(step_size=10.0, max_iterations=5000,
                              max_time_s=segment_time_limit_s, connection_tolerance=5.0),
        uniform_fraction=0.1, smoothing_iterations=10, smoothing_time_s=smoothing_time_s)


def fit_planar_model(demos: Sequence[Demonstration], domain: PlanarDomain,
                     options: KeyframeModelOptions | None = None) -> KeyframeModel:
    return fit_keyframe_model(demos, feature_map=domain, options=options)


def planar_a2f(plan: SequencePlan, problem: PlanarProblem, *, step_px: float = 5.0) -> float:
    """Share of points of the densely interpolated trajectory within tolerance of their set."""
    domain = problem.domain
    points, constraints = [], []
    for seg in plan.segments:
        c = problem.constraint_for_set(seg.constraint_set)
        dense, _ = metrics.densify(
            seg.path, step_px, interpolate_fn=domain.interpolate,
            distance_fn=lambda a, b: float(domain.distance(a, b[None])[0]))
        points.append(dense)
        constraints += [c] * len(dense)
    return metrics.a2f(np.vstack(points), constraints)


def evaluate_plan(plan: SequencePlan, problem: PlanarProblem,
                  reference: np.ndarray | None) -> dict:
    """Metrics of one plan (success, path lengths, A2S, A2F, time); NaN where not defined."""
    domain = problem.domain
    success = bool(plan.success and domain.is_success(plan.path[-1]))
    row = dict(success=success, path_length=math.nan, path_length_paper=math.nan, a2s=math.nan,
               a2f=math.nan, planning_time_s=plan.planning_time_s,
               failure_reason=plan.failure_reason)
    if not plan.success:
        return row
    if not success:
        row["failure_reason"] = "final point farther than the goal tolerance from the goal"
    row["path_length"] = metrics.path_length_xy(plan.path)
    row["path_length_paper"] = metrics.path_length_paper_planar(world_to_screen(plan.path))
    if reference is not None:
        dense, _ = metrics.densify(plan.path, A2S_RESAMPLE_STEP_PX,
                                   interpolate_fn=domain.interpolate)
        row["a2s"] = metrics.a2s(dense, reference)
    row["a2f"] = planar_a2f(plan, problem)
    return row


def run_planar_trial(key: TrialKey, *, base_seed: int, problem: PlanarProblem,
                     model: KeyframeModel, reference: np.ndarray | None,
                     options: SequencingOptions) -> dict:
    """Plans one trial and returns its row (the TRIAL_COLUMNS)."""
    seed = key.seed(base_seed)
    rng = np.random.default_rng(seed)
    opts = dataclasses.replace(options, method=key.ip_method, sampling=key.sampling)
    plan = plan_ipd_relaxation(problem, model, options=opts, rng=rng)
    row = dict(dataclasses.asdict(key), seed=seed)
    row.update(evaluate_plan(plan, problem, reference))
    return {c: row[c] for c in TRIAL_COLUMNS}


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
                    return metrics.read_planar_reference(d.source_file, frame="world")
                return d.configurations
    first = next(iter(demos_by_participant.values()))
    return first[0].configurations


def trial_keys(participants: Sequence[str], *, samplings: Sequence[str],
               ip_methods: Sequence[str], trials: int, domain: str = "planar",
               obstacle: str = "no") -> list[TrialKey]:
    return [TrialKey(domain, p, s, m, obstacle, t) for p in participants for s in samplings
            for m in ip_methods for t in range(trials)]


# Default wall-clock budget of one planar trial in batch evaluation (s): five segments at the
# paper's 60 s limit, the intersection points and the metrics fit well inside it.
PLANAR_TRIAL_TIME_BUDGET_S = 600.0


def _array_digest(h, a) -> None:
    a = np.ascontiguousarray(a)
    h.update(f"{a.dtype.str}{a.shape}".encode())
    h.update(a.tobytes())


def _demo_digest(demo: Demonstration) -> str:
    """SHA-256 of a demonstration's data (times, configurations, constraint labels)."""
    h = hashlib.sha256()
    _array_digest(h, demo.times)
    _array_digest(h, demo.configurations)
    h.update(repr(demo.active_constraints).encode())
    return h.hexdigest()


@dataclasses.dataclass
class PlanarBatchTask:
    """The planar domain's trials for the batch engine (a :class:`ipd_drake.batch.BatchTask`).

    Picklable: it carries the demonstrations, and :meth:`setup` fits one keyframe model per
    participant once per worker process. Keys are :class:`TrialKey`; rows have the
    :data:`TRIAL_COLUMNS`.
    """

    # Demonstrations per participant id.
    demos_by_participant: dict[str, list[Demonstration]]
    # (M, >= 2) A2S reference rows.
    reference: np.ndarray
    # Planner settings (method and sampling are set per trial from its key).
    options: SequencingOptions
    # The batch seed; every trial's seed derives from it and the trial key.
    base_seed: int = 0

    columns = tuple(TRIAL_COLUMNS)

    @classmethod
    def create(cls, demos_by_participant: dict[str, list[Demonstration]], *, base_seed: int = 0,
               segment_time_limit_s: float = PLANAR_SEGMENT_TIME_LIMIT_S,
               reference: np.ndarray | None = None) -> PlanarBatchTask:
        """The task with the paper's planner settings and the default A2S reference."""
        if reference is None:
            reference = find_reference_demo(demos_by_participant)
        options = planar_planner_options(segment_time_limit_s)
        return cls(dict(demos_by_participant), np.asarray(reference, dtype=float), options,
                   int(base_seed))

    def fingerprint(self) -> dict:
        h = hashlib.sha256()
        _array_digest(h, self.reference)
        return {"domain": "planar", "base_seed": self.base_seed,
                "options": dataclasses.asdict(self.options), "reference": h.hexdigest(),
                "demos": {p: [_demo_digest(d) for d in demos]
                          for p, demos in sorted(self.demos_by_participant.items())}}

    def setup(self) -> dict:
        domain = PlanarDomain()
        return {"problem": PlanarProblem(domain),
                "models": {p: fit_planar_model(d, domain)
                           for p, d in self.demos_by_participant.items()}}

    def run_trial(self, state: dict, key: TrialKey) -> dict:
        return run_planar_trial(key, base_seed=self.base_seed, problem=state["problem"],
                                model=state["models"][key.participant],
                                reference=self.reference, options=self.options)

    def failure_row(self, key: TrialKey, reason: str) -> dict:
        row = dict(dataclasses.asdict(key), seed=key.seed(self.base_seed), success=False,
                   path_length=math.nan, path_length_paper=math.nan, a2s=math.nan,
                   a2f=math.nan, planning_time_s=math.inf, failure_reason=reason)
        return {c: row[c] for c in TRIAL_COLUMNS}


def run_planar_batch(demos_by_participant: dict[str, list[Demonstration]], *,
                     samplings: Sequence[str] = SAMPLINGS, ip_methods: Sequence[str] = IP_METHODS,
                     trials: int = 20, base_seed: int = 0,
                     segment_time_limit_s: float = PLANAR_SEGMENT_TIME_LIMIT_S,
                     reference: np.ndarray | None = None,
                     progress: Callable[[batch.BatchProgress], None] | None = None,
                     workers: int | None = 0, scheduler: str | None = None,
                     out_dir: str | Path | None = None, resume: bool = False,
                     overwrite: bool = False,
                     trial_time_budget_s: float | None = PLANAR_TRIAL_TIME_BUDGET_S
                     ) -> pd.DataFrame:
    """Runs every trial with the batch engine and returns the trials, sorted by key.

    Args:
        demos_by_participant: demonstrations per participant id.
        samplings, ip_methods: the conditions.
        trials: trials per participant and condition.
        base_seed: the batch seed; trial seeds derive from it and the trial key.
        segment_time_limit_s: per-segment planning time limit (s).
        reference: (M, >= 2) A2S reference rows (default: the gold demo or the first demo).
        progress: called with a :class:`ipd_drake.batch.BatchProgress` after each trial.
        workers: local worker processes (0: in this process; None: one per CPU).
        scheduler: a Dask scheduler address instead of local workers.
        out_dir: folder for ``trials.db`` and ``trials.csv`` (None: in memory).
        resume, overwrite: what to do with a batch already stored in ``out_dir``.
        trial_time_budget_s: wall-clock budget of one trial (s; not enforced in-process).

    Returns:
        One row per trial (the TRIAL_COLUMNS), in :func:`trial_keys` order.
    """
    task = PlanarBatchTask.create(demos_by_participant, base_seed=base_seed,
                                  segment_time_limit_s=segment_time_limit_s, reference=reference)
    keys = trial_keys(list(demos_by_participant), samplings=samplings, ip_methods=ip_methods,
                      trials=trials)
    result = batch.evaluate(task, keys, out_dir=out_dir,
                            workers=None if scheduler else workers, scheduler=scheduler,
                            resume=resume, overwrite=overwrite,
                            time_budget_s=trial_time_budget_s, progress=progress)
    return result.trials


def synthetic_planar_participants(config: PlanarEvaluationConfig
                                  ) -> dict[str, list[Demonstration]]:
    """Built-in synthetic demonstrators, one seeded generator per participant."""
    from ipd_drake.synthetic.planar import PlanarDemonstratorOptions, generate_planar_demonstrations
    out = {}
    for k in range(config.synthetic_participants):
        name = f"synthetic_{k + 1}"
        rng = np.random.default_rng(np.random.SeedSequence([config.seed, 7919, k]))
        out[name] = generate_planar_demonstrations(
            config.synthetic_demos_per_participant, rng=rng, participant=name,
            options=PlanarDemonstratorOptions(noise_level=config.synthetic_noise_level))
    return out


def load_participants(demos: str, participants: Sequence[str], *, domain: str,
                      synthetic: Callable[[], dict[str, list[Demonstration]]]
                      ) -> dict[str, list[Demonstration]]:
    """Demonstrations per participant from a folder, or from ``synthetic()`` when demos == "".

    Args:
        demos: a folder of participant subfolders or of files (see
            :func:`ipd_drake.importers.discover_participants`); "" for synthetic data.
        participants: keep only these (empty: all found); unknown ones are an error.
        domain: the domain (selects the published file format).
        synthetic: builds the built-in synthetic participants.
    """
    from ipd_drake.importers import discover_participants, load_demonstration_file
    if not demos:
        found = synthetic()
    else:
        files = discover_participants(demos)
        if not files:
            raise FileNotFoundError(f"{demos}: no demonstration files found")
        found = {p: [load_demonstration_file(f, domain=domain, participant=p) for f in fs]
                 for p, fs in files.items()}
    if participants:
        missing = [p for p in participants if p not in found]
        if missing:
            raise ValueError(f"{demos or 'synthetic demonstrations'}: no participant(s) "
                             f"{missing}; found {sorted(found)}")
        found = {p: found[p] for p in participants}
    return found


def load_planar_participants(config: PlanarEvaluationConfig
                             ) -> dict[str, list[Demonstration]]:
    """Demonstrations per participant from config.demos (or the synthetic default)."""
    return load_participants(config.demos, config.participants, domain="planar",
                             synthetic=lambda: synthetic_planar_participants(config))
