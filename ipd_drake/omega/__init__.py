"""Intersection points between consecutive constraint sets: Omega Optimization and its controls.

* :mod:`~ipd_drake.omega.points`: the methods (KF, CO, OO), their options and results.
* :mod:`~ipd_drake.omega.solvers`: solver choice (NLopt by default; SNOPT, IPOPT selectable) and
  gradient helpers for Drake's MathematicalProgram.
* :mod:`~ipd_drake.omega.arm`: the Omega program of robots on implicit manifolds, built from
  the rows of pose residuals (any robots of one plant, any frames).
"""
