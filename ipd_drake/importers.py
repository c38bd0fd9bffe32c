"""Importers for the demonstration files the paper's authors published, and folder loading.

The planar (Domain II) format of the authors' ``cairo_2d_sim`` is a JSON list with one object per
tick::

    {"robot": {"time": unix_s, "x": px, "y": px (screen, y down), "theta": deg (unwrapped)},
     "applied_constraints": {"c1": bool, "c2": bool, "c3": bool}}

:func:`load_planar_published` converts it to a :class:`~ipd_drake.demonstrations.Demonstration`
in the planar world frame (x px, y px up, theta rad wrapped to (-pi, pi]; see
:func:`ipd_drake.domains.planar.screen_to_world`), with times relative to the first tick and flags
c1..c3 as constraint ids 1..3. About a third of the published rows repeat the previous timestamp:
those rows are dropped (the first row of each run is kept) and counted in
``metadata["dropped_duplicate_rows"]``. A time that goes backwards is an error.

The Sawyer formats ("pouring", "biased-sampling") are read by :mod:`ipd_drake.importers_sawyer`,
imported only when such a file is loaded.

:func:`load_demonstrations` reads a file or a folder in either our own format (recognised by its
``"schema"`` key) or the domain's published format; :func:`discover_participants` says which files
a folder holds, per participant. Every problem in a file raises
:class:`~ipd_drake.demonstrations.DemonstrationFormatError` naming the file, the row (index in the
original file) and the field (e.g. ``robot.x``, ``applied_constraints.c2``).
"""

from __future__ import annotations

import dataclasses
import logging
import math
import os
import re
from pathlib import Path
from typing import Any

import numpy as np

from ipd_drake.demonstrations import (
    SCHEMA_NAME,
    Demonstration,
    DemonstrationFormatError,
    demonstration_from_dict,
    read_json,
)
from ipd_drake.domains.planar import CONFIGURATION_NAMES as PLANAR_CONFIGURATION_NAMES
from ipd_drake.domains.planar import DOMAIN_NAME as PLANAR_DOMAIN_NAME
from ipd_drake.domains.planar import PlanarDomainConfig, screen_to_world

_logger = logging.getLogger(__name__)

# Domains whose published demonstration format this module can read (Sawyer ones lazily).
SAWYER_DOMAINS = ("pouring", "biased-sampling")
KNOWN_DOMAINS = (PLANAR_DOMAIN_NAME, *SAWYER_DOMAINS)
# File endings of demonstration files in a folder.
DEMONSTRATION_SUFFIXES = (".json", ".json.gz")
# Folder-name prefixes that mark a participant folder; stripped to give the participant id.
PARTICIPANT_FOLDER_PREFIXES = ("participant_", "subject_")
# Planar published format: constraint flag name -> constraint id.
PLANAR_CONSTRAINT_FLAGS = {"c1": 1, "c2": 2, "c3": 3}
# The fields of the planar published format's "robot" object, in configuration order after time.
_PLANAR_ROBOT_FIELDS = ("time", "x", "y", "theta")
# Fewest ticks (with distinct times) a demonstration may have.
MIN_TICKS = 2


# --------------------------------------------------------------------------- helpers
def _json_type_name(value: Any) -> str:
    """The JSON name of a parsed value's type (for error messages)."""
    if value is None:
        return "null"
    if isinstance(value, bool):
        return "boolean"
    if isinstance(value, (int, float)):
        return "number"
    if isinstance(value, str):
        return "string"
    if isinstance(value, list):
        return "array"
    if isinstance(value, dict):
        return "object"
    return type(value).__name__


def participant_from_folder(folder: str | os.PathLike) -> str:
    """A participant id from a folder name: ``participant_3`` -> ``"3"``, others unchanged."""
    name = Path(folder).name
    for prefix in PARTICIPANT_FOLDER_PREFIXES:
        if name.startswith(prefix) and len(name) > len(prefix):
            return name[len(prefix):]
    return name


def is_demonstration_file(path: str | os.PathLike) -> bool:
    """True for a visible ``*.json`` or ``*.json.gz`` file (hidden files, e.g. temporaries, no)."""
    path = Path(path)
    return (path.is_file() and not path.name.startswith(".")
            and path.name.endswith(DEMONSTRATION_SUFFIXES))


