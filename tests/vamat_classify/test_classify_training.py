"""Training on a small synthetic bag: beats chance on unseen objects, repeatable under a seed."""

import json
from pathlib import Path

import numpy as np
import pytest
import torch
from classify_synth import MATERIALS, tiny_preprocess, write_synthetic_bag
from evaluate import get_args_parser as evaluate_args
from evaluate import main as evaluate_main
from torch.utils.data import WeightedRandomSampler
from train import get_args_parser as train_args
from train import main as train_main

from vamat_classify.checkpoint import load_checkpoint
from vamat_classify.core.classifier import MaterialClassifier
from vamat_classify.core.dataset import ModalityDataset, object_materials, split_by_object
from vamat_classify.core.experiment import train_classifier
from vamat_classify.core.fusion import (
    EmbeddingSet,
    FusionConfig,
    fused_probabilities,
    sample_sets,
    train_fusion,
)
from vamat_classify.core.preprocess import Preprocessor
from vamat_classify.core.recognisers import RecogniserSpec
from vamat_classify.core.training import PreparedDataset, fit, make_loader, recipe
from vamat_classify.dataset_cache import read_bag


@pytest.fixture(scope="module")
def bag(tmp_path_factory: pytest.TempPathFactory) -> Path:
    path = tmp_path_factory.mktemp("bags") / "synthetic"
    write_synthetic_bag(path, objects_per_material=3, samples_per_modality=3, seed=1)
    return path


@pytest.fixture(scope="module")
def vision(bag: Path) -> ModalityDataset:
    return read_bag(bag)["vision"]


def test_vision_beats_chance_on_unseen_objects_and_repeats(vision: ModalityDataset) -> None:
    split = split_by_object(object_materials([vision]), n_splits=3, seed=0)
    spec = RecogniserSpec(input_size="64", epochs=2, tuned_epochs=3, batch_size=8, seed=4)
    runs = [train_classifier(vision, split, spec, kinds=("tuned", "features")) for _ in range(2)]
    metrics = runs[0].payload["metrics"]
    assert set(metrics["candidates"]) == {"tuned", "features"}
    val = {kind: c["val_accuracy"] for kind, c in metrics["candidates"].items()}
    assert metrics["selected"] == max(val, key=lambda kind: (val[kind], kind == "tuned"))
    assert runs[0].payload["recogniser"] == metrics["selected"]
    assert metrics["samples"]["test"] == 18
    assert metrics["test_accuracy"] >= 0.4, metrics  # chance is 1/6
    calibration = runs[0].payload["calibration"]
    assert calibration["fitted"] and calibration["val_samples"] == 18
    assert 0.05 <= calibration["temperature"] <= 20.0
    assert calibration["object_exponent_fitted"] and 0.02 <= calibration["object_exponent"] <= 2.0
    assert np.array(calibration["val_confusion"]).shape == (6, 6)
    assert np.array(calibration["val_confusion"]).sum() == 18
    assert calibration["val_nll"][1] <= calibration["val_nll"][0] + 1e-9  # fitted to lower it
    for kind, scores in runs[0].payload["metrics"]["candidates"].items():
        again = runs[1].payload["metrics"]["candidates"][kind]
        assert (scores["val_accuracy"], scores["test_accuracy"]) == (
            again["val_accuracy"], again["test_accuracy"])
    for key, value in runs[0].payload["model_state"].items():
        assert torch.equal(value, runs[1].payload["model_state"][key]), key


def test_touch_recipe_balances_classes(vision: ModalityDataset) -> None:
    config = recipe("touch")
    settings = (config.optimizer, config.lr, config.momentum, config.step_size, config.gamma)
    assert settings == ("sgd", 1e-3, 0.9, 7, 0.1)
    assert config.weighted_sampler and config.early_stopping_patience > 0 and not config.augment
    data = PreparedDataset(vision.subset(range(6)), Preprocessor(tiny_preprocess("vision")))
    loader = make_loader(data, config, torch.Generator().manual_seed(0), train=True)
    assert isinstance(loader.sampler, WeightedRandomSampler)
    vision_recipe = recipe("vision")
    assert (vision_recipe.optimizer, vision_recipe.lr, vision_recipe.betas, vision_recipe.eps) == (
        "adam", 1e-4, (0.9, 0.999), 1e-8)


