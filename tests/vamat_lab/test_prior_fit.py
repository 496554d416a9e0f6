"""A prior fits any world its inputs fit: found by pool and settings, used across worlds with a warning."""

from __future__ import annotations

import json
import logging
import os
from pathlib import Path

import pytest

from vamat_classify import model_store
from vamat_classify.core.preprocess import PreprocessConfig
from vamat_classify.core.priors import PRIOR_INFO, PriorError, fit_prior, prior_weights, prior_world
from vamat_common.vocabulary import MODALITIES
from vamat_lab import pools
from vamat_lab.pretraining import PretrainSettings
from vamat_lab.study.collection import StudyCollection, world_digest
from vamat_lab.world_truth import WorldTruthError

OLD_WORLD = "a" * 64
NEW_WORLD = "b" * 64


def write_prior(
    folder: Path,
    *,
    world: str | None = OLD_WORLD,
    input_size: str = "cpu",
    modalities: tuple[str, ...] = MODALITIES,
    pool: str = "pool1k",
    mtime_s: int = 1_000_000,
    recorded: bool = True,
    epochs: int = 2,
) -> Path:
    """Write a prior folder as ``scripts/pretrain.py`` does (empty weights files: only their names matter).

    ``recorded`` False writes the ``prior.json`` of priors built before the world digest and each
    modality's preprocessing were recorded.
    """
    folder.mkdir(parents=True)
    settings = PretrainSettings(input_size=input_size, modalities=modalities, epochs=epochs).as_dict()
    source = {"pool": pool, "objects": 3, "bags": [f"{pool}-{(world or 'c' * 12)[:12]}"]}
    entries = {}
    for modality in modalities:
        prior_weights(folder, modality, "resnet18").write_bytes(b"")
        entries[modality] = {"weights": f"{modality}-resnet18.pt", "categories": ["board", "cup"]}
        if recorded:
            entries[modality]["preprocessing"] = PreprocessConfig.for_size(modality, input_size).as_dict()
    if recorded and world:
        source["world"] = world
    info = folder / PRIOR_INFO
    info.write_text(json.dumps({"source": source, "settings": settings, "modalities": entries}))
    os.utime(info, (mtime_s, mtime_s))
    return folder


def test_a_prior_from_another_world_loads_with_a_warning_naming_both(
    tmp_path: Path, caplog: pytest.LogCaptureFixture
) -> None:
    prior = write_prior(tmp_path / "pool1k-old")
    with caplog.at_level(logging.WARNING):
        info = fit_prior(prior, input_size="cpu", world=NEW_WORLD)
    assert info["source"]["world"] == OLD_WORLD
    warnings = [r.getMessage() for r in caplog.records if r.levelno == logging.WARNING]
    assert len(warnings) == 1 and OLD_WORLD[:12] in warnings[0] and NEW_WORLD[:12] in warnings[0]
    caplog.clear()
    with caplog.at_level(logging.WARNING):
        fit_prior(prior, input_size="cpu", world=OLD_WORLD)  # its own world, or none known: silent
        fit_prior(prior, input_size="cpu", world=None)
    assert not caplog.records


def test_a_prior_of_another_input_format_or_without_a_modality_is_refused(tmp_path: Path) -> None:
    small = write_prior(tmp_path / "small", input_size="64")
    with pytest.raises(PriorError, match=r"audio inputs.*n_mels 32, not 64.*--input-size cpu"):
        fit_prior(small, input_size="cpu", modalities=("audio",))
    with pytest.raises(PriorError, match=r"vision inputs.*crop_px 64, not 112"):
        fit_prior(small, input_size="cpu")
    assert fit_prior(small, input_size="64")["settings"]["input_size"] == "64"
    assert fit_prior(small, input_size=None)  # input size unknown: only the files are checked
    no_touch = write_prior(tmp_path / "no-touch", modalities=("vision", "audio"))
    with pytest.raises(PriorError, match="no touch resnet18 weights"):
        fit_prior(no_touch, input_size="cpu")
    with pytest.raises(PriorError, match="not a prior"):
        fit_prior(tmp_path, input_size="cpu")


def test_an_older_prior_names_its_world_by_its_bag_and_its_inputs_by_its_settings(tmp_path: Path) -> None:
    old = write_prior(tmp_path / "old", recorded=False)
    info = json.loads((old / PRIOR_INFO).read_text())
    assert "world" not in info["source"] and prior_world(info) == OLD_WORLD[:12]
    assert fit_prior(old, input_size="cpu")
    with pytest.raises(PriorError, match="crop_px 112, not 224"):
        fit_prior(old, input_size="224")
    assert prior_world({"source": {"bags": ["bags/mine-0123456789ab"]}}) is None  # no pool: unknown


