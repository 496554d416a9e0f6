"""vamat_msgs holds the contract of DESIGN.md and its messages cross process boundaries."""

import importlib

import numpy as np
import pytest
from conftest import TEST_NODES

CONTRACT = {
    "msg.ObjectInfo": ["header", "object_id", "name", "category", "mesh"],
    "msg.MaterialLabel": ["header", "object_id", "material"],
    "msg.InterestPoints": ["header", "episode_id", "strategy", "points", "normals", "saliency"],
    "msg.Viewpoints": ["header", "episode_id", "strategy", "poses", "scores"],
    "msg.AudioClip": ["header", "sample_rate", "channels", "samples"],
    "msg.Sample": ["header", "episode_id", "index", "modality", "strategy", "pose", "point",
                   "direction", "image", "audio"],
    "msg.MaterialVote": ["header", "episode_id", "sample_index", "modality", "model_id", "labels",
                         "probabilities", "predicted", "embedding"],
    "msg.MaterialDecision": ["header", "episode_id", "predicted", "labels", "probabilities",
                             "modality_predictions", "method", "samples_used", "stop_reason", "cost_s"],
    "msg.EpisodeEvent": ["header", "episode_id", "object_id", "strategy", "event", "message", "stop_reason",
                         "cost_s"],
    "msg.MaterialPosterior": ["header", "episode_id", "n_vision", "n_touch", "n_audio", "labels",
                              "probabilities", "modalities", "expected_gain_bits", "method", "message"],
    "msg.AdaptiveStep": ["header", "episode_id", "step", "n_vision", "n_touch", "n_audio", "labels",
                         "probabilities", "modalities", "expected_gain_bits", "cost_s", "candidates_left",
                         "spent_cost_s", "threshold", "max_probes", "max_cost_s", "action", "modality",
                         "candidate", "stop_reason"],
    "srv.ListObjects.Response": ["success", "message", "object_ids", "names", "categories"],
    "srv.LoadObject.Request": ["object_id"],
    "srv.CaptureView.Request": ["camera_pose"],
    "srv.CaptureView.Response": ["success", "message", "color", "depth", "camera_info", "pose"],
    "srv.TactileProbe.Request": ["point", "direction", "force_n"],
    "srv.TactileProbe.Response": ["success", "message", "contact", "image", "press_depth_m"],
    "srv.ImpactProbe.Request": ["point", "direction", "force_n"],
    "srv.ImpactProbe.Response": ["success", "message", "audio"],
    "srv.PlanSampling.Request": ["episode_id", "strategy", "n_views", "n_points", "seed"],
    "srv.PlanSampling.Response": ["success", "message", "interest_points", "viewpoints"],
}


@pytest.mark.parametrize(("type_path", "fields"), CONTRACT.items())
def test_interface_has_contract_fields(type_path: str, fields: list[str]) -> None:
    kind, name, *part = type_path.split(".")
    interface = getattr(importlib.import_module(f"vamat_msgs.{kind}"), name)
    message = getattr(interface, part[0])() if part else interface()
    missing = [field for field in fields if not hasattr(message, field)]
    assert not missing, f"{type_path} lacks {missing}"


def test_no_service_reveals_materials() -> None:
    from vamat_msgs.srv import ListObjects

    assert not [field for field in ListObjects.Response.get_fields_and_field_types() if "material" in field]


@pytest.mark.graph
def test_custom_message_crosses_processes(start_node, ros_client) -> None:
    from vamat_msgs.msg import Sample

    talker = start_node(script=TEST_NODES / "msgs_sample_talker.py")
    received = ros_client.subscribe(Sample, "cell/samples/audio")
    ros_client.wait_for(lambda: len(received) >= 2, timeout_s=20, what="Sample messages")
    assert talker.alive()
    sample = received[-1]
    assert sample.episode_id == "episode-7" and sample.modality == "audio"
    np.testing.assert_allclose(sample.audio.samples, [0.25 * sample.index, -0.5])
    assert bytes(sample.image.data) == bytes(range(6))
