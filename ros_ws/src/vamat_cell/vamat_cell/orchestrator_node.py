"""The orchestrator: runs the cell's episodes through the sensing services and publishes samples.

An episode loads an object, asks the attention node for a plan (attention or random), captures
views at the planned viewpoints, probes touch and strikes audio at the planned points, publishes
every result as a ``Sample``, and waits for the fused decision. The episode loop runs in its
own thread and calls services asynchronously, while an executor in another thread serves the
responses; a failed call is retried a bounded number of times, then the episode is aborted with
the reason and the run goes on with the next one. With ``concurrent_sensing`` the three
modalities are sensed at once (each sensor's requests in order), as separate sensor nodes allow;
without it one request runs at a time, as a single arm carrying every sensor would. With
``start_on_trigger`` each episode waits until ``orchestrator/start_episode`` is called: a person
puts the object in front of real sensors first, or a benchmark does its own work in between.
"""

from __future__ import annotations

import threading
import time
from collections import deque
from collections.abc import Callable, Iterator
from concurrent.futures import FIRST_EXCEPTION, ThreadPoolExecutor, wait
from dataclasses import dataclass
from typing import Any

import rclpy
from rclpy.callback_groups import ReentrantCallbackGroup
from rclpy.duration import Duration
from rclpy.executors import Executor, ExternalShutdownException, ShutdownException, SingleThreadedExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter, parameter_value_to_python
from rclpy.parameter_client import AsyncParameterClient
from rclpy.publisher import Publisher
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from rclpy.task import Future
from std_srvs.srv import Trigger

from vamat_cell import conversions
from vamat_cell.core.episodes import EpisodeSpec, SampleCounts, plan_episodes
from vamat_cell.core.topic_selection import TopicFilter
from vamat_msgs.msg import EpisodeEvent, MaterialDecision, Sample
from vamat_msgs.srv import CaptureView, ImpactProbe, ListObjects, LoadObject, PlanSampling, TactileProbe

MODALITIES = (Sample.MODALITY_VISION, Sample.MODALITY_TOUCH, Sample.MODALITY_AUDIO)
#: Episode events and samples are latched: a subscriber whose side of the DDS match completes
#: after a message was sent (a classifier or the fusion node under load) still gets it, where a
#: volatile one would lose it (vamat_classify.latched_inputs).
LATCHED_QOS = QoSProfile(depth=50, reliability=ReliabilityPolicy.RELIABLE,
                         durability=DurabilityPolicy.TRANSIENT_LOCAL)


class EpisodeAbortedError(RuntimeError):
    """A service kept failing; the message says which and why."""


@dataclass(frozen=True)
class OrchestratorConfig:
    object_ids: tuple[str, ...]
    strategies: tuple[str, ...]
    counts: dict[str, SampleCounts]
    run_seed: int
    touch_force_n: float
    strike_force_n: float
    service_timeout_s: float
    max_attempts: int
    retry_delay_s: float
    concurrent_sensing: bool
    requests_in_flight: int
    wait_for_decision: bool
    decision_timeout_s: float
    wait_for_subscribers_s: float
    recorder_node: str
    fusion_node: str
    start_on_trigger: bool

    def validate(self) -> None:
        if self.max_attempts < 1 or self.retry_delay_s < 0 or self.requests_in_flight < 1:
            raise ValueError("max_attempts and requests_in_flight must be >= 1, retry_delay_s >= 0")
        if min(self.touch_force_n, self.strike_force_n, self.service_timeout_s) <= 0:
            raise ValueError("forces and timeouts must be positive")


