"""Omega Optimization on the planar domain's explicit manifolds (and its CO and KF controls).

Program (per connected piece of the intersection, each solved as its own branch, the cheapest
kept: exact for the paper's binary choice between the top and bottom green line)::

    min_q  w_int * D_int(q) + w_kf * |S (q - q_kf)|^2 + mu * |S (q - q_0)|^2
    s.t.   |r_i(q)| <= epsilon_scale * tol_i   for the piece's residuals r (box in xy, heading)

with S the domain's normalising scale, D_int = sum_i (r_i / tol_i)^2, q_0 the initial guess (the
candidate) and mu a tiny proximal weight that breaks ties exactly as a local solver started at
q_0 would (CO: the branch nearest to the uninformed candidate). Solved with the omega layer's
solver choice (NLopt by default).
"""

from __future__ import annotations

import logging
import math
import time

import numpy as np
from pydrake.solvers import MathematicalProgram

from ipd_drake.domains.planar.world import PlanarDomain, PlanarIntersectionPiece
from ipd_drake.manifolds.constraints import normalized_violation, wrap_angle
from ipd_drake.omega.points import IntersectionMethod, IntersectionPoint, OmegaOptions
from ipd_drake.omega.solvers import solve, with_gradient

_logger = logging.getLogger(__name__)


def paper_omega_options() -> OmegaOptions:
    """The authors' planar settings: epsilon 25 px (5 x the 5 px tolerance), weights (1, 1, 1)."""
    return OmegaOptions(epsilon_scale=5.0)


def _piece_residual(domain: PlanarDomain, piece: PlanarIntersectionPiece, q: np.ndarray):
    """Residuals (px, px[, rad]) of q against one piece, and their Jacobian."""
    (xlo, xhi), (ylo, yhi) = piece.xy_box
    r = [q[0] - min(max(q[0], xlo), xhi), q[1] - min(max(q[1], ylo), yhi)]
    J = np.zeros((3 if piece.heading else 2, 3))
    J[0, 0] = 0.0 if xlo <= q[0] <= xhi else 1.0
    J[1, 1] = 0.0 if ylo <= q[1] <= yhi else 1.0
    if piece.heading:
        h = domain.heading
        r.append(float(wrap_angle(q[2] - h.heading(q[0], q[1]))))
        J[2] = h.jacobian(q)[0]
    return np.array(r), J


def _solve_piece(domain: PlanarDomain, piece: PlanarIntersectionPiece, candidate: np.ndarray,
                 keyframe: np.ndarray | None, options: OmegaOptions):
    tol_px = domain.config.position_tolerance_px
    tol_rad = domain.heading.tolerance[0]
    tol = np.array([tol_px, tol_px] + ([tol_rad] if piece.heading else []))
    eps = options.epsilon_scale
    S2 = np.diag(1.0 / domain.feature_scale**2)
    prog = MathematicalProgram()
    q = prog.NewContinuousVariables(3, "q")
    (xlo, xhi), (ylo, yhi) = piece.xy_box
    prog.AddBoundingBoxConstraint([xlo - eps * tol_px, ylo - eps * tol_px],
                                  [xhi + eps * tol_px, yhi + eps * tol_px], q[:2])
    # theta is unbounded in the program (wrapped afterwards) so the solver never meets +-pi.
    if piece.heading:
        def heading_fn(x):
            r, J = _piece_residual(domain, piece, x)
            return r[2:3], J[2:3]
        prog.AddConstraint(with_gradient(heading_fn), [-eps * tol_rad], [eps * tol_rad], q)
    if options.intersection_weight > 0 and eps > 0.05:
        w = options.intersection_weight

        def dint_fn(x):
            r, J = _piece_residual(domain, piece, x)
            rn = r / tol
            return np.array([w * rn @ rn]), (2 * w * (rn / tol) @ J)[None, :]
        prog.AddCost(with_gradient(dint_fn, scalar=True), q)
    # theta references are unwrapped next to the candidate so the quadratic sees short arcs.
    if keyframe is not None and options.keyframe_weight > 0:
        kf = keyframe.copy()
        kf[2] = candidate[2] + wrap_angle(keyframe[2] - candidate[2])
        prog.AddQuadraticErrorCost(2 * options.keyframe_weight * S2, kf, q)
    if options.proximal_weight > 0:
        prog.AddQuadraticErrorCost(2 * options.proximal_weight * S2, candidate, q)
    result = solve(prog, candidate, options.solver)
    x = result.GetSolution(q)
    cost = float(result.get_optimal_cost()) if result.is_success() else math.inf
    return result.is_success(), x, cost, str(result.get_solution_result())


def planar_intersection_point(domain: PlanarDomain, constraint_ids, candidate: np.ndarray, *,
                              method: IntersectionMethod | str,
                              options: OmegaOptions | None = None) -> IntersectionPoint:
    """Turns a candidate into an intersection point of ``constraint_ids`` on the planar domain.

    Args:
        domain: the planar domain.
        constraint_ids: the union of the two neighbouring constraint sets.
        candidate: (3,) the keyframe sample (KF, OO) or an uninformed sample (CO).
        method: KF, CO or OO.
        options: Omega Optimization options (CO ignores keyframe_weight).

    Returns:
        An IntersectionPoint (success=False with a reason when no branch was feasible).
    """
    method = IntersectionMethod.parse(method)
    options = options or OmegaOptions()
    ids = tuple(sorted(set(constraint_ids)))
    candidate = np.asarray(candidate, dtype=float)
    full = domain.constraint_for_set(ids)
    if method is IntersectionMethod.KF:
        q = domain.wrap(candidate)
        return IntersectionPoint(domain.in_bounds(q), q, method.value, ids, candidate,
                                 violation=normalized_violation(full, q),
                                 reason="" if domain.in_bounds(q) else "out of bounds")
    t0 = time.perf_counter()
    keyframe = candidate if method is IntersectionMethod.OO else None
    best = None
    for piece in domain.intersection_pieces(ids):
        ok, x, cost, status = _solve_piece(domain, piece, candidate, keyframe, options)
        if not ok:
            _logger.debug(f"piece {piece.label} of {ids}: solver {status}")
            continue
        x = domain.wrap(x)
        violation = normalized_violation(full, x)
        if violation > options.epsilon_scale * 1.001 + 1e-9 or not domain.in_bounds(x):
            _logger.debug(f"piece {piece.label} of {ids}: violation {violation:.3g}")
            continue
        if best is None or cost < best[1]:
            best = (x, cost, piece.label, violation)
    elapsed = time.perf_counter() - t0
    if best is None:
        return IntersectionPoint(False, candidate.copy(), method.value, ids, candidate,
                                 solve_time_s=elapsed,
                                 reason=f"no feasible point on the intersection {ids}")
    x, cost, label, violation = best
    return IntersectionPoint(True, x, method.value, ids, candidate, piece=label, cost=cost,
                             violation=violation, solve_time_s=elapsed)
