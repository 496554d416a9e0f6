"""The orchestrator's episode logic without ROS: the state machine, aborts, retries and queued calls."""

from __future__ import annotations

import threading
import time
from collections.abc import Iterator
from types import SimpleNamespace

import pytest

from vamat_cell.core.episode_runner import EpisodeRunner
from vamat_cell.core.episodes import EpisodeSpec, SampleCounts
from vamat_cell.core.orchestrator_config import OrchestratorConfig
from vamat_cell.core.service_calls import EpisodeAbortedError, RetryingCaller, RetryPolicy, failure
from vamat_common.vocabulary import EpisodeEventKind
from vamat_msgs.msg import EpisodeEvent

SPEC = EpisodeSpec("cup:random", "cup", "random", SampleCounts(2, 3), seed=7)


LOST_DECIDER = "the fusion node went away"


class FakeSensing:
    """A cell whose modalities yield given samples, or fail after some."""

    def __init__(self, fail: dict[str, int] | None = None, decision: str | None = "wood") -> None:
        self.fail = fail or {}
        self.decision = decision
        self.log: list[tuple] = []
        self.stops: list[tuple[str, float]] = []  # each event's stop reason and cost
        self.lock = threading.Lock()

    def load_object(self, spec: EpisodeSpec) -> None:
        self.log.append(("load", spec.object_id))

    def plan(self, spec: EpisodeSpec) -> dict[str, int]:
        return {"vision": spec.counts.n_views, "touch": spec.counts.n_points, "audio": spec.counts.n_points}

    def sample_streams(self, spec: EpisodeSpec, plan: dict[str, int]) -> dict[str, Iterator[str]]:
        def stream(modality: str) -> Iterator[str]:
            for index in range(plan[modality]):
                if self.fail.get(modality) == index:
                    raise EpisodeAbortedError(f"{modality} probe {index} kept failing")
                yield f"{modality}{index}"

        return {modality: stream(modality) for modality in plan}

    def publish_sample(self, modality: str, sample: str) -> None:
        with self.lock:
            self.log.append(("sample", sample))

    def publish_event(self, spec: EpisodeSpec, event: EpisodeEventKind, counts, message: str,
                      stop_reason: str = "", cost_s: float = 0.0) -> None:
        self.log.append(("event", event, dict(counts), message))
        self.stops.append((stop_reason, cost_s))

    def wait_for_decision(self, episode_id: str) -> str | None:
        if self.decision == LOST_DECIDER:
            raise EpisodeAbortedError(LOST_DECIDER)
        return self.decision


def events(sensing: FakeSensing) -> list[tuple]:
    return [entry[1:] for entry in sensing.log if entry[0] == "event"]


def test_event_kinds_are_the_messages_constants() -> None:
    assert (EpisodeEventKind.START, EpisodeEventKind.END, EpisodeEventKind.ABORT) == (
        EpisodeEvent.START,
        EpisodeEvent.END,
        EpisodeEvent.ABORT,
    )


@pytest.mark.parametrize("concurrent", [True, False])
def test_an_episode_starts_loads_senses_ends_and_is_decided(concurrent: bool) -> None:
    sensing = FakeSensing()
    runner = EpisodeRunner(sensing, concurrent_sensing=concurrent, wait_for_decision=True, warn=print)
    outcome = runner.run(SPEC)
    runner.close()
    assert (outcome.status, outcome.detail) == ("decided", "wood")
    assert sensing.log[1] == ("load", "cup")
    samples = [entry[1] for entry in sensing.log if entry[0] == "sample"]
    assert sorted(samples) == sorted(
        ["vision0", "vision1", "touch0", "touch1", "touch2", "audio0", "audio1", "audio2"]
    )
    if not concurrent:  # one modality after another, each in order
        assert samples == ["vision0", "vision1", "touch0", "touch1", "touch2", "audio0", "audio1", "audio2"]
    assert events(sensing) == [
        (EpisodeEventKind.START, {"vision": 0, "touch": 0, "audio": 0}, ""),
        (EpisodeEventKind.END, {"vision": 2, "touch": 3, "audio": 3}, ""),
    ]
    assert sensing.stops[-1] == ("plan", 2 * 1.0 + 3 * 4.0 + 3 * 3.0)  # every planned sample, by cost


