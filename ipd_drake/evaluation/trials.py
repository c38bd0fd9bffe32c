"""Trials of IPD-Relaxation: keys, typed rows, resume fingerprints and the generic batch task.

A trial is identified by its :class:`TrialKey` (domain, participant, sampling, ip_method,
obstacle, trial index); its seed is derived from the base seed and the key with numpy's
``SeedSequence``, so a trial's result does not depend on which other trials run, or in which
order. Its outcome is a :class:`TrialRow` (a domain adds its own columns by subclassing), the
record the batch store keeps, ``trials.csv`` holds and the report reads.

:func:`batch_fingerprint` is the one description of everything that changes a batch's results
(the demonstrations' times, configurations and labels, every option, the seed, the code
version); a resume whose fingerprint differs is refused with the differences spelled out
(:func:`ipd_drake.evaluation.batch.fingerprint_differences`). :class:`IpdRelaxationTask` is the
batch engine's task for any domain: a domain subclass says how to set up its problems and models
and how to turn a plan into a row.

A domain's :meth:`IpdRelaxationTask.plan_trial` returns a :class:`PlannedTrial` (the row with
the plan it scored); ``evaluate --save-paths`` wraps the task
(:class:`ipd_drake.evaluation.paths.SavingPathsTask`) to store the plan beside the row.
"""

from __future__ import annotations

import dataclasses
import hashlib
import math
import zlib
from collections.abc import Mapping, Sequence
from typing import Any, ClassVar

import numpy as np

import ipd_drake
from ipd_drake.evaluation.bounds import MAX_PLANNED_TRIALS, planned_trials
from ipd_drake.lfd.demonstrations import Demonstration
from ipd_drake.sequencing.ipd_relaxation import SequencePlan, SequencingOptions
from ipd_drake.trajectories.executable import ExecutionOptions
from ipd_drake.trajectories.timed import RobotJoints, TimedTrajectory


@dataclasses.dataclass(frozen=True)
class TrialKey:
    """Identifies one trial."""

    # Domain name ("planar", "pouring", ...).
    domain: str
    # Demonstrator whose demonstrations trained the model.
    participant: str
    # "biased" or "uniform".
    sampling: str
    # Intersection-point method: "KF", "CO" or "OO".
    ip_method: str
    # Obstacle condition: "yes" or "no".
    obstacle: str
    # Trial number within its condition.
    trial: int

    def seed(self, base_seed: int) -> int:
        """A 63-bit seed from SeedSequence(base_seed, stable hash of the key)."""
        words = [zlib.crc32(s.encode()) for s in (self.domain, self.participant, self.sampling,
                                                   self.ip_method, self.obstacle)]
        ss = np.random.SeedSequence([int(base_seed), *words, int(self.trial)])
        return int(ss.generate_state(1, dtype=np.uint64)[0] >> np.uint64(1))


def trial_keys(domain: str, participants: Sequence[str], *, samplings: Sequence[str],
               ip_methods: Sequence[str], trials: int,
               obstacles: Sequence[str] = ("no",)) -> list[TrialKey]:
    """Every trial of a batch, in the export order (participant, obstacle, sampling, method,
    trial).

    Raises:
        ValueError: more than :data:`MAX_PLANNED_TRIALS` trials (checked before building).
    """
    n = planned_trials(participants=len(participants), samplings=len(samplings),
                       ip_methods=len(ip_methods), trials=trials, obstacles=len(obstacles))
    if n > MAX_PLANNED_TRIALS:
        raise ValueError(f"trials: {n} planned trials ({trials} per condition), more than one "
                         f"batch holds ({MAX_PLANNED_TRIALS}); split the study into batches")
    return [TrialKey(domain, p, s, m, o, t) for p in participants for o in obstacles
            for s in samplings for m in ip_methods for t in range(trials)]


