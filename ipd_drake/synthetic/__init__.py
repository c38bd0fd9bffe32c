"""Synthetic, human-like demonstrators: ipd_drake's built-in data sources.

Each module imitates how people teleoperated one of the paper's domains (speed, pauses, drift off
the constraint manifolds, early or late constraint annotations), so that the default pipeline runs
without the authors' published recordings. Every generator takes an explicit
``numpy.random.Generator`` and is deterministic given its state.

* :mod:`ipd_drake.synthetic.planar`: Domain II, the planar holonomic agent.
"""