def test_a_failing_modality_aborts_the_episode_with_its_reason_and_what_was_taken() -> None:
    sensing = FakeSensing(fail={"touch": 1})
    runner = EpisodeRunner(sensing, concurrent_sensing=False, wait_for_decision=True, warn=print)
    outcome = runner.run(SPEC)
    assert outcome.aborted and outcome.detail == "touch probe 1 kept failing"
    kind, counts, message = events(sensing)[-1]
    assert kind == EpisodeEventKind.ABORT and message == "touch probe 1 kept failing"
    assert counts == {"vision": 2, "touch": 1, "audio": 0}  # audio never started
    assert runner.aborting.is_set() is False  # sequential: nothing else to stop
    runner.run(SPEC)  # the next episode starts clean
    runner.close()


def test_an_episode_without_decision_is_aborted_and_a_collection_episode_ends() -> None:
    sensing = FakeSensing(decision=None)
    undecided = EpisodeRunner(sensing, concurrent_sensing=True, wait_for_decision=True, warn=print)
    collecting = EpisodeRunner(
        FakeSensing(decision=None), concurrent_sensing=True, wait_for_decision=False, warn=print
    )
    outcome = undecided.run(SPEC)
    assert (outcome.status, outcome.detail) == ("aborted", "no fused decision came in time")
    assert [kind for kind, *_ in events(sensing)] == [EpisodeEventKind.START, EpisodeEventKind.END,
                                                       EpisodeEventKind.ABORT]
    assert collecting.run(SPEC).status == "ended"
    undecided.close()
    collecting.close()


def test_an_episode_whose_decider_went_away_is_aborted_with_that_reason() -> None:
    sensing = FakeSensing(decision=LOST_DECIDER)
    runner = EpisodeRunner(sensing, concurrent_sensing=False, wait_for_decision=True, warn=print)
    outcome = runner.run(SPEC)
    assert (outcome.status, outcome.detail) == ("aborted", LOST_DECIDER)
    assert events(sensing)[-1][0] == EpisodeEventKind.ABORT and events(sensing)[-1][2] == LOST_DECIDER
    runner.close()


class FakeFuture:
    def __init__(self, response=None, error: Exception | None = None, done: bool = True) -> None:
        self._response, self._error, self._done = response, error, done

    def done(self) -> bool:
        return self._done

    def result(self):
        return self._response

    def exception(self):
        return self._error


class FakeClient:
    """Answers calls from a script of futures; records calls and removed requests."""

    def __init__(self, futures: list[FakeFuture], available: bool = True) -> None:
        self.futures = list(futures)
        self.available = available
        self.calls: list = []
        self.removed = 0

    def wait_for_service(self, timeout_sec: float) -> bool:
        return self.available

    def service_is_ready(self) -> bool:
        return self.available

    def call_async(self, request):
        self.calls.append(request)
        return self.futures.pop(0)

    def remove_pending_request(self, future) -> None:
        self.removed += 1


def ok(value: int) -> SimpleNamespace:
    return SimpleNamespace(success=True, message="", value=value)


def refused(reason: str) -> SimpleNamespace:
    return SimpleNamespace(success=False, message=reason)


def caller(client: FakeClient, attempts: int = 3, aborting: threading.Event | None = None,
           servers: Iterator[int] | None = None) -> RetryingCaller:
    warnings: list[str] = []
    made = RetryingCaller(
        "tactile/probe",
        client,
        RetryPolicy(60.0, attempts, 0.0),
        lambda future, timeout_s: future.done(),
        aborting or threading.Event(),
        warnings.append,
        servers=None if servers is None else servers.__next__,
    )
    made.warnings = warnings
    return made


def test_failure_sorts_every_outcome_of_a_call() -> None:
    assert failure(None, False, 2.0) == "not available"
    assert failure(FakeFuture(done=False), False, 2.0) == "did not answer within 2.0 s"
    assert failure(FakeFuture(error=RuntimeError("gone")), True, 2.0) == "call failed: gone"
    assert failure(FakeFuture(refused("bottomed out")), True, 2.0) == "bottomed out"
    assert failure(FakeFuture(ok(1)), True, 2.0) is None