def _natural_key(text: str) -> list:
    """Sort key that orders "2" before "10"."""
    return [(0, int(part), "") if part.isdigit() else (1, 0, part)
            for part in re.split(r"(\d+)", text) if part]


def _demonstration_files_in(folder: Path) -> list[Path]:
    return sorted((p for p in folder.iterdir() if is_demonstration_file(p)),
                  key=lambda p: p.name)


def discover_participants(path: str | os.PathLike) -> dict[str, list[Path]]:
    """The demonstration files under ``path``, grouped by participant.

    * A file: ``{participant of its folder: [file]}``.
    * A folder with subfolders named ``participant_*`` (or ``subject_*``), as the authors publish
      them: one entry per such subfolder (``participant_3`` -> ``"3"``) holding its sorted
      ``*.json``/``*.json.gz`` files. Other files and subfolders beside them (e.g.
      ``published_trials/``, a config file) are skipped, with a log message.
    * Otherwise a folder with ``*.json``/``*.json.gz`` files: one participant, named after the
      folder, with those files sorted by name.
    * Otherwise a folder of subfolders: each subfolder holding such files is a participant.

    Hidden files (names starting with ".") are never included. Participants are in natural order
    ("2" before "10").

    Raises:
        FileNotFoundError: the path does not exist, or the folder holds no demonstration files.
    """
    path = Path(path)
    if path.is_file():
        return {participant_from_folder(path.resolve().parent): [path]}
    if not path.is_dir():
        raise FileNotFoundError(f"{path}: no such file or folder")
    subfolders = sorted((p for p in path.iterdir() if p.is_dir() and not p.name.startswith(".")),
                        key=lambda p: _natural_key(p.name))
    marked = [p for p in subfolders if p.name.startswith(PARTICIPANT_FOLDER_PREFIXES)]
    direct = _demonstration_files_in(path)
    found: dict[str, list[Path]] = {}
    if marked:
        skipped = [p.name + "/" for p in subfolders if p not in marked] + [p.name for p in direct]
        if skipped:
            _logger.info(f"{path}: reading participant folders only; skipping "
                         f"{', '.join(skipped)}")
        candidates = marked
    elif direct:
        return {participant_from_folder(path.resolve()): direct}
    else:
        candidates = subfolders
    for folder in candidates:
        files = _demonstration_files_in(folder)
        if not files:
            _logger.debug(f"{folder}: no demonstration files, skipped")
            continue
        participant = participant_from_folder(folder)
        if participant in found:
            raise FileNotFoundError(f"{path}: two folders give participant {participant!r}")
        found[participant] = files
    if not found:
        raise FileNotFoundError(f"{path}: no demonstration files (*.json, *.json.gz) found")
    return dict(sorted(found.items(), key=lambda item: _natural_key(item[0])))


