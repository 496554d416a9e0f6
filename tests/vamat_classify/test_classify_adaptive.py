"""The adaptive policy's gains, choices and stops against hand-computed cases (stub posteriors)."""

import numpy as np
import pytest

from vamat_classify.core.adaptive import (
    AdaptiveConfig,
    LikelihoodModel,
    Probe,
    Stop,
    decide,
    fixed_order,
    posterior,
    run_episode,
)
from vamat_classify.core.calibration import apply_temperature
from vamat_common.vocabulary import StopReason

SHARP = LikelihoodModel(np.array([[0.9, 0.1], [0.1, 0.9]]))
BLUNT = LikelihoodModel(np.array([[0.7, 0.3], [0.3, 0.7]]))
EVEN = np.array([0.5, 0.5])
NONE_USED = {"vision": 0, "touch": 0, "audio": 0}


def config(**overrides) -> AdaptiveConfig:
    return AdaptiveConfig(**{"costs_s": {"vision": 1.0, "touch": 4.0, "audio": 3.0}, **overrides})


def test_expected_information_gain_is_the_mutual_information_in_bits():
    # 1 - H(0.9) = 0.531 bits; 1 - H(0.7) = 0.119 bits
    assert SHARP.expected_information_gain(EVEN) == pytest.approx(0.5310, abs=1e-4)
    assert BLUNT.expected_information_gain(EVEN) == pytest.approx(0.1187, abs=1e-4)
    assert SHARP.expected_information_gain(np.array([1.0, 0.0])) == 0.0  # nothing left to learn


def test_the_largest_gain_per_second_is_probed_next():
    gains = {"vision": 0.531, "touch": 0.119}
    left = {"vision": 4, "touch": 4, "audio": 0}
    # 0.531 / 1 s against 0.119 / 4 s: vision
    assert decide(config(), EVEN, gains, NONE_USED, left, 0.0) == Probe("vision", 0)
    # 0.531 / 10 s against 0.119 / 1 s: touch
    cheap_touch = config(costs_s={"vision": 10.0, "touch": 1.0, "audio": 3.0})
    assert decide(cheap_touch, EVEN, gains, NONE_USED, left, 0.0) == Probe("touch", 0)


def test_ties_go_to_the_cheaper_modality_then_to_the_modality_order():
    left = {"vision": 1, "touch": 1, "audio": 1}
    even_costs = config(costs_s={"vision": 2.0, "touch": 2.0, "audio": 1.0})
    assert decide(even_costs, EVEN, {}, NONE_USED, left, 0.0) == Probe("audio", 0)
    same = config(costs_s={"vision": 1.0, "touch": 1.0, "audio": 1.0})
    assert decide(same, EVEN, {}, NONE_USED, {"vision": 0, "touch": 1, "audio": 1}, 0.0) == Probe("touch", 0)


def test_within_a_modality_the_plan_order_is_kept():
    used = {"vision": 2, "touch": 0, "audio": 0}
    assert decide(config(), EVEN, {"vision": 1.0}, used, {"vision": 2}, 2.0) == Probe("vision", 2)


def test_a_stub_classifier_stops_when_confident_after_two_probes():
    episode = run_episode(config(threshold=0.9), {"vision": [np.array([0.8, 0.2])] * 4}, {"vision": SHARP}, 2)
    assert episode.probes == [Probe("vision", 0), Probe("vision", 1)]
    assert episode.stop_reason == StopReason.CONFIDENT
    assert episode.posterior[0] == pytest.approx(16 / 17)  # 0.941
    assert episode.cost_s == 2.0


def test_calibration_moves_the_stop():
    # T = 2 makes each (0.8, 0.2) a (2/3, 1/3): 0.8, 0.889, 0.941 after 2, 3 and 4 probes
    softened = apply_temperature(np.log([0.8, 0.2]), 2.0)
    assert softened == pytest.approx([2 / 3, 1 / 3])
    episode = run_episode(config(threshold=0.9), {"vision": [softened] * 6}, {"vision": SHARP}, 2)
    assert len(episode.probes) == 4 and episode.stop_reason == StopReason.CONFIDENT
    assert [p[0] for p in episode.posteriors] == pytest.approx([0.5, 2 / 3, 0.8, 8 / 9, 16 / 17])


def test_the_probe_budget_stops_an_unsure_episode():
    episode = run_episode(config(threshold=0.99, max_probes=3), {"vision": [np.array([0.8, 0.2])] * 6},
                          {"vision": SHARP}, 2)
    assert len(episode.probes) == 3 and episode.stop_reason == StopReason.BUDGET
    assert episode.posterior[0] == pytest.approx(64 / 65)  # 0.985


def test_the_cost_budget_skips_what_does_not_fit_and_stops_when_nothing_does():
    pools = {"vision": [EVEN] * 2, "touch": [EVEN] * 2}
    models = {"vision": SHARP, "touch": SHARP}
    episode = run_episode(config(max_cost_s=6.0), pools, models, 2)
    # views first (1 s each), then one press (4 s) fits in 6 s, a second does not
    assert episode.probes == [Probe("vision", 0), Probe("vision", 1), Probe("touch", 0)]
    assert episode.stop_reason == StopReason.BUDGET and episode.cost_s == 6.0


def test_an_episode_that_uses_every_candidate_is_exhausted():
    episode = run_episode(config(), {"audio": [EVEN]}, {"audio": BLUNT}, 2)
    assert episode.probes == [Probe("audio", 0)] and episode.stop_reason == StopReason.EXHAUSTED


def test_a_confident_prior_stops_before_any_probe():
    stop = decide(config(threshold=0.5), EVEN, {}, NONE_USED, {"vision": 1}, 0.0)
    assert stop == Stop(StopReason.CONFIDENT)


@pytest.mark.parametrize("bad, message", [
    ({"max_probes": 0}, "adaptive_max_probes must be >= 1: an episode without a probe cannot decide (got 0)"),
    ({"threshold": 0.0}, "adaptive_threshold must be in (0, 1]"),
    ({"max_cost_s": -1.0}, "adaptive_max_cost_s must be >= 0"),
    ({"costs_s": {"vision": 1.0, "touch": 0.0, "audio": 1.0}}, "probe costs must be positive"),
    ({"costs_s": {"vision": 1.0}}, "no probe cost for ['audio', 'touch']"),
])
def test_bad_settings_are_refused_with_a_clear_message(bad, message):
    with pytest.raises(ValueError) as error:
        config(**bad)
    assert message in str(error.value)


def test_the_posterior_is_the_normalised_product_and_does_not_depend_on_order():
    samples = [np.array([0.8, 0.2]), np.array([0.3, 0.7]), np.array([0.6, 0.4])]
    expected = np.array([0.8 * 0.3 * 0.6, 0.2 * 0.7 * 0.4])
    assert posterior(samples, 2) == pytest.approx(expected / expected.sum())
    assert posterior(samples[::-1], 2) == pytest.approx(posterior(samples, 2))
    assert posterior([], 3) == pytest.approx([1 / 3] * 3)


def test_smoothed_counts_make_no_vote_impossible():
    model = LikelihoodModel.from_counts(np.array([[3, 0], [0, 0]]))
    assert model.confusion == pytest.approx(np.array([[0.8, 0.2], [0.5, 0.5]]))


def test_fixed_plans_are_counted_interleaved():
    assert fixed_order({"vision": 2, "touch": 1, "audio": 2}) == [
        Probe("vision", 0), Probe("touch", 0), Probe("audio", 0), Probe("vision", 1), Probe("audio", 1)]
