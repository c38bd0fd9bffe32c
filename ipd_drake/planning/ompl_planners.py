"""OMPL 2.0.1's constrained planners as segment planners (optional; ``pip install .[bench]``).

:class:`OmplPlanner` is a :class:`~ipd_drake.planning.segment.SegmentPlanner` that plans one
constrained segment with OMPL's RRTConnect in one of its constrained state spaces (Kingston,
Moll and Kavraki, "Exploring implicit spaces for constrained sampling-based planning", IJRR
2019):

* ``"projected"`` (``ProjectedStateSpace``): steps in the ambient space and projects onto the
  manifold (CBiRRT2's idea, with OMPL's Newton projection);
* ``"atlas"`` (``AtlasStateSpace``): an atlas of charts on the tangent spaces, built lazily;
* ``"tangent-bundle"`` (``TangentBundleStateSpace``): the atlas's lazy variant.

The segment's constraint reaches OMPL as an ``ob.Constraint`` whose value is our residual divided
row by row by its tolerance, with OMPL's tolerance 1: ``||F / tol||_2 <= 1`` implies every
``|F_i| <= tol_i``, so mixed units (m, rad) are handled and OMPL's states satisfy our
constraint. Inequality bands (our residuals are zero inside a band, with zero Jacobian rows)
are fine for the projected space; the atlas spaces build tangent spaces from the Jacobian, so
inside a band they explore a thinner slice of it (still valid, just less of it).

OMPL does not enforce the position bounds of its ambient space when it projects, so the
adapter's state validity check does: a state outside the segment's bounds is invalid, then the
segment's own validity callable decides (collision). OMPL checks motions along its geodesic
interpolation at ``delta``; the returned path is that interpolation, so consecutive waypoints
are at most about ``delta`` apart, each valid and on the manifold.

Randomness: OMPL draws from its own process-wide generator, which the adapter seeds from the
``rng`` it is given before every plan (a fresh state space and planner each time), so the same
seed gives the same plan.

This module imports ``ompl`` only when a plan is made; it knows no Drake.
"""

from __future__ import annotations

import dataclasses
import gc
import logging
import math
import time

import numpy as np

from ipd_drake.planning.cbirrt import PlanResult

_logger = logging.getLogger(__name__)

#: The state spaces, by the segment-planner names that select them.
SPACES = {"ompl-projected": "projected", "ompl-atlas": "atlas",
          "ompl-tangent-bundle": "tangent-bundle"}


def ompl_available() -> bool:
    """True when the ``ompl`` Python package can be imported."""
    import importlib.util

    return importlib.util.find_spec("ompl") is not None


