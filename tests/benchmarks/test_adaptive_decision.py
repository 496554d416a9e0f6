"""One adaptive decision (posterior, three gains, the choice) against one vote of a classifier.

An adaptive episode decides before every probe; the decision must cost nothing beside what the
probe already costs. The baseline is the classifier's work for one sample, measured in the same
run: a ResNet-18 forward pass of one 112 px touch image on this CPU. The decision is the fusion
node's and the orchestrator's share: the calibrated product of up to 12 samples of 6 materials,
the expected information gain of each modality, and ``decide``. Figures are printed (run with
``scripts/run_tests.py --benchmarks``).
"""

import numpy as np
import pytest
from timing import best_of_ms

from vamat_classify.core.adaptive import AdaptiveConfig, LikelihoodModel, decide, expected_gains, posterior
from vamat_classify.core.classifier import MaterialClassifier, NetworkScorer
from vamat_classify.core.models import MaterialNet
from vamat_classify.core.preprocess import PreprocessConfig

REPEATS = 20


@pytest.mark.benchmark
def test_a_decision_against_one_vote() -> None:
    rng = np.random.default_rng(0)
    models = {m: LikelihoodModel.from_counts(rng.integers(0, 10, (6, 6)))
              for m in ("vision", "touch", "audio")}
    samples = list(rng.dirichlet(np.ones(6), 12))
    config = AdaptiveConfig()
    left = {"vision": 2, "touch": 3, "audio": 2}
    used = {"vision": 2, "touch": 1, "audio": 2}

    def decision() -> object:
        p = posterior(samples, 6)
        return decide(config, p, expected_gains(p, models), used, left, 12.0)

    preprocess = PreprocessConfig.for_size("touch", "cpu")
    scorer = NetworkScorer(MaterialNet("resnet18", 6, preprocess.in_channels), preprocess)
    classifier = MaterialClassifier(scorer, "touch", [str(k) for k in range(6)], "bench")
    image = rng.integers(0, 256, (240, 320, 3), dtype=np.uint8)
    decision_ms = best_of_ms(decision, 200)
    vote_ms = best_of_ms(lambda: classifier.classify(image), REPEATS)
    print(f"\nadaptive decision (12 samples, 6 materials, 3 gains): {1e3 * decision_ms:.0f} us; "
          f"one touch vote (ResNet-18, 112 px): {vote_ms:.1f} ms; "
          f"decision / vote = {decision_ms / vote_ms:.4f}")
    assert decision_ms < 0.05 * vote_ms
