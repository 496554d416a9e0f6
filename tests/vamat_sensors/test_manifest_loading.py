"""Object sets as YAML manifests: external meshes (pybullet_data, files), repairs and clear failures."""

from pathlib import Path

import numpy as np
import pytest
import trimesh
import yaml

from vamat_sensors.core.object_library import (
    ObjectSetError,
    list_object_sets,
    load_object_set,
    resolve_object_set,
)


def write_manifest(directory: Path, document: dict) -> Path:
    path = directory / "set.yaml"
    path.write_text(yaml.safe_dump(document))
    return path


def one_object(directory: Path, mesh: str, **fields) -> Path:
    return write_manifest(directory, {"name": "t", "seed": 1,
                                      "objects": [{"mesh": mesh, "material": "wood", **fields}]})


def test_packaged_sets_are_listed() -> None:
    assert {"study63", "pybullet_examples"} <= set(list_object_sets())


def test_pybullet_examples_load_as_metric_volumes() -> None:
    objects = load_object_set("pybullet_examples")
    assert list(objects) == ["pybullet_mug", "pybullet_duck", "pybullet_bunny"]
    for obj in objects.values():
        assert obj.mesh.is_watertight and obj.mesh.is_volume
        assert 0.05 <= obj.mesh.extents.max() <= 0.2
        np.testing.assert_allclose(obj.mesh.bounds.mean(axis=0), 0.0, atol=1e-9)
    assert objects["pybullet_mug"].repairs[0].startswith("filled holes")  # its visual mesh has a hole
    assert any("merged" in note for note in objects["pybullet_duck"].repairs)
    assert objects["pybullet_duck"].mesh.extents[2] < objects["pybullet_duck"].mesh.extents[0]
    assert objects["pybullet_mug"].material == "ceramic" and objects["pybullet_duck"].category == "toy"


def test_a_mesh_file_loads_with_scale_and_rotation(tmp_path: Path) -> None:
    trimesh.creation.box([1.0, 2.0, 3.0]).export(tmp_path / "brick.stl")
    objects = load_object_set(one_object(tmp_path, "brick.stl", scale=0.05, rotate_deg=[90, 0, 0]))
    brick = objects["t_brick"]
    np.testing.assert_allclose(brick.mesh.extents, [0.05, 0.15, 0.1], atol=1e-9)
    assert brick.name == "brick" and brick.category == "brick" and brick.repairs == ()


@pytest.mark.parametrize("suffix", [".obj", ".ply", ".glb"])
def test_common_formats_load(tmp_path: Path, suffix: str) -> None:
    trimesh.creation.icosphere(radius=0.05).export(tmp_path / f"ball{suffix}")
    objects = load_object_set(one_object(tmp_path, f"ball{suffix}", id="ball", name="ball"))
    assert objects["ball"].mesh.is_watertight


def test_a_manifest_can_include_the_generated_set(tmp_path: Path) -> None:
    path = write_manifest(tmp_path, {"name": "more", "generated": {"set": "study63"}, "objects": [
        {"mesh": "package://pybullet_data/bunny.obj", "material": "plastic", "scale": 0.05, "id": "bunny"}]})
    objects = load_object_set(path, cache_dir=tmp_path / "cache")
    assert len(objects) == 64 and "study63_062" in objects and objects["bunny"].material == "plastic"


def test_a_manifest_can_generate_its_own_set(tmp_path: Path) -> None:
    path = write_manifest(tmp_path, {"name": "mini", "generated": {"prefix": "mini", "seed": 4,
                                                                   "counts": {"iron": 2, "wood": 1}}})
    objects = load_object_set(path, use_cache=False)
    assert list(objects) == ["mini_000", "mini_001", "mini_002"]
    assert sorted(o.material for o in objects.values()) == ["iron", "iron", "wood"]


