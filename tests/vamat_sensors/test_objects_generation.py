"""The generated world: study63's counts, watertight metric meshes, seeded determinism, caching."""

import collections
import hashlib
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import trimesh

from vamat_sensors.core.household_shapes import GENERATORS, generate_shape
from vamat_sensors.core.object_generator import (
    CATEGORY_PRIORS,
    GeneratedSetSpec,
    MeshCache,
    allocate,
    generate_object,
    generate_set,
)
from vamat_sensors.core.object_library import load_object_set
from vamat_sensors.core.scene_object import MATERIALS

#: Table 1 of the study.
STUDY_COUNTS = {"ceramic": 14, "plastic": 13, "polycarbonate": 10, "steel": 10, "wood": 10, "iron": 6}


@pytest.fixture(scope="module")
def study63() -> dict:
    return load_object_set("study63", use_cache=False)


def digest(objects: dict) -> str:
    """Hash every byte the world gives an object: mesh, texture, colour, physics, surface."""
    h = hashlib.sha256()
    for obj in objects.values():
        h.update(repr((obj.object_id, obj.name, obj.category, obj.material, obj.physical, obj.surface,
                       obj.appearance)).encode())
        h.update(obj.mesh.vertices.tobytes())
        h.update(obj.mesh.faces.tobytes())
        h.update(obj.appearance.texture_rgb.tobytes())
    return h.hexdigest()


def test_study63_has_the_study_counts_and_stable_ids(study63: dict) -> None:
    assert collections.Counter(o.material for o in study63.values()) == STUDY_COUNTS
    assert list(study63) == [f"study63_{i:03d}" for i in range(63)]
    assert all(obj.object_id == key for key, obj in study63.items())
    assert len({o.name for o in study63.values()}) == 63


def test_names_and_categories_never_tell_the_material(study63: dict) -> None:
    for obj in study63.values():
        text = f"{obj.name} {obj.category}".lower()
        assert not any(material in text for material in (*MATERIALS, "metal", "wooden", "glass")), text


def test_ids_do_not_follow_the_material_order(study63: dict) -> None:
    materials = [o.material for o in study63.values()]
    assert materials != sorted(materials, key=MATERIALS.index)


def test_categories_follow_the_material_priors(study63: dict) -> None:
    for obj in study63.values():
        assert obj.category in CATEGORY_PRIORS[obj.material]
    categories = {m: {o.category for o in study63.values() if o.material == m} for m in MATERIALS}
    assert {"pan", "pot"} <= categories["iron"]
    assert "board" in categories["wood"] and "bottle" in categories["polycarbonate"]


def test_every_mesh_is_a_light_watertight_metric_volume(study63: dict) -> None:
    for obj in study63.values():
        mesh = obj.mesh
        assert mesh.is_watertight and mesh.is_volume and mesh.volume > 0, obj.object_id
        assert 0.02 <= mesh.extents.max() <= 0.35, (obj.object_id, mesh.extents)
        assert 1000 <= len(mesh.faces) <= 6000, (obj.object_id, len(mesh.faces))
        np.testing.assert_allclose(mesh.bounds.mean(axis=0), 0.0, atol=1e-9)


def test_vessels_are_shells_not_solids(study63: dict) -> None:
    for obj in study63.values():
        if obj.category in ("mug", "cup", "bowl", "vase", "pot", "box"):
            fill = obj.mesh.volume / obj.mesh.convex_hull.volume
            assert fill < 0.4, (obj.object_id, obj.category, fill)


@pytest.mark.parametrize("category", sorted(GENERATORS))
@pytest.mark.parametrize("seed", [1, 2])
def test_every_category_generates_a_closed_plausible_mesh(category: str, seed: int) -> None:
    shape = generate_shape(category, np.random.default_rng(seed))
    assert shape.mesh.is_watertight and shape.mesh.is_volume
    assert 0.02 <= shape.mesh.extents.max() <= 0.35
    assert shape.descriptor and category not in shape.descriptor


def test_unknown_category_names_the_known_ones() -> None:
    with pytest.raises(KeyError, match="known"):
        generate_shape("teapot", np.random.default_rng(0))


def test_generation_is_deterministic_byte_for_byte(study63: dict) -> None:
    assert digest(load_object_set("study63", use_cache=False)) == digest(study63)


def test_generation_is_deterministic_across_processes(study63: dict) -> None:
    script = (
        f"import sys; sys.path.insert(0, {str(Path(__file__).parent)!r})\n"
        "from test_objects_generation import digest\n"
        "from vamat_sensors.core.object_library import load_object_set\n"
        "print(digest(load_object_set('study63', use_cache=False)))\n"
    )
    result = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, check=True)
    assert result.stdout.strip() == digest(study63)


def test_cached_meshes_give_the_same_set(study63: dict, tmp_path: Path) -> None:
    cold = load_object_set("study63", cache_dir=tmp_path)
    assert len(list((tmp_path / "meshes").glob("*.npz"))) == 63
    warm = load_object_set("study63", cache_dir=tmp_path)
    assert digest(cold) == digest(warm) == digest(study63)


def test_an_unreadable_cache_entry_is_regenerated(tmp_path: Path) -> None:
    cache = MeshCache(tmp_path)
    fresh = generate_object("x_000", 0, "wood", "bowl", (5, 0))
    cache.path("bowl", (5, 0)).parent.mkdir(parents=True)
    cache.path("bowl", (5, 0)).write_bytes(b"not an npz")
    again = generate_object("x_000", 0, "wood", "bowl", (5, 0), cache=cache)
    assert np.array_equal(fresh.mesh.vertices, again.mesh.vertices)


def test_one_object_does_not_depend_on_the_others(study63: dict) -> None:
    target = study63["study63_007"]
    alone = generate_object("study63_007", 7, target.material, target.category, (63, 7))
    assert np.array_equal(alone.mesh.vertices, target.mesh.vertices)
    assert np.array_equal(alone.appearance.texture_rgb, target.appearance.texture_rgb)
    assert alone.physical == target.physical


def test_another_seed_gives_another_world() -> None:
    a = generate_set(GeneratedSetSpec("s", 1, {"ceramic": 3}))
    b = generate_set(GeneratedSetSpec("s", 2, {"ceramic": 3}))
    assert digest(a) != digest(b)


@pytest.mark.parametrize("count", [0, 1, 6, 14])
def test_allocate_splits_exactly(count: int) -> None:
    categories = allocate(count, CATEGORY_PRIORS["ceramic"])
    assert len(categories) == count
    assert set(categories) <= set(CATEGORY_PRIORS["ceramic"])


def test_bad_specs_fail_clearly() -> None:
    with pytest.raises(ValueError, match="unknown materials"):
        GeneratedSetSpec("s", 0, {"glass": 2}).validate()
    with pytest.raises(ValueError, match="negative"):
        GeneratedSetSpec("s", 0, {"wood": -1}).validate()


def test_meshes_survive_a_file_round_trip(study63: dict, tmp_path: Path) -> None:
    mesh = study63["study63_000"].mesh
    path = tmp_path / "object.stl"
    mesh.export(path)
    loaded = trimesh.load(path, force="mesh")
    assert loaded.is_watertight and np.isclose(loaded.volume, mesh.volume, rtol=1e-4)