def test_a_call_is_retried_until_it_succeeds_and_gives_up_with_the_last_reason() -> None:
    client = FakeClient(
        [FakeFuture(refused("object not loaded yet")), FakeFuture(done=False), FakeFuture(ok(5))]
    )
    retrying = caller(client)
    assert retrying.call("request").value == 5
    assert len(client.calls) == 3 and client.removed == 1  # the timed-out request was withdrawn
    assert retrying.warnings == [
        "attempt 1/3: tactile/probe: object not loaded yet",
        "attempt 2/3: tactile/probe: did not answer within 60.0 s",
    ]
    failing = caller(FakeClient([FakeFuture(refused("bad point"))] * 2), attempts=2)
    with pytest.raises(EpisodeAbortedError, match="tactile/probe: bad point"):
        failing.call("request")
    with pytest.raises(EpisodeAbortedError, match="not available"):
        caller(FakeClient([], available=False), attempts=1).call("request")


def test_queued_answers_keep_their_order_and_a_failed_one_is_called_again() -> None:
    client = FakeClient(
        [
            FakeFuture(ok(0)),
            FakeFuture(refused("busy")),
            FakeFuture(ok(2)),
            FakeFuture(ok(3)),
            FakeFuture(ok(1)),
        ]
    )
    answers = [answer.value for answer in caller(client).answers(["r0", "r1", "r2", "r3"], depth=3)]
    assert answers == [0, 1, 2, 3]
    assert client.calls == ["r0", "r1", "r2", "r3", "r1"]  # r1 queued, refused, called again


@pytest.mark.parametrize(("counts", "how"), [
    ([1, 1, 0, 1], "the dead server's lease ended first"),
    ([1, 1, 2, 2], "the respawned server came up first"),
])
def test_a_request_lost_with_its_server_is_sent_again_at_once(counts: list[int], how: str) -> None:
    """Counts: servers at sending, at the first check, at the second; then at the second sending."""
    client = FakeClient([FakeFuture(done=False), FakeFuture(ok(4))])
    retrying = caller(client, servers=iter(counts + [counts[-1]] * 5))
    started = time.monotonic()
    assert retrying.call("request").value == 4, how
    assert time.monotonic() - started < 1.0, "it must not wait out the 60 s time-out"
    assert client.calls == ["request", "request"] and client.removed == 1
    assert retrying.warnings == ["attempt 1/3: tactile/probe: lost: its server went away (a crash?)"]


def test_queued_requests_lost_with_their_server_are_all_sent_again() -> None:
    lost = [FakeFuture(done=False) for _ in range(3)]
    client = FakeClient([*lost, FakeFuture(ok(0)), FakeFuture(ok(1)), FakeFuture(ok(2))])
    answers = caller(client, servers=iter([1, 1, 1, 0] + [1] * 20)).answers(["r0", "r1", "r2"], depth=3)
    assert [answer.value for answer in answers] == [0, 1, 2]
    assert client.calls == ["r0", "r1", "r2", "r0", "r1", "r2"] and client.removed == 3


def test_an_abort_stops_the_next_call() -> None:
    aborting = threading.Event()
    aborting.set()
    with pytest.raises(EpisodeAbortedError, match="another modality aborted"):
        caller(FakeClient([FakeFuture(ok(1))]), aborting=aborting).call("request")


def test_the_configs_defaults_are_the_studys_counts_and_bad_values_are_refused() -> None:
    config = OrchestratorConfig()
    assert config.counts == {"attention": SampleCounts(4, 4), "random": SampleCounts(6, 6),
                             "adaptive": SampleCounts(4, 4)}
    assert config.strategies == ("attention", "random")  # adaptive runs when asked for
    assert config.queue_depth == 3 and OrchestratorConfig(concurrent_sensing=False).queue_depth == 1
    with pytest.raises(ValueError, match="max_attempts"):
        OrchestratorConfig(max_attempts=0)


def test_an_adaptive_budget_of_zero_is_refused_with_a_clear_message() -> None:
    with pytest.raises(ValueError) as error:
        OrchestratorConfig(strategies=("adaptive",), adaptive_max_probes=0)
    assert str(error.value) == ("adaptive_max_probes must be >= 1: an episode without a probe cannot decide "
                                "(got 0)")
    with pytest.raises(ValueError, match="probe costs must be positive"):
        OrchestratorConfig(cost_touch_s=0.0)
    with pytest.raises(ValueError, match="needs wait_for_decision"):
        OrchestratorConfig(strategies=("adaptive",), wait_for_decision=False)
