"""The episode state machine of the orchestrator, driven through an injected sensing interface.

An episode announces its START, loads the object, asks for a plan, takes every planned sample
(one stream per modality, at once or one after another), or for an adaptive episode the probes
its stop rule chooses one by one (``adaptive_episode``), and announces its END with why it
stopped and what its probes cost, or its ABORT with the reason when a service kept failing;
with ``wait_for_decision`` it then waits for the fused decision, and announces an ABORT when
none comes (a crash of the fusion or a classifier lost the episode): every episode ends
decided, ended (collecting) or aborted with a reason, and the run goes on. A failed modality
sets ``aborting``, so that the others stop before their next call. Nothing here knows ROS: the
node implements ``CellSensing`` with service calls and publishers, a test with plain Python.
"""

from __future__ import annotations

import threading
from collections.abc import Callable, Iterable, Mapping, Sequence
from concurrent.futures import FIRST_EXCEPTION, ThreadPoolExecutor, wait
from dataclasses import dataclass
from typing import Any, Protocol

from vamat_cell.core.adaptive_episode import AdaptiveSensing, plan_cost, run_adaptive
from vamat_cell.core.episodes import EpisodeSpec
from vamat_cell.core.service_calls import EpisodeAbortedError
from vamat_classify.core.adaptive import AdaptiveConfig
from vamat_common.vocabulary import MODALITIES, EpisodeEventKind, Outcome, StopReason, Strategy


class CellSensing(AdaptiveSensing, Protocol):
    """What an episode needs of the cell: its services and its publishers."""

    def load_object(self, spec: EpisodeSpec) -> None: ...

    def plan(self, spec: EpisodeSpec) -> Any: ...

    def sample_streams(self, spec: EpisodeSpec, plan: Any) -> Mapping[str, Iterable[Any]]:
        """One iterable per modality; each item is a sample, taken when the iteration reaches it."""
        ...

    def publish_sample(self, modality: str, sample: Any) -> None: ...

    def publish_event(
        self, spec: EpisodeSpec, event: EpisodeEventKind, counts: Mapping[str, int], message: str,
        stop_reason: str = "", cost_s: float = 0.0,
    ) -> None: ...

    def wait_for_decision(self, episode_id: str) -> str | None:
        """Return the decided material, or None when no decision came in time; raise
        EpisodeAbortedError when none can come (the message says why)."""
        ...


@dataclass(frozen=True)
class EpisodeOutcome:
    spec: EpisodeSpec
    status: Outcome  # decided, ended (collecting) or aborted
    detail: str = ""  # the decided material, or why the episode was aborted

    @property
    def aborted(self) -> bool:
        return self.status == Outcome.ABORTED


class EpisodeRunner:
    """Runs episodes one after another; ``aborting`` is shared with the sensing's service callers."""

    def __init__(
        self,
        sensing: CellSensing,
        *,
        concurrent_sensing: bool,
        wait_for_decision: bool,
        warn: Callable[[str], None],
        adaptive: AdaptiveConfig | None = None,
    ) -> None:
        self.sensing = sensing
        self.adaptive = adaptive or AdaptiveConfig()
        self.concurrent_sensing = concurrent_sensing
        self.wait_for_decision = wait_for_decision
        self.aborting = threading.Event()
        self._warn = warn
        self._pool = ThreadPoolExecutor(max_workers=len(MODALITIES), thread_name_prefix="sensing")

    def run(self, spec: EpisodeSpec) -> EpisodeOutcome:
        counts = dict.fromkeys(MODALITIES, 0)
        self.aborting.clear()  # a new episode: an earlier one's abort no longer applies
        self.sensing.publish_event(spec, EpisodeEventKind.START, counts, "")
        try:
            self.sensing.load_object(spec)
            plan = self.sensing.plan(spec)
            if Strategy(spec.strategy).traits.adaptive:
                stop_reason, cost_s = run_adaptive(self.sensing, spec, plan, self.adaptive, counts)
            else:
                self._sense(self.sensing.sample_streams(spec, plan), counts)
                stop_reason, cost_s = StopReason.PLAN, plan_cost(counts, self.adaptive)
        except EpisodeAbortedError as error:
            self._warn(f"{spec.episode_id} aborted: {error}")
            self.sensing.publish_event(spec, EpisodeEventKind.ABORT, counts, str(error))
            return EpisodeOutcome(spec, Outcome.ABORTED, str(error))
        self.sensing.publish_event(spec, EpisodeEventKind.END, counts, "", stop_reason, cost_s)
        if not self.wait_for_decision:
            return EpisodeOutcome(spec, Outcome.ENDED)
        try:
            decided = self.sensing.wait_for_decision(spec.episode_id)
            reason = "no fused decision came in time"
        except EpisodeAbortedError as error:
            decided, reason = None, str(error)
        if decided:
            return EpisodeOutcome(spec, Outcome.DECIDED, decided)
        self._warn(f"{spec.episode_id} aborted: {reason}")
        self.sensing.publish_event(spec, EpisodeEventKind.ABORT, counts, reason)
        return EpisodeOutcome(spec, Outcome.ABORTED, reason)

    def _sense(self, streams: Mapping[str, Iterable[Any]], counts: dict[str, int]) -> None:
        """Take every modality's samples: one job per modality, run at once or one after another."""

        def take(modality: str) -> None:
            for sample in streams[modality]:
                self.sensing.publish_sample(modality, sample)
                counts[modality] += 1

        modalities = [m for m in MODALITIES if m in streams]
        if not self.concurrent_sensing:
            for modality in modalities:
                take(modality)
            return
        futures = [self._pool.submit(take, modality) for modality in modalities]
        done, _ = wait(futures, return_when=FIRST_EXCEPTION)
        failed = [future.exception() for future in done if future.exception() is not None]
        if failed:
            self.aborting.set()  # the other modalities stop before their next call
            wait(futures)
            raise failed[0]

    def close(self) -> None:
        self.aborting.set()
        self._pool.shutdown(wait=True, cancel_futures=True)


def run_summary(outcomes: Sequence[EpisodeOutcome]) -> str:
    aborted = sum(1 for outcome in outcomes if outcome.aborted)
    return f"run finished: {len(outcomes) - aborted} episodes ended, {aborted} aborted"
