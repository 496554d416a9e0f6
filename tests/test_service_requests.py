"""Graph test: hostile requests to every service of the cell's simulators and planner.

Hypothesis draws whole requests (NaN, infinities, subnormal and huge numbers, counts up to 2^32 - 1,
strings with newlines, escape codes and up to 3 million characters) and the test calls the real nodes
with them: every answer is a success with sane content or a refusal with a reason, never an
internal error; the nodes stay up and their logs show no forged line. Each service prints how
many cases it was asked.
"""

from __future__ import annotations

import math
import sys
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest
import trimesh
from geometry_msgs.msg import Point, Pose, Quaternion, Vector3
from hypothesis import HealthCheck, example, given, settings
from hypothesis import strategies as st

from vamat_common import conversions
from vamat_common.geometry import look_at
from vamat_msgs.srv import CaptureView, ImpactProbe, ListObjects, LoadObject, PlanSampling, TactileProbe

sys.path.insert(0, str(Path(__file__).resolve().parent / "vamat_sensors"))
from scene_client import announced_mesh  # noqa: E402

pytestmark = pytest.mark.graph
OBJECT = "study63_000"
INJECTED = "\n[camera] INJECTED line"
CASES = 40
HOSTILE = settings(
    max_examples=CASES,
    derandomize=True,
    database=None,
    deadline=None,
    suppress_health_check=list(HealthCheck),
)

#: Any float64, the ones that break arithmetic more often than chance would draw them.
numbers = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True),
    st.sampled_from([0.0, -0.0, 5e-324, 1e-310, 1e-50, 1e-30, 1e300, -1e300, 1e9, 1e12]),
    st.floats(-0.2, 0.2),
)
strings = st.one_of(
    st.just(""),
    st.just(OBJECT),
    st.just(OBJECT + INJECTED),
    st.text(max_size=40),
    st.builds(
        lambda unit, count: unit * count, st.sampled_from(["a", "ab\n", "\x1b[31m"]), st.integers(1000, 10**6)
    ),
)
uint32 = st.integers(0, 2**32 - 1)
#: Each field is plausible or hostile, so that most requests mix both and some are wholly valid.
object_ids = st.one_of(st.sampled_from(["", OBJECT]), strings)
forces = st.one_of(st.floats(0.01, 100.0), numbers)
directions = st.one_of(st.just((0.0, 0.0, 0.0)), st.tuples(numbers, numbers, numbers))


def near(points: np.ndarray) -> st.SearchStrategy[tuple[float, float, float]]:
    """Surface points of the object, sometimes moved by a hostile number, or hostile numbers."""
    surface = st.sampled_from([tuple(float(v) for v in p) for p in points])
    return st.one_of(
        surface,
        st.builds(lambda p, d: (p[0] + d, p[1], p[2]), surface, numbers),
        st.tuples(numbers, numbers, numbers),
    )


def camera_poses() -> st.SearchStrategy[Pose]:
    """Poses looking at the object from 0.1 to 2 m, or hostile positions and quaternions."""

    def looking(azimuth: float, elevation: float, distance: float) -> Pose:
        eye = distance * np.array(
            [np.cos(elevation) * np.cos(azimuth), np.cos(elevation) * np.sin(azimuth), np.sin(elevation)]
        )
        return conversions.matrix_to_pose(look_at(eye))

    def raw(position, orientation) -> Pose:
        return Pose(
            position=Point(x=position[0], y=position[1], z=position[2]),
            orientation=Quaternion(x=orientation[0], y=orientation[1], z=orientation[2], w=orientation[3]),
        )

    plausible = st.builds(looking, st.floats(-np.pi, np.pi), st.floats(-1.5, 1.5), st.floats(0.1, 2.0))
    return st.one_of(
        plausible,
        st.builds(raw, st.tuples(numbers, numbers, numbers), st.tuples(numbers, numbers, numbers, numbers)),
    )


@pytest.fixture
def cell(start_node, ros_client):
    """The scene with OBJECT loaded, the three sensors and the attention node."""
    nodes = {"scene": start_node("vamat_sensors", "scene", params={"initial_object": OBJECT})}
    for package, name in (
        ("vamat_sensors", "camera"),
        ("vamat_sensors", "tactile"),
        ("vamat_sensors", "impact_audio"),
        ("vamat_attention", "attention"),
    ):
        nodes[name] = start_node(package, name)
    mesh = announced_mesh(ros_client, OBJECT, timeout_s=60)
    return nodes, mesh


def ask(ros_client, srv_type, name: str, request, judge: Callable[[object], None], counts: dict) -> None:
    """Call ``name``; a success must pass ``judge``, a refusal must say why; count both."""
    answer = ros_client.call(srv_type, name, request, timeout_s=60)
    asked, served = counts.get(name, (0, 0))
    counts[name] = (asked + 1, served + answer.success)
    assert "internal error" not in answer.message, f"{name}: {answer.message}"
    if answer.success:
        judge(answer)
    else:
        assert answer.message, f"{name} refused without a reason"


