"""Configuration schemas of the evaluations, and loading them from YAML.

Configs are dataclasses loaded with Drake's ``yaml_load_typed`` (fields commented with units), so
a study can be written down in a file and re-run::

    # planar.yaml
    demos: ../shared/data/domain2_planar
    participants: ["1", "2", "3"]
    trials: 20
    ip_methods: [OO, CO]
    # (pouring) obstacles: ["yes", "no"]   <- quoted: YAML reads bare yes/no as booleans

    ipd-drake evaluate planar --config planar.yaml --trials 5   # flags override the file

This module deliberately does not use ``from __future__ import annotations``: ``yaml_load_typed``
reads the field types at run time.
"""

import dataclasses
import os
from pathlib import Path

from pydrake.common.yaml import yaml_load_typed

SAMPLINGS = ("biased", "uniform")
IP_METHODS = ("KF", "CO", "OO")
OBSTACLES = ("yes", "no")
# The authors' per-segment planning time limits (s): Domain II and Domain III.
PLANAR_SEGMENT_TIME_LIMIT_S = 60.0
POURING_SEGMENT_TIME_LIMIT_S = 30.0


class ConfigError(ValueError):
    """A configuration file or text is invalid; the message names the file and the field."""


def _check_conditions(config, *, obstacles: bool = False) -> None:
    if config.trials < 1:
        raise ConfigError(f"trials must be >= 1, got {config.trials}")
    for s in config.samplings:
        if s not in SAMPLINGS:
            raise ConfigError(f"samplings: unknown sampling '{s}'; choose from {SAMPLINGS}")
    for m in config.ip_methods:
        if m.upper() not in IP_METHODS:
            raise ConfigError(f"ip_methods: unknown ip method '{m}'; choose from {IP_METHODS}")
    if obstacles:
        for o in config.obstacles:
            if o not in OBSTACLES:
                raise ConfigError(f"obstacles: unknown obstacle condition '{o}'; choose from "
                                  f"{OBSTACLES}")
    if not config.segment_time_limit_s > 0:
        raise ConfigError("segment_time_limit_s must be positive")


@dataclasses.dataclass
class EvaluationConfig:
    """Fields every domain's batch evaluation shares."""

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
    # Per-segment planning time limit (s).
    segment_time_limit_s: float = PLANAR_SEGMENT_TIME_LIMIT_S
    # Base seed; every trial's seed derives from it and the trial key.
    seed: int = 0
    # Synthetic data (when demos == ""): participants, demonstrations each, noise level.
    synthetic_participants: int = 3
    synthetic_demos_per_participant: int = 3
    synthetic_noise_level: float = 1.0
    # Output folder (trials.db, trials.csv, summaries, plots).
    out: str = "out/evaluate"

    def validate(self) -> None:
        _check_conditions(self)


@dataclasses.dataclass
class PlanarEvaluationConfig(EvaluationConfig):
    """A batch evaluation on the planar domain (``ipd-drake evaluate planar``).

    Defaults: 20 trials, the paper's 60 s per segment.
    """

    out: str = "out/evaluate_planar"


@dataclasses.dataclass
class PouringEvaluationConfig(EvaluationConfig):
    """A batch evaluation of the pouring task (``ipd-drake evaluate pouring``).

    Defaults: 10 trials, the paper's 30 s per segment, both obstacle conditions.
    """

    trials: int = 10
    segment_time_limit_s: float = POURING_SEGMENT_TIME_LIMIT_S
    # Obstacle conditions ("yes", "no"): with and without the narrow-gap collision object.
    obstacles: list[str] = dataclasses.field(default_factory=lambda: list(OBSTACLES))
    out: str = "out/evaluate_pouring"

    def validate(self) -> None:
        _check_conditions(self, obstacles=True)


def load_config(schema, *, filename: str | os.PathLike | None = None, data: str | None = None,
                defaults=None):
    """Loads a config dataclass from a YAML file or text, on top of ``defaults``.

    Raises:
        ConfigError: the file is missing or unreadable, a field is unknown or mistyped, or the
            values do not validate; the message names the file and the field.
    """
    defaults = defaults if defaults is not None else schema()
    where = str(filename) if filename is not None else "<config text>"
    try:
        if filename is not None:
            path = Path(filename)
            if not path.is_file():
                raise ConfigError(f"{where}: no such config file")
            config = yaml_load_typed(schema=schema, filename=str(path), defaults=defaults)
        else:
            config = yaml_load_typed(schema=schema, data=data or "{}", defaults=defaults)
    except ConfigError:
        raise
    except (RuntimeError, ValueError, TypeError, AssertionError) as e:
        hint = (' (YAML reads bare yes/no as booleans: write "yes" / "no" in quotes)'
                if "bool" in str(e) else "")
        raise ConfigError(f"{where}: {schema.__name__}: {e}{hint}") from e
    if hasattr(config, "validate"):
        try:
            config.validate()
        except ValueError as e:
            raise ConfigError(f"{where}: {e}") from e
    return config
