"""Tests of ipd_drake.domains.planar.experiment (Table II trials) and trial keys."""

import numpy as np
import pandas as pd
import pytest

import ipd_drake.domains.planar.experiment as mut
from ipd_drake.evaluation import batch
from ipd_drake.evaluation.trials import TrialKey


def test_trial_seed_depends_only_on_key_and_base_seed():
    k = TrialKey("planar", "1", "biased", "OO", "no", 3)
    assert k.seed(0) == TrialKey("planar", "1", "biased", "OO", "no", 3).seed(0)
    seeds = {TrialKey("planar", "1", "biased", "OO", "no", t).seed(0) for t in range(50)}
    assert len(seeds) == 50
    assert k.seed(0) != k.seed(1)
    assert 0 <= k.seed(0) < 2**63


def _batch(config):
    task, keys = mut.build_task(config, mut.load_planar_participants(config))
    return batch.evaluate(task, keys, out_dir=None, workers=0).trials


def test_tiny_batch_is_reproducible_and_has_the_columns():
    config = mut.PlanarEvaluationConfig(trials=2, synthetic_participants=1,
                                        samplings=["biased"], ip_methods=["OO", "CO"], seed=3)
    a, b = _batch(config), _batch(config)
    columns = list(mut.PlanarTrialRow.columns())
    assert list(a.columns) == columns
    assert len(a) == 4
    deterministic = [c for c in columns if c != "planning_time_s"]
    pd.testing.assert_frame_equal(a[deterministic], b[deterministic])
    oo = a[a.ip_method == "OO"]
    assert oo.success.all()
    assert (oo.a2f == 1.0).all()
    assert np.isfinite(oo.a2s).all() and (oo.path_length > 1000).all()


def test_unknown_participant_is_a_clear_error():
    config = mut.PlanarEvaluationConfig(participants=["nobody"], synthetic_participants=1)
    with pytest.raises(ValueError, match="nobody"):
        mut.load_planar_participants(config)
    with pytest.raises(ValueError, match="trials"):
        mut.PlanarEvaluationConfig(trials=0).validate()


def test_synthetic_seed_and_noise_vary_the_demonstrators():
    base = mut.PlanarEvaluationConfig(synthetic_participants=1)
    demos = mut.load_planar_participants(base)["synthetic_1"]
    same = mut.load_planar_participants(mut.PlanarEvaluationConfig(
        synthetic_participants=1, synthetic_seed=0, seed=9))["synthetic_1"]
    other = mut.load_planar_participants(mut.PlanarEvaluationConfig(
        synthetic_participants=1, synthetic_seed=1))["synthetic_1"]
    assert np.array_equal(demos[0].configurations, same[0].configurations)
    assert not np.array_equal(demos[0].configurations[-1], other[0].configurations[-1])
    clean = mut.load_planar_participants(mut.PlanarEvaluationConfig(
        synthetic_participants=1, synthetic_noise_level=0.0))["synthetic_1"]
    assert clean[0].metadata["noise_level"] == 0.0


def test_reference_is_the_gold_demo_with_all_rows(shared_data):
    config = mut.PlanarEvaluationConfig(demos=str(shared_data / "domain2_planar"))
    ref = mut.find_reference_demo(mut.load_planar_participants(config))
    assert ref.shape == (2983, 3)  # every stored row of 9c190ce8, duplicates included
