"""The planar domain as an SMPP problem: planner primitives and intersection points."""

import dataclasses
from collections.abc import Sequence

import numpy as np

from ipd_drake.domains.planar.omega import planar_intersection_point
from ipd_drake.domains.planar.world import PlanarDomain, PlanarDomainConfig
from ipd_drake.manifolds.constraints import ManifoldConstraint
from ipd_drake.manifolds.projection import ProjectionOptions, project
from ipd_drake.omega.points import IntersectionMethod, IntersectionPoint, OmegaOptions
from ipd_drake.sequencing.problem import SetProblem


@dataclasses.dataclass
class PlanarProblemOptions:
    """Projection settings used by the planner on the planar domain."""

    # Projection converges when every residual is within this share of its tolerance.
    projection_tolerance_scale: float = 0.01
    # Gauss-Newton iterations per projection.
    projection_max_iterations: int = 20
    # A projection may move the sample at most this far (px); CBiRRT2 rejects long jumps.
    projection_max_travel_px: float = 200.0


class PlanarProblem(SetProblem):
    """The planar agent's SMPP (no obstacles): a :class:`~ipd_drake.sequencing.problem.
    SetProblem` over (x px, y px, theta rad)."""

    def __init__(self, domain: PlanarDomain | None = None,
                 options: PlanarProblemOptions | None = None):
        self.domain = domain or PlanarDomain(PlanarDomainConfig())
        self.options = options or PlanarProblemOptions()
        self.nq = self.domain.nq
        self.start = self.domain.start
        self.goal = self.domain.goal
        self.lower = self.domain.lower
        self.upper = self.domain.upper
        self._projection = ProjectionOptions(
            tolerance_scale=self.options.projection_tolerance_scale,
            max_iterations=self.options.projection_max_iterations,
            max_travel=self.options.projection_max_travel_px)

    def constraint_for_set(self, ids: Sequence[int]) -> ManifoldConstraint:
        return self.domain.constraint_for_set(ids)

    def sample_uniform(self, rng: np.random.Generator) -> np.ndarray:
        return self.domain.sample_uniform(rng)

    def distance(self, q: np.ndarray, Q: np.ndarray) -> np.ndarray:
        return self.domain.distance(q, Q)

    def steer(self, q_from: np.ndarray, q_to: np.ndarray, step: float) -> np.ndarray:
        return self.domain.steer(q_from, q_to, step)

    def project(self, q: np.ndarray, constraint: ManifoldConstraint) -> np.ndarray | None:
        if constraint.codim == 0:
            return q
        result = project(q, constraint, options=self._projection, wrap=self.domain.wrap)
        return result.q if result.success else None

    def is_valid(self, q: np.ndarray) -> bool:
        return self.domain.in_bounds(q)

    def are_valid(self, Q: np.ndarray) -> np.ndarray:
        """(M,) :meth:`is_valid` of every row of Q (M, 3), in one batch (the re-validation's)."""
        Q = np.asarray(Q, dtype=float)
        lower, upper = self.domain.lower, self.domain.upper
        return ((lower[0] <= Q[:, 0]) & (Q[:, 0] <= upper[0])
                & (lower[1] <= Q[:, 1]) & (Q[:, 1] <= upper[1]))

    def is_edge_valid(self, q1: np.ndarray, q2: np.ndarray) -> bool:
        return True  # no obstacles in Domain II; both ends are checked by is_valid

    def intersection_point(self, ids: Sequence[int], candidate: np.ndarray, *,
                           method: IntersectionMethod | str,
                           options: OmegaOptions) -> IntersectionPoint:
        return planar_intersection_point(self.domain, ids, candidate, method=method,
                                         options=options)
