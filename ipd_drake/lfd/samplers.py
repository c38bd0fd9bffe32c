"""Configuration samplers: uniform in the joint limits, and biased toward demonstrations.

The paper's Domain I (Sec. IV-A, Fig. 6) draws the candidates of a constraint projection either
uniformly in the joint limits or from a kernel density estimate (KDE) of demonstrated joint
configurations, and sweeps the fraction drawn from the KDE: :class:`BiasedSampler` is that mixture
(the same idea biases CBiRRT2's samples toward the intermediate trajectory distributions in
Domains II-IV).

Every sampler draws only from the ``numpy.random.Generator`` passed in (no global or legacy
random state), in a documented order, so a given generator state gives bitwise-identical draws.

Joint limits and KDE draws: a gaussian kernel near a joint limit puts some mass beyond it.
:class:`BiasedSampler` uses **rejection**: KDE draws outside the limits are redrawn (new kernel
centre and offset), so the biased draws follow the KDE truncated to the joint-limit box (a clip
would pile that mass up on the limits instead). After ``max_rejection_rounds`` rounds, any draws
still outside, which only happens when most of the KDE's mass lies outside the box, are clipped
onto it and counted in :attr:`BiasedSampler.num_clipped`.
"""

from __future__ import annotations

import logging
from typing import Any, Protocol, runtime_checkable

import numpy as np

_logger = logging.getLogger(__name__)


@runtime_checkable
class ConfigurationDistribution(Protocol):
    """Anything that draws configurations from an explicit generator.

    :class:`ipd_drake.lfd.keyframes.ConfigurationKde` (and the keyframe model's distributions) and
    :class:`UniformJointSampler` satisfy it.
    """

    @property
    def nq(self) -> int:
        """Configuration size."""
        ...

    def sample(self, rng: np.random.Generator, n: int | None = None) -> np.ndarray:
        """(nq,) for ``n`` None, else (n, nq) configurations."""
        ...


class IdentityFeatureMap:
    """The feature map of an arm's joint angles (rad): features are the configuration itself.

    For :class:`ipd_drake.lfd.keyframes.ConfigurationKde` over joint angles; no angle wrapping (the
    Sawyer's joints have limits, and right_j6 spans more than one turn).
    """

    def to_features(self, Q: np.ndarray) -> np.ndarray:
        """(N, nq) configurations -> (N, nq) features (a copy)."""
        return np.array(Q, dtype=float)

    def from_features(self, F: np.ndarray) -> np.ndarray:
        """(N, nq) features -> (N, nq) configurations (a copy)."""
        return np.array(F, dtype=float)

    def __repr__(self) -> str:
        return "IdentityFeatureMap()"


def _check_rng(rng: Any) -> np.random.Generator:
    if not isinstance(rng, np.random.Generator):
        raise TypeError(f"rng must be a numpy.random.Generator (np.random.default_rng(seed)); "
                        f"got {type(rng).__name__}")
    return rng


def _count(n: int | None) -> int:
    count = 1 if n is None else n
    if isinstance(count, bool) or not isinstance(count, (int, np.integer)) or count < 0:
        raise ValueError(f"n must be None or an integer >= 0; got {n!r}")
    return int(count)


class UniformJointSampler:
    """Configurations uniform in the box [lower, upper] (e.g. the joint limits).

    Attributes:
        lower: (nq,) lower bounds (read-only).
        upper: (nq,) upper bounds (read-only).
    """

    def __init__(self, lower, upper):
        """Args:
            lower: (nq,) finite lower bounds.
            upper: (nq,) finite upper bounds, each >= the lower one.

        Raises:
            ValueError: shapes differ, a bound is not finite, or lower > upper somewhere.
        """
        lower = np.array(lower, dtype=float).reshape(-1)
        upper = np.array(upper, dtype=float).reshape(-1)
        if lower.shape != upper.shape or lower.size == 0:
            raise ValueError(f"lower and upper must be (nq,) arrays of one size; got "
                             f"{lower.shape} and {upper.shape}")
        if not (np.all(np.isfinite(lower)) and np.all(np.isfinite(upper))):
            raise ValueError("joint bounds must be finite for uniform sampling")
        if np.any(lower > upper):
            bad = int(np.argmax(lower > upper))
            raise ValueError(f"lower > upper for coordinate {bad}: {lower[bad]} > {upper[bad]}")
        lower.flags.writeable = False
        upper.flags.writeable = False
        self.lower = lower
        self.upper = upper
        self._span = upper - lower

    @property
    def nq(self) -> int:
        """Configuration size."""
        return int(self.lower.size)

    def sample(self, rng: np.random.Generator, n: int | None = None) -> np.ndarray:
        """Uniform draws in the box; consumes one ``rng.random((n, nq))``.

        Returns:
            (nq,) when ``n`` is None, else (n, nq).
        """
        rng = _check_rng(rng)
        count = _count(n)
        Q = self.lower + self._span * rng.random((count, self.nq))
        return Q[0] if n is None else Q

    def contains(self, Q: np.ndarray) -> np.ndarray:
        """Whether each configuration lies in the box: bool for (nq,), (N,) for (N, nq)."""
        Q = np.asarray(Q, dtype=float)
        inside = np.all((Q >= self.lower) & (Q <= self.upper), axis=-1)
        return bool(inside) if Q.ndim == 1 else inside

    def __repr__(self) -> str:
        return f"UniformJointSampler(nq={self.nq})"


