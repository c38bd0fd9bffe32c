"""Constraint-preserving path shortening over the planner's callables, in numpy only.

Shortcutting (as in Berenson et al., IJRR 2011, after CBiRRT2): pick two waypoints, step from
the first toward the second with the same constrained stepping as the planner
(:func:`ipd_drake.planning.cbirrt.constrained_extend`), and splice the new piece in when it
reaches the second waypoint and is shorter. The longest detours go first: the whole path, then
its halves, recursively; then pairs drawn by what they could save per step they would take
(random pairs, as in the classic method, mostly waste attempts on pieces that are already
straight). Elastic shortening (:func:`elastic_shorten`) then pulls the remaining waypoints taut,
each projected back onto the manifold. Every new waypoint is a projection, so the path stays on
the manifold; the end points are never touched, so they stay bitwise identical; every change is
accepted only if shorter, so the output is never longer than the input. Budgets are counts:
the same seed gives the same path at any machine load.
"""

from __future__ import annotations

import dataclasses
import logging
import math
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
    # Passes of elastic shortening made.
    shortening_passes: int = 0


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


def _pair_gains(path: np.ndarray, cumulative: np.ndarray, distance_fn: DistanceFn
                ) -> np.ndarray:
    """(M, M) upper bound of what a shortcut i -> j can save: arc length minus chord, for
    j >= i + 2 (0 elsewhere)."""
    m = path.shape[0]
    gains = np.zeros((m, m))
    chords = np.zeros((m, m))
    for i in range(m - 2):
        chord = np.asarray(distance_fn(path[i], path[i + 2:]), dtype=float)
        chords[i, i + 2:] = chord
        gains[i, i + 2:] = (cumulative[i + 2:] - cumulative[i]) - chord
    # NaN distances (an undefined metric) never look promising
    return np.where(np.isfinite(gains) & (gains > 0.0), gains, 0.0), np.nan_to_num(chords)