@dataclasses.dataclass
class OmplPlanner:
    """OMPL's RRTConnect in a constrained state space (see the module docstring)."""

    # "projected", "atlas" or "tangent-bundle".
    space: str
    # RRTConnect's range (metric units); the atlas spaces use OMPL's rho_s when None.
    step_size: float
    # Reach radius reported to smoothing (metric units; OMPL connects exactly).
    connection_tolerance: float
    # Wall-clock limit of one plan (s).
    max_time_s: float
    # OMPL's geodesic step: interpolation and motion-check resolution (metric units).
    delta: float
    # Newton iterations of OMPL's projection.
    projection_iterations: int = 50

    def __post_init__(self):
        if self.space not in SPACES.values():
            raise ValueError(f"unknown OMPL state space {self.space!r}; choose one of "
                             f"{', '.join(SPACES.values())}")
        for name in ("step_size", "delta", "max_time_s"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0):
                raise ValueError(f"{name} must be a positive number, got {value!r}")

    @property
    def name(self) -> str:
        return f"ompl-{self.space}"

    def plan(self, start, goal, callables, *, rng: np.random.Generator) -> PlanResult:
        """Plans start -> goal on ``callables.constraint`` within ``callables.lower/upper``.

        Raises:
            ValueError: the callables carry no constraint or bounds (OMPL needs both).
            ImportError: ``ompl`` is not installed.
        """
        from ompl import base as ob
        from ompl import geometric as og
        from ompl import util as ou

        constraint = callables.constraint
        if constraint is None or callables.lower is None or callables.upper is None:
            raise ValueError("OMPL's planners need the segment's constraint and bounds")
        start = np.asarray(start, dtype=float)
        goal = np.asarray(goal, dtype=float)
        nq = start.shape[0]
        lower = np.asarray(callables.lower, dtype=float)
        upper = np.asarray(callables.upper, dtype=float)
        t0 = time.perf_counter()
        if not (callables.is_valid_fn(start) and _inside(start, lower, upper)):
            return PlanResult(False, np.empty((0, nq)), "start invalid", 0,
                              time.perf_counter() - t0, (0, 0))
        if not (callables.is_valid_fn(goal) and _inside(goal, lower, upper)):
            return PlanResult(False, np.empty((0, nq)), "goal invalid", 0,
                              time.perf_counter() - t0, (0, 0))
        codim = int(constraint.codim)
        scale = 1.0 / np.asarray(constraint.tolerance, dtype=float) if codim else np.ones(0)

        class Scaled(ob.Constraint):
            def __init__(self):
                super().__init__(nq, max(codim, 1), 1.0)

            def function(self, x, out):
                out[:] = scale * constraint.value(np.asarray(x)) if codim else 0.0

            def jacobian(self, x, out):
                if codim:
                    out[:, :] = scale[:, None] * constraint.jacobian(np.asarray(x))
                else:
                    out[:, :] = 0.0

        def state_valid(state) -> bool:
            q = np.array([state[i] for i in range(nq)])
            return _inside(q, lower, upper) and bool(callables.is_valid_fn(q))

        ou.setLogLevel(ou.LOG_NONE)  # re-seeding logs "random number generation started"
        ou.RNG.setSeed(int(rng.integers(1, 2**31 - 1)))
        ou.setLogLevel(ou.LOG_WARN)
        ompl_constraint = Scaled()
        ompl_constraint.setMaxIterations(int(self.projection_iterations))
        ambient = ob.RealVectorStateSpace(nq)
        bounds = ob.RealVectorBounds(nq)
        for i in range(nq):
            bounds.setLow(i, float(lower[i]))
            bounds.setHigh(i, float(max(upper[i], lower[i] + 1e-12)))
        ambient.setBounds(bounds)
        if self.space == "projected":
            space = ob.ProjectedStateSpace(ambient, ompl_constraint)
            info = ob.ConstrainedSpaceInformation(space)
        elif self.space == "atlas":
            space = ob.AtlasStateSpace(ambient, ompl_constraint)
            info = ob.ConstrainedSpaceInformation(space)
        else:
            space = ob.TangentBundleStateSpace(ambient, ompl_constraint)
            info = ob.TangentBundleSpaceInformation(space)
        space.setDelta(float(self.delta))
        space.setup()
        setup = og.SimpleSetup(info)
        setup.setStateValidityChecker(state_valid)
        s, g = space.allocState(), space.allocState()
        s.copy(start.tolist())
        g.copy(goal.tolist())
        if self.space != "projected":
            space.anchorChart(s)
            space.anchorChart(g)
        setup.setStartAndGoalStates(s, g)
        planner = og.RRTConnect(info)
        planner.setRange(float(self.step_size) if self.space == "projected"
                         else float(space.getRho_s()))
        setup.setPlanner(planner)
        setup.setup()
        status = setup.solve(float(self.max_time_s))
        elapsed = time.perf_counter() - t0
        if setup.haveExactSolutionPath():
            solution = setup.getSolutionPath()
            solution.interpolate()
            path = np.array([[solution.getState(k)[i] for i in range(nq)]
                             for k in range(solution.getStateCount())])
            path[0], path[-1] = start, goal
            result = PlanResult(True, path, "", 0, elapsed, (0, 0))
        else:
            reason = "timeout" if elapsed >= self.max_time_s else f"OMPL: {status}"
            result = PlanResult(False, np.empty((0, nq)), reason, 0, elapsed, (0, 0))
        # Break the Python <-> C++ reference cycles before the next plan.
        del setup, planner, info, space, ambient, ompl_constraint, s, g
        gc.collect()
        _logger.debug(f"{self.name}: {'ok' if result.success else result.reason} in "
                      f"{elapsed:.3f} s")
        return result


def _inside(q: np.ndarray, lower: np.ndarray, upper: np.ndarray) -> bool:
    return bool(np.all(q >= lower) and np.all(q <= upper))