class OrchestratorNode(Node):
    """Runs every planned episode once, then reports and (optionally) shuts the node down."""

    def __init__(self) -> None:
        super().__init__("orchestrator")
        self.config = self._read_config()
        group = ReentrantCallbackGroup()
        self._service_clients = {
            srv: self.create_client(srv_type, srv, callback_group=group)
            for srv, srv_type in [("scene/list_objects", ListObjects), ("scene/load_object", LoadObject),
                                  ("attention/plan", PlanSampling), ("camera/capture", CaptureView),
                                  ("tactile/probe", TactileProbe), ("impact_audio/probe", ImpactProbe)]
        }
        self._episode_pub = self.create_publisher(EpisodeEvent, "cell/episode", LATCHED_QOS)
        self._sample_pubs = {m: self.create_publisher(Sample, f"cell/samples/{m}", LATCHED_QOS)
                             for m in MODALITIES}
        self._decisions: dict[str, MaterialDecision] = {}
        self._decision_arrived = threading.Condition()
        self.create_subscription(MaterialDecision, "fusion/decision", self._on_decision, 50,
                                 callback_group=group)
        self.summary: list[tuple[EpisodeSpec, str]] = []
        self._sensing = ThreadPoolExecutor(max_workers=len(MODALITIES), thread_name_prefix="sensing")
        self._aborting = threading.Event()  # set when one modality of the episode gave up
        self._waiting_episode: str | None = None  # the episode that waits for orchestrator/start_episode
        self._triggered = threading.Event()
        if self.config.start_on_trigger:
            self.create_service(Trigger, "orchestrator/start_episode", self._on_start_episode,
                                callback_group=group)

    def _read_config(self) -> OrchestratorConfig:
        declared = {
            "object_ids": Parameter.Type.STRING_ARRAY, "strategies": Parameter.Type.STRING_ARRAY,
        }
        defaults: dict[str, Any] = {
            "attention_views": 4, "attention_points": 4, "random_views": 6, "random_points": 6,
            "run_seed": 0, "touch_force_n": 10.0, "strike_force_n": 5.0, "service_timeout_s": 60.0,
            "max_attempts": 8, "retry_delay_s": 0.05, "concurrent_sensing": True,
            "requests_in_flight": 3,
            "wait_for_decision": True, "decision_timeout_s": 60.0,
            "wait_for_subscribers_s": 10.0, "recorder_node": "recorder", "fusion_node": "fusion",
            "start_on_trigger": False,
        }
        for name, kind in declared.items():
            self.declare_parameter(name, kind)
        for name, default in defaults.items():
            self.declare_parameter(name, default)
        value = {name: self.get_parameter(name).value for name in [*declared, *defaults]}
        config = OrchestratorConfig(
            object_ids=tuple(object_id for object_id in value["object_ids"] or () if object_id),
            strategies=tuple(value["strategies"] or ("attention", "random")),
            counts={"attention": SampleCounts(value["attention_views"], value["attention_points"]),
                    "random": SampleCounts(value["random_views"], value["random_points"])},
            run_seed=value["run_seed"], touch_force_n=value["touch_force_n"],
            strike_force_n=value["strike_force_n"], service_timeout_s=value["service_timeout_s"],
            max_attempts=value["max_attempts"], retry_delay_s=value["retry_delay_s"],
            concurrent_sensing=value["concurrent_sensing"], requests_in_flight=value["requests_in_flight"],
            wait_for_decision=value["wait_for_decision"],
            decision_timeout_s=value["decision_timeout_s"],
            wait_for_subscribers_s=value["wait_for_subscribers_s"],
            recorder_node=value["recorder_node"], fusion_node=value["fusion_node"],
            start_on_trigger=value["start_on_trigger"],
        )
        config.validate()
        return config

    def run(self, spinning: SpinningThread) -> int:
        """Run every episode (``spinning`` serves our callbacks); return the process exit code."""
        self._spinning = spinning
        try:
            objects = self._call("scene/list_objects", ListObjects.Request())
        except EpisodeAbortedError as error:
            self.get_logger().error(f"cannot list the objects: {error}")
            return 1
        object_ids = list(self.config.object_ids) or list(objects.object_ids)
        missing = sorted(set(object_ids) - set(objects.object_ids))
        if missing:
            self.get_logger().error(f"objects not in the scene's set: {missing}")
            return 2
        episodes = plan_episodes(object_ids, list(self.config.strategies), self.config.counts,
                                 self.config.run_seed)
        self._wait_for_listeners()
        for number, spec in enumerate(episodes, start=1):
            if self.config.start_on_trigger:
                self._wait_for_trigger(spec, f"episode {number}/{len(episodes)}")
            self.get_logger().info(f"episode {number}/{len(episodes)}: {spec.episode_id}")
            self.summary.append((spec, self._run_episode(spec)))
        aborted = sum(1 for _, outcome in self.summary if outcome.startswith("aborted"))
        self.get_logger().info(f"run finished: {len(episodes) - aborted} episodes ended, {aborted} aborted")
        return 0

    def _wait_for_trigger(self, spec: EpisodeSpec, which: str) -> None:
        """Block until orchestrator/start_episode starts ``spec`` (raise on shutdown)."""
        self._triggered.clear()
        self._waiting_episode = spec.episode_id
        self.get_logger().info(f"{which} ({spec.episode_id}) waits for orchestrator/start_episode")
        while not self._triggered.wait(timeout=0.1):
            if not self.context.ok():
                raise ExternalShutdownException()

    def _on_start_episode(self, request: Trigger.Request, response: Trigger.Response) -> Trigger.Response:
        waiting, self._waiting_episode = self._waiting_episode, None  # one executor thread: no race
        if waiting is None:
            response.success = False
            response.message = "no episode is waiting to start (one is running, or the run is over)"
        else:
            response.success, response.message = True, f"starting {waiting}"
            self._triggered.set()
        return response

    def _wait_for_listeners(self) -> None:
        """Wait (bounded) until the recorder, the fusion node and the classifiers listen, matched.

        Nodes discover new topics after a while; an episode started before the recorder listens
        would be missing from the bag (its ground truth, its service calls), one whose events the
        fusion node or whose samples a classifier missed is decided without them. The recorder is
        awaited on our own topics and on every topic with a publisher that its parameters say it
        records; with ``wait_for_decision`` the fusion node on ``cell/episode`` and, for each
        modality it fuses, a classifier (a subscriber other than the recorder) on its samples.
        Our own writers must also have matched every subscriber we see: a message written before
        its writer matched a reader reaches that reader only through DDS's late-joiner path, which
        Fast DDS does not always take (eProsima/Fast-DDS#3822); once matched, our latched topics
        reach a reader whose side of the match lags through the reliable protocol.
        """
        recorded = self._recorder_topic_filter() if self.config.recorder_node else None
        deciding = self.config.wait_for_decision and bool(self.config.fusion_node)
        fused = self._fused_modalities() if deciding else ()
        own = {p.topic_name: p for p in [self._episode_pub, *self._sample_pubs.values()]}
        deadline = time.monotonic() + self.config.wait_for_subscribers_s
        while True:
            wanted = []
            if recorded is not None:
                graph_topics = [topic for topic, types in self.get_topic_names_and_types() if len(types) == 1
                                and recorded.accepts(topic) and self.count_publishers(topic)]
                wanted += [(topic, self.config.recorder_node) for topic in {*own, *graph_topics}]
            if deciding:
                wanted.append((self._episode_pub.topic_name, self.config.fusion_node))
            unheard = [(topic, node) for topic, node in wanted if not self._heard_by(topic, node)]
            unheard += [(self._sample_pubs[m].topic_name, "a classifier") for m in fused
                        if not self._heard_by_other_than(self._sample_pubs[m].topic_name,
                                                         self.config.recorder_node)]
            unmatched = [topic for topic, publisher in own.items() if not self._matched_all(publisher)]
            if not unheard and not unmatched:
                return
            if time.monotonic() > deadline:
                self.get_logger().warning(f"not subscribed yet (topic, node): {sorted(unheard)}; not matched "
                                          f"yet: {sorted(unmatched)}; starting anyway")
                return
            time.sleep(0.05)

    def _recorder_topic_filter(self) -> TopicFilter:
        """Which topics the recorder records, from its parameters (every topic when they cannot be read)."""
        values = self._remote_parameters(self.config.recorder_node, ("exclude_topics", "include_hidden"))
        if values is None:
            return TopicFilter()
        exclude, include_hidden = values
        return TopicFilter(tuple(exclude or ()), bool(include_hidden))

    def _fused_modalities(self) -> tuple[str, ...]:
        """The modalities the fusion node fuses, from its parameters (every one when they cannot be read)."""
        values = self._remote_parameters(self.config.fusion_node, ("modalities",))
        fused = tuple(values[0] or ()) if values is not None else MODALITIES
        return tuple(m for m in fused if m in self._sample_pubs)

    def _remote_parameters(self, node_name: str, names: tuple[str, ...]) -> list[Any] | None:
        """Return a remote node's parameters, or None (with a warning) when they cannot be read."""
        client = AsyncParameterClient(self, node_name)
        timeout_s = self.config.wait_for_subscribers_s
        try:
            if not client.wait_for_services(timeout_sec=timeout_s):
                raise TimeoutError("its parameter services did not appear")
            return [self._remote_parameter(client, name, timeout_s) for name in names]
        except TimeoutError as error:
            self.get_logger().warning(f"cannot read the parameters of '{node_name}' ({error}); "
                                      "waiting as if they were the defaults")
            return None

    def _remote_parameter(self, client: AsyncParameterClient, name: str, timeout_s: float) -> Any:
        """Return a remote node's parameter; None when it is declared without a value (or not at all).

        One name per request: a parameter without a value empties the answer for every name asked.
        """
        future = client.get_parameters([name])
        if not self._spinning.wait_for(future, timeout_s):
            raise TimeoutError(f"no answer for '{name}' within {timeout_s} s")
        values = future.result().values
        return parameter_value_to_python(values[0]) if values else None

    def _heard_by(self, topic: str, node_name: str) -> bool:
        return any(info.node_name == node_name for info in self.get_subscriptions_info_by_topic(topic))

    def _heard_by_other_than(self, topic: str, node_name: str) -> bool:
        return any(info.node_name != node_name for info in self.get_subscriptions_info_by_topic(topic))

    def _matched_all(self, publisher: Publisher) -> bool:
        """Whether our writer has matched every subscriber of its topic that the graph shows us."""
        seen = self.get_subscriptions_info_by_topic(publisher.topic_name)
        return publisher.get_subscription_count() >= len(seen)

    def _run_episode(self, spec: EpisodeSpec) -> str:
        counts = dict.fromkeys(MODALITIES, 0)
        self._aborting.clear()  # a new episode: an earlier one's abort no longer applies
        self._publish_event(spec, EpisodeEvent.START, counts, "")
        try:
            self._call("scene/load_object", LoadObject.Request(object_id=spec.object_id))
            plan = self._call("attention/plan", PlanSampling.Request(
                episode_id=spec.episode_id, strategy=spec.strategy, n_views=spec.counts.n_views,
                n_points=spec.counts.n_points, seed=spec.seed, object_id=spec.object_id))
            self._sense(spec, plan, counts)
        except EpisodeAbortedError as error:
            self.get_logger().warning(f"{spec.episode_id} aborted: {error}")
            self._publish_event(spec, EpisodeEvent.ABORT, counts, str(error))
            return f"aborted: {error}"
        self._publish_event(spec, EpisodeEvent.END, counts, "")
        if not self.config.wait_for_decision:
            return "ended"
        decision = self._wait_for_decision(spec.episode_id)
        return f"decided {decision.predicted}" if decision else "ended without a decision"

    def _sense(self, spec: EpisodeSpec, plan: PlanSampling.Response, counts: dict[str, int]) -> None:
        """Take every planned sample: one job per modality, run at once or one after another."""
        touch_force, strike_force = self.config.touch_force_n, self.config.strike_force_n
        inward = [conversions.inward(normal) for normal in plan.interest_points.normals]
        points = list(zip(plan.interest_points.points, inward, strict=True))
        seed = spec.sample_seed
        vision = [CaptureView.Request(camera_pose=pose, seed=seed(Sample.MODALITY_VISION, index),
                                      object_id=spec.object_id)
                  for index, pose in enumerate(plan.viewpoints.poses)]
        touch = [TactileProbe.Request(point=point, direction=direction, force_n=touch_force,
                                      seed=seed(Sample.MODALITY_TOUCH, index), object_id=spec.object_id)
                 for index, (point, direction) in enumerate(points)]
        audio = [ImpactProbe.Request(point=point, direction=direction, force_n=strike_force,
                                     seed=seed(Sample.MODALITY_AUDIO, index), object_id=spec.object_id)
                 for index, (point, direction) in enumerate(points)]
        jobs: list[Callable[[], None]] = [
            lambda: self._take_samples(spec, "camera/capture", vision, counts, lambda index, view: (
                conversions.vision_sample(spec, index, view.pose.pose, view.color, self._now()))),
            lambda: self._take_samples(spec, "tactile/probe", touch, counts, lambda index, answer: (
                conversions.probe_sample(spec, index, Sample.MODALITY_TOUCH, *points[index], touch_force,
                                         self._now(), image=answer.image))),
            lambda: self._take_samples(spec, "impact_audio/probe", audio, counts, lambda index, answer: (
                conversions.probe_sample(spec, index, Sample.MODALITY_AUDIO, *points[index], strike_force,
                                         self._now(), audio=answer.audio))),
        ]
        if not self.config.concurrent_sensing:
            for job in jobs:
                job()
            return
        futures = [self._sensing.submit(job) for job in jobs]
        done, _ = wait(futures, return_when=FIRST_EXCEPTION)
        failed = [future.exception() for future in done if future.exception() is not None]
        if failed:
            self._aborting.set()  # the other modalities stop before their next call
            wait(futures)
            raise failed[0]

    def _take_samples(self, spec: EpisodeSpec, service: str, requests: list[Any], counts: dict[str, int],
                      to_sample: Callable[[int, Any], Sample]) -> None:
        """Call ``service`` with every request in order and publish each answer as a Sample."""
        for index, answer in enumerate(self._answers(service, requests)):
            sample = to_sample(index, answer)
            self._publish_sample(sample)
            counts[sample.modality] += 1

    def _answers(self, service: str, requests: list[Any]) -> Iterator[Any]:
        """Yield each request's successful response, in order.

        With concurrent sensing up to ``requests_in_flight`` requests wait at the server, so that
        it never idles while the orchestrator handles an answer; a request whose queued call
        failed (or timed out) is called again under ``_call``'s retry policy.
        """
        depth = self.config.requests_in_flight if self.config.concurrent_sensing else 1
        if depth <= 1:
            yield from (self._call(service, request) for request in requests)
            return
        client = self._service_clients[service]
        waiting = iter(requests)
        queued: deque[tuple[Any, Any]] = deque()  # (request, its future; None: call it again)

        def top_up() -> None:
            while len(queued) < depth and (request := next(waiting, None)) is not None:
                queued.append((request, client.call_async(request) if client.service_is_ready() else None))

        top_up()
        while queued:
            request, future = queued.popleft()
            answer = self._queued_answer(service, future)
            if answer is None and future is not None and not future.done():  # timed out: the server is gone
                for index, (other, other_future) in enumerate(queued):
                    if other_future is not None:
                        client.remove_pending_request(other_future)
                    queued[index] = (other, None)
            top_up()
            yield answer if answer is not None else self._call(service, request)

    def _queued_answer(self, service: str, future: Any) -> Any | None:
        """Return the successful response of a queued call, or None (with a warning) to call again."""
        if future is None:
            return None
        if self._aborting.is_set():
            raise EpisodeAbortedError(f"{service} not called: another modality aborted the episode")
        if not self._spinning.wait_for(future, self.config.service_timeout_s):
            self._service_clients[service].remove_pending_request(future)
            reason = f"did not answer within {self.config.service_timeout_s} s"
        elif future.result() is None:
            reason = f"call failed: {future.exception()}"
        elif not getattr(future.result(), "success", True):
            reason = future.result().message
        else:
            return future.result()
        self.get_logger().warning(f"queued {service} request: {reason}; calling it again")
        return None

    def _call(self, service: str, request: Any) -> Any:
        """Call a service until it answers success, at most max_attempts times."""
        client = self._service_clients[service]
        reason = ""
        for attempt in range(1, self.config.max_attempts + 1):
            if self._aborting.is_set():
                raise EpisodeAbortedError(f"{service} not called: another modality aborted the episode")
            if not client.wait_for_service(timeout_sec=self.config.service_timeout_s):
                reason = f"{service} is not available"
            else:
                future = client.call_async(request)
                if not self._spinning.wait_for(future, self.config.service_timeout_s):
                    client.remove_pending_request(future)
                    reason = f"{service} did not answer within {self.config.service_timeout_s} s"
                elif future.result() is None:
                    reason = f"{service} call failed: {future.exception()}"
                elif not getattr(future.result(), "success", True):
                    reason = f"{service}: {future.result().message}"
                else:
                    return future.result()
            self.get_logger().warning(f"attempt {attempt}/{self.config.max_attempts}: {reason}")
            if attempt < self.config.max_attempts:
                # Back off exponentially: an object not yet announced to a node takes milliseconds,
                # a respawning node is awaited by wait_for_service above.
                time.sleep(self.config.retry_delay_s * 2 ** (attempt - 1))
        raise EpisodeAbortedError(reason)

    def _wait_for_decision(self, episode_id: str) -> MaterialDecision | None:
        deadline = time.monotonic() + self.config.decision_timeout_s
        with self._decision_arrived:
            while episode_id not in self._decisions:
                remaining = deadline - time.monotonic()
                if remaining <= 0 or not self._decision_arrived.wait(remaining):
                    self.get_logger().warning(f"no decision for {episode_id} within "
                                              f"{self.config.decision_timeout_s} s")
                    return None
            return self._decisions[episode_id]

    def _on_decision(self, msg: MaterialDecision) -> None:
        with self._decision_arrived:
            self._decisions[msg.episode_id] = msg
            self._decision_arrived.notify_all()

    def _publish_sample(self, sample: Sample) -> None:
        self._sample_pubs[sample.modality].publish(sample)

    def _publish_event(self, spec: EpisodeSpec, event: int, counts: dict[str, int], message: str) -> None:
        self._episode_pub.publish(conversions.episode_event(spec, event, counts, message, self._now()))

    def flush(self, timeout_s: float = 5.0) -> None:
        """Wait until subscribers (the recorder) acknowledged every published event and sample."""
        for publisher in [self._episode_pub, *self._sample_pubs.values()]:
            publisher.wait_for_all_acked(Duration(seconds=timeout_s))

    def _now(self) -> Any:
        return self.get_clock().now().to_msg()

    def destroy_node(self) -> None:
        self._aborting.set()
        self._sensing.shutdown(wait=True, cancel_futures=True)
        super().destroy_node()


