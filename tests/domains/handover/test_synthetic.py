"""The synthetic hand-over teleoperator: determinism, the sequence, validity, noise, the format."""

import dataclasses

import numpy as np
import pytest

import ipd_drake.domains.handover.synthetic as mut
from ipd_drake.domains.handover.entry import demonstration_rules
from ipd_drake.domains.handover.experiment import demonstration_holders
from ipd_drake.domains.handover.scene import COORDINATE_GROUPS, ROUTE
from ipd_drake.lfd.demonstrations import load_demonstration, save_demonstration
from ipd_drake.lfd.validation import check_demonstrations


def test_three_demonstrations_with_the_intended_sequence_and_groups(demos):
    assert len(demos) == 3
    check_demonstrations(demos, demonstration_rules())
    for d in demos:
        assert d.constraint_sequence() == list(mut.INTENDED_SEQUENCE)
        assert d.nq == 16 and d.coordinate_groups == COORDINATE_GROUPS
        assert np.array_equal(d.configurations[0], ROUTE["start"])
        assert d.domain == "handover" and 800 < d.num_ticks < 2000
        np.testing.assert_allclose(np.diff(d.times), 0.05)
        assert np.abs(np.diff(d.configurations, axis=0)).max() <= 0.15


def test_same_seed_same_demonstrations_bitwise(demo_setup, demos):
    again = mut.generate_handover_demonstrations(3, rng=np.random.default_rng(7),
                                                 setup=demo_setup)
    first = mut.generate_handover_demonstrations(1, rng=np.random.default_rng(7),
                                                 setup=demo_setup)
    for a, b in zip(demos, again):
        assert np.array_equal(a.configurations, b.configurations)
        assert a.active_constraints == b.active_constraints
    assert np.array_equal(first[0].configurations, demos[0].configurations)


def test_the_demonstrator_uses_the_start_side_and_is_collision_free(problem, demos):
    for d in demos:
        holders = demonstration_holders(d)
        runs = d.constraint_runs()
        first_transfer = next(first for ids, first, _ in runs if 2 in ids)
        assert d.configurations[first_transfer, 7] < -0.60  # base x on the start side
        for k in range(0, d.num_ticks, 10):
            assert problem.is_valid(d.configurations[k], (holders[k],))


def test_noise_free_demonstrations_keep_every_annotated_constraint(problem, demo_setup):
    options = mut.HandoverDemonstratorOptions(noise_level=0.0)
    demo = mut.generate_handover_demonstrations(1, rng=np.random.default_rng(2),
                                                options=options, setup=demo_setup)[0]
    runs = demo.constraint_runs()
    sequence = [r[0] for r in runs]
    for k, (_, first, end) in enumerate(runs):
        c = problem.constraint_for_segment(sequence, k)
        for q in demo.configurations[first:end]:
            assert c.codim == 0 or np.all(np.abs(c.value(q)) <= c.tolerance)
    # No jitter: the toggles fall on their nominal times.
    assert demo.metadata["toggle_times_s"] == demo.metadata["nominal_toggle_times_s"]


def test_noise_moves_the_toggles_and_the_route_varies_independently(demo_setup):
    quiet = mut.generate_handover_demonstrations(
        1, rng=np.random.default_rng(4), setup=demo_setup,
        options=mut.HandoverDemonstratorOptions(noise_level=0.0))[0]
    noisy = mut.generate_handover_demonstrations(
        1, rng=np.random.default_rng(4), setup=demo_setup,
        options=mut.HandoverDemonstratorOptions(noise_level=2.0))[0]
    assert noisy.metadata["toggle_times_s"] != noisy.metadata["nominal_toggle_times_s"]
    # The same seed is the same person: same route at every noise level.
    assert quiet.metadata["route"] == noisy.metadata["route"]
    assert not np.array_equal(quiet.configurations[:100], noisy.configurations[:100]) or \
        quiet.num_ticks != noisy.num_ticks


def test_round_trip_through_our_file_format(tmp_path, demos):
    path = save_demonstration(demos[0], tmp_path / "handover.json.gz")
    loaded = load_demonstration(path)
    assert loaded.coordinate_groups == demos[0].coordinate_groups
    assert np.array_equal(loaded.configurations, demos[0].configurations)
    np.testing.assert_array_equal(loaded.group("mobile_base"), demos[0].configurations[:, 7:9])


@pytest.mark.parametrize("change", [dict(noise_level=-1.0), dict(rate_hz=0.0),
                                    dict(upright_target_rad=0.2), dict(max_attempts=0),
                                    dict(check_collisions=1)])
def test_bad_options_are_refused(change):
    with pytest.raises(ValueError):
        dataclasses.replace(mut.HandoverDemonstratorOptions(), **change).validate()
    with pytest.raises(ValueError, match="num_demos"):
        mut.generate_handover_demonstrations(-1, rng=np.random.default_rng(0))
