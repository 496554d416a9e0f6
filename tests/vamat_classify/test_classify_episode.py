"""Episode fusion: votes gathered per episode, decided at END (complete or after the grace period)."""

import numpy as np
import torch

from vamat_classify.core.episode import EpisodeFuser, Vote
from vamat_classify.core.models import FusionMLP

LABELS = ("ceramic", "iron", "plastic", "polycarbonate", "steel", "wood")


def vote(modality: str, index: int, winner: int, labels: tuple[str, ...] = LABELS, dim: int = 4) -> Vote:
    probabilities = np.full(len(labels), 0.02)
    probabilities[winner] = 0.9
    return Vote(modality, index, labels, probabilities, np.full(dim, float(winner), np.float32))


def test_decision_waits_for_every_counted_vote() -> None:
    fuser = EpisodeFuser(LABELS, grace_s=5.0)
    fuser.add_vote("e1", vote("vision", 0, 2))
    fuser.end("e1", {"vision": 2, "touch": 1, "audio": 0}, now_s=0.0)
    assert fuser.due(1.0) == []
    fuser.add_vote("e1", vote("vision", 1, 2))
    fuser.add_vote("e1", vote("touch", 0, 3))
    assert fuser.due(1.0) == ["e1"]
    decision = fuser.decide("e1")
    assert decision.modalities == ("touch", "vision") and decision.samples_used == (1, 2)
    assert decision.modality_predictions == ("polycarbonate", "plastic")
    assert decision.method == "mean_probability" and np.isclose(decision.probabilities.sum(), 1.0)
    assert fuser.decide("e1") is None


def test_grace_period_decides_with_the_votes_that_came() -> None:
    fuser = EpisodeFuser(LABELS, grace_s=2.0)
    fuser.add_vote("e", vote("audio", 0, 5))
    fuser.end("e", {"audio": 3}, now_s=10.0)
    assert fuser.due(11.0) == [] and fuser.due(12.0) == ["e"]
    assert fuser.decide("e").predicted == "wood"


def test_votes_in_another_label_order_are_aligned() -> None:
    fuser = EpisodeFuser(LABELS)
    reversed_labels = tuple(reversed(LABELS))
    fuser.add_vote("e", vote("vision", 0, 0, reversed_labels))  # "wood" first in its order
    fuser.end("e", {"vision": 1}, 0.0)
    assert fuser.decide("e").predicted == "wood"


def test_abort_forgets_the_episode() -> None:
    fuser = EpisodeFuser(LABELS)
    fuser.add_vote("e", vote("vision", 0, 1))
    fuser.abort("e")
    fuser.end("e", {"vision": 0}, 0.0)
    assert fuser.decide("e") is None


def test_feature_mlp_fuses_when_every_modality_voted() -> None:
    torch.manual_seed(0)
    mlp = FusionMLP(8, len(LABELS), hidden_dim=8).eval()
    fuser = EpisodeFuser(LABELS, mlp=mlp, mlp_modalities=("vision", "audio"))
    for i in range(3):
        fuser.add_vote("e", vote("vision", i, 1))
    fuser.add_vote("e", vote("audio", 0, 4))
    fuser.end("e", {"vision": 3, "audio": 1}, 0.0)
    decision = fuser.decide("e")
    assert decision.method == "feature_mlp" and decision.modalities == ("audio", "vision")
    row = torch.from_numpy(np.concatenate([np.full(4, 1.0), np.full(4, 4.0)]).astype(np.float32))
    expected = torch.softmax(mlp(row[None]), dim=1)[0].detach().numpy()
    assert np.allclose(decision.probabilities, expected, atol=1e-6)
    fuser.add_vote("f", vote("vision", 0, 1))  # audio missing: falls back
    fuser.end("f", {"vision": 1}, 0.0)
    assert fuser.decide("f").method == "mean_probability"


def test_an_adaptive_episode_has_a_posterior_by_counts_whatever_the_order_of_its_votes() -> None:
    from vamat_classify.core.adaptive import LikelihoodModel, posterior

    sharp = LikelihoodModel.from_counts(np.eye(len(LABELS)) * 20)
    votes = [vote("vision", 0, 2), vote("touch", 1, 3), vote("touch", 0, 2), vote("audio", 0, 2)]
    seen = []
    for order in (votes, votes[::-1]):
        fuser = EpisodeFuser(LABELS, likelihoods={"vision": sharp})
        fuser.start("e", "adaptive")
        first = fuser.posterior("e")
        assert first.counts == {"vision": 0, "touch": 0, "audio": 0}
        assert np.allclose(first.probabilities, 1 / 6) and first.gains["touch"] == 0.0
        assert 1.0 < first.gains["vision"] < np.log2(6)  # a vote right 81 % of the time, 6 materials
        assert fuser.posterior("e") is None  # nothing new
        posteriors = []
        for v in order:
            fuser.add_vote("e", v)
            posteriors.append(fuser.posterior("e"))
        seen.append({tuple(p.counts.values()): p.probabilities for p in posteriors if p is not None})
        fuser.end("e", {"vision": 1, "touch": 2, "audio": 1}, 0.0, stop_reason="confident", cost_s=12.0)
        decision = fuser.decide("e")
        assert decision.method == "calibrated_product" and decision.stop_reason == "confident"
        assert decision.cost_s == 12.0 and decision.samples_used == (1, 2, 1)  # audio, touch, vision
        assert np.allclose(decision.probabilities, posterior([v.probabilities for v in votes], 6))
    # touch 1 before touch 0 holds the posterior at touch 0 votes: the counts name a prefix
    assert np.allclose(seen[0][(1, 2, 1)], seen[1][(1, 2, 1)])
    assert (1, 0, 0) in seen[0] and (0, 0, 1) in seen[1] and (0, 1, 0) not in seen[1]


def test_fixed_episodes_have_no_posterior_and_keep_their_fusion() -> None:
    fuser = EpisodeFuser(LABELS)
    fuser.start("e", "attention")
    fuser.add_vote("e", vote("vision", 0, 2))
    assert fuser.posterior("e") is None
    fuser.end("e", {"vision": 1}, 0.0, stop_reason="plan", cost_s=1.0)
    decision = fuser.decide("e")
    assert decision.method == "mean_probability" and decision.stop_reason == "plan"