@dataclasses.dataclass
class TrialRow:
    """One trial's record; the defaults are pessimistic (a row nobody filled in is a failure).

    A domain subclasses it to add columns; :meth:`columns` puts them after ``path_length``.
    """

    # The key's fields (see TrialKey) and the trial's seed.
    domain: str
    participant: str
    sampling: str
    ip_method: str
    obstacle: str
    trial: int
    seed: int
    # Whether the trial succeeded (the domain's definition).
    success: bool = False
    # Path length in the domain's units (planar px over xy, pouring rad in joint space); NaN
    # when there is no path.
    path_length: float = math.nan
    # Adherence to Style: DTW distance to the gold demonstration (NaN when none).
    a2s: float = math.nan
    # Adherence to Form: share in [0, 1] of the trajectory within its constraints' tolerance.
    a2f: float = math.nan
    # All planning work, optimisation and smoothing included (s; inf when it did not finish).
    planning_time_s: float = math.inf
    # Why it failed ("" on success).
    failure_reason: str = ""
    # The remedy's retries (0 with the remedy off).
    retries: int = 0
    # The timed trajectory (:mod:`ipd_drake.trajectories`; NaN / "" without one): its duration
    # (s), its peak joint speed as a share of that joint's limit (dimensionless), how its
    # segments were timed ("toppra", or "fallback" when any segment needed the conservative
    # retiming) and how many segments needed the fallback.
    trajectory_duration_s: float = math.nan
    peak_speed_share: float = math.nan
    timing: str = ""
    fallback_segments: int = 0

    @classmethod
    def columns(cls) -> tuple[str, ...]:
        """The CSV columns: the base fields, a subclass's own fields after ``path_length``."""
        base = [f.name for f in dataclasses.fields(TrialRow)]
        extra = [f.name for f in dataclasses.fields(cls) if f.name not in base]
        at = base.index("path_length") + 1
        return tuple(base[:at] + extra + base[at:])

    @classmethod
    def for_key(cls, key: TrialKey, seed: int, **values) -> TrialRow:
        """A row of ``key`` with ``values`` filled in (the rest at their defaults)."""
        return cls(**dataclasses.asdict(key), seed=int(seed), **values)

    def to_record(self) -> dict[str, Any]:
        """A flat dict in :meth:`columns` order."""
        values = dataclasses.asdict(self)
        return {c: values[c] for c in self.columns()}


# ----------------------------------------------------------------------------- fingerprints


def array_digest(a) -> str:
    a = np.ascontiguousarray(a)
    return hashlib.sha256(f"{a.dtype.str}{a.shape}".encode() + a.tobytes()).hexdigest()


def demonstration_digest(demo: Demonstration) -> dict[str, str]:
    """SHA-256 digests of a demonstration's times, configurations and constraint labels."""
    return {"times": array_digest(demo.times),
            "configurations": array_digest(demo.configurations),
            "labels": hashlib.sha256(repr(demo.active_constraints).encode()).hexdigest()}


def batch_fingerprint(*, domain: str, base_seed: int,
                      demos_by_participant: Mapping[str, Sequence[Demonstration]],
                      options: Mapping[str, Any], extra: Mapping[str, Any] | None = None
                      ) -> dict[str, Any]:
    """Everything that changes a batch's trial results, as JSON-ready data.

    Args:
        domain: the domain name.
        base_seed: the batch seed.
        demos_by_participant: the demonstrations (digests of times, configurations and labels
            of each, in order).
        options: named option objects (dataclasses are expanded), e.g. the sequencing options
            and the problem's configuration.
        extra: anything else a domain's results depend on (e.g. the A2S reference's digest).

    Returns:
        ``{"domain", "code_version", "base_seed", "options", "demos", "extra"}``.
    """
    def plain(value):
        if dataclasses.is_dataclass(value) and not isinstance(value, type):
            return dataclasses.asdict(value)
        return value

    return {"domain": domain, "code_version": ipd_drake.__version__,
            "base_seed": int(base_seed),
            "options": {k: plain(v) for k, v in options.items()},
            "demos": {p: [demonstration_digest(d) for d in demos]
                      for p, demos in sorted(demos_by_participant.items())},
            "extra": {k: plain(v) for k, v in (extra or {}).items()}}


