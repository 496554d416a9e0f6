"""Collect an episode's votes and fuse them into one material decision when it ends.

The fusion node feeds every MaterialVote and episode event here. An ended episode is decided
once every vote the END event counted has arrived, or once its grace period has passed (a vote
can trail the END event). The decision holds each modality's majority vote and fused
probabilities: the feature MLP's, averaged over the episode's sample sets, when a fusion model
is loaded and every modality it needs voted; else the mean of the modalities' mean
probabilities. An adaptive episode (``core.adaptive``) is decided by the calibrated product its
stop rule trusted, and has a posterior after every vote: that of the first n samples of each
modality, so that it depends on the counts and not on the order the votes arrived in.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np

from vamat_classify.core import adaptive
from vamat_classify.core.adaptive import LikelihoodModel
from vamat_classify.core.fusion import fused_probabilities
from vamat_classify.core.models import FusionMLP
from vamat_classify.core.voting import majority_vote
from vamat_common.vocabulary import MODALITIES, STRATEGY_TRAITS


@dataclass(frozen=True)
class Vote:
    modality: str
    sample_index: int
    labels: tuple[str, ...]
    probabilities: np.ndarray
    embedding: np.ndarray


@dataclass(frozen=True)
class Decision:
    episode_id: str
    predicted: str
    labels: tuple[str, ...]
    probabilities: np.ndarray
    modalities: tuple[str, ...]
    modality_predictions: tuple[str, ...]
    samples_used: tuple[int, ...]
    method: str
    stop_reason: str = ""
    cost_s: float = 0.0


@dataclass(frozen=True)
class Posterior:
    """An adaptive episode's posterior over the first ``counts[m]`` samples of each modality."""

    episode_id: str
    counts: dict[str, int]
    labels: tuple[str, ...]
    probabilities: np.ndarray
    gains: dict[str, float]  # expected information gain of one more probe per modality, bits


@dataclass
class _Episode:
    votes: dict[str, dict[int, Vote]] = field(default_factory=dict)
    expected: dict[str, int] | None = None
    deadline_s: float = float("inf")
    adaptive: bool = False
    stop_reason: str = ""
    cost_s: float = 0.0
    posted: tuple[int, ...] | None = None  # the counts of the last posterior handed out

    def prefix(self, modality: str) -> int:
        """How many of the modality's samples 0, 1, ... have voted without a gap."""
        votes, n = self.votes.get(modality, {}), 0
        while n in votes:
            n += 1
        return n


