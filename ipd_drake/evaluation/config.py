"""Configuration schemas of the evaluations, and loading them from YAML.

Configs are dataclasses loaded with Drake's ``yaml_load_typed`` (fields commented with units), so
a study can be written down in a file and re-run; an evaluation's config covers everything that
changes a result (conditions, demonstrations, the keyframe model, planner, Omega Optimization,
smoothing), and ``--dump-config`` writes the one in use::

    # planar.yaml
    demos: ../shared/data/domain2_planar
    participants: ["1", "2", "3"]
    trials: 20
    ip_methods: [OO, CO]
    planner: {step_size: 10.0, max_time_s: 60.0}
    smoothing: {iterations: 100}   # the post-processing budget S (--smoothing-budget)
    # (pouring) obstacles: ["yes", "no"]   <- quoted: YAML reads bare yes/no as booleans

    ipd-drake evaluate planar --config planar.yaml --trials 5   # flags override the file

:class:`EvaluationConfig` holds the fields every domain shares; a domain's config subclasses it
with its planner defaults and its problem's options. This module (and every module whose
dataclasses a config nests) does not use ``from __future__ import annotations``:
``yaml_load_typed`` reads the field types at run time.
"""

import contextlib
import dataclasses
import os
from collections.abc import Callable
from pathlib import Path

import numpy as np
from pydrake.common.yaml import yaml_dump_typed, yaml_load_typed

from ipd_drake import atomic
from ipd_drake.checks import (
    check_choice,
    check_choices,
    check_finite_fields,
    check_fraction,
    check_int,
    check_number,
    check_positive,
)
from ipd_drake.lfd.keyframes import KeyframeModelOptions
from ipd_drake.omega.points import IntersectionMethod, OmegaOptions
from ipd_drake.planning.segment import SEGMENT_PLANNERS
from ipd_drake.sequencing.ipd_relaxation import SAMPLINGS, SequencingOptions
from ipd_drake.sequencing.remedy import RemedyOptions

#: The intersection-point methods, in the paper's order.
IP_METHODS = tuple(m.value for m in IntersectionMethod)
#: Obstacle conditions.
OBSTACLES = ("yes", "no")
#: Most synthetic participants, and demonstrations of each, one config may ask for.
MAX_SYNTHETIC = 1000
#: Largest synthetic noise level (a multiplier of every human-like imperfection).
MAX_SYNTHETIC_NOISE = 100.0


class ConfigError(ValueError):
    """A configuration file or text is invalid; the message names the file and the field."""


@contextlib.contextmanager
def config_errors(prefix: str = ""):
    """Turns a ValueError of the checks (:mod:`ipd_drake.checks`) inside into a ConfigError,
    its message prefixed (e.g. ``"planner: "``)."""
    try:
        yield
    except ConfigError:
        raise
    except ValueError as e:
        raise ConfigError(f"{prefix}{e}") from None