# ----------------------------------------------------------------------------- the task
@dataclasses.dataclass
class PlannedTrial:
    """A trial's row with the plan it scored: what ``--save-paths`` stores of a trial."""

    # The trial's row.
    row: TrialRow
    # The sequencer's plan (complete or partial).
    plan: SequencePlan
    # (nq,) the problem's start and the goal the plan was asked for.
    start: np.ndarray
    goal: np.ndarray
    # What the domain's replay needs to draw the scene (JSON-ready; see
    # ipd_drake.evaluation.paths.PathRecord.scene).
    scene: dict[str, Any] = dataclasses.field(default_factory=dict)
    # The robots and their columns (joint names per robot).
    robots: tuple[RobotJoints, ...] = ()
    # The timed trajectory of the plan (None when it was not timed).
    trajectory: TimedTrajectory | None = None


@dataclasses.dataclass
class IpdRelaxationTask:
    """The batch engine's task (:class:`ipd_drake.evaluation.batch.BatchTask`) for a domain.

    Picklable: it carries the demonstrations and options; :meth:`setup` (per worker process)
    builds the problems and fits the models once. A domain subclasses it, sets ``domain`` and
    ``row_type``, and implements :meth:`setup`, :meth:`plan_trial` and
    :meth:`problem_options`.
    """

    # Demonstrations per participant id.
    demos_by_participant: dict[str, list[Demonstration]]
    # Sequencing options (method and sampling are set per trial from its key).
    options: SequencingOptions
    # The batch seed; every trial's seed derives from it and the trial key.
    base_seed: int = 0
    # How each successful plan is timed and re-validated (:mod:`ipd_drake.trajectories`).
    execution: ExecutionOptions = dataclasses.field(default_factory=ExecutionOptions)

    domain: ClassVar[str] = ""
    row_type: ClassVar[type[TrialRow]] = TrialRow

    @property
    def columns(self) -> tuple[str, ...]:
        return self.row_type.columns()

    def problem_options(self) -> dict[str, Any]:
        """The domain's option objects that change results (besides the sequencing options)."""
        return {}

    def fingerprint_extra(self) -> dict[str, Any]:
        """Anything else results depend on (e.g. the A2S reference)."""
        return {}

    def fingerprint(self) -> dict[str, Any]:
        return batch_fingerprint(domain=self.domain, base_seed=self.base_seed,
                                 demos_by_participant=self.demos_by_participant,
                                 options={"sequencing": self.options,
                                          "execution": self.execution,
                                          **self.problem_options()},
                                 extra=self.fingerprint_extra())

    def setup(self) -> Any:
        raise NotImplementedError

    def plan_trial(self, state: Any, key: TrialKey, *, seed: int, rng: np.random.Generator,
                   options: SequencingOptions) -> TrialRow | PlannedTrial:
        """Plans one trial with ``options`` (the key's method and sampling) and scores it
        (a :class:`PlannedTrial` carries the plan too, for ``save_paths``)."""
        raise NotImplementedError

    def execution_for(self, options: SequencingOptions) -> ExecutionOptions:
        """The execution options of a trial planned with ``options``: under
        ``strict_intersection_points`` every sample is checked against its constraint (see
        :class:`~ipd_drake.trajectories.validate.ValidationOptions`)."""
        if not options.strict_intersection_points:
            return self.execution
        return dataclasses.replace(self.execution, validation=dataclasses.replace(
            self.execution.validation, constraint_from_manifold=False))

    def plan_key(self, state: Any, key: TrialKey) -> TrialRow | PlannedTrial:
        """Plans the trial of ``key``: its seed, its method and sampling, :meth:`plan_trial`."""
        seed = key.seed(self.base_seed)
        options = dataclasses.replace(self.options, ip_method=key.ip_method, sampling=key.sampling)
        return self.plan_trial(state, key, seed=seed, rng=np.random.default_rng(seed),
                               options=options)

    def run_trial(self, state: Any, key: TrialKey) -> dict[str, Any]:
        out = self.plan_key(state, key)
        return (out.row if isinstance(out, PlannedTrial) else out).to_record()

    def failure_row(self, key: TrialKey, reason: str) -> dict[str, Any]:
        return self.row_type.for_key(key, key.seed(self.base_seed),
                                     failure_reason=reason).to_record()

