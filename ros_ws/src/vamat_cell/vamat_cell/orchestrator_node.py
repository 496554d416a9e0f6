"""The orchestrator: runs the cell's episodes through the sensing services and publishes samples.

An episode loads an object, asks the attention node for a plan (attention or random), captures
views at the planned viewpoints, probes touch and strikes audio at the planned points, publishes
every result as a ``Sample``, and waits for the fused decision (``core.episode_runner``). An
adaptive episode probes the attention plan's candidates one at a time, each chosen on the
fusion's posterior of the samples so far (``fusion/posterior``), and records every decision on
``cell/adaptive/steps`` (``core.adaptive_episode``). The
episodes run in the main thread and call services asynchronously, while an executor in another
thread serves the responses; a failed call is retried a bounded number of times
(``core.service_calls``; a request lost to a crashed server is sent again as soon as the
server is back), then the episode is aborted with the reason and the run goes on with the next
one. With ``concurrent_sensing`` the three modalities are sensed at once (each sensor's
requests in order), as separate sensor nodes allow; without it one request runs at a time, as a
single arm carrying every sensor would. With ``start_on_trigger`` each episode waits until
``orchestrator/start_episode`` is called: a person puts the object in front of real sensors
first, or a benchmark does its own work in between.

This node only adapts: it builds the requests and samples, and implements ``CellSensing``.
"""

from __future__ import annotations

import functools
import sys
import threading
import time
from collections.abc import Iterable, Iterator, Mapping
from typing import Any

from rclpy.callback_groups import ReentrantCallbackGroup
from rclpy.duration import Duration
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node
from std_srvs.srv import Trigger

from vamat_cell import conversions
from vamat_cell.core.adaptive_episode import PosteriorView, Step
from vamat_cell.core.decisions import DecisionBoard
from vamat_cell.core.episode_runner import EpisodeOutcome, EpisodeRunner, run_summary
from vamat_cell.core.episodes import EpisodeSpec, plan_episodes
from vamat_cell.core.orchestrator_config import OrchestratorConfig
from vamat_cell.core.service_calls import EpisodeAbortedError, RetryingCaller
from vamat_cell.graph_readiness import Listeners, endpoints, wait_for_listeners
from vamat_classify.core.adaptive import AdaptiveConfig
from vamat_common.nodes import NodeJob, declare_parameters, spin_node
from vamat_common.parameters import config_from_parameters, parameter_table
from vamat_common.qos import CELL_STREAM, SERVICES, VOTES_INPUT
from vamat_common.spinning import SpinningThread
from vamat_common.vocabulary import MODALITIES, EpisodeEventKind, Modality
from vamat_msgs.msg import AdaptiveStep, EpisodeEvent, MaterialDecision, MaterialPosterior, Sample
from vamat_msgs.srv import CaptureView, ImpactProbe, ListObjects, LoadObject, PlanSampling, TactileProbe

#: The service type that senses each modality (``Modality.sensing`` names the service and the type).
SENSING_TYPES = {Modality.VISION: CaptureView, Modality.TOUCH: TactileProbe, Modality.AUDIO: ImpactProbe}
#: The services an episode calls, with their types.
SERVICE_TYPES = {
    "scene/list_objects": ListObjects,
    "scene/load_object": LoadObject,
    "attention/plan": PlanSampling,
    **{modality.sensing.service: srv_type for modality, srv_type in SENSING_TYPES.items()},
}


