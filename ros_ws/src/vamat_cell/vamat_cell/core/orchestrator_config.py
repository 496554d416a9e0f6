"""The orchestrator's parameters: every default and its meaning, once (the node declares them from here).

The sample counts are the study's: attention takes its top 4 viewpoints and points, random 6 of
each (252 and 378 samples per modality over 63 objects). Adaptive probing chooses among the
attention plan's candidates; its stop rule and costs default to ``vamat_classify.core.adaptive``'s.
"""

from __future__ import annotations

from dataclasses import dataclass

from vamat_cell.core.episodes import SampleCounts
from vamat_cell.core.service_calls import RetryPolicy
from vamat_classify.core.adaptive import (
    DEFAULT_COSTS_S,
    DEFAULT_MAX_PROBES,
    DEFAULT_THRESHOLD,
    AdaptiveConfig,
)
from vamat_common.parameters import described
from vamat_common.vocabulary import DEFAULT_STRATEGIES, STRATEGY_TRAITS, Strategy


@dataclass(frozen=True)
class OrchestratorConfig:
    object_ids: tuple[str, ...] = described(
        (), "objects to explore (ids of the scene's object set); empty: all"
    )
    strategies: tuple[str, ...] = described(
        DEFAULT_STRATEGIES,
        "sampling strategies; each object is explored once per strategy: attention, random, adaptive",
    )
    attention_views: int = described(4, "viewpoints the attention strategy captures per object")
    attention_points: int = described(4, "points the attention strategy touches and strikes per object")
    random_views: int = described(6, "viewpoints the random strategy captures per object")
    random_points: int = described(6, "points the random strategy touches and strikes per object")
    adaptive_views: int = described(4, "viewpoints adaptive may choose from (the attention plan's best)")
    adaptive_points: int = described(4, "points adaptive may touch and strike (the most salient)")
    adaptive_threshold: float = described(
        DEFAULT_THRESHOLD, "adaptive stops when the fusion's top probability reaches this"
    )
    adaptive_max_probes: int = described(
        DEFAULT_MAX_PROBES, "adaptive stops after this many probes (12: attention's 4 + 4 + 4)"
    )
    adaptive_max_cost_s: float = described(
        0.0, "adaptive stops when no probe fits this much robot time, s (0: no cost budget)"
    )
    cost_vision_s: float = described(
        DEFAULT_COSTS_S["vision"], "robot time of one view: move the camera, capture (no contact), s"
    )
    cost_touch_s: float = described(
        DEFAULT_COSTS_S["touch"], "robot time of one press: slow approach to the force, hold, retract, s"
    )
    cost_audio_s: float = described(
        DEFAULT_COSTS_S["audio"], "robot time of one strike: approach, strike, record 2 s, retract, s"
    )
    posterior_timeout_s: float = described(
        30.0, "adaptive: longest wait for the fusion's posterior after a probe, s"
    )
    run_seed: int = described(0, "seeds every plan, capture and probe of the run")
    touch_force_n: float = described(10.0, "tactile pressing force, N")
    strike_force_n: float = described(5.0, "impact force of the striker, N")
    service_timeout_s: float = described(60.0, "longest wait for a service to appear, and for one answer, s")
    max_attempts: int = described(
        8, "calls per service before the episode is aborted (back-off: 6.35 s in all)"
    )
    retry_delay_s: float = described(
        0.05, "first pause between attempts, doubled after each (an object not yet announced), s"
    )
    concurrent_sensing: bool = described(
        True, "sense the three modalities at once; false: one request at a time, as one arm would"
    )
    requests_in_flight: int = described(3, "with concurrent_sensing, requests queued at each sensor")
    wait_for_decision: bool = described(
        True, "after each episode wait for fusion/decision (false: collecting)"
    )
    decision_timeout_s: float = described(60.0, "longest wait for one decision, s")
    wait_for_subscribers_s: float = described(
        10.0, "longest wait before the first episode for the recorder, fusion and classifiers, s"
    )
    recorder_node: str = described("recorder", "node that must record before the first episode ('': none)")
    fusion_node: str = described(
        "fusion", "with wait_for_decision, node that must hear cell/episode, and classifiers what it fuses"
    )
    start_on_trigger: bool = described(False, "each episode waits until orchestrator/start_episode is called")

    def __post_init__(self) -> None:
        if self.max_attempts < 1 or self.retry_delay_s < 0 or self.requests_in_flight < 1:
            raise ValueError("max_attempts and requests_in_flight must be >= 1, retry_delay_s >= 0")
        if min(self.touch_force_n, self.strike_force_n, self.service_timeout_s) <= 0:
            raise ValueError("forces and timeouts must be positive")
        for counts in self.counts.values():
            counts.validate()
        _ = self.adaptive  # building it refuses a probe budget of 0, a bad threshold or cost
        if any(STRATEGY_TRAITS[s].adaptive for s in self.strategies if s in STRATEGY_TRAITS) \
                and not self.wait_for_decision:
            raise ValueError("the adaptive strategy needs wait_for_decision: it decides by the posterior")
        if self.posterior_timeout_s <= 0:
            raise ValueError("posterior_timeout_s must be positive")

    @property
    def counts(self) -> dict[str, SampleCounts]:
        return {
            Strategy.ATTENTION: SampleCounts(self.attention_views, self.attention_points),
            Strategy.RANDOM: SampleCounts(self.random_views, self.random_points),
            Strategy.ADAPTIVE: SampleCounts(self.adaptive_views, self.adaptive_points),
        }

    @property
    def adaptive(self) -> AdaptiveConfig:
        """The adaptive stop rule and costs (refuses a budget of 0 and costs that are not positive)."""
        return AdaptiveConfig(
            threshold=self.adaptive_threshold,
            max_probes=self.adaptive_max_probes,
            max_cost_s=self.adaptive_max_cost_s,
            costs_s={"vision": self.cost_vision_s, "touch": self.cost_touch_s, "audio": self.cost_audio_s},
        )

    @property
    def retry_policy(self) -> RetryPolicy:
        return RetryPolicy(self.service_timeout_s, self.max_attempts, self.retry_delay_s)

    @property
    def queue_depth(self) -> int:
        """Requests kept waiting at each sensor: one at a time unless sensing is concurrent."""
        return self.requests_in_flight if self.concurrent_sensing else 1
