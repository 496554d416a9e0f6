"""Meshes nobody here made load as solids, and the planners plan only contacts the sensors accept.

pybullet_data's 1,000 random objects (random_urdfs) are convex decompositions: closed pieces that
overlap, share edges and touch face to face. CI loads every 50th; the slow test loads all 1,000
and prints the counts, the reasons of the refused and the time per object.
"""

from __future__ import annotations

import collections
import logging
import re
import time
from pathlib import Path

import numpy as np
import pybullet_data
import pytest
import trimesh

from vamat_attention.core.planner import AttentionPlanner, Capture, PlannerConfig
from vamat_sensors.core.mesh_repair import mesh_defects
from vamat_sensors.core.object_library import load_object_set
from vamat_sensors.core.object_manifest import ObjectSetError, load_external_mesh
from vamat_sensors.core.probe_request import validate_probe
from vamat_sensors.core.renderer import Renderer, RendererConfig

DATA = Path(pybullet_data.getDataPath())
RANDOM_OBJECTS = sorted(DATA.glob("random_urdfs/*/*.urdf"))
EXTERNAL_SET = "pybullet_random18"


def loads(path: Path) -> trimesh.Trimesh:
    mesh, _ = load_external_mesh(path)
    assert mesh.is_volume and mesh_defects(mesh).non_manifold_edges == 0, path
    return mesh


@pytest.mark.parametrize("path", RANDOM_OBJECTS[::50], ids=lambda path: path.stem)
def test_a_sample_of_the_random_objects_loads_as_solids(path: Path) -> None:
    loads(path)


@pytest.mark.parametrize(("name", "note"), [("objects/mug.obj", "filled holes"),
                                            ("lego/lego.urdf", "united")])
def test_meshes_with_holes_and_pieces_from_pybullet_data_load(name: str, note: str) -> None:
    mesh, notes = load_external_mesh(DATA / name)
    assert mesh.is_volume and any(note in n for n in notes), notes


@pytest.mark.slow
def test_at_least_99_percent_of_the_random_objects_load() -> None:
    assert len(RANDOM_OBJECTS) == 1000
    logging.disable(logging.WARNING)  # one repair note per object
    refused: dict[str, list[str]] = collections.defaultdict(list)
    seconds = []
    try:
        for path in RANDOM_OBJECTS:
            start = time.perf_counter()
            try:
                loads(path)
            except ObjectSetError as error:
                reason = re.sub(r"\S*/", "", str(error))  # the file's folder out: reasons group
                refused[re.sub(r"\d+(\.\d+)?", "N", reason)].append(path.stem)
            seconds.append(time.perf_counter() - start)
    finally:
        logging.disable(logging.NOTSET)
    times_ms = 1e3 * np.array(seconds)
    count = sum(len(stems) for stems in refused.values())
    print(f"\n{len(RANDOM_OBJECTS) - count} of {len(RANDOM_OBJECTS)} load; load and repair per object: "
          f"median {np.median(times_ms):.1f} ms, p95 {np.percentile(times_ms, 95):.1f} ms, "
          f"max {times_ms.max():.0f} ms")
    for reason, stems in refused.items():
        print(f"  refused {len(stems)}: {reason} ({', '.join(stems)})")
    assert count <= 10


@pytest.fixture(scope="module")
def external_set() -> dict:
    return load_object_set(EXTERNAL_SET)


def assert_on_the_surface_going_in(scene_object, points: np.ndarray, normals: np.ndarray) -> None:
    """Each point on the outer surface, its normal out of the solid, and the sensors accept it.

    The step across the surface is small (1 µm on 10 cm): where two pieces of a decomposition
    meet at an acute angle, a point a few micrometres from the crease is still on the outside.
    """
    mesh = scene_object.mesh
    step = 1e-5 * mesh.extents.max()
    _, distances, _ = trimesh.proximity.closest_point(mesh, points)
    np.testing.assert_array_less(distances, 1e-6 * mesh.scale)
    assert not mesh.contains(points + step * normals).any(), scene_object.object_id
    assert mesh.contains(points - step * normals).all(), scene_object.object_id
    for point, normal in zip(points, normals, strict=True):
        validate_probe(mesh, point, -normal, 1.0, 10.0, 1e-3)


def test_random_plans_on_the_external_set_touch_the_outside_going_in(external_set: dict) -> None:
    planner = AttentionPlanner()
    assert len(external_set) >= 18
    for index, scene_object in enumerate(external_set.values()):
        plan = planner.plan("random", scene_object.mesh, 2, 30, index)
        assert len(plan.interest) == 30
        assert_on_the_surface_going_in(scene_object, plan.interest.points, plan.interest.normals)


@pytest.mark.parametrize("every", [pytest.param(3, id="a third"),
                                   pytest.param(1, id="all", marks=pytest.mark.slow)])
def test_attention_plans_on_the_external_set_touch_the_outside_going_in(external_set: dict,
                                                                         every: int) -> None:
    planner = AttentionPlanner(PlannerConfig(exploration_views=4))
    with Renderer(RendererConfig(width=128, height=128)) as renderer:
        for index, scene_object in enumerate(list(external_set.values())[::every]):
            def capture(pose: np.ndarray, seed: int, scene_object=scene_object) -> Capture:
                view = renderer.render(scene_object, pose, seed)
                return Capture(view.color_rgb, view.depth_m, renderer.intrinsics.matrix, view.camera_pose)

            plan = planner.plan("attention", scene_object.mesh, 2, 20, index, capture)
            assert len(plan.interest) > 0
            assert_on_the_surface_going_in(scene_object, plan.interest.points, plan.interest.normals)
