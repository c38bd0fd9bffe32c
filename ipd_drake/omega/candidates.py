"""Keyframe-like candidates without demonstrations: perturbed projections onto the sets.

Where no demonstrations are at hand (the Omega solver benchmark, tests), candidates near the
intersections stand in for a transition keyframe's samples.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from ipd_drake.manifolds.projection import ProjectionOptions, project
from ipd_drake.omega.points import constraint_ids


def near_intersection_candidates(
        optimizer, ids_sequence: Sequence[Sequence[int]], count: int,
        rng: np.random.Generator, *, noise_rad: float = 0.1, max_attempts: int = 200,
) -> list[tuple[tuple[int, ...], np.ndarray, np.ndarray]]:
    """Synthetic keyframe-like candidates: perturbed projections of random configurations.

    For each set (cycling through ``ids_sequence``), a configuration uniform in the limits is
    projected onto the set (damped least squares inside the limits, the constraints'
    tolerance); a collision-free projection q_on is perturbed by N(0, noise_rad^2) per
    coordinate and clipped into the limits to give the candidate. Used where the real
    demonstrations are absent (benchmark) and in tests.

    Args:
        optimizer: supplies the constraints, limits and collision checker.
        ids_sequence: the sets, e.g. ``[(1,), (1, 3), (1, 2, 3), (1, 2)]``.
        count: number of candidates.
        rng: the random source.
        noise_rad: standard deviation of the perturbation per coordinate.
        max_attempts: projections tried per candidate before giving up on it.

    Returns:
        Up to ``count`` tuples (ids, candidate (nq,), the on-set configuration (nq,)).
    """
    out = []
    projection = ProjectionOptions(max_iterations=100, tolerance_scale=0.5)
    for k in range(count):
        ids = constraint_ids(ids_sequence[k % len(ids_sequence)])
        constraint = optimizer.constraint_for_set(ids)
        for _ in range(max_attempts):
            q0 = optimizer.uniform_candidate(rng)
            result = project(q0, constraint, options=projection, lower=optimizer.lower,
                             upper=optimizer.upper)
            if result.success and optimizer.is_valid(result.q):
                noise = rng.normal(0.0, noise_rad, size=optimizer.nq)
                candidate = np.clip(result.q + noise, optimizer.lower, optimizer.upper)
                out.append((ids, candidate, result.q.copy()))
                break
    return out