@dataclasses.dataclass
class EvaluationConfig:
    """Fields every domain's batch evaluation shares (a domain's config adds ``planner``,
    ``smoothing`` and its problem's options)."""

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
    # Base seed; every trial's seed derives from it and the trial key (>= 0).
    seed: int = 0
    # Synthetic data (when demos == ""): the demonstrators' seed (None: the base seed),
    # participants, demonstrations each, and the noise level (dimensionless multiplier of
    # every human-like imperfection; 0 = an ideal demonstrator).
    synthetic_seed: int | None = None
    synthetic_participants: int = 3
    synthetic_demos_per_participant: int = 3
    synthetic_noise_level: float = 1.0
    # Share in [0, 1] of each synthetic participant's demonstrations that take the
    # intersection dooming a later segment (ipd_drake.lfd.synthetic; the misleading study).
    synthetic_misleading_share: float = 0.0
    # The keyframe model (KDE bandwidth, blip cleaning, transition windows).
    keyframes: KeyframeModelOptions = dataclasses.field(default_factory=KeyframeModelOptions)
    # Omega Optimization (CO uses it without the keyframe term).
    omega: OmegaOptions = dataclasses.field(default_factory=OmegaOptions)
    # With biased sampling, the share of samples drawn uniformly (dimensionless).
    uniform_fraction: float = 0.1
    # Candidates tried per transition before the intersection counts as failed.
    max_candidates: int = 20
    # The segment planner: "cbirrt" (ours), or OMPL's "ompl-projected", "ompl-atlas",
    # "ompl-tangent-bundle" (the optional ompl package; Euclidean joint-space metrics only).
    segment_planner: str = "cbirrt"
    # Retries after a failed segment (enabled: false keeps the paper's protocol).
    remedy: RemedyOptions = dataclasses.field(default_factory=RemedyOptions)
    # The paper's reading of off-manifold intersection points (KF's): one farther than its
    # set's tolerance from a segment's manifold fails the segment (false: our CBiRRT2 steps
    # onto the manifold from it).
    strict_intersection_points: bool = False
    # Store each trial's planned path (a failed trial's partial plan included) and its timed
    # trajectory, compressed, in the trial store (``ipd-drake replay`` shows them). It changes
    # what is kept, not the results: not part of the batch's fingerprint.
    save_paths: bool = False
    # Wall-clock budget of one trial (s); a trial over it is a timeout failure.
    trial_time_budget_s: float = 600.0
    # Output folder (trials.db, trials.csv, summaries, plots).
    out: str = "out/evaluate"

    def sequencing_options(self) -> SequencingOptions:
        """The sequencing options of every trial (method and sampling come from its key)."""
        return SequencingOptions(planner=self.planner, uniform_fraction=self.uniform_fraction,
                                 max_candidates=self.max_candidates, omega=self.omega,
                                 smoothing=self.smoothing, segment_planner=self.segment_planner,
                                 remedy=self.remedy,
                                 strict_intersection_points=self.strict_intersection_points)

    def synthetic_base_seed(self) -> int:
        """The synthetic demonstrators' seed."""
        return self.seed if self.synthetic_seed is None else self.synthetic_seed

    def synthetic_demonstrators(self, generate: Callable[[str, np.random.Generator], list], *,
                                stream: int) -> dict[str, list]:
        """``synthetic_participants`` demonstrators "synthetic_1", ...: one generator each,
        seeded by (the synthetic seed, the domain's ``stream``, the participant's index), so a
        participant is the same person whatever the number of participants.

        Args:
            generate: ``(name, rng) -> demonstrations`` of one participant.
            stream: the domain's seed offset (its streams differ from the trials').
        """
        seed = self.synthetic_base_seed()
        return {f"synthetic_{k + 1}": generate(
                    f"synthetic_{k + 1}",
                    np.random.default_rng(np.random.SeedSequence([seed, stream, k])))
                for k in range(self.synthetic_participants)}

    def load_demonstrations(self, *, domain: str, published_format: str | None, rules,
                            synthetic: Callable[["EvaluationConfig"], dict]) -> dict[str, list]:
        """Demonstrations per participant: from ``demos`` (the published format or ours), else
        the domain's ``synthetic(config)``; checked with the domain's ``rules`` as they load
        (the one validation ``demos inspect`` applies), then ``participants`` selected.

        Raises:
            DemonstrationFormatError: a file breaks a rule (names the file and the field).
            ValueError: no demonstrations, or an unknown participant.
        """
        from ipd_drake.lfd.importers import load_participants, select_participants
        from ipd_drake.lfd.validation import check_demonstrations

        if self.demos:
            found = load_participants(self.demos, domain=domain,
                                      published_format=published_format, rules=rules)
        else:
            found = synthetic(self)
            for demos in found.values():
                check_demonstrations(demos, rules)
        return select_participants(found, self.participants,
                                   source=self.demos or "synthetic demonstrations")

    def validate(self) -> None:
        """Raises ConfigError naming the first invalid field."""
        from ipd_drake.evaluation.bounds import MAX_PLANNED_TRIALS, planned_trials

        with config_errors():
            check_int("trials", self.trials, 1)
            check_choices("samplings", self.samplings, SAMPLINGS)
            check_choices("ip_methods", self.ip_methods, IP_METHODS)
            for name in ("participants", "obstacles"):
                values = list(getattr(self, name, []))
                if len(set(values)) != len(values):
                    raise ConfigError(f"{name}: {values} names a value twice")
            # The plan must fit before anything is built (participants found later are checked
            # again when the trial keys are made).
            obstacles = getattr(self, "obstacles", ["no"])
            participants = len(self.participants) or (1 if self.demos else
                                                      max(1, self.synthetic_participants))
            n = planned_trials(participants=participants, samplings=len(self.samplings),
                               ip_methods=len(self.ip_methods), trials=self.trials,
                               obstacles=max(1, len(obstacles)))
            if n > MAX_PLANNED_TRIALS:
                raise ConfigError(f"trials: {self.trials} trials per condition make at least {n} "
                                  f"planned trials, more than one batch holds "
                                  f"({MAX_PLANNED_TRIALS}); split the study into batches (by "
                                  "participant or seed)")
            check_int("seed", self.seed, 0)
            if self.synthetic_seed is not None:
                check_int("synthetic_seed", self.synthetic_seed, 0)
            check_int("synthetic_participants", self.synthetic_participants, 1,
                      highest=MAX_SYNTHETIC)
            check_int("synthetic_demos_per_participant", self.synthetic_demos_per_participant,
                      1, highest=MAX_SYNTHETIC)
            check_number("synthetic_noise_level (--synthetic-noise)", self.synthetic_noise_level,
                         lowest=0.0, highest=MAX_SYNTHETIC_NOISE)
            check_fraction("synthetic_misleading_share", self.synthetic_misleading_share)
            check_fraction("uniform_fraction", self.uniform_fraction)
            check_int("max_candidates", self.max_candidates, 1)
            check_choice("segment_planner", self.segment_planner, SEGMENT_PLANNERS)
            check_positive("trial_time_budget_s", self.trial_time_budget_s)
            check_positive("planner.step_size", self.planner.step_size)
            check_positive("planner.max_time_s", self.planner.max_time_s)
            check_number("omega.epsilon_scale", self.omega.epsilon_scale, lowest=0.0)
            check_number("omega.keyframe_weight", self.omega.keyframe_weight, lowest=0.0)
        for name, check in (("planner", self.planner.validate),
                            ("smoothing", self.smoothing.validate),
                            ("remedy", self.remedy.validate),
                            ("keyframes", self.keyframes.validate)):
            with config_errors(f"{name}: "):
                check()
        with config_errors():
            check_finite_fields(self)
        if not str(self.out).strip():
            raise ConfigError("out: give an output folder")

