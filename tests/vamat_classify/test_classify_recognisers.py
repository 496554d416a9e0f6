"""Recogniser kinds: feature models as tensors, checkpoints of each kind, nested choice, tempering."""

from pathlib import Path

import numpy as np
import pytest
from classify_synth import write_synthetic_bag
from sklearn.ensemble import ExtraTreesClassifier
from sklearn.linear_model import LogisticRegression
from sklearn.preprocessing import StandardScaler

from vamat_classify.checkpoint import load_checkpoint, save_checkpoint
from vamat_classify.core import adaptive, calibration, experiment
from vamat_classify.core.classifier import MaterialClassifier
from vamat_classify.core.dataset import ModalityDataset, object_materials, split_by_object
from vamat_classify.core.feature_models import TREES, fit_feature_model
from vamat_classify.core.recognisers import KINDS, RecogniserSpec, select
from vamat_classify.dataset_cache import read_bag


@pytest.fixture(scope="module")
def vision(tmp_path_factory: pytest.TempPathFactory) -> ModalityDataset:
    path = tmp_path_factory.mktemp("kinds") / "bag"
    write_synthetic_bag(path, objects_per_material=3, samples_per_modality=2, seed=3)
    return read_bag(path)["vision"]


def blobs(seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    labels = rng.integers(0, 4, 240)  # labels 4 and 5 never occur: absent from training
    features = rng.normal(size=(240, 7)) + labels[:, None] * np.linspace(0.2, 1.0, 7)
    return features.astype(np.float32), labels


def test_feature_models_predict_exactly_as_scikit_learn_did() -> None:
    features, labels = blobs()
    scaled = StandardScaler().fit(features).transform(features).astype(np.float32)
    reference = {
        "linear": LogisticRegression(C=1.0, max_iter=5000, random_state=0).fit(scaled, labels),
        "trees": ExtraTreesClassifier(n_estimators=TREES, max_features="sqrt", random_state=0,
                                      n_jobs=1).fit(scaled, labels),
    }
    for family, fitted in reference.items():
        model = fit_feature_model(family, features, labels, 6, seed=0)
        ours = np.exp(model.predict_log_proba(features))
        assert ours.shape == (240, 6) and np.allclose(ours.sum(1), 1.0)
        assert np.allclose(ours[:, :4], fitted.predict_proba(scaled), atol=1e-6), family
        assert (ours[:, 4:] < 1e-9).all()  # the absent labels


@pytest.mark.parametrize("kind", ["paper", "tuned", "features", "hybrid"])
def test_every_kind_saves_loads_and_votes_as_it_trained(vision: ModalityDataset, kind: str,
                                                        tmp_path: Path) -> None:
    split = split_by_object(object_materials([vision]), n_splits=3, seed=0)
    spec = RecogniserSpec(input_size="64", epochs=1, tuned_epochs=1, batch_size=8)
    trained = experiment.train_classifier(vision, split, spec, kinds=(kind,))
    payload = load_checkpoint(save_checkpoint(tmp_path / "c.pt", "classifier", **trained.payload))
    assert payload["recogniser"] == kind and KINDS[kind].form in ("network", "features", "hybrid")
    loaded = MaterialClassifier.from_checkpoint(payload)
    built = MaterialClassifier.from_checkpoint(trained.payload)
    test = vision.select(objects=split.test_objects)
    for ours, theirs in zip(loaded.classify_batch(test.inputs, test.sample_rates_hz),
                            built.classify_batch(test.inputs, test.sample_rates_hz), strict=True):
        assert np.allclose(ours.probabilities, theirs.probabilities, atol=1e-6)
        assert ours.embedding.shape == (payload["embedding_dim"],)
    assert loaded.temperature == payload["calibration"]["temperature"]


def test_the_choice_sees_only_validation_objects(vision: ModalityDataset, monkeypatch) -> None:
    """A spy on the inner split: training sees training objects, the choice validation objects only."""
    split = split_by_object(object_materials([vision]), n_splits=3, seed=0)
    seen: dict[str, set[str]] = {"train": set(), "val": set(), "chosen on": set()}
    real_train, real_calibrate = experiment.train_candidates, experiment.calibrate

    def spy_train(kinds, parts, features, spec, on_epoch=None):
        seen["train"] |= set(parts["train"].object_ids)
        seen["val"] |= set(parts["val"].object_ids)
        return real_train(kinds, parts, features, spec, on_epoch)

    def spy_calibrate(classifier, validation):
        seen["chosen on"] |= set(validation.object_ids)
        return real_calibrate(classifier, validation)

    monkeypatch.setattr(experiment, "train_candidates", spy_train)
    monkeypatch.setattr(experiment, "calibrate", spy_calibrate)
    spec = RecogniserSpec(input_size="64", epochs=1, batch_size=8)
    trained = experiment.train_classifier(vision, split, spec, kinds=("features", "paper"))
    assert seen["train"] == set(split.train_objects) and seen["chosen on"] == set(split.val_objects)
    assert not (seen["train"] | seen["chosen on"]) & set(split.test_objects)
    scores = {k: c["val_accuracy"] for k, c in trained.payload["metrics"]["candidates"].items()}
    assert trained.payload["metrics"]["selected"] == select(scores)


def test_select_prefers_validation_accuracy_then_the_earlier_candidate() -> None:
    assert select({"paper": 0.4, "tuned": 0.6, "features": 0.6}) == "tuned"
    assert select({"paper": float("nan"), "features": 0.1}) == "features"
    assert select({"paper": float("nan"), "features": float("nan")}) == "paper"


def test_the_tempered_product_is_the_hand_computed_one() -> None:
    first, second = np.array([0.6, 0.3, 0.1]), np.array([0.5, 0.1, 0.4])
    a = 0.5
    hand = np.array([(0.6 * 0.5) ** a, (0.3 * 0.1) ** a, (0.1 * 0.4) ** a])
    hand /= hand.sum()
    assert np.allclose(calibration.object_posteriors([np.stack([first, second])], a)[0], hand)
    assert np.allclose(adaptive.posterior([first, second], 3, [a, a]), hand)
    assert np.allclose(adaptive.posterior([first, second], 3), first * second / (first * second).sum())


def test_the_exponent_of_duplicated_samples_is_one_half() -> None:
    """Two copies of one calibrated sample tell what one does: the product must be square-rooted."""
    rng = np.random.default_rng(0)
    groups, labels = [], []
    for _ in range(3000):
        voted, confidence = int(rng.integers(6)), float(rng.uniform(0.3, 0.95))
        p = np.full(6, (1.0 - confidence) / 5.0)
        p[voted] = confidence
        others = [k for k in range(6) if k != voted]
        labels.append(voted if rng.random() < confidence else int(rng.choice(others)))
        groups.append(np.stack([p, p]))
    exponent, fitted = calibration.fit_object_exponent(groups, labels)
    assert fitted and abs(exponent - 0.5) < 0.05, exponent
    assert calibration.fit_object_exponent([p[None] for p in [np.ones(6) / 6]], [0]) == (1.0, False)


def test_the_prior_kinds_start_from_the_prior_and_the_linear_one_keeps_it(vision: ModalityDataset,
                                                                         tmp_path: Path) -> None:
    """prior_tuned starts from the prior's weights; prior_linear trains its head only, batch norm included."""
    import torch
    from torchvision import models

    from vamat_classify.core.priors import prior_weights
    from vamat_classify.core.recognisers import train_candidates

    torch.manual_seed(7)
    prior = models.resnet18(weights=None)
    torch.save(prior.state_dict(), prior_weights(tmp_path, "vision", "resnet18"))
    split = split_by_object(object_materials([vision]), n_splits=3, seed=0)
    parts = {name: vision.select(objects=objects) for name, objects in
             (("train", split.train_objects), ("val", split.val_objects), ("test", split.test_objects))}
    spec = RecogniserSpec(input_size="64", tuned_epochs=1, batch_size=8, prior=tmp_path)
    trained = train_candidates(("prior_tuned", "prior_linear"), parts, {}, spec)
    start = {k: v for k, v in prior.state_dict().items() if not k.startswith("fc.")}
    linear = trained["prior_linear"].fields["model_state"]
    assert all(torch.equal(linear[f"backbone.{k}"], v) for k, v in start.items())  # frozen, BN stats too
    tuned = trained["prior_tuned"].fields["model_state"]
    assert not torch.equal(tuned["backbone.conv1.weight"], start["conv1.weight"])  # fine-tuned
    assert trained["prior_tuned"].fields["config"]["initialisation"].startswith("weights")
