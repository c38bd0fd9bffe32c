"""Sampling-based planning on one constraint manifold, in numpy only (no Drake, no constraints).

* :mod:`ipd_drake.planning.cbirrt`: CBiRRT2 (Berenson et al. 2009/2011) written against callables
  (sample, distance, steer, project, validity, edge validity); :func:`~ipd_drake.planning.cbirrt.
  constrained_extend` is its step-and-project routine.
* :mod:`ipd_drake.planning.smoothing`: constraint-preserving shortcut smoothing over the same
  callables, reusing ``constrained_extend``.

Import the submodules directly; ``ipd_drake.robots.primitives`` builds the callables from a Drake
scene and a constraint.
"""