class OrchestratorNode(Node):
    """Runs every planned episode once, then reports and (optionally) shuts the node down."""

    def __init__(self, spinning: SpinningThread) -> None:
        super().__init__("orchestrator")
        values = declare_parameters(self, parameter_table(OrchestratorConfig))
        values["object_ids"] = [object_id for object_id in values["object_ids"] if object_id]
        self.config: OrchestratorConfig = config_from_parameters(OrchestratorConfig, values)
        self._spinning = spinning
        self.runner = EpisodeRunner(
            self,
            concurrent_sensing=self.config.concurrent_sensing,
            wait_for_decision=self.config.wait_for_decision,
            warn=self.get_logger().warning,
            adaptive=self.config.adaptive,
        )
        group = ReentrantCallbackGroup()
        self._callers = self._service_callers(group)
        self._episode_pub = self.create_publisher(EpisodeEvent, "cell/episode", CELL_STREAM)
        self._sample_pubs = {
            m: self.create_publisher(Sample, m.sample_topic, CELL_STREAM) for m in MODALITIES
        }
        self._step_pub = self.create_publisher(AdaptiveStep, "cell/adaptive/steps", CELL_STREAM)
        self._decisions = DecisionBoard()
        self._posteriors = DecisionBoard()  # keyed by episode and counts (posterior_key)
        spinning.on_stop(self._decisions.close)  # a signal's shutdown ends the wait for a decision
        spinning.on_stop(self._posteriors.close)
        self._deciders_at_start: frozenset[bytes] = frozenset()  # the fusion nodes when the episode began
        self._listening: dict[str, frozenset[bytes]] = {}  # the listeners' subscriptions we waited for
        self.create_subscription(
            MaterialDecision,
            "fusion/decision",
            lambda msg: self._decisions.post(msg.episode_id, msg),
            VOTES_INPUT,
            callback_group=group,
        )
        self.create_subscription(
            MaterialPosterior,
            "fusion/posterior",
            lambda msg: self._posteriors.post(
                posterior_key(msg.episode_id, (msg.n_vision, msg.n_touch, msg.n_audio)), msg),
            VOTES_INPUT,
            callback_group=group,
        )
        self._waiting_episode: str | None = None  # the episode that waits for orchestrator/start_episode
        self._triggered = threading.Event()
        if self.config.start_on_trigger:
            self.create_service(
                Trigger, "orchestrator/start_episode", self._on_start_episode, qos_profile=SERVICES,
                callback_group=group,
            )

    def _service_callers(self, group: ReentrantCallbackGroup) -> dict[str, RetryingCaller]:
        """One retrying caller per service an episode calls (``SERVICE_TYPES``)."""
        clients = {name: self.create_client(srv_type, name, qos_profile=SERVICES, callback_group=group)
                   for name, srv_type in SERVICE_TYPES.items()}
        return {
            name: RetryingCaller(
                name,
                client,
                self.config.retry_policy,
                self._spinning.wait_for,
                self.runner.aborting,
                self.get_logger().warning,
                servers=functools.partial(self.count_services, client.srv_name),
            )
            for name, client in clients.items()
        }

    def run(self) -> int:
        """Run every episode; return the process exit code."""
        try:
            objects = self._callers["scene/list_objects"].call(ListObjects.Request())
        except EpisodeAbortedError as error:
            self.get_logger().error(f"cannot list the objects: {error}")
            return 1
        object_ids = list(self.config.object_ids) or list(objects.object_ids)
        missing = sorted(set(object_ids) - set(objects.object_ids))
        if missing:
            self.get_logger().error(f"objects not in the scene's set: {missing}")
            return 2
        episodes = plan_episodes(
            object_ids, list(self.config.strategies), self.config.counts, self.config.run_seed
        )
        self._wait_for_listeners()
        outcomes: list[EpisodeOutcome] = []
        for number, spec in enumerate(episodes, start=1):
            if self.config.start_on_trigger:
                self._wait_for_trigger(spec, f"episode {number}/{len(episodes)}")
            self._wait_for_replaced_listeners()
            self.get_logger().info(f"episode {number}/{len(episodes)}: {spec.episode_id}")
            outcomes.append(self.runner.run(spec))
        self.get_logger().info(run_summary(outcomes))
        return 0

    def _wait_for_listeners(self) -> None:
        """Wait until the recorder, the fusion node and the classifiers listen (``graph_readiness``)."""
        wait_for_listeners(
            self,
            self._spinning,
            [self._episode_pub, *self._sample_pubs.values()],
            self._sample_pubs,
            Listeners(
                self.config.recorder_node,
                self.config.fusion_node if self.config.wait_for_decision else "",
                self.config.wait_for_subscribers_s,
            ),
        )
        self._listening = self._listener_endpoints()

    def _listener_endpoints(self) -> dict[str, frozenset[bytes]]:
        """The subscriptions to ``cell/episode`` of the recorder and the fusion node, by node."""
        names = [self.config.recorder_node, self.config.fusion_node if self.config.wait_for_decision else ""]
        infos = self.get_subscriptions_info_by_topic(self._episode_pub.topic_name)
        return {name: endpoints(infos, name) for name in names if name}

    def _wait_for_replaced_listeners(self) -> None:
        """After a crash of the recorder or the fusion node, wait for the respawned one before the
        next episode: a recorder missing would lose the episode's sensor streams and service events,
        a fusion node missing its START its decision. The old node is awaited out of the graph
        first (its lease), because until then its subscriptions make every topic look heard."""
        now = self._listener_endpoints()
        replaced = {name: old for name, old in self._listening.items() if now[name] != old}
        if not replaced:
            return
        self.get_logger().warning(f"{' and '.join(replaced)} changed (a crash?): waiting for "
                                  "the new one before the next episode")
        deadline = time.monotonic() + self.config.wait_for_subscribers_s
        while time.monotonic() < deadline and any(
                old & self._listener_endpoints()[name] for name, old in replaced.items()):
            time.sleep(0.05)
        self._wait_for_listeners()

    # CellSensing: what an episode does in the graph.

    def load_object(self, spec: EpisodeSpec) -> None:
        self._callers["scene/load_object"].call(LoadObject.Request(object_id=spec.object_id))

    def plan(self, spec: EpisodeSpec) -> PlanSampling.Response:
        return self._callers["attention/plan"].call(
            PlanSampling.Request(
                episode_id=spec.episode_id,
                strategy=spec.plan_strategy,
                n_views=spec.counts.n_views,
                n_points=spec.counts.n_points,
                seed=spec.seed,
                object_id=spec.object_id,
            )
        )

    def sample_streams(self, spec: EpisodeSpec, plan: PlanSampling.Response) -> dict[str, Iterable[Sample]]:
        """The planned captures and probes of every modality, each answer made into its Sample."""
        depth = self.config.queue_depth

        def stream(modality: str) -> Iterator[Sample]:
            """One modality's samples; a function, so that each stream keeps its own modality."""
            requests = [self._request(spec, plan, modality, index)
                        for index in range(self.candidates(plan)[modality])]
            answers = self._callers[Modality(modality).sensing.service].answers(requests, depth)
            for index, answer in enumerate(answers):
                yield self._sample(spec, plan, modality, index, answer)

        return {modality: stream(modality) for modality in MODALITIES}

    def candidates(self, plan: PlanSampling.Response) -> dict[str, int]:
        points = len(plan.interest_points.points)
        return {"vision": len(plan.viewpoints.poses), "touch": points, "audio": points}

    def probe(self, spec: EpisodeSpec, plan: PlanSampling.Response, modality: str, rank: int) -> Sample:
        caller = self._callers[Modality(modality).sensing.service]
        answer = caller.call(self._request(spec, plan, modality, rank))
        return self._sample(spec, plan, modality, rank, answer)

    def _request(self, spec: EpisodeSpec, plan: PlanSampling.Response, modality: str, index: int) -> Any:
        """The capture or probe of candidate ``index`` of the plan, seeded by the episode and index."""
        seed = spec.sample_seed(modality, index)
        if modality == "vision":
            return CaptureView.Request(camera_pose=plan.viewpoints.poses[index], seed=seed,
                                       object_id=spec.object_id)
        srv_type, force_n = ((TactileProbe, self.config.touch_force_n) if modality == "touch"
                             else (ImpactProbe, self.config.strike_force_n))
        return srv_type.Request(
            point=plan.interest_points.points[index],
            direction=conversions.inward(plan.interest_points.normals[index]),
            force_n=force_n,
            seed=seed,
            object_id=spec.object_id,
        )

    def _sample(self, spec: EpisodeSpec, plan: PlanSampling.Response, modality: str, index: int,
                answer: Any) -> Sample:
        if modality == "vision":
            return conversions.vision_sample(spec, index, answer.pose.pose, answer.color, self._now())
        point = plan.interest_points.points[index]
        direction = conversions.inward(plan.interest_points.normals[index])
        if modality == "touch":
            return conversions.probe_sample(spec, index, "touch", point, direction, self.config.touch_force_n,
                                            self._now(), image=answer.image)
        return conversions.probe_sample(spec, index, "audio", point, direction, self.config.strike_force_n,
                                        self._now(), audio=answer.audio)

    def publish_sample(self, modality: str, sample: Sample) -> None:
        self._sample_pubs[modality].publish(sample)

    def publish_event(
        self, spec: EpisodeSpec, event: EpisodeEventKind, counts: Mapping[str, int], message: str,
        stop_reason: str = "", cost_s: float = 0.0,
    ) -> None:
        if event == EpisodeEventKind.START:
            self._deciders_at_start = self._deciders()
        self._episode_pub.publish(conversions.episode_event(spec, int(event), counts, message, self._now(),
                                                            stop_reason, cost_s))

    def publish_step(self, spec: EpisodeSpec, step: Step, config: AdaptiveConfig) -> None:
        self._step_pub.publish(conversions.adaptive_step(spec, step, config, self._now()))

    def wait_for_posterior(self, episode_id: str, counts: Mapping[str, int]) -> PosteriorView:
        """Wait for the fusion's posterior of exactly ``counts``; raise EpisodeAbortedError when none
        can come (the fusion node went away) or none came within posterior_timeout_s."""
        key = posterior_key(episode_id, tuple(counts[m] for m in MODALITIES))
        msg = self._posteriors.wait(key, self.config.posterior_timeout_s, self._decider_gone())
        if self._posteriors.closed:
            raise ExternalShutdownException()
        if msg is None:
            within = f"within {self.config.posterior_timeout_s} s"
            raise EpisodeAbortedError(f"no posterior of {dict(counts)} from the fusion node {within}"
                                      + (" (it went away: a crash?)" if self._decider_gone()() else ""))
        return conversions.posterior_view(msg)

    def _decider_gone(self) -> Any:
        """A check that a fusion node of the episode's start has left the graph."""
        at_start = self._deciders_at_start
        return lambda: not at_start <= self._deciders()

    def _deciders(self) -> frozenset[bytes]:
        return endpoints(self.get_publishers_info_by_topic("fusion/decision"))

    def wait_for_decision(self, episode_id: str) -> str | None:
        """Wait for the decision; raise EpisodeAbortedError once a fusion node of the episode's start
        has left the graph (a respawned one missed the episode's votes: no decision can come)."""
        gone = self._decider_gone()
        decision = self._decisions.wait(episode_id, self.config.decision_timeout_s, gone)
        if self._decisions.closed:
            raise ExternalShutdownException()
        if decision is None and gone():
            raise EpisodeAbortedError("the fusion node went away before it decided (a crash?)")
        if decision is None:
            self.get_logger().warning(
                f"no decision for {episode_id} within {self.config.decision_timeout_s} s"
            )
            return None
        return decision.predicted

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

    def flush(self, timeout_s: float = 5.0) -> None:
        """Wait until subscribers (the recorder) acknowledged every published event and sample."""
        for publisher in [self._episode_pub, *self._sample_pubs.values()]:
            publisher.wait_for_all_acked(Duration(seconds=timeout_s))

    def _now(self) -> Any:
        return self.get_clock().now().to_msg()

    def destroy_node(self) -> None:
        self.runner.close()
        super().destroy_node()


def posterior_key(episode_id: str, counts: tuple[int, ...]) -> str:
    """The posterior board's key: an episode and its vision, touch and audio counts."""
    return f"{episode_id}/{'/'.join(str(n) for n in counts)}"


def run_episodes(node: OrchestratorNode) -> int:
    """Run every episode, then wait until the recorder has every message (an exit would drop them)."""
    exit_code = node.run()
    node.flush()
    return exit_code


def main(args: list[str] | None = None) -> int:
    # A bad parameter is a refusal to start: one line, exit code 2. One thread spins the node:
    # its callbacks are short (answers, decisions).
    return spin_node(OrchestratorNode, args, refusals={ValueError: 2}, logger_name="orchestrator",
                     job=NodeJob(run_episodes, executor=SingleThreadedExecutor))


if __name__ == "__main__":
    sys.exit(main())