def test_hostile_requests_are_answered_and_never_break_a_node(cell, ros_client) -> None:
    nodes, mesh = cell
    surface, _ = trimesh.sample.sample_surface(mesh, 64, seed=0)
    counts: dict[str, tuple[int, int]] = {}

    def sane_touch(answer) -> None:
        assert answer.image.width > 0 and math.isfinite(answer.press_depth_m) and answer.press_depth_m >= 0

    def sane_sound(answer) -> None:
        samples = np.asarray(answer.audio.samples, dtype=np.float64)
        assert samples.size and np.isfinite(samples).all() and np.abs(samples).max() > 0

    def sane_view(answer) -> None:
        depth = np.frombuffer(bytes(answer.depth.data), dtype=np.float32)
        assert np.isfinite(depth).any(), "a successful capture must see the object"

    def probe_cases(srv, name: str, judge: Callable[[object], None]) -> Callable[[], None]:
        on_top = tuple(float(v) for v in surface[0])

        @HOSTILE
        @given(point=near(surface), direction=directions, force=forces, seed=uint32, object_id=object_ids)
        @example(
            point=on_top, direction=(0.0, 0.0, 0.0), force=5e-324, seed=0, object_id=""
        )  # the cases
        @example(point=on_top, direction=(0.0, 0.0, 0.0), force=1e-50, seed=0, object_id="")
        @example(point=(0.0, 0.0, 1e9), direction=(0.0, 0.0, 0.0), force=5.0, seed=0, object_id="")
        @example(point=(1e12, 0.0, 0.0), direction=(0.0, 0.0, 0.0), force=5.0, seed=0, object_id="")
        @example(point=on_top, direction=(1e300, 1e300, 1e300), force=5.0, seed=0, object_id="")
        @example(point=on_top, direction=(0.0, 0.0, 0.0), force=5.0, seed=0, object_id="x" * 10**7)
        def cases(point, direction, force, seed, object_id) -> None:
            request = srv.Request(
                point=Point(x=point[0], y=point[1], z=point[2]),
                direction=Vector3(x=direction[0], y=direction[1], z=direction[2]),
                force_n=force,
                seed=seed,
                object_id=object_id,
            )
            ask(ros_client, srv, name, request, judge, counts)

        return cases

    far = [conversions.matrix_to_pose(look_at(np.array([distance, 0.0, 0.0]))) for distance in (100.0, 1e9)]

    @HOSTILE
    @given(pose=camera_poses(), seed=uint32, object_id=object_ids)
    @example(pose=far[0], seed=0, object_id="")
    @example(pose=far[1], seed=0, object_id="")
    @example(pose=far[0], seed=0, object_id=OBJECT + INJECTED)
    def captures(pose, seed, object_id) -> None:
        request = CaptureView.Request(camera_pose=pose, seed=seed, object_id=object_id)
        ask(ros_client, CaptureView, "camera/capture", request, sane_view, counts)

    @HOSTILE
    @given(
        strategy=st.one_of(st.sampled_from(["random", "attention"]), strings),
        n_views=st.one_of(st.integers(1, 6), uint32),
        n_points=st.one_of(st.integers(1, 12), uint32),
        seed=uint32,
        episode_id=strings,
        object_id=object_ids,
    )
    @example(strategy="random", n_views=4, n_points=10**6, seed=0, episode_id="", object_id="")
    @example(strategy="random", n_views=4, n_points=2**32 - 1, seed=0, episode_id="", object_id="")
    def plans(strategy, n_views, n_points, seed, episode_id, object_id) -> None:
        request = PlanSampling.Request(
            episode_id=episode_id,
            strategy=strategy,
            n_views=n_views,
            n_points=n_points,
            seed=seed,
            object_id=object_id,
        )

        def sane_plan(answer) -> None:
            assert len(answer.interest_points.points) <= n_points and len(answer.viewpoints.poses) <= n_views
            assert answer.interest_points.episode_id == episode_id

        ask(ros_client, PlanSampling, "attention/plan", request, sane_plan, counts)

    @HOSTILE
    @given(object_id=object_ids)
    def loads(object_id) -> None:
        ask(
            ros_client,
            LoadObject,
            "scene/load_object",
            LoadObject.Request(object_id=object_id),
            lambda answer: None,
            counts,
        )

    probe_cases(TactileProbe, "tactile/probe", sane_touch)()
    probe_cases(ImpactProbe, "impact_audio/probe", sane_sound)()
    captures()
    plans()
    loads()
    listed = ros_client.call(ListObjects, "scene/list_objects", ListObjects.Request(), timeout_s=30)
    assert OBJECT in listed.object_ids
    print(
        "hostile requests (asked, served): " + ", ".join(f"{name} {n}" for name, n in sorted(counts.items()))
    )
    assert all(served for _, served in counts.values()), "every service must also have served some requests"
    for name, node in nodes.items():
        assert node.alive(), f"{name} died: {node.log()[-2000:]}"
        log = node.log()
        assert "failed unexpectedly" not in log, f"{name}: {log[-3000:]}"
        assert not any(line.startswith("[camera] INJECTED") for line in log.splitlines()), f"{name} forged"
