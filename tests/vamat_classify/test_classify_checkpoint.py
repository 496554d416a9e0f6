"""Checkpoints round-trip through the one loader; anything else is refused and never runs."""

import os
import pickle
from pathlib import Path

import numpy as np
import pytest
import torch
from classify_synth import MATERIALS

from vamat_classify.checkpoint import CheckpointError, load_checkpoint, save_checkpoint
from vamat_classify.core.classifier import MaterialClassifier
from vamat_classify.core.models import MaterialNet
from vamat_classify.core.preprocess import PreprocessConfig


def classifier_fields(modality: str = "touch") -> dict:
    preprocess = PreprocessConfig(modality, resize_px=36, crop_px=32)
    model = MaterialNet("resnet18", len(MATERIALS), preprocess.in_channels)
    return {"labels": list(MATERIALS), "modality": modality, "backbone": "resnet18",
            "embedding_dim": model.embedding_dim, "preprocessing": preprocess.as_dict(),
            "config": {"model_id": "test-model", "lr": 1e-3}, "split": {"test_objects": ["a"]},
            "metrics": {"test_accuracy": 0.5}, "model_state": model.state_dict()}


@pytest.fixture(scope="module")
def saved(tmp_path_factory: pytest.TempPathFactory) -> Path:
    path = tmp_path_factory.mktemp("ckpt") / "checkpoint.pt"
    return save_checkpoint(path, "classifier", **classifier_fields())


def test_round_trip_rebuilds_the_same_classifier(saved: Path) -> None:
    payload = load_checkpoint(saved, kind="classifier")
    assert payload["labels"] == list(MATERIALS) and payload["config"]["model_id"] == "test-model"
    classifier = MaterialClassifier.from_checkpoint(payload)
    reference = classifier_fields()["model_state"]
    state = classifier.scorer.model.state_dict()
    assert state.keys() == reference.keys()
    assert classifier.modality == "touch" and classifier.model_id == "test-model"


def test_wrong_kind_is_refused(saved: Path) -> None:
    with pytest.raises(CheckpointError, match="expected fusion"):
        load_checkpoint(saved, kind="fusion")


class Exploit:
    def __init__(self, marker: Path) -> None:
        self.marker = marker

    def __reduce__(self):
        return os.system, (f"touch {self.marker}",)


def test_a_pickle_with_code_is_refused_and_nothing_runs(tmp_path: Path) -> None:
    marker = tmp_path / "ran"
    path = tmp_path / "evil.pt"
    torch.save({"format": "vamat.checkpoint", "payload": Exploit(marker)}, path)
    with pytest.raises(CheckpointError, match="refused"):
        load_checkpoint(path)
    assert not marker.exists()


def test_a_plain_pickle_is_refused(tmp_path: Path) -> None:
    path = tmp_path / "plain.pkl"
    marker = tmp_path / "ran"
    path.write_bytes(pickle.dumps(Exploit(marker), protocol=2))
    with pytest.raises(CheckpointError):
        load_checkpoint(path)
    assert not marker.exists()
    path.write_bytes(pickle.dumps({"weights": [1, 2, 3]}, protocol=2))
    with pytest.raises(CheckpointError):
        load_checkpoint(path)


def test_a_truncated_file_is_refused(saved: Path, tmp_path: Path) -> None:
    path = tmp_path / "truncated.pt"
    path.write_bytes(saved.read_bytes()[: saved.stat().st_size // 2])
    with pytest.raises(CheckpointError, match="not a readable checkpoint"):
        load_checkpoint(path)


def test_another_projects_model_is_refused(tmp_path: Path) -> None:
    path = tmp_path / "other.pt"
    torch.save(torch.nn.Linear(3, 2).state_dict(), path)
    with pytest.raises(CheckpointError, match="not a vamat checkpoint"):
        load_checkpoint(path)
    torch.save(torch.nn.Linear(3, 2), path)  # a whole pickled module
    with pytest.raises(CheckpointError, match="refused unread"):
        load_checkpoint(path)


@pytest.mark.parametrize("missing", ["labels", "model_state", "preprocessing", "split"])
def test_incomplete_checkpoints_are_refused(tmp_path: Path, missing: str) -> None:
    fields = classifier_fields()
    payload = {"format": "vamat.checkpoint", "version": 1, "kind": "classifier", **fields}
    del payload[missing]
    torch.save(payload, tmp_path / "partial.pt")
    with pytest.raises(CheckpointError, match=missing):
        load_checkpoint(tmp_path / "partial.pt")
    with pytest.raises(CheckpointError):
        del fields[missing]
        save_checkpoint(tmp_path / "never.pt", "classifier", **fields)


def test_a_missing_file_says_how_to_train(tmp_path: Path) -> None:
    with pytest.raises(CheckpointError, match="scripts/train.py"):
        load_checkpoint(tmp_path / "nothing.pt")


def test_a_loaded_classifier_predicts_like_the_saved_model(tmp_path: Path) -> None:
    torch.manual_seed(0)
    fields = classifier_fields("audio")
    path = save_checkpoint(tmp_path / "audio.pt", "classifier", **fields)
    classifier = MaterialClassifier.from_checkpoint(load_checkpoint(path))
    reference = MaterialNet("resnet18", len(MATERIALS), 1)
    reference.load_state_dict(fields["model_state"])
    clip = np.sin(np.arange(44100, dtype=np.float32) * 0.05) * 0.5
    prediction = classifier.classify(clip, 44100)
    expected, embedding = reference.eval().predict(classifier.scorer.preprocessor(clip, 44100)[None])
    assert np.allclose(prediction.probabilities, expected[0].numpy(), atol=1e-6)
    assert prediction.embedding.shape == (512,)
    # channels-last convolutions sum in another order than the reference's: equal to float32 rounding
    assert np.allclose(prediction.embedding, embedding[0].numpy(), atol=1e-5)


def test_a_calibrated_classifier_divides_its_logits_by_the_temperature(tmp_path: Path) -> None:
    fields = classifier_fields("audio")
    plain = MaterialClassifier.from_checkpoint(
        load_checkpoint(save_checkpoint(tmp_path / "a.pt", "classifier", **fields)))
    calibrated = MaterialClassifier.from_checkpoint(load_checkpoint(save_checkpoint(
        tmp_path / "b.pt", "classifier", **fields, calibration={"temperature": 2.5, "fitted": True})))
    assert plain.temperature == 1.0 and calibrated.temperature == 2.5  # a checkpoint without one: T = 1
    clip = np.sin(np.arange(44100, dtype=np.float32) * 0.05) * 0.5
    raw, scaled = plain.classify(clip, 44100).probabilities, calibrated.classify(clip, 44100).probabilities
    expected = np.exp(np.log(raw) / 2.5) / np.exp(np.log(raw) / 2.5).sum()
    assert np.allclose(scaled, expected, atol=1e-5) and scaled.argmax() == raw.argmax()


@pytest.mark.parametrize(("changes", "reason"), [
    ({"recogniser": "oracle"}, "unknown recogniser kind 'oracle'"),
    ({"recogniser": "features"}, "without its feature model"),
    ({"recogniser": "features", "feature_family": "trees", "feature_state": {"mean": [0.0]}},
     "feature_state that is not a tensor dict"),
    ({"recogniser": "tuned", "model_state": {}}, "without network weights"),
])
def test_a_recogniser_without_what_its_kind_needs_is_refused(tmp_path: Path, changes: dict,
                                                            reason: str) -> None:
    with pytest.raises(CheckpointError, match=reason):
        save_checkpoint(tmp_path / "never.pt", "classifier", **{**classifier_fields(), **changes})
