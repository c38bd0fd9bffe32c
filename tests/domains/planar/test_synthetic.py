"""Tests of the synthetic planar demonstrator (ipd_drake/synthetic/planar.py)."""

import dataclasses
import json

import numpy as np
import pytest

import ipd_drake.domains.planar.synthetic as mut
from ipd_drake.domains.planar.world import PlanarDomain
from ipd_drake.lfd.demonstrations import demonstration_from_dict, demonstration_to_dict
from ipd_drake.manifolds.constraints import is_satisfied

NUM_DEMOS = 6


@pytest.fixture(scope="module")
def domain():
    return PlanarDomain()


@pytest.fixture(scope="module")
def noisy(domain):
    return mut.generate_planar_demonstrations(NUM_DEMOS, rng=np.random.default_rng(7),
                                              domain=domain)


@pytest.fixture(scope="module")
def ideal(domain):
    options = mut.PlanarDemonstratorOptions(noise_level=0.0)
    return mut.generate_planar_demonstrations(3, rng=np.random.default_rng(7), domain=domain,
                                              options=options)


def _satisfied_shares(demo, domain):
    """{constraint set: share of its ticks satisfying it}, one entry per run."""
    shares = []
    for ids, i0, i1 in demo.constraint_runs():
        constraint = domain.constraint_for_set(ids)
        ok = [is_satisfied(constraint, q) for q in demo.configurations[i0:i1]]
        shares.append((ids, float(np.mean(ok))))
    return shares


def _assert_identical(a, b):
    np.testing.assert_array_equal(a.times, b.times)
    np.testing.assert_array_equal(a.configurations, b.configurations)
    assert a.active_constraints == b.active_constraints
    assert a.metadata == b.metadata


def test_same_seed_gives_identical_demos(noisy, domain):
    again = mut.generate_planar_demonstrations(NUM_DEMOS, rng=np.random.default_rng(7),
                                               domain=domain)
    for a, b in zip(noisy, again, strict=True):
        _assert_identical(a, b)


def _same(a, b):
    return a.configurations.shape == b.configurations.shape and np.array_equal(
        a.configurations, b.configurations)


def test_different_seeds_and_demos_differ(noisy, domain):
    other = mut.generate_planar_demonstrations(1, rng=np.random.default_rng(8), domain=domain)[0]
    assert not _same(other, noisy[0])
    assert not any(_same(a, b) for i, a in enumerate(noisy) for b in noisy[i + 1:])


def test_prefix_does_not_depend_on_count(noisy, domain):
    fewer = mut.generate_planar_demonstrations(2, rng=np.random.default_rng(7), domain=domain)
    for a, b in zip(fewer, noisy[:2], strict=True):
        _assert_identical(a, b)


def test_consumes_only_the_given_generator(domain):
    np.random.seed(0)
    before = np.random.get_state()[1].copy()
    mut.generate_planar_demonstrations(1, rng=np.random.default_rng(1), domain=domain)
    np.testing.assert_array_equal(np.random.get_state()[1], before)


@pytest.mark.parametrize("which", ["noisy", "ideal"])
def test_sequence_is_the_intended_one(which, request):
    for demo in request.getfixturevalue(which):
        assert demo.constraint_sequence() == list(mut.INTENDED_SEQUENCE)


@pytest.mark.parametrize("which", ["noisy", "ideal"])
def test_start_and_end(which, request, domain):
    for demo in request.getfixturevalue(which):
        q = demo.configurations
        assert np.linalg.norm(q[0, :2] - domain.start[:2]) <= 3.0
        assert q[0, 2] == pytest.approx(domain.start[2], abs=1e-12)
        assert np.linalg.norm(q[-1, :2] - domain.goal[:2]) <= 50.0
        assert domain.is_success(q[-1])


@pytest.mark.parametrize("which", ["noisy", "ideal"])
def test_well_formed(which, request):
    for demo in request.getfixturevalue(which):
        assert demo.domain == "planar"
        assert demo.participant == "synthetic"
        assert demo.configuration_names == ("x", "y", "theta")
        assert demo.configurations.shape == (demo.num_ticks, 3)
        assert np.isfinite(demo.configurations).all() and np.isfinite(demo.times).all()
        assert demo.times[0] == 0.0
        assert (np.diff(demo.times) > 0).all()
        np.testing.assert_allclose(np.diff(demo.times), 0.01, atol=1e-9)
        theta = demo.configurations[:, 2]
        assert (theta > -np.pi).all() and (theta <= np.pi).all()


def test_noisy_demos_satisfy_their_sets_mostly(noisy, domain):
    for demo in noisy:
        for ids, share in _satisfied_shares(demo, domain):
            assert share >= 0.7, (ids, share)


def test_noisy_demos_are_imperfect(noisy, domain):
    """Several px of drift off the red line, and not every tick on its manifold."""
    shares = [share for demo in noisy for _, share in _satisfied_shares(demo, domain)]
    assert min(shares) < 1.0
    max_offsets = []
    for demo in noisy:
        on_c1 = np.array([ids == (1,) for ids in demo.active_constraints])
        max_offsets.append(np.abs(demo.configurations[on_c1, 0] - 405.0).max())
    assert 2.0 < np.median(max_offsets) < 20.0


