"""Tests for ipd_drake.lfd.samplers: uniform and biased samplers, explicit generators, joint
limits."""

from __future__ import annotations

import numpy as np
import pytest

import ipd_drake.lfd.samplers as mut
from ipd_drake.lfd.keyframes import ConfigurationKde

LOWER = np.array([-1.0, -2.0, 0.0])
UPPER = np.array([1.0, 2.0, 0.5])


def make_kde(centres, bandwidth=0.05) -> ConfigurationKde:
    return ConfigurationKde(np.asarray(centres, dtype=float), mut.IdentityFeatureMap(), bandwidth)


def test_uniform_shapes_limits_and_determinism():
    dut = mut.UniformJointSampler(LOWER, UPPER)
    assert dut.nq == 3
    Q = dut.sample(np.random.default_rng(7), 2000)
    assert Q.shape == (2000, 3)
    assert np.all(Q >= LOWER) and np.all(Q <= UPPER)
    assert dut.contains(Q).all()
    # Covers the box: per-coordinate means near the centre.
    assert np.all(np.abs(Q.mean(axis=0) - 0.5 * (LOWER + UPPER)) < 0.05 * (UPPER - LOWER))
    np.testing.assert_array_equal(Q, dut.sample(np.random.default_rng(7), 2000))
    assert dut.sample(np.random.default_rng(7)).shape == (3,)
    assert dut.sample(np.random.default_rng(7), 0).shape == (0, 3)


def test_uniform_rejects_bad_input():
    with pytest.raises(ValueError, match="lower > upper"):
        mut.UniformJointSampler([0.0, 1.0], [1.0, 0.0])
    with pytest.raises(ValueError, match="finite"):
        mut.UniformJointSampler([0.0, -np.inf], [1.0, 1.0])
    with pytest.raises(ValueError, match="one size"):
        mut.UniformJointSampler([0.0], [1.0, 1.0])
    dut = mut.UniformJointSampler(LOWER, UPPER)
    with pytest.raises(TypeError, match="Generator"):
        dut.sample(np.random.RandomState(0), 3)
    with pytest.raises(ValueError, match="n must be"):
        dut.sample(np.random.default_rng(0), -1)


def test_biased_is_deterministic_given_the_generator_state():
    kde = make_kde([[0.2, 0.3, 0.25], [-0.5, 1.0, 0.1]])
    dut = mut.BiasedSampler(kde, mut.UniformJointSampler(LOWER, UPPER), 0.5)
    Q1, s1 = dut.sample_with_sources(np.random.default_rng(3), 500)
    Q2, s2 = dut.sample_with_sources(np.random.default_rng(3), 500)
    np.testing.assert_array_equal(Q1, Q2)
    np.testing.assert_array_equal(s1, s2)
    Q3, _ = dut.sample_with_sources(np.random.default_rng(4), 500)
    assert not np.array_equal(Q1, Q3)
    # sample() is sample_with_sources() without the sources.
    np.testing.assert_array_equal(dut.sample(np.random.default_rng(3), 500), Q1)


@pytest.mark.parametrize("fraction", [0.0, 0.2, 0.5, 1.0])
def test_bias_fraction_is_respected(fraction):
    # KDE mass sits in a tiny region of the box: draws from it are recognisable.
    centre = np.array([0.5, 1.5, 0.4])
    kde = make_kde([centre], bandwidth=0.01)
    dut = mut.BiasedSampler(kde, mut.UniformJointSampler(LOWER, UPPER), fraction)
    n = 4000
    Q, from_kde = dut.sample_with_sources(np.random.default_rng(11), n)
    # The coin: binomial, within 4.5 standard deviations.
    sd = np.sqrt(n * fraction * (1 - fraction))
    assert abs(from_kde.sum() - fraction * n) <= 4.5 * sd + 1e-9
    # The KDE draws are near the centre, the uniform ones spread over the box.
    near = np.linalg.norm(Q - centre, axis=1) < 0.06
    assert near[from_kde].all()
    if fraction < 1:
        assert near[~from_kde].mean() < 0.01
    assert dut.uniform.contains(Q).all()


def test_kde_draws_near_a_limit_are_rejected_not_clipped():
    # Centre on the upper limit of coordinate 2: half of the kernel lies outside the box.
    centre = np.array([0.0, 0.0, 0.5])
    kde = make_kde([centre], bandwidth=0.05)
    dut = mut.BiasedSampler(kde, mut.UniformJointSampler(LOWER, UPPER), 1.0)
    Q = dut.sample(np.random.default_rng(5), 4000)
    assert np.all(Q <= UPPER) and np.all(Q >= LOWER)
    assert dut.num_rejected > 1000  # about half were redrawn
    assert dut.num_clipped == 0
    # Rejection keeps the truncated gaussian: no pile-up on the limit (clipping would put about
    # half of the draws exactly at 0.5).
    assert np.mean(Q[:, 2] == 0.5) < 0.001
    assert np.mean(Q[:, 2] > 0.45) == pytest.approx(0.68, abs=0.05)  # P(|z| < 1) in the half


def test_kde_entirely_outside_is_clipped_after_the_rejection_rounds():
    kde = make_kde([[0.0, 0.0, 5.0]], bandwidth=0.01)  # far above the upper limit 0.5
    dut = mut.BiasedSampler(kde, mut.UniformJointSampler(LOWER, UPPER), 1.0,
                            max_rejection_rounds=3)
    Q = dut.sample(np.random.default_rng(0), 10)
    assert dut.num_clipped == 10
    np.testing.assert_array_equal(Q[:, 2], 0.5)


def test_biased_validation():
    kde = make_kde([[0.0, 0.0, 0.1]])
    uniform = mut.UniformJointSampler(LOWER, UPPER)
    with pytest.raises(ValueError, match="bias_fraction"):
        mut.BiasedSampler(kde, uniform, 1.5)
    with pytest.raises(ValueError, match="nq"):
        mut.BiasedSampler(make_kde([[0.0, 0.0]]), uniform, 0.5)
    assert isinstance(uniform, mut.ConfigurationDistribution)
    assert isinstance(kde, mut.ConfigurationDistribution)


def test_configuration_kde_identity_features_round_trip():
    samples = np.random.default_rng(0).normal(size=(50, 7))
    kde = make_kde(samples, bandwidth=0.1)
    assert kde.nq == 7 and kde.num_samples == 50
    np.testing.assert_allclose(kde.mean, samples.mean(axis=0))
    assert "num_samples=50" in repr(kde)
    draws = kde.sample(np.random.default_rng(1), 3000)
    # Mixture variance = sample variance + bandwidth^2.
    np.testing.assert_allclose(draws.var(axis=0), samples.var(axis=0) + 0.01, rtol=0.15)
