"""Adaptive probing: a posterior over materials, the information a probe is expected to give, when to stop.

The posterior after n samples is the normalised product of their calibrated probabilities
(a uniform prior, samples taken as independent given the material). The next probe is the
modality whose next candidate promises the most information per second: the expected
information gain of one more vote of modality m is the mutual information between the material
and that vote, I(M; V_m) = sum_k,v p(k) C_m[k, v] log2(C_m[k, v] / P(v)), where C_m is the
modality's confusion on validation objects (Laplace-smoothed) and P(v) = sum_k p(k) C_m[k, v].
The vote is a function of the sample, so this is a conservative bound on the gain of the sample's
full output. Within a modality candidates are taken in the attention plan's order (best viewpoint
or most salient point first): the model does not tell one point of a modality from another.

The episode stops, checked in this order before every probe: the top probability reaches the
threshold (``confident``; a threshold of 1 never stops it, since a float posterior saturates);
the probe count or the cost budget is spent, or no candidate left fits the cost budget
(``budget``); every candidate was used (``exhausted``).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np

from vamat_classify.core.calibration import log_probabilities
from vamat_common.vocabulary import MODALITIES, StopReason  # ties go in MODALITIES' order, after cost

#: Seconds of robot time per probe. A view moves the camera and captures without contact; a strike
#: approaches, strikes, records the 2 s clip and retracts; a press approaches slowly under force
#: control up to 10 N, holds for the image and retracts.
DEFAULT_COSTS_S = {"vision": 1.0, "touch": 4.0, "audio": 3.0}
DEFAULT_THRESHOLD = 0.95
DEFAULT_MAX_PROBES = 12  # the attention episode's fixed 4 views, 4 presses and 4 strikes
LAPLACE_ALPHA = 1.0


@dataclass(frozen=True)
class AdaptiveConfig:
    """When to stop and what a probe costs; ``max_cost_s`` 0 means no cost budget."""

    threshold: float = DEFAULT_THRESHOLD
    max_probes: int = DEFAULT_MAX_PROBES
    max_cost_s: float = 0.0
    costs_s: Mapping[str, float] = field(default_factory=lambda: dict(DEFAULT_COSTS_S))

    def __post_init__(self) -> None:
        if self.max_probes < 1:
            raise ValueError(
                "adaptive_max_probes must be >= 1: an episode without a probe cannot decide "
                f"(got {self.max_probes})"
            )
        if not 0.0 < self.threshold <= 1.0:
            raise ValueError(f"adaptive_threshold must be in (0, 1], got {self.threshold}")
        if not math.isfinite(self.max_cost_s) or self.max_cost_s < 0.0:
            raise ValueError(f"adaptive_max_cost_s must be >= 0 (0: no cost budget), got {self.max_cost_s}")
        missing = sorted(set(MODALITIES) - set(self.costs_s))
        if missing:
            raise ValueError(f"no probe cost for {missing}")
        bad = {m: c for m, c in self.costs_s.items() if not (math.isfinite(c) and c > 0.0)}
        if bad:
            raise ValueError(f"probe costs must be positive seconds, got {bad}")


@dataclass(frozen=True)
class Probe:
    """Take candidate ``rank`` (its place in the plan) of ``modality`` next."""

    modality: str
    rank: int


@dataclass(frozen=True)
class Stop:
    reason: StopReason  # confident, budget or exhausted


class LikelihoodModel:
    """How a modality's votes fall given the material: C[k, v] = P(vote v | material k)."""

    def __init__(self, confusion: np.ndarray) -> None:
        confusion = np.asarray(confusion, np.float64)
        if confusion.ndim != 2 or confusion.shape[0] != confusion.shape[1]:
            raise ValueError(f"a likelihood model needs a square matrix, got shape {confusion.shape}")
        if np.any(confusion < 0) or not np.allclose(confusion.sum(1), 1.0):
            raise ValueError("every row of a likelihood model must be a probability distribution")
        self.confusion = confusion

    @classmethod
    def from_counts(cls, counts: np.ndarray, alpha: float = LAPLACE_ALPHA) -> LikelihoodModel:
        """Smooth (true, voted) counts: (N[k, v] + alpha) / (N[k] + K alpha), so no vote is impossible."""
        counts = np.asarray(counts, np.float64) + alpha
        return cls(counts / counts.sum(1, keepdims=True))

    def expected_information_gain(self, posterior: np.ndarray) -> float:
        """Mutual information in bits between the material (distributed as ``posterior``) and one vote."""
        joint = np.asarray(posterior, np.float64)[:, None] * self.confusion
        marginal = joint.sum(0)
        with np.errstate(divide="ignore", invalid="ignore"):
            terms = joint * np.log2(self.confusion / marginal[None, :])
        return float(max(np.nansum(np.where(joint > 0, terms, 0.0)), 0.0))


