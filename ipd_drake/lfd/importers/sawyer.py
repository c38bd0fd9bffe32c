"""Importer for the authors' published Sawyer demonstrations (Domains I and III), and FK checks.

The published format (paper_facts.md, "Demonstration file formats") is a JSON list with one object
per tick::

    {"time": s,
     "robot": {"position": [x, y, z],              # m, right_hand in the robot base frame
               "orientation": [qx, qy, qz, qw],    # xyzw order!
               "joint_angle": [right_j0 .. right_j6], # rad
               ...},
     "applied_constraints": [ids],                  # constraint ids active at this tick
     ...}

Pouring demonstrations (Domain III) are recorded at 20 Hz; Domain I demonstrations at ~60-100 Hz
and carry no annotations (their ``applied_constraints`` are all empty). The Domain I orientation
demonstration has its recorded pose zeroed (``position`` [0, 0, 0], ``orientation`` [0, 0, 0, 0]):
such rows are flagged, and :func:`recorded_or_fk_poses` recomputes them from the joints by FK.

The shared files contain no repeated or decreasing times; the importer still drops a tick whose
time is not greater than the previous kept tick's (keeping the first), and reports it.

Recorded poses are frame B (the robot base, ``base`` in our model). :func:`fk_errors` compares
them with our FK expressed in B (X_BE), so it holds wherever a scene places the robot's base.
The pouring files record right_hand's origin (FK agrees to ~2.4 mm / ~0.3 deg on average). The
Domain I glue files record a tool point ~0.137 m along right_hand's z axis (their orientation is
right_hand's): pass that offset as ``p_EP`` (:func:`estimate_recorded_point_offset` finds it).
"""

from __future__ import annotations

import logging
import os
from pathlib import Path
from typing import Any

import numpy as np
from pydrake.common.eigen_geometry import Quaternion
from pydrake.math import RigidTransform, RotationMatrix

from ipd_drake.lfd.demonstrations import (
    Demonstration,
    DemonstrationFormatError,
    describe_value,
    finite_float,
    read_json,
)
from ipd_drake.lfd.importers.discovery import participant_from_folder

_logger = logging.getLogger(__name__)

#: Value of metadata["source_format"] for files read here.
SOURCE_FORMAT = "sawyer_published"
#: The arm joints, in the order of the file's joint_angle lists.
JOINT_NAMES = tuple(f"right_j{i}" for i in range(7))
def _is_number(value: Any) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool)


def _number_list(file, row: int, field: str, value: Any, size: int) -> list[float]:
    if not isinstance(value, list):
        raise DemonstrationFormatError(
            file, f"expected a list of {size} numbers, got {type(value).__name__}", row=row,
            field=field)
    if len(value) != size:
        raise DemonstrationFormatError(
            file, f"expected {size} values, got {len(value)}", row=row, field=field)
    out = []
    for v in value:
        if not _is_number(v):
            raise DemonstrationFormatError(
                file, f"expected numbers, got {type(v).__name__} {describe_value(v)}", row=row,
                field=field)
        f = finite_float(v)
        if f is None:
            raise DemonstrationFormatError(file, f"value is not finite ({describe_value(v)})",
                                           row=row, field=field)
        out.append(f)
    return out


def _parse_tick(file, row: int, tick: Any):
    if not isinstance(tick, dict):
        raise DemonstrationFormatError(
            file, f"expected a JSON object per tick, got {type(tick).__name__}", row=row)
    if "time" not in tick:
        raise DemonstrationFormatError(file, "required field is missing", row=row, field="time")
    t = tick["time"]
    if not _is_number(t):
        raise DemonstrationFormatError(file, f"expected a number, got {type(t).__name__}",
                                       row=row, field="time")
    if finite_float(t) is None:
        raise DemonstrationFormatError(file, f"time is not finite ({describe_value(t)})", row=row,
                                       field="time")
    robot = tick.get("robot")
    if not isinstance(robot, dict):
        reason = ("required field is missing" if "robot" not in tick
                  else f"expected a JSON object, got {type(robot).__name__}")
        raise DemonstrationFormatError(file, reason, row=row, field="robot")
    values = {}
    for name, size in (("joint_angle", 7), ("position", 3), ("orientation", 4)):
        if name not in robot:
            raise DemonstrationFormatError(file, "required field is missing", row=row,
                                           field=f"robot.{name}")
        values[name] = _number_list(file, row, f"robot.{name}", robot[name], size)
    if "applied_constraints" not in tick:
        raise DemonstrationFormatError(file, "required field is missing", row=row,
                                       field="applied_constraints")
    ids = tick["applied_constraints"]
    if not isinstance(ids, list) or not all(
            isinstance(v, int) and not isinstance(v, bool) for v in ids):
        raise DemonstrationFormatError(
            file, f"expected a list of integer constraint ids, got {describe_value(ids)}",
            row=row, field="applied_constraints")
    return finite_float(t), values["joint_angle"], values["position"], values["orientation"], \
        tuple(sorted(set(ids)))


