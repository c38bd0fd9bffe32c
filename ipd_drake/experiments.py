"""Trials and batch evaluation of IPD-Relaxation on the planar domain (the paper's Table II).

A trial is identified by its key (domain, participant, sampling, ip_method, obstacle, trial
index); its seed is derived from the base seed and the key with numpy's ``SeedSequence``, so a
trial's result does not depend on which other trials run, or in which order.
"""

from __future__ import annotations

import dataclasses
import logging
import math
import zlib
from collections.abc import Callable, Sequence
from pathlib import Path

import numpy as np
import pandas as pd

from ipd_drake import metrics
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
SAMPLINGS = ("biased", "uniform")
IP_METHODS = ("KF", "CO", "OO")
# The authors' per-segment planning time limit for Domain II (s).
PLANAR_SEGMENT_TIME_LIMIT_S = 60.0
# The authors' gold demonstration for Adherence to Style (participant 1).
PLANAR_GOLD_DEMO_PREFIX = "9c190ce8"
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


def planar_planner_options(segment_time_limit_s: float = PLANAR_SEGMENT_TIME_LIMIT_S
                           ) -> SequencingOptions:
    """Planner settings for Domain II: 10 px steps (the paper), 5000 iterations per segment.

    Smoothing is light (10 shortcut attempts, at most 20 ms per segment): the planar segments
    are nearly straight already.
    """
    return SequencingOptions(
        planner=CbirrtOptions(step_size=10.0, max_iterations=5000,
                              max_time_s=segment_time_limit_s, connection_tolerance=5.0),
        uniform_fraction=0.1, smoothing_iterations=10, smoothing_time_s=0.02)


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


def run_planar_batch(demos_by_participant: dict[str, list[Demonstration]], *,
                     samplings: Sequence[str] = SAMPLINGS, ip_methods: Sequence[str] = IP_METHODS,
                     trials: int = 20, base_seed: int = 0,
                     segment_time_limit_s: float = PLANAR_SEGMENT_TIME_LIMIT_S,
                     reference: np.ndarray | None = None,
                     progress: Callable[[dict], None] | None = None) -> pd.DataFrame:
    """Runs every trial serially (one keyframe model per participant) and returns trials.

    Args:
        demos_by_participant: demonstrations per participant id.
        samplings, ip_methods: the conditions.
        trials: trials per participant and condition.
        base_seed: the batch seed; trial seeds derive from it and the trial key.
        segment_time_limit_s: per-segment planning time limit (s).
        reference: (M, >= 2) A2S reference rows (default: the gold demo or the first demo).
        progress: called with each finished row.
    """
    domain = PlanarDomain()
    problem = PlanarProblem(domain)
    models = {p: fit_planar_model(d, domain) for p, d in demos_by_participant.items()}
    if reference is None:
        reference = find_reference_demo(demos_by_participant)
    options = planar_planner_options(segment_time_limit_s)
    rows = []
    for key in trial_keys(list(demos_by_participant), samplings=samplings, ip_methods=ip_methods,
                          trials=trials):
        row = run_planar_trial(key, base_seed=base_seed, problem=problem,
                               model=models[key.participant], reference=reference,
                               options=options)
        rows.append(row)
        if progress is not None:
            progress(row)
    return pd.DataFrame(rows, columns=TRIAL_COLUMNS)


@dataclasses.dataclass
class PlanarEvaluationConfig:
    """A batch evaluation on the planar domain (``ipd-drake evaluate planar``)."""

    # Folder of participant subfolders or of demonstration files; "" = built-in synthetic ones.
    demos: str = ""
    # Participants to evaluate (folder names without "participant_"); empty = all found.
    participants: list[str] = dataclasses.field(default_factory=list)
    # Trials per participant and condition.
    trials: int = 20
    # Sampling conditions ("biased", "uniform").
    samplings: list[str] = dataclasses.field(default_factory=lambda: list(SAMPLINGS))
    # Intersection-point methods ("KF", "CO", "OO").
    ip_methods: list[str] = dataclasses.field(default_factory=lambda: list(IP_METHODS))
    # Per-segment planning time limit (s); the paper's value by default.
    segment_time_limit_s: float = PLANAR_SEGMENT_TIME_LIMIT_S
    # Base seed; every trial's seed derives from it and the trial key.
    seed: int = 0
    # Synthetic data (when demos == ""): participants, demos each, noise level.
    synthetic_participants: int = 3
    synthetic_demos_per_participant: int = 3
    synthetic_noise_level: float = 1.0
    # Output folder for trials.csv, summary.csv and summary.md.
    out: str = "out/evaluate_planar"

    def validate(self) -> None:
        if self.trials < 1:
            raise ValueError(f"trials must be >= 1, got {self.trials}")
        for s in self.samplings:
            if s not in SAMPLINGS:
                raise ValueError(f"unknown sampling '{s}'; choose from {SAMPLINGS}")
        for m in self.ip_methods:
            if m.upper() not in IP_METHODS:
                raise ValueError(f"unknown ip method '{m}'; choose from {IP_METHODS}")
        if not self.segment_time_limit_s > 0:
            raise ValueError("segment_time_limit_s must be positive")


def synthetic_planar_participants(config: PlanarEvaluationConfig
                                  ) -> dict[str, list[Demonstration]]:
    """Built-in synthetic demonstrators, one seeded generator per participant."""
    from ipd_drake.synthetic.planar import PlanarDemonstratorOptions, \
        generate_planar_demonstrations
    out = {}
    for k in range(config.synthetic_participants):
        name = f"synthetic_{k + 1}"
        rng = np.random.default_rng(np.random.SeedSequence([config.seed, 7919, k]))
        out[name] = generate_planar_demonstrations(
            config.synthetic_demos_per_participant, rng=rng, participant=name,
            options=PlanarDemonstratorOptions(noise_level=config.synthetic_noise_level))
    return out


def load_planar_participants(config: PlanarEvaluationConfig
                             ) -> dict[str, list[Demonstration]]:
    """Demonstrations per participant from config.demos (or the synthetic default)."""
    from ipd_drake.importers import discover_participants, load_demonstration_file
    if not config.demos:
        found = synthetic_planar_participants(config)
    else:
        files = discover_participants(config.demos)
        if not files:
            raise FileNotFoundError(f"{config.demos}: no demonstration files found")
        found = {p: [load_demonstration_file(f, domain="planar", participant=p) for f in fs]
                 for p, fs in files.items()}
    if config.participants:
        missing = [p for p in config.participants if p not in found]
        if missing:
            raise ValueError(f"{config.demos or 'synthetic demonstrations'}: no participant(s) "
                             f"{missing}; found {sorted(found)}")
        found = {p: found[p] for p in config.participants}
    return found


def write_table_atomically(df: pd.DataFrame, path: Path) -> Path:
    tmp = path.with_name(".tmp-" + path.name)
    df.to_csv(tmp, index=False)
    tmp.replace(path)
    return path


def write_text_atomically(text: str, path: Path) -> Path:
    tmp = path.with_name(".tmp-" + path.name)
    tmp.write_text(text, encoding="utf-8")
    tmp.replace(path)
    return path