def test_fusion_mlp_trains_on_training_objects() -> None:
    rng = np.random.default_rng(0)
    centres = rng.normal(0, 1, (3, 6, 8))  # modality x material x feature

    def modality_set(m: int, objects: range) -> EmbeddingSet:
        labels = np.repeat([o % 6 for o in objects], 4)
        embeddings = centres[m][labels] + rng.normal(0, 0.6, (len(labels), 8))
        return EmbeddingSet(embeddings.astype(np.float32), labels, [f"o{o}" for o in np.repeat(objects, 4)])

    train = [modality_set(m, range(0, 24)) for m in range(3)]
    test = [modality_set(m, range(24, 36)) for m in range(3)]
    features, labels, groups = sample_sets(train, 2, np.random.default_rng(1))
    assert features.shape == (24 * 8, 24) and len(set(groups)) == 24
    model, history = train_fusion(features, labels, 6, FusionConfig(epochs=30, seed=0))
    assert history[-1]["train_loss"] < history[0]["train_loss"]
    test_features, test_labels, _ = sample_sets(test, 1, np.random.default_rng(2))
    accuracy = (fused_probabilities(model, test_features).argmax(1) == test_labels).mean()
    assert accuracy > 0.9


def test_train_and_evaluate_scripts_write_their_reports(bag: Path, tmp_path: Path) -> None:
    common = ["--bag", str(bag), "--cache-dir", str(tmp_path / "cache")]
    args = train_args().parse_args([*common, "--modality", "vision", "audio", "--input-size", "cpu",
                                    "--epochs", "1", "--n-splits", "3", "--batch-size", "8", "--fusion",
                                    "--fusion-epochs", "5", "--output-dir", str(tmp_path / "train"),
                                    "--run-name", "r"])
    summary = train_main(args)
    run = tmp_path / "train" / "r"
    for name in ("vision", "audio"):
        assert {"checkpoint.pt", "curves.csv", "curves.png", "metrics.json"} <= {
            p.name for p in (run / name).iterdir()}
    assert summary["initialisation"] == "scratch" and "fusion" in summary["models"]
    checkpoints = [str(run / m / "checkpoint.pt") for m in ("vision", "audio", "fusion")]
    metrics = evaluate_main(evaluate_args().parse_args([
        *common, "--checkpoint", *checkpoints, "--n-combinations", "2",
        "--output-dir", str(tmp_path / "eval"), "--run-name", "e"]))
    report = (tmp_path / "eval" / "e" / "report.md").read_text()
    for table in ("Table 2", "Table 3", "Table 4", "Table 6", "precision"):
        assert table in report
    names = {r["name"] for r in metrics["results"]}
    assert names == {"vision", "audio", "fusion"}
    split = json.loads((run / "summary.json").read_text())["split"]
    assert all(r["objects"] == len(split["test_objects"]) for r in metrics["results"])
    assert len(list((tmp_path / "eval" / "e").glob("confusion_*.png"))) == 3


class Points(torch.utils.data.Dataset):
    """Two-class points; ``flip`` labels them the other way round (a validation set that disagrees)."""

    def __init__(self, flip: bool) -> None:
        self.x = torch.from_numpy(np.random.default_rng(0).normal(0, 1, (32, 2)).astype(np.float32))
        self.labels = ((self.x[:, 0] > 0) != flip).long()

    def __len__(self) -> int:
        return len(self.x)

    def __getitem__(self, i: int) -> tuple[torch.Tensor, torch.Tensor]:
        return self.x[i], self.labels[i]


def test_early_stopping_keeps_the_best_validation_epoch() -> None:
    torch.manual_seed(0)
    model = torch.nn.Linear(2, 2)
    config = recipe("touch", epochs=10, batch_size=8, lr=0.5, early_stopping_patience=2,
                    weighted_sampler=False)
    result = fit(model, Points(False), Points(True), config)
    losses = [h.val_loss for h in result.history]
    assert len(result.history) < 10 and result.best_epoch == int(np.argmin(losses)) + 1
    assert len(result.history) == result.best_epoch + 2


def test_a_seventh_material_in_the_bags_trains_a_seven_way_classifier(tmp_path: Path) -> None:
    """The label set is data: a bag with glass beside the study's six trains and fuses seven labels."""
    materials = (*MATERIALS, "glass")
    bag = tmp_path / "seven"
    write_synthetic_bag(bag, objects_per_material=3, samples_per_modality=2, seed=3, materials=materials)
    args = train_args().parse_args([
        "--bag", str(bag), "--cache-dir", str(tmp_path / "cache"), "--modality", "vision", "touch",
        "--input-size", "cpu", "--epochs", "1", "--n-splits", "3", "--batch-size", "8", "--fusion",
        "--fusion-epochs", "2", "--output-dir", str(tmp_path / "train"), "--run-name", "r"])
    train_main(args)
    run = tmp_path / "train" / "r"
    payloads = {m: load_checkpoint(run / m / "checkpoint.pt") for m in ("vision", "touch", "fusion")}
    for payload in payloads.values():
        assert payload["labels"] == sorted(materials)
    classifier = MaterialClassifier.from_checkpoint(payloads["vision"])
    image = read_bag(bag)["vision"].inputs[0]
    assert classifier.classify(image).probabilities.shape == (7,)