def test_the_default_prior_is_found_without_a_matching_world(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, caplog: pytest.LogCaptureFixture
) -> None:
    monkeypatch.setattr(pools, "pool_world", lambda pool: NEW_WORLD)
    priors = model_store.priors_dir(tmp_path)
    older = write_prior(priors / "pool1k-older", world="d" * 64, mtime_s=1_000)
    newer = write_prior(priors / "renamed", mtime_s=2_000)  # found by its prior.json, not by its name
    write_prior(priors / "pool1k-224", world=NEW_WORLD, input_size="224", mtime_s=3_000)
    write_prior(priors / "pool2k-here", world=NEW_WORLD, pool="pool2k", mtime_s=4_000)
    write_prior(priors / "pool1k-long", world=NEW_WORLD, epochs=4, mtime_s=5_000)  # not the default settings
    with caplog.at_level(logging.WARNING):
        assert pools.default_prior(tmp_path) == newer
    assert any(OLD_WORLD[:12] in r.getMessage() and NEW_WORLD[:12] in r.getMessage() for r in caplog.records)
    assert pools.default_prior(tmp_path, input_size="224") == priors / "pool1k-224"
    assert pools.default_prior(tmp_path, pool="pool2k") == priors / "pool2k-here"
    assert pools.default_prior(tmp_path, pool="pool3k") is None
    here = write_prior(priors / "pool1k-here", world=NEW_WORLD, mtime_s=500)
    caplog.clear()
    with caplog.at_level(logging.WARNING):
        assert pools.default_prior(tmp_path) == here  # this world's prior wins over newer ones
    assert not caplog.records
    assert older.exists()


def test_the_default_prior_needs_no_world_and_is_refused_when_its_files_are_missing(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    def no_simulator(pool: str):
        raise WorldTruthError("no simulator")

    monkeypatch.setattr(pools, "pool_collection", no_simulator)
    prior = write_prior(model_store.priors_dir(tmp_path) / "pool1k-x")
    assert pools.pool_world("pool1k") is None
    assert pools.default_prior(tmp_path) == prior
    assert pools.checked_prior(prior, "cpu") == prior
    prior_weights(prior, "touch", "resnet18").unlink()
    with pytest.raises(PriorError, match="no touch resnet18 weights"):
        pools.default_prior(tmp_path)


def test_a_prior_named_by_hand_is_checked_against_its_pool_s_present_world(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, caplog: pytest.LogCaptureFixture
) -> None:
    monkeypatch.setattr(pools, "pool_world", lambda pool: NEW_WORLD)
    prior = write_prior(tmp_path / "mine")
    with caplog.at_level(logging.WARNING):
        assert pools.checked_prior(prior, "cpu") == prior
    assert any(NEW_WORLD[:12] in r.getMessage() for r in caplog.records)
    with pytest.raises(PriorError, match="--input-size 224"):
        pools.checked_prior(prior, "224")


def test_a_pool_s_source_records_the_world_its_bag_was_recorded_in(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    materials = {"pool1k_000": "wood", "pool1k_001": "steel"}
    collection = StudyCollection("pool1k", "pool1k", tuple(sorted(materials)), chunk_size=50)
    monkeypatch.setattr(pools, "pool_collection", lambda pool: (collection, materials))
    monkeypatch.setattr(pools, "bag_root", lambda: tmp_path)
    bag = pools.merged_bag(collection, materials, tmp_path)
    bag.mkdir()
    (bag / "metadata.yaml").write_text("")
    bags, source = pools.pool_source("pool1k")
    assert bags == [bag]
    assert source == {"pool": "pool1k", "objects": 2, "bags": [bag.name],
                      "world": world_digest(collection, materials)}
    assert prior_world({"source": source}) == bag.name.rsplit("-", 1)[1]


def test_the_main_job_and_the_study_refuse_a_prior_that_does_not_fit(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture
) -> None:
    from run_cell import get_args_parser as cell_args
    from run_cell import job_prior
    from run_study import resolve_prior

    monkeypatch.setattr(pools, "pool_world", lambda pool: NEW_WORLD)
    large = write_prior(tmp_path / "large", input_size="224")
    with pytest.raises(SystemExit) as stopped:
        job_prior(cell_args().parse_args(["--prior", str(large)]))
    assert stopped.value.code == 2
    assert "run_cell.py: error: the prior" in capsys.readouterr().err
    assert job_prior(cell_args().parse_args(["--prior", str(large), "--input-size", "224"])) == large
    assert job_prior(cell_args().parse_args(["--prior", "none"])) is None
    assert resolve_prior(str(large), "224") == str(large)
    with pytest.raises(PriorError, match="--input-size cpu"):
        resolve_prior(str(large), "cpu")