def load_config(schema, *, filename: str | os.PathLike | None = None, data: str | None = None,
                defaults=None):
    """Loads a config dataclass from a YAML file or text, on top of ``defaults``.

    Raises:
        ConfigError: the file is missing or unreadable, its YAML is invalid, a field is unknown
            or mistyped, or the values do not validate; the message names the file and field.
    """
    defaults = defaults if defaults is not None else schema()
    where = str(filename) if filename is not None else "<config text>"
    try:
        if filename is not None:
            path = Path(filename)
            if not path.is_file():
                raise ConfigError(f"{where}: no such config file")
            text = path.read_text(encoding="utf-8")
        else:
            text = data or "{}"
        config = yaml_load_typed(schema=schema, data=text or "{}", defaults=defaults)
    except ConfigError:
        raise
    except (OSError, UnicodeDecodeError) as e:
        raise ConfigError(f"{where}: cannot read the file: {e}") from None
    except (RuntimeError, ValueError, TypeError, AssertionError, KeyError, AttributeError,
            RecursionError, OverflowError) as e:
        message = " ".join(str(e).split())
        hint = (' (YAML reads bare yes/no as booleans: write "yes" / "no" in quotes)'
                if "bool" in message else "")
        field = _failing_field(schema, text, defaults)
        where_field = f"field '{field}'" if field else schema.__name__
        raise ConfigError(f"{where}: {where_field}: {message[:300]}{hint}") from None
    except Exception as e:  # noqa: BLE001  (the YAML parser's own error classes)
        if type(e).__module__.startswith("yaml"):
            message = " ".join(str(e).split())
            hint = (" (YAML tags such as !!python/... are not accepted; nothing was run)"
                    if "!!python" in text else "")
            raise ConfigError(f"{where}: invalid YAML: {message[:300]}{hint}") from None
        raise
    if hasattr(config, "validate"):
        try:
            config.validate()
        except ValueError as e:
            raise ConfigError(f"{where}: {e}") from None
    return config


def _failing_field(schema, text: str, defaults) -> str | None:
    """The dotted name of the first field whose value alone fails to load (for messages:
    Drake's loader does not always say which field it was reading), or None."""
    try:
        import yaml

        data = yaml.safe_load(text)
    except Exception:  # noqa: BLE001  (any parser problem: no field to name)
        return None

    def loads(tree) -> bool:
        try:
            yaml_load_typed(schema=schema, data=yaml.safe_dump(tree), defaults=defaults)
            return True
        except Exception:  # noqa: BLE001
            return False

    def search(tree: dict, path: list[str]) -> str | None:
        for key, value in tree.items():
            def wrap(v, p=path, k=key):
                for name in reversed([*p, k]):
                    v = {name: v}
                return v
            if not loads(wrap(value)):
                if isinstance(value, dict) and value:
                    deeper = search(value, [*path, str(key)])
                    if deeper:
                        return deeper
                return ".".join([*path, str(key)])
        return None

    return search(data, []) if isinstance(data, dict) else None


def dump_config(config, path: str | os.PathLike) -> Path:
    """Writes a config as YAML (atomically) that :func:`load_config` reads back equal."""
    return atomic.write_text(path, yaml_dump_typed(config))