def load_sawyer_published(path: str | os.PathLike, *, domain: str,
                          participant: str | None = None) -> Demonstration:
    """Reads one published Sawyer demonstration file.

    Args:
        path: the ``.json`` (or ``.json.gz``) file.
        domain: domain name stored in the demonstration ("pouring", "biased-sampling", ...).
        participant: demonstrator id; defaults to the parent folder's name without its
            ``participant_``/``subject_`` prefix (``participant_1`` -> "1").

    Returns:
        A Demonstration with configurations (N, 7) = joint angles right_j0..right_j6 (rad), times
        (N,) s relative to the first tick and the per-tick constraint-id sets. Its metadata holds
        (all JSON-serialisable, one entry per kept tick where it is a list):

        - ``source_format``: "sawyer_published"; ``time_offset_s``: absolute time of tick 0;
        - ``num_dropped_ticks`` and ``dropped_rows`` (file row indices): ticks dropped because
          their time did not increase (the count also as ``dropped_duplicate_rows``, the key the
          planar importer and :mod:`ipd_drake.lfd.inspection` use);
        - ``recorded_frame``: "base" (the recorded poses are right_hand in the robot base frame);
        - ``recorded_p_WE`` (N, 3) m and ``recorded_quat_wxyz`` (N, 4) (Drake's w, x, y, z order,
          normalised): the recorded right_hand pose. As recorded they are in the base frame,
          which is W for scenes that weld the base at the world origin;
        - ``recorded_position_zeroed`` / ``recorded_orientation_zeroed`` (N,) bools: the recording
          holds zeros there (no pose was logged); recompute those from the joints by FK
          (:func:`recorded_or_fk_poses`). Zeroed rows keep zeros in the arrays above.

    Raises:
        DemonstrationFormatError: unreadable or invalid JSON, not a list of ticks, a missing or
            mistyped field, a wrong number of joints, a NaN/inf value, fewer than 2 usable ticks.
            The message names the file, the row and the field. Nothing is returned half loaded.
    """
    path = Path(path)
    if participant is None:
        participant = participant_from_folder(path.resolve().parent)
    return sawyer_from_published_records(read_json(path), file=path, domain=domain,
                                         participant=participant)


def sawyer_from_published_records(data: Any, *, file: str | os.PathLike, domain: str,
                                  participant: str) -> Demonstration:
    """Converts parsed published Sawyer ticks to a Demonstration (see
    :func:`load_sawyer_published`, which reads the file)."""
    path = Path(file)
    if not isinstance(data, list):
        raise DemonstrationFormatError(
            path, f"expected a JSON list of ticks, got {type(data).__name__}")
    if len(data) < 2:
        raise DemonstrationFormatError(path, f"a demonstration needs at least 2 ticks, the file "
                                       f"has {len(data)}")
    times, q, p, quat, active, dropped = [], [], [], [], [], []
    for row, tick in enumerate(data):
        t, joints, position, orientation, ids = _parse_tick(path, row, tick)
        if times and t <= times[-1]:
            dropped.append(row)
            continue
        times.append(t)
        q.append(joints)
        p.append(position)
        quat.append(orientation)
        active.append(ids)
    if len(times) < 2:
        raise DemonstrationFormatError(path, "fewer than 2 ticks with increasing times",
                                       field="time")
    if dropped:
        _logger.info(f"{path}: dropped {len(dropped)} ticks whose time did not increase")
    p_arr = np.asarray(p)
    quat_xyzw = np.asarray(quat)
    position_zeroed = np.all(p_arr == 0.0, axis=1)
    norms = np.linalg.norm(quat_xyzw, axis=1)
    orientation_zeroed = norms < 1e-9
    quat_wxyz = np.zeros_like(quat_xyzw)
    ok = ~orientation_zeroed
    quat_wxyz[ok] = quat_xyzw[ok][:, [3, 0, 1, 2]] / norms[ok, None]
    if position_zeroed.any() or orientation_zeroed.any():
        _logger.info(f"{path}: {int(position_zeroed.sum())} zeroed recorded positions, "
                     f"{int(orientation_zeroed.sum())} zeroed orientations (use FK there)")
    times_arr = np.asarray(times)
    metadata = {
        "source_format": SOURCE_FORMAT,
        "time_offset_s": float(times_arr[0]),
        "num_dropped_ticks": len(dropped),
        "dropped_duplicate_rows": len(dropped),  # the key the planar importer uses, same count
        "dropped_rows": dropped,
        "recorded_frame": "base",
        "recorded_p_WE": p_arr.tolist(),
        "recorded_quat_wxyz": quat_wxyz.tolist(),
        "recorded_position_zeroed": position_zeroed.tolist(),
        "recorded_orientation_zeroed": orientation_zeroed.tolist(),
    }
    return Demonstration(
        times=times_arr - times_arr[0], configurations=np.asarray(q, dtype=float),
        active_constraints=tuple(active), domain=domain,
        participant=participant,
        source_file=str(path), configuration_names=JOINT_NAMES, metadata=metadata)