def test_external_objects_are_seeded(tmp_path: Path) -> None:
    trimesh.creation.box([0.1, 0.1, 0.1]).export(tmp_path / "cube.stl")
    first = load_object_set(one_object(tmp_path, "cube.stl"))["t_cube"]
    second = load_object_set(one_object(tmp_path, "cube.stl"))["t_cube"]
    assert first.physical == second.physical
    assert np.array_equal(first.appearance.texture_rgb, second.appearance.texture_rgb)


@pytest.mark.parametrize(("make", "message"), [
    (lambda d: "missing.obj", "no such mesh file"),
    (lambda d: (d / "junk.obj").write_text("this is not\nan obj file\n") and "junk.obj", "no triangles"),
    (lambda d: (d / "junk.stl").write_bytes(b"\x00\x01garbage" * 10) and "junk.stl", "junk.stl"),
    (lambda d: (d / "noise.stl").write_bytes(np.random.default_rng(3).bytes(3000)) and "noise.stl",
     "noise.stl: the file holds no triangles"),  # read as ASCII: its text encoding is detected first
    (lambda d: (d / "model.fbx").write_text("x") and "model.fbx", "unsupported mesh format"),
    (lambda d: (d / "robot.urdf").write_text("<robot><link name='a'/></robot>") and "robot.urdf",
     "no visual or collision mesh"),
    (lambda d: (d / "bad.urdf").write_text("<robot") and "bad.urdf", "not a readable URDF"),
])
def test_broken_files_fail_clearly(tmp_path: Path, make, message: str) -> None:
    path = one_object(tmp_path, make(tmp_path))
    with pytest.raises(ObjectSetError, match=message):
        load_object_set(path)


def test_a_mesh_that_cannot_be_closed_is_rejected_with_its_defects(tmp_path: Path) -> None:
    sphere = trimesh.creation.icosphere(subdivisions=3)
    bowl = sphere.submesh([np.flatnonzero(sphere.triangles_center[:, 2] < 0.3)], append=True)
    bowl.export(tmp_path / "open.ply")
    with pytest.raises(ObjectSetError, match=r"open.ply: cannot be made a closed solid: \d+ open edges"):
        load_object_set(one_object(tmp_path, "open.ply"))


def test_a_repaired_mesh_keeps_its_notes(tmp_path: Path) -> None:
    sphere = trimesh.creation.icosphere(subdivisions=3, radius=0.05)
    kept = np.flatnonzero(sphere.triangles_center[:, 2] < 0.0485)  # a scan missing the top of a ball
    sphere.submesh([kept], append=True).export(tmp_path / "holed.stl")
    holed = load_object_set(one_object(tmp_path, "holed.stl"))["t_holed"]
    assert holed.mesh.is_volume and any(note.startswith("filled holes") for note in holed.repairs)


def test_repaired_meshes_come_from_the_cache_as_they_were_made(tmp_path: Path) -> None:
    pieces = trimesh.util.concatenate([trimesh.creation.box([0.1, 0.1, 0.1]),
                                       trimesh.creation.box([0.1, 0.1, 0.1]).apply_translation([0.05, 0, 0])])
    pieces.export(tmp_path / "pieces.obj")
    manifest = one_object(tmp_path, "pieces.obj", scale=0.5)
    cold = load_object_set(manifest, cache_dir=tmp_path / "cache")["t_pieces"]
    assert len(list((tmp_path / "cache").rglob("external_*.npz"))) == 1
    warm = load_object_set(manifest, cache_dir=tmp_path / "cache")["t_pieces"]
    uncached = load_object_set(manifest, use_cache=False)["t_pieces"]
    assert cold.repairs == warm.repairs == uncached.repairs and cold.repairs[-1].startswith("united 2 bodies")
    for other in (warm, uncached):
        assert other.mesh.vertices.tobytes() == cold.mesh.vertices.tobytes()
        assert other.mesh.faces.tobytes() == cold.mesh.faces.tobytes()
        assert other.mesh.face_normals.tobytes() == cold.mesh.face_normals.tobytes()