# --------------------------------------------------------------------------- planar
def planar_from_published_records(records: Any, *, file: str | os.PathLike | None = None,
                                  participant: str = "") -> Demonstration:
    """Converts parsed planar published records (see the module docstring) to a Demonstration.

    Every row is checked before any is dropped, so error rows are indices in the original list.

    Args:
        records: the parsed JSON (must be a list of tick objects).
        file: the file the records came from (for messages and ``source_file``).
        participant: demonstrator id.

    Raises:
        DemonstrationFormatError: naming the file, the original row and the field.
    """
    if not isinstance(records, list):
        raise DemonstrationFormatError(
            file, f"expected a JSON array of ticks (the published planar format) or an ipd_drake "
            f"demonstration object with a 'schema' key, got {_json_type_name(records)}")
    screen = np.empty((len(records), 3))  # x px, y_screen px, theta deg, for every original row
    times = np.empty(len(records))  # unix s
    flags: list[tuple[int, ...]] = []
    for i, record in enumerate(records):
        if not isinstance(record, dict):
            raise DemonstrationFormatError(
                file, f"expected an object per tick, got {_json_type_name(record)}", row=i)
        robot = record.get("robot")
        if robot is None and "robot" not in record:
            raise DemonstrationFormatError(file, "required field is missing", row=i,
                                           field="robot")
        if not isinstance(robot, dict):
            raise DemonstrationFormatError(
                file, f"expected an object, got {_json_type_name(robot)}", row=i, field="robot")
        values = []
        for name in _PLANAR_ROBOT_FIELDS:
            if name not in robot:
                raise DemonstrationFormatError(file, "required field is missing", row=i,
                                               field=f"robot.{name}")
            v = robot[name]
            if isinstance(v, bool) or not isinstance(v, (int, float)):
                raise DemonstrationFormatError(
                    file, f"expected a number, got {_json_type_name(v)} {v!r}", row=i,
                    field=f"robot.{name}")
            if not math.isfinite(v):
                raise DemonstrationFormatError(file, f"not a finite number ({v!r})", row=i,
                                               field=f"robot.{name}")
            values.append(float(v))
        times[i] = values[0]
        screen[i] = values[1:]
        applied = record.get("applied_constraints")
        if applied is None and "applied_constraints" not in record:
            raise DemonstrationFormatError(file, "required field is missing", row=i,
                                           field="applied_constraints")
        if not isinstance(applied, dict):
            raise DemonstrationFormatError(
                file, f"expected an object, got {_json_type_name(applied)}", row=i,
                field="applied_constraints")
        unexpected = sorted(set(applied) - set(PLANAR_CONSTRAINT_FLAGS))
        if unexpected:
            raise DemonstrationFormatError(
                file, f"unexpected constraint flag (the planar format has "
                f"{', '.join(PLANAR_CONSTRAINT_FLAGS)})", row=i,
                field=f"applied_constraints.{unexpected[0]}")
        active = []
        for name, constraint_id in PLANAR_CONSTRAINT_FLAGS.items():
            if name not in applied:
                raise DemonstrationFormatError(file, "required field is missing", row=i,
                                               field=f"applied_constraints.{name}")
            flag = applied[name]
            if not isinstance(flag, bool):
                raise DemonstrationFormatError(
                    file, f"expected true or false, got {_json_type_name(flag)} {flag!r}", row=i,
                    field=f"applied_constraints.{name}")
            if flag:
                active.append(constraint_id)
        flags.append(tuple(active))
        if i > 0 and times[i] < times[i - 1]:
            raise DemonstrationFormatError(
                file, f"time goes backwards ({times[i - 1]!r} s in row {i - 1}, then "
                f"{times[i]!r} s)", row=i, field="robot.time")

    # Keep the first row of every run of equal timestamps.
    keep = np.ones(len(records), dtype=bool)
    if len(records) > 1:
        keep[1:] = times[1:] != times[:-1]
    kept_rows = np.flatnonzero(keep)
    dropped = int(len(records) - kept_rows.size)
    # Dropped rows whose pose or flags differ from the kept row of their run (a flag toggled
    # within one timestamp is then seen one tick later).
    differing = 0
    run_first = 0
    for i in range(1, len(records)):
        if keep[i]:
            run_first = i
        elif (flags[i] != flags[run_first]
              or not np.array_equal(screen[i], screen[run_first])):
            differing += 1
    if kept_rows.size < MIN_TICKS:
        raise DemonstrationFormatError(
            file, f"a demonstration needs at least {MIN_TICKS} ticks with distinct times; found "
            f"{kept_rows.size} ({len(records)} rows, {dropped} repeating the previous timestamp)",
            field="robot.time")
    t0 = float(times[0])
    metadata = {
        "source_format": "cairo_2d_sim planar",
        "source_rows": len(records),
        "dropped_duplicate_rows": dropped,
        "dropped_duplicate_rows_differing": differing,
        "start_time_unix_s": t0,
    }
    if dropped:
        _logger.debug(f"{file}: dropped {dropped} of {len(records)} rows that repeat the "
                      f"previous timestamp ({differing} of them with a different pose or flags)")
    return Demonstration(
        times=times[kept_rows] - t0,
        configurations=screen_to_world(screen[kept_rows], PlanarDomainConfig().height_px),
        active_constraints=tuple(flags[i] for i in kept_rows),
        domain=PLANAR_DOMAIN_NAME,
        participant=participant,
        source_file=str(file) if file is not None else "",
        configuration_names=PLANAR_CONFIGURATION_NAMES,
        metadata=metadata)