def _recorded(demo: Demonstration):
    try:
        meta = demo.metadata
        p = np.asarray(meta["recorded_p_WE"], dtype=float).reshape(demo.num_ticks, 3)
        quat = np.asarray(meta["recorded_quat_wxyz"], dtype=float).reshape(demo.num_ticks, 4)
        p_zeroed = np.asarray(meta["recorded_position_zeroed"], dtype=bool).reshape(-1)
        R_zeroed = np.asarray(meta["recorded_orientation_zeroed"], dtype=bool).reshape(-1)
    except (KeyError, ValueError, TypeError) as e:
        raise ValueError(f"{demo.source_file or 'demonstration'}: no recorded poses in its "
                         f"metadata (not from load_sawyer_published?): {e}") from None
    if p_zeroed.shape != (demo.num_ticks,) or R_zeroed.shape != (demo.num_ticks,):
        raise ValueError("recorded pose flags do not match the number of ticks")
    return p, quat, p_zeroed, R_zeroed


def _fk_in_base(demo: Demonstration, kinematics) -> list[RigidTransform]:
    if demo.nq != kinematics.num_joints:
        raise ValueError(f"demonstration has {demo.nq} coordinates, kinematics "
                         f"{kinematics.num_joints}")
    return [kinematics.X_BE(q) for q in demo.configurations]


def recorded_or_fk_poses(demo: Demonstration, kinematics) -> tuple[np.ndarray, np.ndarray]:
    """The recorded right_hand poses with zeroed rows recomputed from the joints by FK.

    Args:
        demo: from :func:`load_sawyer_published`.
        kinematics: a :class:`ipd_drake.robots.sawyer.SawyerKinematics`.

    Returns:
        p_BE (N, 3) m and quat_wxyz (N, 4), in the robot base frame B (equal to W when the base
        is welded at the world origin).
    """
    p, quat, p_zeroed, R_zeroed = _recorded(demo)
    p, quat = p.copy(), quat.copy()
    for i in np.flatnonzero(p_zeroed | R_zeroed):
        X_BE = kinematics.X_BE(demo.configurations[i])
        if p_zeroed[i]:
            p[i] = X_BE.translation()
        if R_zeroed[i]:
            quat[i] = X_BE.rotation().ToQuaternion().wxyz()
    return p, quat


def _stats(values: np.ndarray) -> dict[str, float | None]:
    if values.size == 0:
        return {"mean": None, "max": None, "count": 0}
    return {"mean": float(values.mean()), "max": float(values.max()), "count": int(values.size)}


def fk_errors(demo: Demonstration, kinematics, *,
              p_EP=None) -> dict[str, dict[str, float | None]]:
    """How far our FK is from the recorded right_hand poses.

    FK is evaluated as X_BE (right_hand in the robot base frame), the frame of the recordings,
    so the result does not depend on where the scene puts the base. Rows with a zeroed recorded
    position (orientation) are skipped for the position (orientation) error.

    Args:
        demo: from :func:`load_sawyer_published`.
        kinematics: a :class:`ipd_drake.robots.sawyer.SawyerKinematics`.
        p_EP: (3,) m, optional offset of the recorded point P in frame E, for recordings of a
            tool point instead of right_hand's origin (the Domain I glue demonstrations record a
            point ~0.137 m along E's z; see :func:`estimate_recorded_point_offset`). Default 0.

    Returns:
        ``{"fk_position_error_mm": {"mean", "max", "count"}, "fk_orientation_error_deg": {...}}``;
        mean and max are None when no row has a recorded value (count 0).
    """
    p, quat, p_zeroed, R_zeroed = _recorded(demo)
    p_EP = np.zeros(3) if p_EP is None else np.asarray(p_EP, dtype=float).reshape(3)
    X_BE = _fk_in_base(demo, kinematics)
    position_errors, angle_errors = [], []
    for i, X in enumerate(X_BE):
        if not p_zeroed[i]:
            position_errors.append(np.linalg.norm(X.multiply(p_EP) - p[i]))
        if not R_zeroed[i]:
            R_rec = RotationMatrix(Quaternion(quat[i]))
            R_err = R_rec.inverse().multiply(X.rotation())
            angle_errors.append(R_err.ToAngleAxis().angle())
    return {
        "fk_position_error_mm": _stats(1e3 * np.asarray(position_errors)),
        "fk_orientation_error_deg": _stats(np.degrees(np.asarray(angle_errors))),
    }


def estimate_recorded_point_offset(demo: Demonstration, kinematics) -> np.ndarray | None:
    """Least-squares offset p_EP (3,) m of the recorded point in frame E.

    The mean over rows with a recorded position of R_BE^T (p_recorded - p_BE): ~0 when the
    recording is right_hand's origin (pouring), ~(0, 0, 0.137) for the Domain I glue files.
    None when every recorded position is zeroed.
    """
    p, _, p_zeroed, _ = _recorded(demo)
    X_BE = _fk_in_base(demo, kinematics)
    offsets = [X.rotation().inverse().multiply(p[i] - X.translation())
               for i, X in enumerate(X_BE) if not p_zeroed[i]]
    return np.mean(offsets, axis=0) if offsets else None