def test_size_m_scales_the_longest_extent(tmp_path: Path) -> None:
    trimesh.creation.box([10.0, 20.0, 40.0]).export(tmp_path / "brick.stl")
    brick = load_object_set(one_object(tmp_path, "brick.stl", size_m=0.12, rotate_deg=[90, 0, 0]))["t_brick"]
    np.testing.assert_allclose(brick.mesh.extents, [0.03, 0.12, 0.06], atol=1e-9)


@pytest.mark.parametrize(("extent", "hint"), [
    (120.0, r"looks like millimetres \(scale: 0.001\) or centimetres \(scale: 0.01\)"),
    (30.0, r"looks like millimetres \(scale: 0.001\) or centimetres \(scale: 0.01\) or inches"),
    (1e5, r"\(meshes are in metres\): give 'scale', or 'size_m'"),
])
def test_an_implausible_size_names_the_units_it_looks_drawn_in(tmp_path: Path, extent: float,
                                                                hint: str) -> None:
    trimesh.creation.box([extent] * 3).export(tmp_path / "cube.stl")
    with pytest.raises(ObjectSetError, match=hint):
        load_object_set(one_object(tmp_path, "cube.stl"))


@pytest.mark.parametrize(("fields", "message"), [
    ({"material": "glass"}, "unknown material"),
    ({"scale": 100.0}, "10 m across after scaling"),
    ({"scale": 1.0, "size_m": 0.1}, "give 'scale' or 'size_m', not both"),
    ({"size_m": -1}, "'size_m' .* must be a positive number"),
    ({"size_m": "big"}, "'size_m' .* must be a positive number"),
    ({"material": None}, "'material' must be a string"),
    ({"scale": [1.0, 2.0]}, "'scale' must be a number or"),
    ({"scale": 0}, "must not be zero"),
    ({"rotate_deg": "up"}, "'rotate_deg' must be a number or"),
])
def test_bad_entries_fail_clearly(tmp_path: Path, fields: dict, message: str) -> None:
    trimesh.creation.box([0.1, 0.1, 0.1]).export(tmp_path / "cube.stl")
    with pytest.raises(ObjectSetError, match=message):
        load_object_set(one_object(tmp_path, "cube.stl", **fields))


@pytest.mark.parametrize(("document", "message"), [
    ("- a list", "a manifest is a mapping"),
    ("name: empty\n", "defines no objects"),
    ("generated: {counts: {glass: 2}}\n", "unknown materials"),
    ("objects: {mesh: x}\n", "must be a list"),
    ("generated: [1]\n", "must be a mapping"),
    ("{unclosed", "cannot read manifest"),
    ("seed: abc\nobjects: []\n", "'seed' must be an integer, got 'abc'"),
    ("texture_size: 0\nobjects: []\n", "'texture_size' must be positive"),
    ("texture_size: 1.5\nobjects: []\n", "'texture_size' must be an integer"),
])
def test_bad_manifests_fail_clearly(tmp_path: Path, document: str, message: str) -> None:
    path = tmp_path / "bad.yaml"
    path.write_text(document)
    with pytest.raises(ObjectSetError, match=message):
        load_object_set(path)


def test_duplicate_ids_and_cycles_are_rejected(tmp_path: Path) -> None:
    trimesh.creation.box([0.1, 0.1, 0.1]).export(tmp_path / "cube.stl")
    entry = {"mesh": "cube.stl", "material": "wood", "id": "same"}
    with pytest.raises(ObjectSetError, match="duplicate object id"):
        load_object_set(write_manifest(tmp_path, {"objects": [entry, entry]}))
    cyclic = tmp_path / "loop.yaml"
    cyclic.write_text(f"generated: {{set: {cyclic}}}\n")
    with pytest.raises(ObjectSetError, match="cycle"):
        load_object_set(cyclic)


def test_unknown_set_names_list_the_packaged_ones(tmp_path: Path) -> None:
    with pytest.raises(ObjectSetError, match="study63"):
        resolve_object_set("study64")
    with pytest.raises(ObjectSetError, match="no such object set manifest"):
        resolve_object_set(tmp_path / "absent.yaml")
