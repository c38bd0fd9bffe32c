"""Constraint-preserving shortcut smoothing over the planner's callables, in numpy only.

Randomised shortcutting (as in Berenson et al., IJRR 2011, after CBiRRT2): pick two waypoints,
step from the first toward the second with the same constrained stepping as the planner
(:func:`ipd_drake.planning.cbirrt.constrained_extend`), and splice the new piece in when it
reaches the second waypoint and is shorter. Every new waypoint is a projection, so the path stays
on the manifold; the path's end points are never touched, so they stay bitwise identical.
"""

from __future__ import annotations

import dataclasses
import logging
import time

import numpy as np

from ipd_drake.planning.cbirrt import (
    CbirrtOptions,
    DistanceFn,
    EdgeValidFn,
    ProjectFn,
    SteerFn,
    ValidFn,
    constrained_extend,
)

_logger = logging.getLogger(__name__)


@dataclasses.dataclass
class SmoothingResult:
    """Outcome of :func:`shortcut_smooth`."""

    # (M', nq) smoothed path, with the input's first and last rows bitwise unchanged.
    path: np.ndarray
    # Shortcut attempts made.
    iterations: int
    # Path length by distance_fn before and after (metric units).
    length_before: float
    length_after: float
    # Wall-clock time spent (s).
    time_s: float
    # Shortcuts accepted.
    num_shortcuts: int = 0


def _edge_lengths(path: np.ndarray, distance_fn: DistanceFn) -> np.ndarray:
    """(M - 1,) distance_fn between consecutive rows of path (M, nq)."""
    return np.array([float(distance_fn(path[k], path[k + 1:k + 2])[0])
                     for k in range(path.shape[0] - 1)], dtype=float)


def path_length(path: np.ndarray, distance_fn: DistanceFn) -> float:
    """Sum of distance_fn over consecutive waypoints of path (M, nq); 0 for M < 2."""
    path = np.asarray(path, dtype=float)
    if path.ndim != 2:
        raise ValueError(f"path must have shape (M, nq), got {path.shape}")
    return float(np.sum(_edge_lengths(path, distance_fn)))


def shortcut_smooth(path: np.ndarray, *, distance_fn: DistanceFn, steer_fn: SteerFn,
                    project_fn: ProjectFn, is_valid_fn: ValidFn, is_edge_valid_fn: EdgeValidFn,
                    step_size: float, connection_tolerance: float, max_iterations: int,
                    max_time_s: float, rng: np.random.Generator,
                    min_step_fraction: float = CbirrtOptions.min_step_fraction,
                    max_extension_steps: int = 1000) -> SmoothingResult:
    """Shortens a path by random constrained shortcuts.

    Each iteration draws waypoint indices i < j with j - i >= 2, steps from path[i] toward
    path[j] as the planner does, and replaces path[i+1:j] with the new waypoints when the
    stepping reaches path[j] (within ``connection_tolerance``, last edge valid) and the new piece
    is shorter by ``distance_fn``. Stepping gives up as soon as the piece cannot be shorter.
    New edges are at most ``step_size`` long, except the last, at most ``connection_tolerance``.

    Args:
        path: (M, nq) path, e.g. PlanResult.path. Not modified.
        distance_fn, steer_fn, project_fn, is_valid_fn, is_edge_valid_fn: as for
            :func:`ipd_drake.planning.cbirrt.cbirrt`.
        step_size: largest step (metric units); use the planner's.
        connection_tolerance: reach radius (metric units); use the planner's.
        max_iterations: shortcut attempts.
        max_time_s: wall-clock budget (s); as for the planner, the only non-deterministic stop.
        rng: the source of every random draw (the waypoint indices).
        min_step_fraction: a step shorter than this fraction of step_size is no progress
            (the planner's default).
        max_extension_steps: cap on the steps of one shortcut.

    Returns:
        A SmoothingResult.

    Raises:
        ValueError: path is not a finite (M, nq) array.
    """
    t0 = time.perf_counter()
    path = np.array(path, dtype=float)
    if path.ndim != 2:
        raise ValueError(f"path must have shape (M, nq), got {path.shape}")
    if not np.all(np.isfinite(path)):
        raise ValueError("path must be finite")
    edges = _edge_lengths(path, distance_fn)
    length_before = float(np.sum(edges))
    min_step = min_step_fraction * step_size
    iterations = 0
    num_shortcuts = 0
    while iterations < max_iterations and path.shape[0] >= 3:
        if time.perf_counter() - t0 > max_time_s:
            break
        iterations += 1
        m = path.shape[0]
        i = int(rng.integers(0, m - 2))
        j = int(rng.integers(i + 2, m))
        old_length = float(np.sum(edges[i:j]))
        extension = constrained_extend(
            path[i], path[j], distance_fn=distance_fn, steer_fn=steer_fn, project_fn=project_fn,
            is_valid_fn=is_valid_fn, is_edge_valid_fn=is_edge_valid_fn, step_size=step_size,
            connection_tolerance=connection_tolerance, max_steps=max_extension_steps,
            min_step=min_step, max_length=old_length)
        if not extension.reached:
            continue
        new_points = extension.configurations
        if new_points.shape[0] > 0 and np.array_equal(new_points[-1], path[j]):
            new_points = new_points[:-1]  # the last step landed exactly on path[j]
            new_edges = extension.step_lengths
        else:
            new_edges = np.append(extension.step_lengths, extension.gap)
        if float(np.sum(new_edges)) >= old_length:
            continue
        path = np.concatenate([path[:i + 1], new_points, path[j:]])
        edges = np.concatenate([edges[:i], new_edges, edges[j:]])
        num_shortcuts += 1
    length_after = path_length(path, distance_fn)
    elapsed = time.perf_counter() - t0
    _logger.debug(f"shortcut_smooth: {num_shortcuts} shortcuts in {iterations} iterations, "
                  f"length {length_before:.4g} -> {length_after:.4g}, {elapsed * 1e3:.1f} ms")
    return SmoothingResult(path, iterations, length_before, length_after, elapsed, num_shortcuts)


