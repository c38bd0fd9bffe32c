"""ipd_drake: IPD-Relaxation for sequential manifold planning problems, on Drake.

Reference: "Human Demonstrations Enable Efficient Solutions to Sequential Manifold Planning
Problems" (IPD-Relaxation). Import submodules directly; this package imports nothing heavy.
"""

__version__ = "0.1.0"
