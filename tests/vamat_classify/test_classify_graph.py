"""Graph test: samples in, votes and a fused decision out; ground truth never subscribed."""

import time
from pathlib import Path

import numpy as np
import pytest
from classify_synth import synthetic_image, write_synthetic_bag
from rclpy.qos import QoSProfile, ReliabilityPolicy

from vamat_classify.checkpoint import load_checkpoint, save_checkpoint
from vamat_classify.core.dataset import object_materials, split_by_object
from vamat_classify.core.experiment import train_classifier
from vamat_classify.core.recognisers import RecogniserSpec
from vamat_classify.dataset_cache import read_bag
from vamat_common import conversions
from vamat_common.qos import CELL_STREAM
from vamat_msgs.msg import EpisodeEvent, MaterialDecision, MaterialVote, Sample

QOS = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE)


#: Every recogniser kind that trains without a prior (the prior ones save as networks, as ``tuned``).
KINDS = ("paper", "tuned", "features", "hybrid")


@pytest.fixture(scope="module")
def vision_checkpoints(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    """A vision checkpoint of every kind, each trained alone on a synthetic bag (so it is selected)."""
    folder = tmp_path_factory.mktemp("graph")
    write_synthetic_bag(folder / "bag", objects_per_material=3, samples_per_modality=2, seed=2)
    vision = read_bag(folder / "bag")["vision"]
    split = split_by_object(object_materials([vision]), n_splits=3, seed=0)
    spec = RecogniserSpec(input_size="64", epochs=1, tuned_epochs=1, batch_size=8)
    paths = {}
    for kind in KINDS:
        trained = train_classifier(vision, split, spec, kinds=(kind,))
        assert trained.payload["recogniser"] == kind
        paths[kind] = save_checkpoint(folder / f"vision-{kind}.pt", "classifier", **trained.payload)
    return paths


def wait_exit(node, timeout_s: float) -> int | None:
    deadline = time.monotonic() + timeout_s
    while node.alive() and time.monotonic() < deadline:
        time.sleep(0.1)
    return node.process.poll()


@pytest.mark.graph
def test_classifier_refuses_to_start_without_a_checkpoint(start_node) -> None:
    node = start_node("vamat_classify", "touch_classifier")
    assert wait_exit(node, 60.0) not in (None, 0), node.log()
    assert "scripts/train.py" in node.log()


@pytest.mark.graph
def test_fusion_gets_events_sent_before_it_matched_and_skips_older_ones(start_node, ros_client) -> None:
    episodes = ros_client.node.create_publisher(EpisodeEvent, "/cell/episode", CELL_STREAM)
    def end(episode_id: str) -> EpisodeEvent:
        return EpisodeEvent(episode_id=episode_id, object_id="o1", strategy="random",
                            event=EpisodeEvent.END, n_vision=1)

    episodes.publish(end("ep_before"))  # history by the time the fusion node starts
    fusion = start_node("vamat_classify", "fusion", params={"grace_s": 0.5})
    fusion.wait_for_log("fusing", 60.0)
    # As the orchestrator does: write once our side has matched. The fusion node's side may not
    # have yet; a volatile subscriber would then lose the END, a latched one gets it.
    ros_client.wait_for(lambda: episodes.get_subscription_count() >= 1, 30.0, "our writer matched fusion")
    episodes.publish(end("ep_after"))
    fusion.wait_for_log("episode ep_after ended without votes", 60.0)
    time.sleep(1.0)
    assert "ep_before" not in fusion.log()


@pytest.mark.graph
@pytest.mark.parametrize("kind", KINDS)
def test_samples_become_votes_and_a_decision(start_node, ros_client, vision_checkpoints: dict[str, Path],
                                             kind: str) -> None:
    """Every kind's checkpoint loads in the classifier node and votes the same way."""
    checkpoint = vision_checkpoints[kind]
    classifier = start_node("vamat_classify", "vision_classifier", params={"checkpoint": str(checkpoint)})
    fusion = start_node("vamat_classify", "fusion", params={"grace_s": 20.0})
    votes = ros_client.subscribe(MaterialVote, "/classify/vision/votes", QOS)
    decisions = ros_client.subscribe(MaterialDecision, "/fusion/decision", QOS)
    samples = ros_client.node.create_publisher(Sample, "/cell/samples/vision", CELL_STREAM)
    episodes = ros_client.node.create_publisher(EpisodeEvent, "/cell/episode", CELL_STREAM)
    def connected() -> bool:
        # Votes go to the fusion node as well as to this client: both must be in the graph.
        return (samples.get_subscription_count() >= 1 and episodes.get_subscription_count() >= 1
                and ros_client.node.count_publishers("/fusion/decision") >= 1
                and ros_client.node.count_publishers("/classify/vision/votes") >= 1
                and ros_client.node.count_subscribers("/classify/vision/votes") >= 2)

    ros_client.wait_for(connected, 60.0, f"classify nodes\n{classifier.log()}\n{fusion.log()}")
    time.sleep(2.0)  # let the reverse (vote, decision) subscriptions match too: slower on a loaded machine
    rng = np.random.default_rng(0)
    episodes.publish(EpisodeEvent(episode_id="ep1", object_id="o1", strategy="random",
                                  event=EpisodeEvent.START))
    for index in range(3):
        sample = Sample(episode_id="ep1", index=index, modality="vision", strategy="random")
        sample.image = conversions.image_to_msg(synthetic_image(2, rng), "rgb8")
        samples.publish(sample)
    episodes.publish(EpisodeEvent(episode_id="ep1", object_id="o1", strategy="random",
                                  event=EpisodeEvent.END, n_vision=3))
    ros_client.wait_for(lambda: len(votes) == 3 and len(decisions) == 1, 60.0,
                        f"votes and a decision\n{classifier.log()}\n{fusion.log()}")
    assert sorted(v.sample_index for v in votes) == [0, 1, 2]
    for vote in votes:
        assert vote.episode_id == "ep1" and vote.modality == "vision"
        assert len(vote.embedding) == load_checkpoint(checkpoint)["embedding_dim"] and kind in vote.model_id
        assert np.isclose(sum(vote.probabilities), 1.0, atol=1e-4) and vote.predicted in vote.labels
    decision = decisions[0]
    assert decision.episode_id == "ep1" and decision.method == "mean_probability"
    assert list(decision.modalities) == ["vision"] and list(decision.samples_used) == [3]
    assert decision.predicted in decision.labels
    for name in ("vision_classifier", "fusion"):
        topics = [topic for topic, _ in ros_client.node.get_subscriber_names_and_types_by_node(name, "/")]
        assert topics and not any(topic.endswith("scene/ground_truth") for topic in topics), topics
    assert ros_client.node.count_subscribers("/scene/ground_truth") == 0


@pytest.mark.graph
@pytest.mark.parametrize(("executable", "params", "reason"), [
    ("vision_classifier", [], "no checkpoint configured for the vision classifier"),
    ("fusion", ["-p", "grace_s:=-1.0"], "grace_s must be >= 0"),
])
def test_a_node_without_what_it_needs_refuses_to_start_in_one_line(executable: str, params: list[str],
                                                                  reason: str, ros_domain: int) -> None:
    import os
    import subprocess

    from conftest import executable_path

    result = subprocess.run([str(executable_path("vamat_classify", executable)), "--ros-args", *params],
                            capture_output=True, text=True, timeout=120,
                            env={**os.environ, "ROS_DOMAIN_ID": str(ros_domain)})
    output = result.stdout + result.stderr
    assert result.returncode == 1, output
    assert f"refusing to start: {reason}" in output and "Traceback" not in output, output
