"""Evaluation: trial keys and rows, the batch engine, metrics, reports and configs.

* :mod:`~ipd_drake.evaluation.trials`: trial keys, typed trial rows, resume fingerprints.
* :mod:`~ipd_drake.evaluation.batch`: the resumable, parallel trial store and executors.
* :mod:`~ipd_drake.evaluation.metrics`: path length, A2S, A2F and summaries (pure functions).
* :mod:`~ipd_drake.evaluation.report`: the paper's tables and plots of an output folder.
* :mod:`~ipd_drake.evaluation.config`: evaluation configs loaded with ``yaml_load_typed``.
"""
