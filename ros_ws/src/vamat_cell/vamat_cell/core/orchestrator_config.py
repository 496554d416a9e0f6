"""The orchestrator's parameters: every default and its meaning, once (the node declares them from here).

The sample counts are the study's: attention takes its top 4 viewpoints and points, random 6 of
each (252 and 378 samples per modality over 63 objects).
"""

from __future__ import annotations

from dataclasses import dataclass

from vamat_cell.core.episodes import STRATEGIES, SampleCounts
from vamat_cell.core.service_calls import RetryPolicy
from vamat_common.parameters import described


@dataclass(frozen=True)
class OrchestratorConfig:
    object_ids: tuple[str, ...] = described(
        (), "objects to explore (ids of the scene's object set); empty: all"
    )
    strategies: tuple[str, ...] = described(
        STRATEGIES, "sampling strategies; each object is explored once per strategy: attention, random"
    )
    attention_views: int = described(4, "viewpoints the attention strategy captures per object")
    attention_points: int = described(4, "points the attention strategy touches and strikes per object")
    random_views: int = described(6, "viewpoints the random strategy captures per object")
    random_points: int = described(6, "points the random strategy touches and strikes per object")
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

    @property
    def counts(self) -> dict[str, SampleCounts]:
        return {
            "attention": SampleCounts(self.attention_views, self.attention_points),
            "random": SampleCounts(self.random_views, self.random_points),
        }

    @property
    def retry_policy(self) -> RetryPolicy:
        return RetryPolicy(self.service_timeout_s, self.max_attempts, self.retry_delay_s)

    @property
    def queue_depth(self) -> int:
        """Requests kept waiting at each sensor: one at a time unless sensing is concurrent."""
        return self.requests_in_flight if self.concurrent_sensing else 1