class SpinningThread:
    """Spins an executor in a thread of its own; other threads wait here for its futures.

    A waiting thread is woken after every callback the executor ran and looks at its future.
    A done callback on the future would cost more: rclpy runs each as one more task, one more
    executor wake (about 1 ms of CPU), for every service answer.
    """

    def __init__(self, executor: Executor) -> None:
        self._executor = executor
        self._progress = threading.Condition()
        self._stopping = threading.Event()  # spin_once returns at once after executor.shutdown()
        self._thread = threading.Thread(target=self._spin, name="executor", daemon=True)

    def start(self, node: Node) -> None:
        self._executor.add_node(node)
        self._thread.start()

    def _spin(self) -> None:
        try:
            while self._executor.context.ok() and not self._stopping.is_set():
                self._executor.spin_once(timeout_sec=0.1)
                with self._progress:
                    self._progress.notify_all()
        except (ShutdownException, ExternalShutdownException):
            pass
        except Exception:
            # A context shut down while the executor built its wait set raises an rcl error.
            if self._executor.context.ok():
                raise

    def wait_for(self, future: Future, timeout_s: float) -> bool:
        """Block this (non-executor) thread until ``future`` is done; False on time-out."""
        with self._progress:
            return self._progress.wait_for(future.done, timeout_s)

    def stop(self) -> None:
        self._stopping.set()
        self._executor.shutdown()
        if self._thread.is_alive():
            self._thread.join(timeout=5)


def main(args: list[str] | None = None) -> None:
    rclpy.init(args=args)
    node = None
    spinning = SpinningThread(SingleThreadedExecutor())  # its callbacks are short: answers, decisions
    exit_code = 0
    try:
        node = OrchestratorNode()
        spinning.start(node)
        exit_code = node.run(spinning)
        node.flush()
    except (KeyboardInterrupt, ExternalShutdownException):
        exit_code = 130
    finally:
        spinning.stop()
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
    raise SystemExit(exit_code)
