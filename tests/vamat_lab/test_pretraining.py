"""Pretraining a prior on categories: material-free labels, a weights file the training loads, DDP."""

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import torch
from classify_synth import write_synthetic_bag
from pretrain import get_args_parser as pretrain_args
from pretrain import main as pretrain_main

from vamat_classify.core.dataset import DatasetError, ModalityDataset
from vamat_classify.core.models import MaterialNet, ModelError
from vamat_classify.core.preprocess import PreprocessConfig
from vamat_classify.core.priors import (
    PRIOR_INFO,
    PriorError,
    fit_prior,
    initialisation_name,
    prior_weights,
    weights_file,
)
from vamat_classify.dataset_cache import read_bag
from vamat_classify.training_run import TrainingOptions, train_models
from vamat_lab.pretraining import category_labels, thin, validation_objects

REPO = Path(__file__).resolve().parents[2]
CATEGORIES = ("cup", "board")


def tiny_run(bag: Path, output: Path, modalities: str) -> list[str]:
    """Return pretrain.py's arguments for one epoch at the smallest input size."""
    return [
        "--bags",
        str(bag),
        "--output",
        str(output),
        "--epochs",
        "1",
        "--input-size",
        "64",
        "--modalities",
        modalities,
    ]


@pytest.fixture(scope="module")
def pool_bag(tmp_path_factory: pytest.TempPathFactory) -> Path:
    bag = tmp_path_factory.mktemp("pool") / "bag"
    write_synthetic_bag(bag, objects_per_material=2, samples_per_modality=2, categories=CATEGORIES)
    return bag


@pytest.fixture(scope="module")
def prior(pool_bag: Path, tmp_path_factory: pytest.TempPathFactory) -> Path:
    output = tmp_path_factory.mktemp("priors") / "tiny-prior"
    args = pretrain_args().parse_args(tiny_run(pool_bag, output, "vision,audio"))
    assert pretrain_main(args) == 0
    return output


def dataset(categories: list[str], materials: tuple[str, ...] = ("wood",)) -> ModalityDataset:
    data = ModalityDataset("vision")
    for i, category in enumerate(categories):
        data.append(
            np.zeros((4, 4, 3), np.uint8),
            material=materials[i % len(materials)],
            object_id=f"o{i}",
            episode_id=f"e{i}",
            strategy="random",
            index=0,
            category=category,
        )
    return data


def test_the_bag_gives_every_sample_its_category(pool_bag: Path) -> None:
    data = read_bag(pool_bag)["vision"]
    assert set(data.categories) == set(CATEGORIES)
    labels, names = category_labels(data)
    assert names == sorted(CATEGORIES)
    assert [names[i] for i in labels] == data.categories


def test_category_labels_never_include_a_material_name() -> None:
    """The materials are the data's own label set: a category naming one of them is refused."""
    with pytest.raises(DatasetError, match="name a material"):
        category_labels(dataset(["cup", "steel_pan"], materials=("wood", "steel")))
    with pytest.raises(DatasetError, match="name a material"):
        category_labels(dataset(["glass_jar", "cup"], materials=("glass", "wood")))
    with pytest.raises(DatasetError, match="no category"):
        category_labels(dataset(["cup", ""]))


def test_thin_keeps_the_first_samples_of_each_object_by_strategy_and_index() -> None:
    data = ModalityDataset("touch")
    for strategy, index in (("random", 1), ("attention", 2), ("random", 0), ("attention", 0)):
        data.append(
            np.zeros((2, 2, 3), np.uint8),
            material="wood",
            object_id="o",
            episode_id=strategy,
            strategy=strategy,
            index=index,
            category="cup",
        )
    kept = thin(data, 2)
    assert list(zip(kept.strategies, kept.indices, strict=True)) == [("attention", 0), ("attention", 2)]
    assert len(thin(data, 0)) == 4


def test_validation_objects_are_seeded_and_never_empty() -> None:
    objects = [f"o{i}" for i in range(40)]
    assert validation_objects(objects, 0.1, 3) == validation_objects(objects, 0.1, 3)
    assert len(validation_objects(objects, 0.1, 3)) == 4
    assert len(validation_objects(objects[:3], 0.05, 0)) == 1


