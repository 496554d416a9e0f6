"""Graph test: several clients call each sensing service at once; every answer is right and in order.

Each of CLIENTS clients (its own DDS endpoints) first sends its REQUESTS seeded requests one at
a time (the reference answers), then all of them without waiting, every client at the same
time. Each answer must be byte for byte the one the same request got alone (the sensors are
seeded: the same request, the same data), each client's answers must complete in the order it
sent them, and none may be lost.
"""

from __future__ import annotations

import sys
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest
import trimesh
from geometry_msgs.msg import Point, Vector3

from vamat_common import conversions
from vamat_common.geometry import look_at
from vamat_msgs.srv import CaptureView, ImpactProbe, TactileProbe

sys.path.insert(0, str(Path(__file__).resolve().parent / "vamat_sensors"))
from scene_client import announced_mesh  # noqa: E402

pytestmark = pytest.mark.graph
OBJECT = "study63_000"
CLIENTS = 3
REQUESTS = 4


def probe(srv_type, point: np.ndarray, force_n: float, seed: int):
    """A press or strike at ``point`` along the inward normal (a zero direction)."""
    return srv_type.Request(point=Point(x=float(point[0]), y=float(point[1]), z=float(point[2])),
                            direction=Vector3(), force_n=force_n, seed=seed, object_id=OBJECT)


def capture(azimuth: float, seed: int) -> CaptureView.Request:
    eye = 0.5 * np.array([np.cos(azimuth), np.sin(azimuth), 0.4])
    pose = conversions.matrix_to_pose(look_at(eye))
    return CaptureView.Request(camera_pose=pose, seed=seed, object_id=OBJECT)


#: What of an answer must repeat exactly.
CONTENT: dict[str, Callable[[object], bytes]] = {
    "tactile/probe": lambda answer: bytes(answer.image.data),
    "impact_audio/probe": lambda answer: np.asarray(answer.audio.samples, dtype=np.float32).tobytes(),
    "camera/capture": lambda answer: bytes(answer.color.data) + bytes(answer.depth.data),
}


def requests_of(service: str, surface: np.ndarray, client: int) -> list:
    seeds = [1000 * client + index for index in range(REQUESTS)]
    points = [surface[(client * REQUESTS + index) % len(surface)] for index in range(REQUESTS)]
    if service == "tactile/probe":
        return [probe(TactileProbe, point, 10.0, seed) for point, seed in zip(points, seeds, strict=True)]
    if service == "impact_audio/probe":
        return [probe(ImpactProbe, point, 5.0, seed) for point, seed in zip(points, seeds, strict=True)]
    return [capture(0.7 * client + 0.3 * index, seed) for index, seed in enumerate(seeds)]


@pytest.fixture
def sensors(start_node, ros_client) -> np.ndarray:
    """The cell's simulators on OBJECT; return surface points to probe."""
    start_node("vamat_sensors", "scene", params={"initial_object": OBJECT})
    for name in ("camera", "tactile", "impact_audio"):
        start_node("vamat_sensors", name)
    mesh = announced_mesh(ros_client, OBJECT, timeout_s=60)
    return trimesh.sample.sample_surface(mesh, CLIENTS * REQUESTS, seed=0)[0]


@pytest.mark.parametrize("service", list(CONTENT))
def test_concurrent_clients_get_every_answer_right_and_in_order(sensors, ros_client, service: str) -> None:
    srv_type = {"tactile/probe": TactileProbe, "impact_audio/probe": ImpactProbe,
                "camera/capture": CaptureView}[service]
    requests = {client: requests_of(service, sensors, client) for client in range(CLIENTS)}
    clients = {client: ros_client.node.create_client(srv_type, service) for client in requests}
    for client in clients.values():
        assert client.wait_for_service(timeout_sec=30)
    ros_client.wait_for(lambda: ros_client.call(srv_type, service, requests[0][0]).success, 60,
                        f"{service} to have the object")  # scene/object reaches each node in its time
    alone = {client: [ros_client.answer(clients[client].call_async(request), service, timeout_s=120)
                      for request in sent]
             for client, sent in requests.items()}  # one request at a time: the reference answers
    assert all(answer.success for answers in alone.values() for answer in answers), \
        [answer.message for answers in alone.values() for answer in answers if not answer.success]

    futures = {client: [] for client in clients}
    for index in range(REQUESTS):  # interleaved: every client has requests waiting at once
        for client, rclpy_client in clients.items():
            futures[client].append(rclpy_client.call_async(requests[client][index]))
    completed: dict[int, list[int]] = {client: [] for client in clients}  # indices, as they complete
    deadline = time.monotonic() + 120
    while sum(map(len, completed.values())) < CLIENTS * REQUESTS and time.monotonic() < deadline:
        for client, sent in futures.items():
            completed[client] += [i for i, f in enumerate(sent) if f.done() and i not in completed[client]]
        time.sleep(0.001)
    print(f"{service}: {CLIENTS} clients x {REQUESTS} requests at once: "
          f"{sum(map(len, completed.values()))} answers")
    answers = {client: [future.result() for future in sent] for client, sent in futures.items()}
    for client in clients:
        assert completed[client] == list(range(REQUESTS)), f"client {client} got answers out of order"
        for index, (together, single) in enumerate(zip(answers[client], alone[client], strict=True)):
            assert together.success, together.message
            assert CONTENT[service](together) == CONTENT[service](single), (service, client, index)
