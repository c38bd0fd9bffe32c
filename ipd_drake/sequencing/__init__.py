"""IPD-Relaxation (the paper's Algorithm 1) over any domain's SMPP problem.

* :mod:`~ipd_drake.sequencing.problem`: the :class:`SmppProblem` protocol a domain implements.
* :mod:`~ipd_drake.sequencing.robot_problem`: the SMPP of robots of one Drake plant.
* :mod:`~ipd_drake.sequencing.ipd_relaxation`: intersection points, then one segment per set;
  optionally the remedy's retries and the paper's strict reading of off-manifold points.
* :mod:`~ipd_drake.sequencing.remedy`: the remedy's options.
"""
