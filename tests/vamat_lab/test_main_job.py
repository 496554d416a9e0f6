"""The main job's plain parts: the object split, the models' identity, the cell overrides."""

import dataclasses
import json
import os
from pathlib import Path

import pytest

from vamat_classify import model_store
from vamat_lab import main_job
from vamat_lab.main_job import JobConfig, split_objects
from vamat_sensors.core.object_library import load_object_set


@pytest.fixture(scope="module")
def materials() -> dict[str, str]:
    return {object_id: item.material for object_id, item in load_object_set("study63").items()}


def test_the_split_holds_out_a_stratified_third(materials: dict[str, str]) -> None:
    train, held_out = split_objects(JobConfig())
    assert not set(train) & set(held_out)
    assert sorted(train + held_out) == sorted(materials)
    assert len(held_out) == 21
    for material in set(materials.values()):
        total = sum(1 for m in materials.values() if m == material)
        assert sum(1 for o in held_out if materials[o] == material) in (total // 3, -(-total // 3))


def test_the_split_is_seeded() -> None:
    assert split_objects(JobConfig(seed=1)) == split_objects(JobConfig(seed=1))
    assert split_objects(JobConfig(seed=1)) != split_objects(JobConfig(seed=2))


def test_quick_runs_take_a_few_objects_of_each_material(materials: dict[str, str]) -> None:
    train, held_out = split_objects(JobConfig(objects_per_material=3))
    chosen = train + held_out
    assert len(chosen) == 18
    assert {m: sum(1 for o in chosen if materials[o] == m) for m in set(materials.values())} == dict.fromkeys(
        set(materials.values()), 3)


def test_models_are_keyed_by_objects_and_training_settings() -> None:
    key = JobConfig().models_key(["a", "b"])
    assert key == JobConfig().models_key(["b", "a"])
    assert key.startswith("study63-")
    assert key != JobConfig(epochs=3).models_key(["a", "b"])
    assert key != JobConfig().models_key(["a", "c"])


def test_models_keys_are_those_existing_models_folders_have() -> None:
    """The main job finds the models it trained before: the same stem and digest of the same settings."""
    config = JobConfig(object_set="study63", seed=0, epochs=12, fusion_epochs=60, input_size="cpu",
                       strategies=("attention", "random"))
    assert config.models_key(["a", "b"]) == "study63-db7d328e8807"
    with_prior = dataclasses.replace(config, prior=Path("models/priors/pool1k-x"))
    assert with_prior.models_key(["a", "b"]) == "study63-9e522f4bee2a"


def test_episode_settings_are_yaml_the_launcher_accepts() -> None:
    settings = main_job.job_episode_settings(JobConfig(seed=4), ["study63_001", "study63_002"])
    values = dict(setting.split("=", 1) for setting in settings)
    assert json.loads(values["orchestrator.object_ids"]) == ["study63_001", "study63_002"]
    assert values["orchestrator.run_seed"] == "4"
    simulators = ("scene", "camera", "tactile", "impact_audio")
    assert {values[f"{node}.object_set"] for node in simulators} == {"study63"}


def test_newest_complete_models_are_found(tmp_path: Path) -> None:
    assert model_store.newest_run(tmp_path) is None
    for index, name in enumerate(["old", "new", "partial"]):
        files = model_store.MODEL_FILES.values() if name != "partial" else ["vision/checkpoint.pt"]
        for file in files:
            path = tmp_path / name / file
            path.parent.mkdir(parents=True, exist_ok=True)
            path.write_bytes(b"")
            os.utime(path, (1000 + index, 1000 + index))
    assert model_store.newest_run(tmp_path) == tmp_path / "new"
    settings = main_job.model_settings(tmp_path / "new")
    assert any(s.startswith("vision_classifier.checkpoint=") for s in settings)
    assert any(s.startswith("fusion.fusion_checkpoint=") for s in settings)
