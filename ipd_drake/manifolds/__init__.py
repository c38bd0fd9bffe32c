"""Constraint manifolds: the constraint protocol and projection, TSRs, pose residuals.

* :mod:`~ipd_drake.manifolds.constraints`: :class:`ManifoldConstraint` (value, Jacobian,
  tolerance), stacking, restriction to moving coordinates, damped-least-squares projection.
* :mod:`~ipd_drake.manifolds.tsr`: Task Space Regions as SE(3) math (no plant).
* :mod:`~ipd_drake.manifolds.pose`: residuals of frame poses (TSRs, tilt cones, discs, boxes,
  relative positions between two frames) and the constraints they make over q.
"""
