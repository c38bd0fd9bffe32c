"""The planar domain's metrics in the authors' conventions (for comparison with their tables).

* :func:`path_length_paper_planar`: the authors' Domain II path length, the sum of the norms of
  consecutive differences of their stored (x px, y_screen px, theta deg in [0, 360)) rows, wrap
  jumps of the heading included (about 58 % of their reported length). Convert our world-frame
  paths with :func:`planar_world_to_paper` first.
* :func:`read_planar_reference`: the gold demonstration for A2S, **row by row as stored,
  including the rows that repeat a timestamp** (about a third of them; dropping them changes A2S
  by ~30 %), which :class:`~ipd_drake.lfd.demonstrations.Demonstration` (strictly increasing
  times) cannot hold.
"""

from __future__ import annotations

import json
import logging
import math
import os
from collections.abc import Mapping
from pathlib import Path
from typing import Literal

import numpy as np

from ipd_drake.evaluation.metrics import _as_path, path_length
from ipd_drake.lfd.importers.planar import screen_to_world, world_to_screen

_logger = logging.getLogger(__name__)


def planar_world_to_paper(path_world, *, height_px: float = 1000.0) -> np.ndarray:
    """Our planar world path (x px, y px up, theta rad) -> the authors' stored rows.

    Args:
        path_world: (N, 3) world-frame configurations.
        height_px: World height (px) used for the y flip.

    Returns:
        (N, 3) rows (x px, y_screen px, theta deg in [0, 360)), the form their trial files store.
    """
    p = _as_path(path_world, min_columns=3, name="path_world")
    return world_to_screen(p[:, :3], height_px)


def path_length_paper_planar(path_screen_deg) -> float:
    """The authors' Domain II path length: step norms of (x, y, theta in degrees as stored).

    The heading is used as stored (degrees in [0, 360)), so a 359 -> 0 wrap adds ~359 "px".
    This reproduces their reported ``path_length`` values to floating-point precision.

    Args:
        path_screen_deg: (N, 3) rows (x px, y_screen px, theta deg); for our world-frame paths
            pass ``planar_world_to_paper(path_world)``.
    """
    p = _as_path(path_screen_deg, min_columns=3, name="path_screen_deg")
    return path_length(p[:, :3])


def read_planar_reference(path: str | os.PathLike, *, frame: Literal["world", "screen"] = "world",
                          height_px: float = 1000.0) -> np.ndarray:
    """Every row of an authors' planar demonstration file, as the A2S reference.

    Unlike the demonstration importer, this keeps the rows that repeat the previous timestamp:
    the authors' A2S used the file row by row.

    Args:
        path: A JSON list of ``{"robot": {"time", "x", "y", "theta"}, ...}`` objects
            (``*_demo.json``).
        frame: ``"world"`` (x px, y px up, theta rad wrapped) or ``"screen"`` (x px, y px down,
            theta deg exactly as stored).
        height_px: World height (px) for the y flip.

    Returns:
        (N, 3) configurations, one per stored row.

    Raises:
        ValueError: The file is not a non-empty list of rows with numeric robot x, y, theta.
    """
    path = Path(path)
    with path.open("r", encoding="utf-8") as f:
        data = json.load(f)
    if not isinstance(data, list) or not data:
        raise ValueError(f"{path}: expected a non-empty JSON list of ticks")
    rows = np.empty((len(data), 3))
    for k, tick in enumerate(data):
        robot = tick.get("robot") if isinstance(tick, Mapping) else None
        if not isinstance(robot, Mapping):
            raise ValueError(f"{path}: row {k} has no 'robot' object")
        for c, key in enumerate(("x", "y", "theta")):
            value = robot.get(key)
            if isinstance(value, bool) or not isinstance(value, (int, float)) \
                    or not math.isfinite(value):
                raise ValueError(f"{path}: row {k}: robot.{key} is not a finite number: {value!r}")
            rows[k, c] = value
    _logger.debug(f"read {len(rows)} reference rows from {path}")
    if frame == "screen":
        return rows
    if frame == "world":
        return screen_to_world(rows, height_px)
    raise ValueError(f"frame must be 'world' or 'screen'; got {frame!r}")
