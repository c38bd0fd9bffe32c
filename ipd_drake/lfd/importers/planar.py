"""The planar (Domain II) demonstration format of the authors' ``cairo_2d_sim`` simulator.

A JSON list with one object per tick::

    {"robot": {"time": unix_s, "x": px, "y": px (screen, y down), "theta": deg (unwrapped)},
     "applied_constraints": {"c1": bool, "c2": bool, "c3": bool}}

The simulator's screen is 1800 x 1000 px with y pointing down and the heading in degrees. Our
planar world frame is the same plane with **y up** (y_W = height - y_screen) and the heading in
radians wrapped to (-pi, pi]: :func:`screen_to_world` and :func:`world_to_screen` convert (the
simulator's heading convention ``360 - atan2(ty - y, tx - x)`` in screen axes is exactly the
counter-clockwise heading in y-up axes).

:func:`load_planar_published` converts a file to a
:class:`~ipd_drake.lfd.demonstrations.Demonstration` in the world frame, with times relative to
the first tick and flags c1..c3 as constraint ids 1..3. About a third of the published rows
repeat the previous timestamp: those rows are dropped (the first row of each run is kept) and
counted in ``metadata["dropped_duplicate_rows"]``. A time that goes backwards is an error. Every
problem raises :class:`~ipd_drake.lfd.demonstrations.DemonstrationFormatError` naming the file,
the row (index in the original file) and the field (e.g. ``robot.x``,
``applied_constraints.c2``).
"""

from __future__ import annotations

import logging
import os
from pathlib import Path
from typing import Any

import numpy as np

from ipd_drake.lfd.demonstrations import (
    Demonstration,
    DemonstrationFormatError,
    describe_value,
    finite_float,
    read_json,
)
from ipd_drake.lfd.importers.discovery import participant_from_folder
from ipd_drake.manifolds.constraints import wrap_angle

_logger = logging.getLogger(__name__)

#: Name of this format (``metadata["source_format"]`` of the demonstrations read here).
FORMAT_NAME = "cairo_2d_sim planar"
#: Domain name the demonstrations are stored under, and their coordinates (world frame).
DOMAIN_NAME = "planar"
CONFIGURATION_NAMES = ("x", "y", "theta")
#: The simulator's screen height (px; the y flip).
SCREEN_HEIGHT_PX = 1000.0
#: Constraint flag name -> constraint id.
PLANAR_CONSTRAINT_FLAGS = {"c1": 1, "c2": 2, "c3": 3}
# The fields of the "robot" object, in configuration order after time.
_PLANAR_ROBOT_FIELDS = ("time", "x", "y", "theta")
#: Fewest ticks (with distinct times) a demonstration may have.
MIN_TICKS = 2


def screen_to_world(xy_theta_screen: np.ndarray,
                    height_px: float = SCREEN_HEIGHT_PX) -> np.ndarray:
    """(N, 3) screen (x px, y px down, theta deg) -> world (x px, y px up, theta rad)."""
    s = np.atleast_2d(np.asarray(xy_theta_screen, dtype=float))
    out = np.empty_like(s)
    out[:, 0] = s[:, 0]
    out[:, 1] = height_px - s[:, 1]
    out[:, 2] = wrap_angle(np.radians(s[:, 2]))
    return out.reshape(np.shape(xy_theta_screen))


def world_to_screen(q_world: np.ndarray, height_px: float = SCREEN_HEIGHT_PX) -> np.ndarray:
    """(N, 3) world -> screen with theta in degrees in [0, 360) (the authors' stored form)."""
    w = np.atleast_2d(np.asarray(q_world, dtype=float))
    out = np.empty_like(w)
    out[:, 0] = w[:, 0]
    out[:, 1] = height_px - w[:, 1]
    out[:, 2] = np.mod(np.degrees(w[:, 2]), 360.0)
    return out.reshape(np.shape(q_world))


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
                    file, f"expected a number, got {_json_type_name(v)} {describe_value(v)}", row=i,
                    field=f"robot.{name}")
            value = finite_float(v)
            if value is None:
                raise DemonstrationFormatError(file, f"not a finite number ({describe_value(v)})",
                                               row=i, field=f"robot.{name}")
            values.append(value)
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
                    file, f"expected true or false, got {_json_type_name(flag)} "
                    f"{describe_value(flag)}", row=i, field=f"applied_constraints.{name}")
            if flag:
                active.append(constraint_id)
        flags.append(tuple(active))
        if i > 0 and times[i] < times[i - 1]:
            raise DemonstrationFormatError(
                file, f"time goes backwards ({float(times[i - 1])!r} s in row {i - 1}, then "
                f"{float(times[i])!r} s)", row=i, field="robot.time")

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
        "source_format": FORMAT_NAME,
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
        configurations=screen_to_world(screen[kept_rows], SCREEN_HEIGHT_PX),
        active_constraints=tuple(flags[i] for i in kept_rows),
        domain=DOMAIN_NAME,
        participant=participant,
        source_file=str(file) if file is not None else "",
        configuration_names=CONFIGURATION_NAMES,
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