def load_planar_published(path: str | os.PathLike, *,
                          participant: str | None = None) -> Demonstration:
    """Reads one planar demonstration in the authors' published format (``.json`` or ``.json.gz``).

    Args:
        path: the file.
        participant: demonstrator id; by default the parent folder's name with a
            ``participant_`` prefix stripped.

    Returns:
        The demonstration in the planar world frame (x px, y px up, theta rad), times in s since
        the first tick.

    Raises:
        DemonstrationFormatError: unreadable file, bad JSON or a malformed row (names file, row
            and field).
    """
    path = Path(path)
    if participant is None:
        participant = participant_from_folder(path.resolve().parent)
    return planar_from_published_records(read_json(path), file=path, participant=participant)


# --------------------------------------------------------------------------- dispatch
def _load_sawyer(path: Path, domain: str, participant: str | None) -> Demonstration:
    try:
        from ipd_drake import importers_sawyer
    except ModuleNotFoundError as e:
        if e.name != "ipd_drake.importers_sawyer":
            raise
        raise NotImplementedError(
            f"{path}: reading the published {domain!r} format needs ipd_drake.importers_sawyer, "
            f"which is not available yet") from e
    return importers_sawyer.load_sawyer_published(path, domain=domain, participant=participant)


def _check_domain(domain: str) -> None:
    if domain not in KNOWN_DOMAINS:
        raise ValueError(f"unknown domain {domain!r}; known: {', '.join(KNOWN_DOMAINS)}")


def load_demonstration_file(path: str | os.PathLike, *, domain: str,
                            participant: str | None = None) -> Demonstration:
    """Reads one file in our own format or in ``domain``'s published format.

    Our format is recognised by a ``"schema"`` key at the top level; its ``domain`` must match.
    The participant is ``participant`` when given, else (our format) the stored one when not
    empty, else the parent folder's name with a ``participant_`` prefix stripped.

    Raises:
        DemonstrationFormatError: the file is unreadable or malformed, or is for another domain.
        NotImplementedError: the domain's published importer is not available.
        ValueError: unknown domain.
    """
    _check_domain(domain)
    path = Path(path)
    data = read_json(path)
    if isinstance(data, dict) and "schema" in data:
        demo = demonstration_from_dict(data, file=path)
        if demo.domain != domain:
            raise DemonstrationFormatError(
                path, f"the file is a {demo.domain!r} demonstration, expected {domain!r}",
                field="domain")
        if participant is None and not demo.participant:
            participant = participant_from_folder(path.resolve().parent)
        if participant is not None and participant != demo.participant:
            demo = dataclasses.replace(demo, participant=participant)
        _logger.debug(f"{path}: read {demo.num_ticks} ticks ({SCHEMA_NAME})")
        return demo
    if domain == PLANAR_DOMAIN_NAME:
        if participant is None:
            participant = participant_from_folder(path.resolve().parent)
        demo = planar_from_published_records(data, file=path, participant=participant)
    else:
        del data  # the Sawyer importer reads the file itself
        demo = _load_sawyer(path, domain, participant)
    _logger.debug(f"{path}: read {demo.num_ticks} ticks (published {domain} format)")
    return demo


def load_demonstrations(path: str | os.PathLike, *, domain: str,
                        participant: str | None = None) -> list[Demonstration]:
    """Reads every demonstration in a file or folder (see :func:`discover_participants`).

    All or nothing: if any file is bad, the error is raised and nothing is returned.

    Args:
        path: a demonstration file, a folder of them, or a folder of participant folders.
        domain: "planar", "pouring" or "biased-sampling"; selects the published format.
        participant: overrides the participant of every demonstration (by default each file's
            folder gives it, with a ``participant_`` prefix stripped; our format's stored
            participant wins over the folder).

    Returns:
        The demonstrations, participants in natural order, files sorted by name.

    Raises:
        DemonstrationFormatError: any malformed file (names file, row and field).
        FileNotFoundError: the path does not exist or holds no demonstration files.
        NotImplementedError: the domain's published importer is not available.
        ValueError: unknown domain.
    """
    _check_domain(domain)
    groups = discover_participants(path)
    demos = [load_demonstration_file(file, domain=domain, participant=participant)
             for files in groups.values() for file in files]
    _logger.info(f"{path}: loaded {len(demos)} {domain} demonstration(s) of "
                 f"{len(groups)} participant(s)")
    return demos