class EpisodeFuser:
    """Per-episode vote store and decision maker; time is passed in, never read.

    ``labels``: the label order of decisions (a fusion checkpoint's); empty: the first vote's.
    ``likelihoods``: each modality's vote likelihood, for the gains of adaptive episodes (a
    modality without one gains nothing). ``exponents``: how far each modality's repeated samples
    are trusted together in an adaptive episode's posterior (1, independent, without one).
    """

    def __init__(self, labels: Sequence[str] = (), *, grace_s: float = 5.0, mlp: FusionMLP | None = None,
                 mlp_modalities: Sequence[str] = (),
                 likelihoods: Mapping[str, LikelihoodModel] | None = None,
                 exponents: Mapping[str, float] | None = None) -> None:
        self.labels = tuple(labels)
        self.grace_s = grace_s
        self.mlp = mlp
        self.mlp_modalities = tuple(mlp_modalities)
        self.likelihoods = dict(likelihoods or {})
        self.exponents = dict(exponents or {})
        self._episodes: dict[str, _Episode] = {}

    def start(self, episode_id: str, strategy: str) -> None:
        """Begin an episode; an adaptive one gets posteriors from now on, the first without votes."""
        traits = STRATEGY_TRAITS.get(strategy)  # an unknown strategy is not adaptive
        self._episodes.setdefault(episode_id, _Episode()).adaptive = traits is not None and traits.adaptive

    def add_vote(self, episode_id: str, vote: Vote) -> None:
        """Store a vote, its probabilities reordered to this fuser's labels."""
        if not self.labels:
            self.labels = tuple(vote.labels)
        if set(vote.labels) != set(self.labels):
            raise ValueError(f"a {vote.modality} vote has labels {list(vote.labels)}, "
                             f"want {list(self.labels)}")
        order = [vote.labels.index(label) for label in self.labels]
        probabilities = np.asarray(vote.probabilities, np.float64)[order]
        aligned = Vote(vote.modality, vote.sample_index, self.labels, probabilities,
                       np.asarray(vote.embedding, np.float32))
        self._episodes.setdefault(episode_id, _Episode()).votes.setdefault(vote.modality, {})[
            vote.sample_index] = aligned

    def end(self, episode_id: str, expected: dict[str, int], now_s: float, stop_reason: str = "",
            cost_s: float = 0.0) -> None:
        """Mark an episode ended, expecting ``expected[modality]`` votes; its decision says why it stopped."""
        episode = self._episodes.setdefault(episode_id, _Episode())
        episode.expected = {m: n for m, n in expected.items() if n > 0}
        episode.deadline_s = now_s + self.grace_s
        episode.stop_reason, episode.cost_s = stop_reason, cost_s

    def posterior(self, episode_id: str) -> Posterior | None:
        """The adaptive episode's posterior if its counts changed since the last one handed out, else None."""
        episode = self._episodes.get(episode_id)
        if episode is None or not episode.adaptive or not self.labels:
            return None
        counts = {m: episode.prefix(m) for m in MODALITIES}
        if tuple(counts.values()) == episode.posted:
            return None
        episode.posted = tuple(counts.values())
        votes = [episode.votes[m][i] for m in MODALITIES for i in range(counts[m])]
        p = self.tempered_posterior(votes)
        gains = {**dict.fromkeys(MODALITIES, 0.0), **adaptive.expected_gains(p, self.likelihoods)}
        return Posterior(episode_id, counts, self.labels, p, gains)

    def abort(self, episode_id: str) -> None:
        self._episodes.pop(episode_id, None)

    def due(self, now_s: float) -> list[str]:
        """Return ended episodes whose votes are complete or whose grace period is over."""
        return [e for e, ep in self._episodes.items() if ep.expected is not None and (
            now_s >= ep.deadline_s or all(len(ep.votes.get(m, {})) >= n for m, n in ep.expected.items()))]

    def decide(self, episode_id: str) -> Decision | None:
        """Fuse and forget an episode; None when it has no votes."""
        episode = self._episodes.pop(episode_id, None)
        if episode is None or not episode.votes:
            return None
        modalities = tuple(sorted(episode.votes, key=lambda m: (m not in self.mlp_modalities, m)))
        per_modality = {m: [episode.votes[m][i] for i in sorted(episode.votes[m])] for m in modalities}
        predictions = []
        for m in modalities:
            probabilities = np.stack([v.probabilities for v in per_modality[m]])
            predictions.append(self.labels[majority_vote(probabilities.argmax(1), probabilities)])
        if episode.adaptive:
            fused = self.tempered_posterior([v for m in modalities for v in per_modality[m]])
            method = "calibrated_product"
        else:
            fused, method = self._fuse(per_modality)
        return Decision(episode_id, self.labels[int(np.argmax(fused))], self.labels, fused, modalities,
                        tuple(predictions), tuple(len(per_modality[m]) for m in modalities), method,
                        episode.stop_reason, episode.cost_s)

    def tempered_posterior(self, votes: Sequence[Vote]) -> np.ndarray:
        """The product of the votes' calibrated probabilities, each tempered by its modality's exponent."""
        return adaptive.posterior([v.probabilities for v in votes], len(self.labels),
                                  [self.exponents.get(v.modality, 1.0) for v in votes])

    def _fuse(self, per_modality: dict[str, list[Vote]]) -> tuple[np.ndarray, str]:
        if self.mlp is not None and all(m in per_modality for m in self.mlp_modalities):
            count = max(len(per_modality[m]) for m in self.mlp_modalities)
            rows = np.stack([np.concatenate([per_modality[m][t % len(per_modality[m])].embedding
                                             for m in self.mlp_modalities]) for t in range(count)])
            if rows.shape[1] == self.mlp.feature_mean.numel():
                return fused_probabilities(self.mlp, rows).mean(axis=0), "feature_mlp"
        means = [np.mean([v.probabilities for v in votes], axis=0) for votes in per_modality.values()]
        fused = np.mean(means, axis=0)
        return fused / fused.sum(), "mean_probability"
