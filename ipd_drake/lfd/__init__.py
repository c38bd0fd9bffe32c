"""Learning from demonstration: the data model, file formats, DTW, the keyframe model, samplers.

* :mod:`~ipd_drake.lfd.demonstrations`: :class:`Demonstration` and ipd_drake's own JSON format.
* :mod:`~ipd_drake.lfd.importers`: the authors' published formats and folder discovery.
* :mod:`~ipd_drake.lfd.dtw`: dynamic time warping (exact and FastDTW).
* :mod:`~ipd_drake.lfd.keyframes`: the constrained keyframe model (CC-LfD) and its KDEs.
* :mod:`~ipd_drake.lfd.samplers`: uniform and demonstration-biased configuration samplers.
* :mod:`~ipd_drake.lfd.inspection`: per-demonstration summaries (timing, sequence, adherence).

This layer knows no planner, no robot and no domain.
"""