def test_ideal_demos_satisfy_their_sets_exactly(ideal, domain):
    for demo in ideal:
        for ids, share in _satisfied_shares(demo, domain):
            assert share == 1.0, (ids, share)
        toggles = demo.metadata["toggle_times_s"]
        assert toggles == demo.metadata["nominal_toggle_times_s"]


def test_ideal_demo_stays_on_the_lines(ideal, domain):
    demo = ideal[0]
    q = demo.configurations
    active = demo.active_constraints
    on_c1 = np.array([1 in ids for ids in active])
    on_c2 = np.array([2 in ids for ids in active])
    np.testing.assert_allclose(q[on_c1, 0], 405.0, atol=1e-9)
    np.testing.assert_allclose(q[on_c2, 1], domain.c2_y_values[0], atol=1e-9)
    heading = np.arctan2(domain.target_xy[1] - q[on_c2, 1], domain.target_xy[0] - q[on_c2, 0])
    np.testing.assert_allclose(q[on_c2, 2], heading, atol=1e-9)


def test_speed_and_duration_are_human_like(noisy, ideal):
    for demo in noisy:
        v = np.linalg.norm(np.diff(demo.configurations[:, :2], axis=0), axis=1) / np.diff(
            demo.times)
        moving = v > 20.0
        assert 90.0 < np.median(v[moving]) < 160.0
        assert v.max() < 300.0
        assert 0.3 < np.mean(v < 1.0) < 0.85  # humans stand still a lot
        assert 20.0 < demo.duration_s < 120.0
    for demo in ideal:
        assert 15.0 < demo.duration_s < 25.0


def test_metadata_records_the_options_and_round_trips(noisy):
    demo = noisy[0]
    assert demo.metadata["noise_level"] == 1.0
    assert demo.metadata["options"] == dataclasses.asdict(mut.PlanarDemonstratorOptions())
    assert demo.metadata["demo_index"] == 0
    back = demonstration_from_dict(json.loads(json.dumps(demonstration_to_dict(demo))))
    _assert_identical(back, demo)


def test_rate_and_participant_options(domain):
    options = mut.PlanarDemonstratorOptions(rate_hz=50.0)
    demo = mut.generate_planar_demonstrations(1, rng=np.random.default_rng(3), domain=domain,
                                              options=options, participant="p9")[0]
    np.testing.assert_allclose(np.diff(demo.times), 0.02, atol=1e-9)
    assert demo.participant == "p9"
    assert demo.constraint_sequence() == list(mut.INTENDED_SEQUENCE)


def test_bad_input_is_rejected(domain):
    rng = np.random.default_rng(0)
    assert mut.generate_planar_demonstrations(0, rng=rng) == []
    with pytest.raises(ValueError, match="num_demos"):
        mut.generate_planar_demonstrations(-1, rng=rng)
    with pytest.raises(ValueError, match="noise_level"):
        mut.generate_planar_demonstrations(
            1, rng=rng, options=mut.PlanarDemonstratorOptions(noise_level=-1.0))
    with pytest.raises(ValueError, match="rate_hz"):
        mut.generate_planar_demonstrations(
            1, rng=rng, options=mut.PlanarDemonstratorOptions(rate_hz=0.0))
    with pytest.raises(ValueError, match="probability"):
        mut.generate_planar_demonstrations(
            1, rng=rng, options=mut.PlanarDemonstratorOptions(pause_probability=1.5))


def test_misleading_demonstrations_take_the_bottom_corner(domain):
    """The first round(share * n) demonstrations toggle c2 at the bottom corner; the rest is
    the honest demonstration, bit for bit, up to the red line."""
    from ipd_drake.lfd.keyframes import fit_keyframe_model

    options = mut.PlanarDemonstratorOptions(misleading_share=0.67)
    demos = mut.generate_planar_demonstrations(3, rng=np.random.default_rng(4), domain=domain,
                                               options=options)
    honest = mut.generate_planar_demonstrations(3, rng=np.random.default_rng(4), domain=domain)
    assert [d.metadata["misleading"] for d in demos] == [True, True, False]
    top, bottom = domain.c2_y_values
    for demo, reference in zip(demos, honest, strict=True):
        assert demo.constraint_sequence() == list(mut.INTENDED_SEQUENCE)
        first_toggle = demo.active_constraints.index((1,))
        np.testing.assert_array_equal(demo.configurations[:first_toggle],
                                      reference.configurations[:first_toggle])
        corner = demo.configurations[demo.active_constraints.index((1, 2))]
        want = bottom if demo.metadata["misleading"] else top
        assert abs(corner[1] - want) < 10.0
        np.testing.assert_allclose(demo.configurations[-1][:2], domain.goal[:2], atol=15.0)
    np.testing.assert_array_equal(honest[2].configurations, demos[2].configurations)
    model = fit_keyframe_model(demos, feature_map=domain)
    ys = model.transitions[1].samples[:, 1]
    assert np.sum(np.abs(ys - bottom) < 10) == 2 * np.sum(np.abs(ys - top) < 10)


def test_share_zero_is_the_default_demonstrator(domain):
    a = mut.generate_planar_demonstrations(
        2, rng=np.random.default_rng(1), domain=domain,
        options=mut.PlanarDemonstratorOptions(misleading_share=0.0))
    b = mut.generate_planar_demonstrations(2, rng=np.random.default_rng(1), domain=domain)
    for x, y in zip(a, b, strict=True):
        _assert_identical(x, y)