class BiasedSampler:
    """A mixture: each draw comes from the KDE with probability ``bias_fraction``, else uniform.

    Draws from the KDE are restricted to the uniform sampler's box by rejection (see the module
    docstring). ``bias_fraction`` 0 is plain uniform sampling and 1 pure KDE sampling (the
    paper's Fig. 6 sweeps it; the paper's planners used 0.9 in Domain III).

    Attributes:
        kde: the demonstration distribution (e.g. a
        :class:`~ipd_drake.lfd.keyframes.ConfigurationKde`). uniform: the uniform sampler; its box
        also bounds the KDE draws. bias_fraction: probability that a draw comes from the KDE, in
        [0, 1]. max_rejection_rounds: redraw rounds for KDE draws outside the box before clipping.
        num_rejected: KDE draws rejected (outside the box) so far.
        num_clipped: KDE draws clipped onto the box after the last rejection round, so far.
    """

    def __init__(self, kde: ConfigurationDistribution, uniform: UniformJointSampler,
                 bias_fraction: float, *, max_rejection_rounds: int = 100):
        """Raises:
            ValueError: ``bias_fraction`` outside [0, 1], sizes of kde and uniform differ, or
                ``max_rejection_rounds`` < 0.
        """
        bias_fraction = float(bias_fraction)
        if not (0.0 <= bias_fraction <= 1.0):
            raise ValueError(f"bias_fraction must be in [0, 1]; got {bias_fraction!r}")
        if int(kde.nq) != uniform.nq:
            raise ValueError(f"the KDE has nq={kde.nq}, the uniform sampler nq={uniform.nq}")
        if int(max_rejection_rounds) < 0:
            raise ValueError(f"max_rejection_rounds must be >= 0; got {max_rejection_rounds!r}")
        self.kde = kde
        self.uniform = uniform
        self.bias_fraction = bias_fraction
        self.max_rejection_rounds = int(max_rejection_rounds)
        self.num_rejected = 0
        self.num_clipped = 0

    @property
    def nq(self) -> int:
        """Configuration size."""
        return self.uniform.nq

    def sample_kde(self, rng: np.random.Generator, n: int) -> np.ndarray:
        """(n, nq) draws from the KDE truncated to the box (rejection, then clipping).

        Consumes ``kde.sample(rng, n)``, then one ``kde.sample(rng, m)`` per rejection round
        for the m draws still outside the box.
        """
        rng = _check_rng(rng)
        count = _count(n)
        Q = np.asarray(self.kde.sample(rng, count), dtype=float).reshape(count, self.nq)
        outside = np.flatnonzero(~self.uniform.contains(Q)) if count else np.zeros(0, int)
        rounds = 0
        while outside.size and rounds < self.max_rejection_rounds:
            self.num_rejected += int(outside.size)
            redraw = np.asarray(self.kde.sample(rng, int(outside.size)), dtype=float)
            Q[outside] = redraw.reshape(outside.size, self.nq)
            outside = outside[~self.uniform.contains(Q[outside])]
            rounds += 1
        if outside.size:
            self.num_clipped += int(outside.size)
            self.num_rejected += int(outside.size)
            Q[outside] = np.clip(Q[outside], self.uniform.lower, self.uniform.upper)
            _logger.debug(f"clipped {outside.size} KDE draws onto the joint limits after "
                          f"{rounds} rejection rounds")
        return Q

    def sample_with_sources(self, rng: np.random.Generator, n: int
                            ) -> tuple[np.ndarray, np.ndarray]:
        """Draws n configurations and says which came from the KDE.

        Consumes, in this order: ``rng.random(n)`` (the per-draw coin: KDE when below
        ``bias_fraction``), the KDE draws (:meth:`sample_kde`), then one uniform
        ``rng.random((m, nq))`` for the m uniform draws. The KDE draws fill their slots in order.

        Returns:
            Q (n, nq) and from_kde (n,) bool.
        """
        rng = _check_rng(rng)
        count = _count(n)
        from_kde = rng.random(count) < self.bias_fraction
        Q = np.empty((count, self.nq))
        num_kde = int(from_kde.sum())
        if num_kde:
            Q[from_kde] = self.sample_kde(rng, num_kde)
        if num_kde < count:
            Q[~from_kde] = self.uniform.sample(rng, count - num_kde)
        return Q, from_kde

    def sample(self, rng: np.random.Generator, n: int | None = None) -> np.ndarray:
        """Mixture draws (see :meth:`sample_with_sources`); (nq,) for ``n`` None else (n, nq)."""
        Q, _ = self.sample_with_sources(rng, _count(n))
        return Q[0] if n is None else Q

    def __repr__(self) -> str:
        return (f"BiasedSampler(bias_fraction={self.bias_fraction}, kde={self.kde!r}, "
                f"uniform={self.uniform!r})")
