"""The study's collection: bags named after the study and keyed by the world and the settings."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import pytest

from vamat_cell import launcher
from vamat_lab.study import collection as study_collection
from vamat_lab.study.collection import StudyCollection, study_bags, world_digest, world_parameters
from vamat_lab.world_truth import object_materials

MATERIALS = object_materials("study63", objects_per_material=1)
COLLECTION = StudyCollection("trial", "study63", tuple(sorted(MATERIALS)))


def test_digest_follows_every_collection_setting_but_not_the_name() -> None:
    digest = world_digest(COLLECTION, MATERIALS)
    assert digest == world_digest(dataclasses.replace(COLLECTION, name="other"), MATERIALS)
    for change in (
        {"episodes_per_object": 2},
        {"seed": 1},
        {"strategies": ("random",)},
        {"objects": COLLECTION.objects[:-1]},
    ):
        assert world_digest(dataclasses.replace(COLLECTION, **change), MATERIALS) != digest
    relabelled = {**MATERIALS, COLLECTION.objects[0]: "glass"}
    assert world_digest(COLLECTION, relabelled) != digest


def test_world_parameters_name_the_simulators_and_the_sampling() -> None:
    world = world_parameters(COLLECTION, MATERIALS)
    assert world["objects"] == 6 and set(world["materials"].values()) == {1}
    assert {
        "vamat_sensors/tactile.yaml",
        "vamat_attention/attention.yaml",
        "vamat_cell/orchestrator.yaml",
    } <= set(world["parameters"])
    assert len(world["code_digest"]) == 64 and len(world["sampling_code_digest"]) == 64


def test_complete_bags_are_reused_and_interrupted_ones_moved_aside(
    tmp_path: Path, monkeypatch, cell_config_under
) -> None:
    config = cell_config_under(tmp_path)
    base = launcher.LaunchOptions(config_path=config)
    collection = dataclasses.replace(COLLECTION, episodes_per_object=2)
    digest = world_digest(collection, MATERIALS)[:12]
    done = tmp_path / "bags" / f"trial-{digest}-e0"
    done.mkdir(parents=True)
    (done / "metadata.yaml").write_text("rosbag2_bagfile_information: {}\n")
    interrupted = tmp_path / "bags" / f"trial-{digest}-e1"
    interrupted.mkdir()
    calls = []

    def fake_collect(options, settings, run_id):  # the real one is a cell run (graph tests)
        calls.append((run_id, dict(s.split("=", 1) for s in settings)["orchestrator.run_seed"]))
        bag = tmp_path / "bags" / run_id
        bag.mkdir()
        (bag / "metadata.yaml").write_text("rosbag2_bagfile_information: {}\n")
        return launcher.EXIT_OK, bag

    monkeypatch.setattr(study_collection, "collect", fake_collect)
    bags = study_bags(collection, MATERIALS, base)
    assert [b.name for b in bags] == [f"trial-{digest}-e0", f"trial-{digest}-e1"]
    assert calls == [(f"trial-{digest}-e1", "1000")]  # repetition 1: seed + 1000
    assert (tmp_path / "bags" / f"trial-{digest}-e1.interrupted-1").is_dir()


def test_a_failed_collection_is_an_error_naming_its_logs(tmp_path: Path, monkeypatch) -> None:
    monkeypatch.chdir(tmp_path)  # the default cell's bags/ and runs/ are relative to it
    monkeypatch.setattr(study_collection, "collect", lambda *args: (launcher.EXIT_FAILED, tmp_path / "none"))
    with pytest.raises(study_collection.CollectionError, match="logs"):
        study_bags(COLLECTION, MATERIALS, launcher.LaunchOptions(config_path=launcher.default_config_path()))