def shortcut_smooth(path: np.ndarray, *, distance_fn: DistanceFn, steer_fn: SteerFn,
                    project_fn: ProjectFn, is_valid_fn: ValidFn, is_edge_valid_fn: EdgeValidFn,
                    step_size: float, connection_tolerance: float, max_iterations: int,
                    rng: np.random.Generator, max_time_s: float = math.inf,
                    min_step_fraction: float = CbirrtOptions.min_step_fraction,
                    max_extension_steps: int = 1000, min_gain: float | None = None,
                    max_stalled: int = 20, shortening_passes: int = 0) -> SmoothingResult:
    """Shortens a path by constrained shortcuts, longest detours first, then optionally by
    projected elastic shortening.

    A shortcut attempt i -> j steps from path[i] toward path[j] as the planner does and
    replaces path[i+1:j] with the new waypoints when the stepping reaches path[j] (within
    ``connection_tolerance``, last edge valid) and the new piece is shorter by
    ``distance_fn``; stepping gives up as soon as the piece cannot be shorter. Attempts go
    longest detour first: the whole path; a span that cannot be cut short is split at its
    middle (by arc length) and both halves tried, depth first; then pairs not tried yet, drawn
    with probability proportional to what they could save at most (arc length minus distance)
    per step they would take. Attempts stop after ``max_iterations``, or earlier when no
    untried pair could save more than ``min_gain`` or ``max_stalled`` drawn pairs in a row
    saved nothing. New edges are at most ``step_size`` long,
    except the last of a shortcut, at most ``connection_tolerance``.

    Then ``shortening_passes`` passes of :func:`elastic_shorten` (stopping at the first pass
    that gains nothing) pull the remaining waypoints taut on the manifold.

    Every decision is made by counts, so a seed gives the same path on any machine and load;
    ``max_time_s`` is only a safety net (a budget that is hit makes the result depend on the
    machine).

    Args:
        path: (M, nq) path, e.g. PlanResult.path. Not modified.
        distance_fn, steer_fn, project_fn, is_valid_fn, is_edge_valid_fn: as for
            :func:`ipd_drake.planning.cbirrt.cbirrt`.
        step_size: largest step (metric units); use the planner's.
        connection_tolerance: reach radius (metric units); use the planner's.
        max_iterations: shortcut attempts at most.
        rng: the source of every random draw (the waypoint pairs).
        max_time_s: wall-clock safety net (s).
        min_step_fraction: a step shorter than this fraction of step_size is no progress
            (the planner's default).
        max_extension_steps: cap on the steps of one shortcut.
        min_gain: pairs that could save at most this much are not tried (metric units);
            None: 1e-2 x step_size.
        max_stalled: drawn pairs in a row without a shortcut that end the attempts.
        shortening_passes: passes of elastic shortening after the shortcuts (0: none).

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
    min_gain = 1e-2 * step_size if min_gain is None else float(min_gain)
    # Waypoint identities, so that a pair tried once is not tried again after a splice.
    ids = np.arange(path.shape[0])
    next_id = path.shape[0]
    tried: set[tuple[int, int]] = set()
    iterations = 0
    num_shortcuts = 0

    def attempt(i: int, j: int) -> bool:
        """One shortcut path[i] -> path[j]; splices it in and returns True when shorter."""
        nonlocal path, edges, ids, next_id, iterations, num_shortcuts
        iterations += 1
        tried.add((int(ids[i]), int(ids[j])))
        old_length = float(np.sum(edges[i:j]))
        extension = constrained_extend(
            path[i], path[j], distance_fn=distance_fn, steer_fn=steer_fn, project_fn=project_fn,
            is_valid_fn=is_valid_fn, is_edge_valid_fn=is_edge_valid_fn, step_size=step_size,
            connection_tolerance=connection_tolerance, max_steps=max_extension_steps,
            min_step=min_step, max_length=old_length)
        if not extension.reached:
            return False
        new_points = extension.configurations
        if new_points.shape[0] > 0 and np.array_equal(new_points[-1], path[j]):
            new_points = new_points[:-1]  # the last step landed exactly on path[j]
            new_edges = extension.step_lengths
        else:
            new_edges = np.append(extension.step_lengths, extension.gap)
        if float(np.sum(new_edges)) >= old_length:
            return False
        path = np.concatenate([path[:i + 1], new_points, path[j:]])
        edges = np.concatenate([edges[:i], new_edges, edges[j:]])
        new_ids = np.arange(next_id, next_id + new_points.shape[0])
        next_id += new_points.shape[0]
        ids = np.concatenate([ids[:i + 1], new_ids, ids[j:]])
        num_shortcuts += 1
        return True

    def out_of_budget() -> bool:
        return iterations >= max_iterations or time.perf_counter() - t0 > max_time_s

    # 1. Divide and conquer: the whole path first; a span that cannot be cut short is split
    # at its middle (by arc length) and each half tried, depth first.
    spans = [(int(ids[0]), int(ids[-1]))]
    while spans and not out_of_budget():
        a, b = spans.pop()
        i, j = int(np.flatnonzero(ids == a)[0]), int(np.flatnonzero(ids == b)[0])
        if j - i < 2:
            continue
        arc = np.cumsum(edges[i:j])
        if not arc[-1] - float(distance_fn(path[i], path[j:j + 1])[0]) > min_gain:
            continue
        if attempt(i, j) or j - i < 4:
            continue
        mid = i + 1 + int(np.searchsorted(arc[:-1], 0.5 * arc[-1]))
        mid = min(max(mid, i + 1), j - 1)
        spans += [(int(ids[mid]), b), (a, int(ids[mid]))]  # the first half is popped first
    # 2. Pairs by what they could save per step they would take, untried ones only.
    gains = None
    stalled = 0
    while path.shape[0] >= 3 and not out_of_budget():
        if gains is None:
            cumulative = np.concatenate([[0.0], np.cumsum(edges)])
            gains, chords = _pair_gains(path, cumulative, distance_fn)
            position = {int(v): k for k, v in enumerate(ids)}
            for a, b in tried:
                if a in position and b in position:
                    gains[position[a], position[b]] = 0.0
            cost = 1.0 + chords / step_size  # steps the extension would take
        weights = np.where(gains > min_gain, gains / cost, 0.0).ravel()
        cumulative_weights = np.cumsum(weights)
        total = float(cumulative_weights[-1])
        if not total > 0.0:
            break  # nothing left that could pay
        k = int(np.searchsorted(cumulative_weights, rng.random() * total, side="right"))
        i, j = divmod(min(k, weights.size - 1), path.shape[0])
        gains[i, j] = 0.0
        if attempt(i, j):
            gains = None
            stalled = 0
        else:
            stalled += 1
            if stalled >= max_stalled:
                break  # a run of attempts gained nothing: what is left is not worth the steps
    passes = 0
    if shortening_passes > 0 and path.shape[0] >= 3:
        elastic = elastic_shorten(path, distance_fn=distance_fn, steer_fn=steer_fn,
                                  project_fn=project_fn, is_valid_fn=is_valid_fn,
                                  is_edge_valid_fn=is_edge_valid_fn, step_size=step_size,
                                  max_passes=shortening_passes, min_gain=min_gain)
        path, passes = elastic.path, elastic.passes
    length_after = path_length(path, distance_fn)
    elapsed = time.perf_counter() - t0
    _logger.debug(f"shortcut_smooth: {num_shortcuts} shortcuts in {iterations} iterations, "
                  f"{passes} shortening passes, length {length_before:.4g} -> "
                  f"{length_after:.4g}, {elapsed * 1e3:.1f} ms")
    return SmoothingResult(path, iterations, length_before, length_after, elapsed, num_shortcuts,
                           passes)


@dataclasses.dataclass
class ElasticResult:
    """Outcome of :func:`elastic_shorten`."""

    # (M', nq) the shortened path, end rows bitwise unchanged.
    path: np.ndarray
    # Passes made (the last one gained nothing, unless max_passes stopped it).
    passes: int
    # Waypoints moved and removed.
    num_moved: int
    num_removed: int


def elastic_shorten(path: np.ndarray, *, distance_fn: DistanceFn, steer_fn: SteerFn,
                    project_fn: ProjectFn, is_valid_fn: ValidFn, is_edge_valid_fn: EdgeValidFn,
                    step_size: float, max_passes: int, min_gain: float = 0.0) -> ElasticResult:
    """Pulls a path taut on the manifold: each interior waypoint moves toward the midpoint of
    its neighbours, projected back onto the manifold.

    A pass visits the interior waypoints in order. A waypoint is removed when its neighbours
    are at most ``step_size`` apart and the edge between them is valid; otherwise it is
    replaced by the projection of the neighbours' midpoint (``steer_fn`` half-way), or failing
    that of the point a half or a quarter of the way from it to that midpoint, when the
    replacement is valid, its two edges are valid and they are shorter together. Every
    accepted change strictly shortens the path, so the result is never longer than the input.
    Waypoints whose two edges are longer than the chord by at most ``min_gain`` are left
    alone. Passes stop when one saves at most ``min_gain`` or 0.1 % of the length, or after
    ``max_passes``; no random draws, no clock. A waypoint that could not move is not tried
    again while it and its neighbours stay as they are (the callables are deterministic: the
    same three waypoints give the same answer).

    Args:
        path: (M, nq) waypoints, ends kept bitwise.
        distance_fn, steer_fn, project_fn, is_valid_fn, is_edge_valid_fn: the planner's
            callables.
        step_size: the planner's step (metric units): the longest edge a removal may create.
        max_passes: passes at most.
        min_gain: a pass saving at most this much is the last (metric units).
    """
    path = np.array(path, dtype=float)
    pts = list(path)
    passes = moved = removed = 0
    stuck: set[bytes] = set()  # (a, q, b) triples, by their bytes, where q could not move
    while passes < max_passes and len(pts) >= 3:
        passes += 1
        gain = 0.0
        k = 1
        while k < len(pts) - 1:
            a, q, b = pts[k - 1], pts[k], pts[k + 1]
            triple = a.tobytes() + q.tobytes() + b.tobytes()
            if triple in stuck:
                k += 1
                continue
            d = np.asarray(distance_fn(q, np.stack([a, b])), dtype=float)
            old = float(d[0] + d[1])
            chord = float(distance_fn(a, b[None, :])[0])
            if not old - chord > min_gain:
                k += 1
                continue  # straight enough (or the metric is undefined here)
            if chord <= step_size and is_edge_valid_fn(a, b):
                del pts[k]
                gain += old - chord
                removed += 1
                continue
            mid = np.asarray(steer_fn(a, b, 0.5 * chord), dtype=float)
            to_mid = float(distance_fn(q, mid[None, :])[0])
            for fraction in (1.0, 0.5, 0.25):
                target = mid if fraction == 1.0 else steer_fn(q, mid, fraction * to_mid)
                p = project_fn(np.asarray(target, dtype=float))
                if p is None:
                    continue
                p = np.array(p, dtype=float)
                d_new = np.asarray(distance_fn(p, np.stack([a, b])), dtype=float)
                new = float(d_new[0] + d_new[1])
                if not new < old:
                    continue
                if is_valid_fn(p) and is_edge_valid_fn(a, p) and is_edge_valid_fn(p, b):
                    pts[k] = p
                    gain += old - new
                    moved += 1
                    break
            else:
                stuck.add(triple)
            k += 1
        if not gain > max(min_gain, 1e-3 * path_length(np.vstack(pts), distance_fn)):
            break
    return ElasticResult(np.vstack(pts), passes, moved, removed)


#: Where densification tries points between an interpolated chord point (t = 0) and its
#: projection (t = 1) when the projection's piece is in collision, in order.
_CHORD_BLENDS = (0.5, 0.25, 0.0)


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
    # Inserted points taken on or toward the chord because their projection was in collision
    # (counted in num_unprojected too).
    num_chord_points: int = 0
    # Indices of the input edges kept as they were (edge i joins path[i] and path[i + 1]).
    kept_edges: tuple[int, ...] = ()


def densify_on_manifold(path: np.ndarray, *, distance_fn: DistanceFn, steer_fn: SteerFn,
                        project_fn: ProjectFn, is_edge_valid_fn: EdgeValidFn,
                        max_step: float, is_valid_fn: ValidFn | None = None,
                        within_fn: ValidFn | None = None,
                        check_every_edge: bool = False) -> DensifyResult:
    """Inserts projected points so that consecutive waypoints are at most ``max_step`` apart.

    A planner's waypoints lie on the manifold but the straight edges between them leave it (the
    chord of a curved manifold, or of the boundary of an inequality band). Interpolated points
    projected back onto the manifold shrink that deviation quadratically with the spacing, so
    the trajectory as executed (densely interpolated) adheres to the constraints.

    Each interpolated point (``steer_fn`` from the edge's start by k / n of its length) is
    projected; when projection fails or moves it farther than ``max_step`` (next to an
    off-manifold root) the interpolated point itself is kept. When the projection is there but
    its piece is not valid (``is_edge_valid_fn``: the projection moved into collision; next to
    an obstacle, a planning band narrowed inside the real one pulls points toward it), a point
    half or a quarter of the way from the interpolated point to its projection, or the
    interpolated point itself (on the straight edge, which the planner checked), is taken
    instead when ``within_fn`` says it satisfies the constraint the motion is checked against
    and its piece is valid. When a densified edge's pieces are still not all valid, the edge
    is re-stepped with the planner's constrained extension at ``max_step`` (needs
    ``is_valid_fn``); if that does not arrive either, the edge is left as it was.

    Args:
        path: (M, nq) waypoints.
        distance_fn, steer_fn, project_fn, is_edge_valid_fn: the planner's callables.
        max_step: largest spacing of the output (metric units).
        is_valid_fn: the planner's configuration check, for the re-stepping.
        within_fn: within_fn(q) -> bool, q satisfies the segment's own constraint (what the
            executed motion is checked against; the planner may project onto a narrowed one);
            None never takes a chord point in place of a projection in collision.
        check_every_edge: also check the edges no point is inserted into (at most
            ``max_step`` long) with ``is_edge_valid_fn``, and re-step them as above when they
            fail: for a path whose edges were checked more coarsely than ``is_edge_valid_fn``
            checks (a planner's search at a coarser resolution); False takes them as they
            are.
    """
    path = np.asarray(path, dtype=float)
    if not max_step > 0:
        raise ValueError(f"max_step must be positive, got {max_step!r}")
    if path.ndim != 2 or path.shape[0] < 2:
        return DensifyResult(path.copy(), 0, 0, 0, 0)
    out = [path[0]]
    inserted = unprojected = chord = 0
    kept_edges = []
    for index, (a, b) in enumerate(zip(path[:-1], path[1:], strict=True)):
        d = float(distance_fn(a, b[None, :])[0])
        n = int(np.ceil(d / max_step))
        # A short edge found in collision goes straight to the re-stepping below.
        short_invalid = n <= 1 and check_every_edge and not is_edge_valid_fn(a, b)
        if n <= 1 and not short_invalid:
            out.append(b)
            continue
        piece, prev, ok, raw, on_chord = [], a, True, 0, 0
        for k in range(1, n):
            q = np.asarray(steer_fn(a, b, d * k / n), dtype=float)
            p = project_fn(q)
            if p is None or float(distance_fn(q, np.asarray(p)[None, :])[0]) > max_step:
                p, raw = q, raw + 1
                valid = is_edge_valid_fn(prev, p)
            else:
                p = np.asarray(p, dtype=float)
                valid = is_edge_valid_fn(prev, p)
                if not valid and within_fn is not None:
                    # Part of the way from the chord (collision-free) toward the projection.
                    for t in _CHORD_BLENDS:
                        blend = q + t * (p - q)
                        if within_fn(blend) and is_edge_valid_fn(prev, blend):
                            p, valid = blend, True
                            raw, on_chord = raw + 1, on_chord + 1
                            break
            if not valid:
                ok = False
                break
            piece.append(np.asarray(p, dtype=float))
            prev = piece[-1]
        if ok and not short_invalid and is_edge_valid_fn(prev, b):
            out.extend(piece)
            inserted += len(piece)
            unprojected += raw
            chord += on_chord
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
                kept_edges.append(index)
        else:
            kept_edges.append(index)
        out.append(b)
    return DensifyResult(np.vstack(out), inserted, unprojected, len(kept_edges), chord,
                         tuple(kept_edges))
