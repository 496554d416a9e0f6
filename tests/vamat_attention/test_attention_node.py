"""Graph test: the attention node plans on the real scene and camera nodes."""

from __future__ import annotations

import time

import pytest
from sensor_msgs.msg import Image
from visualization_msgs.msg import MarkerArray

from vamat_msgs.srv import PlanSampling

pytestmark = pytest.mark.graph


def request(strategy: str = "attention", n_views: int = 4, n_points: int = 6,
            seed: int = 3) -> PlanSampling.Request:
    return PlanSampling.Request(episode_id="ep1", strategy=strategy, n_views=n_views, n_points=n_points,
                                seed=seed)


def test_attention_node_plans_through_the_camera(start_node, ros_client) -> None:
    attention = start_node("vamat_attention", "attention", params={"exploration_views": 4})
    camera = start_node("vamat_sensors", "camera")

    empty = ros_client.call(PlanSampling, "attention/plan", request(), timeout_s=60)
    assert not empty.success and "no object" in empty.message

    start_node("vamat_sensors", "scene", params={"initial_object": "study63_000"})
    saliency = ros_client.subscribe(Image, "attention/saliency")
    markers = ros_client.subscribe(MarkerArray, "attention/markers")
    answer = None
    for _ in range(60):  # until the object announcement has reached the attention node
        answer = ros_client.call(PlanSampling, "attention/plan", request(), timeout_s=60)
        if answer.success or "no object" not in answer.message:
            break
        time.sleep(0.5)
    assert answer.success, answer.message + attention.log() + camera.log()
    assert len(answer.interest_points.points) == 6 and len(answer.viewpoints.poses) == 4
    assert answer.interest_points.episode_id == "ep1" and answer.viewpoints.strategy == "attention"
    assert len(answer.feature_names) == 8 and sum(answer.feature_weights) == pytest.approx(1.0, abs=1e-5)
    ros_client.wait_for(lambda: len(saliency) >= 4 and markers, 10, "saliency overlays and markers")
    assert saliency[0].encoding == "rgb8"

    again = ros_client.call(PlanSampling, "attention/plan", request(), timeout_s=60)
    assert [p.x for p in again.interest_points.points] == [p.x for p in answer.interest_points.points]
    random_plan = ros_client.call(PlanSampling, "attention/plan", request("random"), timeout_s=30)
    assert random_plan.success and len(random_plan.viewpoints.poses) == 4

    for bad, reason in [(request("saliency"), "unknown strategy"), (request(n_views=0), "must be in [1, "),
                        (request("random", n_points=0), "must be in [1, "),
                        (request("random", n_points=10**6), "[1, 1000]")]:
        refused = ros_client.call(PlanSampling, "attention/plan", bad, timeout_s=30)
        assert not refused.success and reason in refused.message
    assert attention.alive()
