"""An adaptive episode: decide on the fusion's posterior, probe the chosen candidate, until the rule stops.

The candidates are the attention plan's viewpoints and points, each modality in plan order. Before
every probe the episode waits for the fusion's posterior of exactly the samples it has taken
(keyed by the counts), lets ``vamat_classify.core.adaptive.decide`` choose, and records the step
(inputs and action) so that a replay can check the decision. Probes run one at a time: the next
choice depends on the last answer. Nothing here knows ROS.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any, Protocol

import numpy as np

from vamat_cell.core.episodes import EpisodeSpec
from vamat_classify.core.adaptive import AdaptiveConfig, Probe, Stop, decide
from vamat_common.vocabulary import MODALITIES


@dataclass(frozen=True)
class PosteriorView:
    """What the orchestrator knows after some samples: the fusion's posterior and gains."""

    labels: tuple[str, ...]
    probabilities: np.ndarray
    gains: dict[str, float]  # bits per modality


@dataclass(frozen=True)
class Step:
    """One decision of an adaptive episode, as ``cell/adaptive/steps`` records it."""

    step: int
    counts: dict[str, int]  # samples taken before it
    posterior: PosteriorView
    candidates_left: dict[str, int]
    spent_cost_s: float
    action: Probe | Stop


class AdaptiveSensing(Protocol):
    """What an adaptive episode needs of the cell besides what every episode needs."""

    def candidates(self, plan: Any) -> dict[str, int]:
        """How many candidates the plan holds per modality."""
        ...

    def probe(self, spec: EpisodeSpec, plan: Any, modality: str, rank: int) -> Any:
        """Take candidate ``rank`` of ``modality`` (sample index and seed: ``rank``); return its sample."""
        ...

    def publish_sample(self, modality: str, sample: Any) -> None: ...

    def wait_for_posterior(self, episode_id: str, counts: Mapping[str, int]) -> PosteriorView:
        """Return the posterior of exactly ``counts``; raise EpisodeAbortedError when none comes."""
        ...

    def publish_step(self, spec: EpisodeSpec, step: Step, config: AdaptiveConfig) -> None: ...


def run_adaptive(sensing: AdaptiveSensing, spec: EpisodeSpec, plan: Any, config: AdaptiveConfig,
                 counts: dict[str, int]) -> tuple[str, float]:
    """Probe until the stop rule says so; update ``counts``; return (stop reason, cost spent in s)."""
    pool = sensing.candidates(plan)
    spent, number = 0.0, 0
    while True:
        posterior = sensing.wait_for_posterior(spec.episode_id, counts)
        left = {m: pool.get(m, 0) - counts[m] for m in MODALITIES}
        action = decide(config, posterior.probabilities, posterior.gains, counts, left, spent)
        sensing.publish_step(spec, Step(number, dict(counts), posterior, left, spent, action), config)
        if isinstance(action, Stop):
            return action.reason, spent
        sensing.publish_sample(action.modality, sensing.probe(spec, plan, action.modality, action.rank))
        counts[action.modality] += 1
        spent += config.costs_s[action.modality]
        number += 1


def plan_cost(counts: Mapping[str, int], config: AdaptiveConfig) -> float:
    """Robot time of a fixed plan's samples by the same costs, s."""
    return float(sum(config.costs_s[m] * n for m, n in counts.items()))