@dataclasses.dataclass
class DensifyResult:
    """Outcome of :func:`densify_on_manifold`."""

    # (M', nq) the path with projected points inserted; input rows kept bitwise.
    path: np.ndarray
    # Points inserted.
    num_inserted: int
    # Inserted points left unprojected (projection failed or travelled too far; e.g. next to
    # an off-manifold root).
    num_unprojected: int
    # Edges kept as they were because a densified piece was not collision-free.
    num_edges_kept: int


def densify_on_manifold(path: np.ndarray, *, distance_fn: DistanceFn, steer_fn: SteerFn,
                        project_fn: ProjectFn, is_edge_valid_fn: EdgeValidFn,
                        max_step: float, is_valid_fn: ValidFn | None = None) -> DensifyResult:
    """Inserts projected points so that consecutive waypoints are at most ``max_step`` apart.

    A planner's waypoints lie on the manifold but the straight edges between them leave it (the
    chord of a curved manifold, or of the boundary of an inequality band). Interpolated points
    projected back onto the manifold shrink that deviation quadratically with the spacing, so
    the trajectory as executed (densely interpolated) adheres to the constraints.

    Each interpolated point (``steer_fn`` from the edge's start by k / n of its length) is
    projected; when projection fails or moves it farther than ``max_step`` (next to an
    off-manifold root) the interpolated point itself is kept. When a densified edge's pieces
    are not all valid (``is_edge_valid_fn``), the edge is re-stepped with the planner's
    constrained extension at ``max_step`` (needs ``is_valid_fn``); if that does not arrive
    either, the edge is left as it was.

    Args:
        path: (M, nq) waypoints.
        distance_fn, steer_fn, project_fn, is_edge_valid_fn: the planner's callables.
        max_step: largest spacing of the output (metric units).
    """
    path = np.asarray(path, dtype=float)
    if not max_step > 0:
        raise ValueError(f"max_step must be positive, got {max_step!r}")
    if path.ndim != 2 or path.shape[0] < 2:
        return DensifyResult(path.copy(), 0, 0, 0)
    out = [path[0]]
    inserted = unprojected = kept = 0
    for a, b in zip(path[:-1], path[1:], strict=True):
        d = float(distance_fn(a, b[None, :])[0])
        n = int(np.ceil(d / max_step))
        if n <= 1:
            out.append(b)
            continue
        piece, prev, ok, raw = [], a, True, 0
        for k in range(1, n):
            q = np.asarray(steer_fn(a, b, d * k / n), dtype=float)
            p = project_fn(q)
            if p is None or float(distance_fn(q, np.asarray(p)[None, :])[0]) > max_step:
                p, raw = q, raw + 1
            if not is_edge_valid_fn(prev, p):
                ok = False
                break
            piece.append(np.asarray(p, dtype=float))
            prev = piece[-1]
        if ok and is_edge_valid_fn(prev, b):
            out.extend(piece)
            inserted += len(piece)
            unprojected += raw
        elif is_valid_fn is not None:
            step = constrained_extend(a, b, distance_fn=distance_fn, steer_fn=steer_fn,
                                      project_fn=project_fn, is_valid_fn=is_valid_fn,
                                      is_edge_valid_fn=is_edge_valid_fn, step_size=max_step,
                                      connection_tolerance=0.5 * max_step,
                                      max_steps=4 * n + 10, distance_from_start=d)
            if step.reached:
                out.extend(step.configurations)
                inserted += len(step.configurations)
            else:
                kept += 1
        else:
            kept += 1
        out.append(b)
    return DensifyResult(np.vstack(out), inserted, unprojected, kept)
