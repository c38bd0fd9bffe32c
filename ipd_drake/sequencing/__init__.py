"""IPD-Relaxation (the paper's Algorithm 1) over any domain's SMPP problem.

* :mod:`~ipd_drake.sequencing.problem`: the :class:`SmppProblem` protocol a domain implements.
* :mod:`~ipd_drake.sequencing.ipd_relaxation`: intersection points, then one segment per set.
"""
