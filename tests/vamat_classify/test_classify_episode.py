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
