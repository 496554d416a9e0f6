"""Object pools: any size in study63's material shares, and nothing shared with study63."""

import collections

import pytest

from vamat_sensors.core.object_fingerprint import shared_parts
from vamat_sensors.core.object_generator import GeneratedSetSpec, counts_in_shares, generate_set, object_id
from vamat_sensors.core.object_library import ObjectSetError, load_object_set
from vamat_sensors.core.scene_object import MATERIALS

STUDY_COUNTS = {"ceramic": 14, "plastic": 13, "polycarbonate": 10, "steel": 10, "wood": 10, "iron": 6}


@pytest.fixture(scope="module")
def study63() -> dict:
    return load_object_set("study63")


@pytest.fixture(scope="module")
def pool1k() -> dict:
    return load_object_set("pool1k")


def test_pool1k_has_1000_objects_in_the_material_shares_of_study63(pool1k: dict) -> None:
    counts = collections.Counter(o.material for o in pool1k.values())
    assert sum(counts.values()) == 1000
    assert dict(counts) == counts_in_shares(1000, STUDY_COUNTS)
    for material, count in counts.items():
        assert abs(count / 1000 - STUDY_COUNTS[material] / 63) < 1 / 1000
    assert sorted(pool1k)[0] == "pool1k_000" and sorted(pool1k)[-1] == "pool1k_999"


def test_pool1k_shares_no_mesh_texture_or_relief_with_study63(pool1k: dict, study63: dict) -> None:
    assert shared_parts(pool1k, study63) == []


def test_the_check_finds_a_disguised_study_object(study63: dict) -> None:
    disguised = {"pool_x": study63["study63_007"]}
    assert {part for part, _, _ in shared_parts(disguised, study63)} == {"mesh", "texture", "relief"}


def test_categories_are_never_material_names(pool1k: dict) -> None:
    categories = {o.category for o in pool1k.values()}
    assert len(categories) >= 10
    assert not categories & set(MATERIALS)
    assert not any(material in category for category in categories for material in MATERIALS)


@pytest.mark.parametrize(("size", "expected"), [(0, {m: 0 for m in STUDY_COUNTS}), (63, STUDY_COUNTS)])
def test_counts_in_shares_is_exact(size: int, expected: dict) -> None:
    assert counts_in_shares(size, STUDY_COUNTS) == expected


@pytest.mark.parametrize("size", [1, 7, 999, 10_000])
def test_counts_in_shares_sums_to_the_size(size: int) -> None:
    assert sum(counts_in_shares(size, STUDY_COUNTS).values()) == size


def test_ids_get_more_digits_from_1000_objects_on() -> None:
    assert object_id("p", 7, 63) == "p_007"
    assert object_id("p", 999, 1000) == "p_999"
    assert object_id("p", 7, 10_000) == "p_0007"
    assert len(generate_set(GeneratedSetSpec("p", 1, {"wood": 3}))) == 3


def test_a_sized_manifest_needs_shares_of(tmp_path) -> None:
    manifest = tmp_path / "bad.yaml"
    manifest.write_text("generated: {prefix: bad, size: 10}\n")
    with pytest.raises(ObjectSetError, match="shares_of"):
        load_object_set(manifest)
    manifest.write_text("generated: {prefix: bad, size: 12, shares_of: pybullet_examples}\n")
    with pytest.raises(ObjectSetError, match="not a generated set with counts"):
        load_object_set(manifest)


def test_a_sized_manifest_keeps_the_shares(tmp_path) -> None:
    manifest = tmp_path / "pool12.yaml"
    manifest.write_text("seed: 5\ngenerated: {prefix: pool12, size: 12, shares_of: study63}\n")
    objects = load_object_set(manifest)
    assert dict(collections.Counter(o.material for o in objects.values())) == {
        k: v for k, v in counts_in_shares(12, STUDY_COUNTS).items() if v
    }