def posterior(samples: Sequence[np.ndarray], n_labels: int,
              exponents: Sequence[float] | None = None) -> np.ndarray:
    """Return the normalised product of calibrated per-sample probabilities (uniform without samples).

    ``exponents`` (one per sample, default 1) temper each sample: p_i ** a_i, so that an object's
    repeated samples of one modality count as fewer (``calibration.fit_object_exponent``).
    """
    log_p = np.zeros(n_labels, np.float64)
    weights = [1.0] * len(samples) if exponents is None else list(exponents)
    for probabilities, weight in zip(samples, weights, strict=True):
        log_p += weight * log_probabilities(probabilities)
    log_p -= log_p.max()
    p = np.exp(log_p)
    return p / p.sum()


def entropy_bits(p: np.ndarray) -> float:
    p = np.asarray(p, np.float64)
    return float(-(p[p > 0] * np.log2(p[p > 0])).sum())


def expected_gains(posterior_now: np.ndarray, models: Mapping[str, LikelihoodModel]) -> dict[str, float]:
    return {m: models[m].expected_information_gain(posterior_now) for m in MODALITIES if m in models}


def decide(config: AdaptiveConfig, posterior_now: np.ndarray, gains: Mapping[str, float],
           used: Mapping[str, int], left: Mapping[str, int], spent_cost_s: float) -> Probe | Stop:
    """Stop, or name the next probe: the largest gain per second among candidates that fit the budget.

    Ties go to the cheaper modality, then to the order of ``MODALITIES``; within a modality the
    next candidate is the first unused one of the plan.
    """
    top = float(np.max(posterior_now)) if np.size(posterior_now) else 0.0
    # A threshold of 1 never stops: a float posterior saturates at 1 long before it is certain.
    if config.threshold < 1.0 and top >= config.threshold:
        return Stop(StopReason.CONFIDENT)
    if sum(used.values()) >= config.max_probes:
        return Stop(StopReason.BUDGET)
    remaining = [m for m in MODALITIES if left.get(m, 0) > 0]
    if not remaining:
        return Stop(StopReason.EXHAUSTED)
    fitting = [m for m in remaining
               if not config.max_cost_s or spent_cost_s + config.costs_s[m] <= config.max_cost_s + 1e-9]
    if not fitting:
        return Stop(StopReason.BUDGET)
    best = min(fitting, key=lambda m: (-gains.get(m, 0.0) / config.costs_s[m], config.costs_s[m],
                                       MODALITIES.index(m)))
    return Probe(best, used.get(best, 0))


@dataclass
class Episode:
    """What one adaptive episode did: the order it probed in, its final posterior and why it stopped."""

    probes: list[Probe]
    posterior: np.ndarray
    stop_reason: str
    cost_s: float
    posteriors: list[np.ndarray]  # before each decision, the last one at the stop

    def counts(self) -> dict[str, int]:
        return {m: sum(1 for p in self.probes if p.modality == m) for m in MODALITIES}


def run_episode(config: AdaptiveConfig, pools: Mapping[str, Sequence[np.ndarray]],
                models: Mapping[str, LikelihoodModel], n_labels: int) -> Episode:
    """Probe ``pools`` (calibrated probabilities of each candidate, in plan order) until the rule stops.

    The offline twin of the orchestrator's loop, for the study and for tests with known posteriors.
    """
    taken: dict[str, list[np.ndarray]] = {m: [] for m in MODALITIES}
    probes: list[Probe] = []
    history: list[np.ndarray] = []
    cost = 0.0
    while True:
        p = posterior([q for m in MODALITIES for q in taken[m]], n_labels)
        history.append(p)
        used = {m: len(taken[m]) for m in MODALITIES}
        left = {m: len(pools.get(m, ())) - used[m] for m in MODALITIES}
        action = decide(config, p, expected_gains(p, models), used, left, cost)
        if isinstance(action, Stop):
            return Episode(probes, p, action.reason, cost, history)
        probes.append(action)
        taken[action.modality].append(pools[action.modality][action.rank])
        cost += config.costs_s[action.modality]


def fixed_order(counts: Mapping[str, int]) -> list[Probe]:
    """The order a fixed plan's samples are counted in for a budget: v0, t0, a0, v1, t1, a1, ..."""
    longest = max(counts.values(), default=0)
    return [Probe(m, i) for i in range(longest) for m in MODALITIES if i < counts.get(m, 0)]
