"""Adaptive episodes without ROS: a stub classifier of known posteriors drives probes and stops."""

from __future__ import annotations

import numpy as np
import pytest

from vamat_cell.core.adaptive_episode import PosteriorView
from vamat_cell.core.episode_runner import EpisodeRunner
from vamat_cell.core.episodes import EpisodeSpec, SampleCounts
from vamat_cell.core.service_calls import EpisodeAbortedError
from vamat_classify.core.adaptive import AdaptiveConfig, LikelihoodModel, Probe, Stop, posterior
from vamat_common.vocabulary import EpisodeEventKind

SPEC = EpisodeSpec("cup:adaptive", "cup", "adaptive", SampleCounts(4, 4), seed=7)
SHARP = LikelihoodModel(np.array([[0.9, 0.1], [0.1, 0.9]]))
BLUNT = LikelihoodModel(np.array([[0.7, 0.3], [0.3, 0.7]]))


class StubCell:
    """A cell whose every sample of a modality the stub classifier scores ``outputs[modality]``;
    its posteriors are what the fusion node computes: the product of the samples taken."""

    def __init__(self, outputs: dict[str, np.ndarray], models: dict[str, LikelihoodModel],
                 lose_posterior_after: int | None = None) -> None:
        self.outputs, self.models = outputs, models
        self.lose_posterior_after = lose_posterior_after
        self.taken: list[tuple[str, int]] = []
        self.steps: list = []
        self.events: list[tuple] = []

    def load_object(self, spec):
        pass

    def plan(self, spec):
        return {"vision": spec.counts.n_views, "touch": spec.counts.n_points, "audio": spec.counts.n_points}

    def candidates(self, plan):
        return dict(plan)

    def probe(self, spec, plan, modality, rank):
        assert rank < plan[modality]
        return (modality, rank)

    def publish_sample(self, modality, sample):
        self.taken.append(sample)

    def wait_for_posterior(self, episode_id, counts):
        assert counts == {m: sum(1 for t, _ in self.taken if t == m) for m in ("vision", "touch", "audio")}
        if self.lose_posterior_after is not None and len(self.taken) > self.lose_posterior_after:
            raise EpisodeAbortedError("no posterior of the fusion node within 30 s")
        p = posterior([self.outputs[m] for m, _ in self.taken], 2)
        return PosteriorView(("wood", "steel"), p, {m: model.expected_information_gain(p)
                                                    for m, model in self.models.items()})

    def publish_step(self, spec, step, config):
        self.steps.append(step)

    def publish_event(self, spec, event, counts, message, stop_reason="", cost_s=0.0):
        self.events.append((event, dict(counts), message, stop_reason, cost_s))

    def wait_for_decision(self, episode_id):
        return "wood"


def run(cell: StubCell, config: AdaptiveConfig):
    runner = EpisodeRunner(cell, concurrent_sensing=True, wait_for_decision=True, warn=print, adaptive=config)
    try:
        return runner.run(SPEC)
    finally:
        runner.close()


def test_views_first_when_they_tell_more_per_second_then_stop_when_confident():
    # gains at (.5, .5): vision 0.531 bits / 1 s, touch 0.119 bits / 4 s -> vision; a stub vision
    # output (.8, .2) gives 0.8, then 0.941 >= 0.9 -> confident after two views
    cell = StubCell({"vision": np.array([0.8, 0.2]), "touch": np.array([0.6, 0.4])},
                    {"vision": SHARP, "touch": BLUNT})
    outcome = run(cell, AdaptiveConfig(threshold=0.9))
    assert outcome.status == "decided"
    assert cell.taken == [("vision", 0), ("vision", 1)]
    assert [s.action for s in cell.steps] == [Probe("vision", 0), Probe("vision", 1), Stop("confident")]
    assert cell.steps[-1].posterior.probabilities[0] == pytest.approx(16 / 17)
    assert cell.steps[1].counts == {"vision": 1, "touch": 0, "audio": 0}
    assert cell.steps[0].candidates_left == {"vision": 4, "touch": 4, "audio": 4}
    end = cell.events[1]
    assert end[0] == EpisodeEventKind.END and end[1] == {"vision": 2, "touch": 0, "audio": 0}
    assert end[3:] == ("confident", 2.0)


def test_expensive_views_send_it_to_touch():
    cell = StubCell({"vision": np.array([0.8, 0.2]), "touch": np.array([0.8, 0.2])},
                    {"vision": SHARP, "touch": BLUNT})
    costs = {"vision": 10.0, "touch": 1.0, "audio": 3.0}
    run(cell, AdaptiveConfig(threshold=0.9, costs_s=costs))
    assert cell.taken[0] == ("touch", 0)  # 0.119 bits / 1 s beats 0.531 bits / 10 s


def test_the_budget_stops_an_unsure_episode_and_says_so():
    cell = StubCell({"vision": np.array([0.8, 0.2])}, {"vision": SHARP})
    run(cell, AdaptiveConfig(threshold=0.99, max_probes=3))
    assert len(cell.taken) == 3 and cell.events[1][3:] == ("budget", 3.0)
    assert cell.steps[-1].posterior.probabilities[0] == pytest.approx(64 / 65)  # 0.985 < 0.99


def test_an_episode_that_used_every_candidate_is_exhausted():
    cell = StubCell({m: np.array([0.5, 0.5]) for m in ("vision", "touch", "audio")}, {})
    run(cell, AdaptiveConfig())
    assert len(cell.taken) == 12 and cell.events[1][3] == "budget"  # 12 probes is also the budget
    cell = StubCell({m: np.array([0.5, 0.5]) for m in ("vision", "touch", "audio")}, {})
    run(cell, AdaptiveConfig(max_probes=20))
    assert len(cell.taken) == 12 and cell.events[1][3:] == ("exhausted", 4 * (1.0 + 4.0 + 3.0))
    # without gains the cheapest modality goes first, in plan order
    assert cell.taken[:5] == [("vision", 0), ("vision", 1), ("vision", 2), ("vision", 3), ("audio", 0)]


def test_a_posterior_that_never_comes_aborts_the_episode_with_the_reason():
    cell = StubCell({"vision": np.array([0.6, 0.4])}, {"vision": SHARP}, lose_posterior_after=1)
    outcome = run(cell, AdaptiveConfig())
    assert outcome.status == "aborted" and "no posterior of the fusion node" in outcome.detail
    assert cell.events[-1][0] == EpisodeEventKind.ABORT and cell.events[-1][1] == {"vision": 2, "touch": 0,
                                                                                   "audio": 0}
