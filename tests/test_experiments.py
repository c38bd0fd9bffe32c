import numpy as np
import pandas as pd
import pytest

import ipd_drake.experiments as mut


def test_trial_seed_depends_only_on_key_and_base_seed():
    k = mut.TrialKey("planar", "1", "biased", "OO", "no", 3)
    assert k.seed(0) == mut.TrialKey("planar", "1", "biased", "OO", "no", 3).seed(0)
    seeds = {mut.TrialKey("planar", "1", "biased", "OO", "no", t).seed(0) for t in range(50)}
    assert len(seeds) == 50
    assert k.seed(0) != k.seed(1)
    assert 0 <= k.seed(0) < 2**63


def test_tiny_batch_is_reproducible_and_has_the_columns():
    config = mut.PlanarEvaluationConfig(trials=2, synthetic_participants=1)
    demos = mut.load_planar_participants(config)
    kwargs = dict(samplings=["biased"], ip_methods=["OO", "CO"], trials=2, base_seed=3)
    a = mut.run_planar_batch(demos, **kwargs)
    b = mut.run_planar_batch(demos, **kwargs)
    assert list(a.columns) == mut.TRIAL_COLUMNS
    assert len(a) == 4
    deterministic = [c for c in mut.TRIAL_COLUMNS if c != "planning_time_s"]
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


def test_reference_is_the_gold_demo_with_all_rows(shared_data):
    from ipd_drake.importers import discover_participants, load_demonstration_file
    files = discover_participants(shared_data / "domain2_planar")
    demos = {p: [load_demonstration_file(f, domain="planar", participant=p) for f in fs]
             for p, fs in files.items()}
    ref = mut.find_reference_demo(demos)
    assert ref.shape == (2983, 3)  # every stored row of 9c190ce8, duplicates included