def test_pretraining_writes_a_prior_that_the_training_loads(
    prior: Path, pool_bag: Path, tmp_path: Path
) -> None:
    info = json.loads((prior / PRIOR_INFO).read_text())
    assert set(info["modalities"]) == {"vision", "audio"}
    assert info["modalities"]["vision"]["categories"] == sorted(CATEGORIES)
    assert info["modalities"]["audio"]["preprocessing"] == PreprocessConfig.for_size("audio", "64").as_dict()
    assert fit_prior(prior, input_size="64", modalities=("vision", "audio")) == info
    with pytest.raises(PriorError, match="pretrained on other vision inputs"):
        fit_prior(prior, input_size="cpu", modalities=("vision",))
    weights = prior_weights(prior, "vision", "resnet18")
    state = torch.load(weights, weights_only=True)
    assert not any(key.startswith("fc.") for key in state)
    torch.manual_seed(0)
    scratch = MaterialNet("resnet18", 6)
    torch.manual_seed(0)
    started = MaterialNet("resnet18", 6, init_weights=weights)
    assert torch.equal(started.backbone.conv1.weight, state["conv1.weight"])
    assert not torch.equal(started.backbone.conv1.weight, scratch.backbone.conv1.weight)
    audio = MaterialNet("resnet18", 6, 1, init_weights=prior_weights(prior, "audio", "resnet18"))
    assert audio.backbone.conv1.weight.shape[1] == 1

    summary = train_models(
        TrainingOptions(
            bags=(pool_bag,),
            modalities=("vision",),
            input_size="64",
            epochs=1,
            n_splits=3,
            init_weights=prior,
            cache_dir=tmp_path / "cache",
        ),
        tmp_path / "run",
    )
    assert summary["initialisation"] == f"prior {prior.name}"


def test_a_prior_without_the_modality_or_a_foreign_file_is_refused(prior: Path, tmp_path: Path) -> None:
    with pytest.raises(PriorError, match="no touch resnet18 weights"):
        weights_file(prior, "touch", "resnet18")
    with pytest.raises(ModelError, match="not a densenet121"):
        MaterialNet("densenet121", 6, init_weights=prior_weights(prior, "vision", "resnet18"))
    assert initialisation_name(None) == "scratch"
    assert initialisation_name(prior_weights(prior, "vision", "resnet18")) == f"prior {prior.name}"
    (tmp_path / "imagenet.pth").write_bytes(b"")
    assert initialisation_name(tmp_path / "imagenet.pth") == "weights imagenet.pth"


def test_an_existing_prior_is_kept(prior: Path, pool_bag: Path, capsys: pytest.CaptureFixture) -> None:
    before = prior_weights(prior, "vision", "resnet18").stat().st_mtime_ns
    args = pretrain_args().parse_args(["--bags", str(pool_bag), "--output", str(prior)])
    assert pretrain_main(args) == 0
    assert "exists" in capsys.readouterr().out
    assert prior_weights(prior, "vision", "resnet18").stat().st_mtime_ns == before


@pytest.mark.skipif(
    shutil.which("torchrun", path=str(Path(sys.executable).parent)) is None,
    reason="torchrun is not installed beside this Python",
)
def test_two_process_ddp_pretraining_writes_one_prior(pool_bag: Path, tmp_path: Path) -> None:
    torchrun = Path(sys.executable).parent / "torchrun"
    output = tmp_path / "ddp-prior"
    env = {**os.environ, "OMP_NUM_THREADS": "1"}
    result = subprocess.run(
        [
            str(torchrun),
            "--standalone",
            "--nproc_per_node=2",
            str(REPO / "scripts" / "pretrain.py"),
            *tiny_run(pool_bag, output, "touch"),
        ],
        cwd=tmp_path,
        env=env,
        capture_output=True,
        text=True,
        timeout=240,
        check=False,
    )
    assert result.returncode == 0, result.stderr[-3000:]
    info = json.loads((output / PRIOR_INFO).read_text())
    assert info["processes"] == 2
    assert info["modalities"]["touch"]["samples"]["train"] > 0
    assert prior_weights(output, "touch", "resnet18").is_file()
    assert not list(output.glob("*.partial"))
