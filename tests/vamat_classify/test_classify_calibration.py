"""Temperature scaling and calibration error, against cases worked out by hand."""

import numpy as np
import pytest

from vamat_classify.core.calibration import (
    apply_temperature,
    fit_temperature,
    log_probabilities,
    nll,
    reliability,
)


def overconfident(rng: np.random.Generator, n: int = 600) -> tuple[np.ndarray, np.ndarray]:
    """Logits 5 times too sharp: labels drawn from softmax(z / 5)."""
    logits = rng.normal(size=(n, 4)) * 5.0
    true = apply_temperature(logits, 5.0)
    labels = np.array([rng.choice(4, p=p) for p in true])
    return logits, labels


def test_over_confident_logits_get_a_temperature_above_one_and_a_lower_error():
    logits, labels = overconfident(np.random.default_rng(0))
    temperature, fitted = fit_temperature(logits, labels)
    assert fitted and 3.5 < temperature < 7.0
    before = reliability(apply_temperature(logits, 1.0), labels)
    after = reliability(apply_temperature(logits, temperature), labels)
    assert after.ece < before.ece / 2
    assert nll(apply_temperature(logits, temperature), labels) < nll(apply_temperature(logits, 1.0), labels)


def test_log_probabilities_give_the_temperature_of_their_logits():
    logits, labels = overconfident(np.random.default_rng(1))
    from_logits, _ = fit_temperature(logits, labels)
    from_probabilities, _ = fit_temperature(log_probabilities(apply_temperature(logits, 1.0)), labels)
    assert from_probabilities == pytest.approx(from_logits, rel=1e-4)


def test_temperature_changes_no_prediction():
    logits, _ = overconfident(np.random.default_rng(2), 50)
    assert (apply_temperature(logits, 3.0).argmax(1) == logits.argmax(1)).all()


def test_without_samples_the_temperature_is_one_and_not_fitted():
    assert fit_temperature(np.zeros((0, 3)), np.zeros(0, np.int64)) == (1.0, False)


def test_expected_calibration_error_by_hand():
    # bin (0.5, 0.6]: confidences .55 and .55, one right: |0.5 - 0.55| = 0.05
    # bin (0.9, 1.0]: confidence .95, wrong: |0 - 0.95| = 0.95; ECE = (2 * 0.05 + 0.95) / 3 = 0.35
    probabilities = np.array([[0.55, 0.45], [0.55, 0.45], [0.95, 0.05]])
    labels = np.array([0, 1, 1])
    bins = reliability(probabilities, labels)
    assert bins.counts.sum() == 3 and bins.counts[5] == 2 and bins.counts[9] == 1
    assert bins.ece == pytest.approx(0.35)
    assert np.isnan(reliability(np.zeros((0, 2)), np.zeros(0, np.int64)).ece)
