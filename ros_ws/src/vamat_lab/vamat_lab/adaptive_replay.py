"""Check a replay of an adaptive run against what the live run recorded on ``cell/adaptive/steps``.

A replay feeds the recorded samples to fresh classifiers and fusion at once, so its intermediate
posteriors arrive in another order than the live ones did; what must hold is that (1) the policy
applied to every recorded step's inputs gives the recorded action, (2) the posterior of the
replay's votes, limited to each step's counts, is the recorded posterior, and (3) every episode
is decided as it was live. Nothing here knows ROS: it reads bags.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from vamat_bag.reader import BagReader
from vamat_classify.core.adaptive import AdaptiveConfig, Probe, Stop, decide, posterior
from vamat_common.vocabulary import MODALITIES

STEP_TYPE = "vamat_msgs/msg/AdaptiveStep"
VOTE_TYPE = "vamat_msgs/msg/MaterialVote"
DECISION_TYPE = "vamat_msgs/msg/MaterialDecision"
#: Largest difference of a recomputed posterior allowed: the votes are float32 and a replay's
#: classifier may batch samples that the live one classified one at a time.
POSTERIOR_TOLERANCE = 1e-4


@dataclass
class ReplayCheck:
    """What a replay reproduced of an adaptive run."""

    steps: int = 0
    episodes: int = 0
    actions_differ: list[str] = field(default_factory=list)
    posteriors_differ: list[str] = field(default_factory=list)
    posteriors_unchecked: int = 0  # steps whose votes the replay does not hold
    decisions_differ: list[str] = field(default_factory=list)
    largest_difference: float = 0.0

    @property
    def reproduced(self) -> bool:
        return not (self.actions_differ or self.posteriors_differ or self.decisions_differ)

    def summary(self) -> str:
        checked = self.steps - self.posteriors_unchecked
        same = checked - len(self.posteriors_differ)
        lines = [f"adaptive steps: {self.steps - len(self.actions_differ)} of {self.steps} decisions of "
                 f"{self.episodes} episodes reproduced by the policy; {same} of "
                 f"{checked} posteriors recomputed from the replay's votes (largest difference "
                 f"{self.largest_difference:.2g}); {len(self.decisions_differ)} episodes decided otherwise"]
        lines += [f"  {problem}" for problem in (*self.actions_differ, *self.posteriors_differ,
                                                 *self.decisions_differ)]
        return "\n".join(lines)


def messages(bag: Path, type_name: str) -> list[Any]:
    with BagReader(bag) as reader:
        topics = [topic for topic, name in reader.topics.items() if name == type_name]
        return [m.message for m in reader.messages(topics)] if topics else []


def recorded_action(step: Any) -> Probe | Stop:
    return Probe(step.modality, int(step.candidate)) if step.action == "probe" else Stop(step.stop_reason)


def redecide(step: Any) -> Probe | Stop:
    """The policy applied to a recorded step's inputs."""
    modalities = list(step.modalities)
    config = AdaptiveConfig(threshold=float(step.threshold), max_probes=int(step.max_probes),
                            max_cost_s=float(step.max_cost_s),
                            costs_s=dict(zip(modalities, map(float, step.cost_s), strict=True)))
    counts = {"vision": int(step.n_vision), "touch": int(step.n_touch), "audio": int(step.n_audio)}
    gains = dict(zip(modalities, map(float, step.expected_gain_bits), strict=True))
    left = dict(zip(modalities, map(int, step.candidates_left), strict=True))
    return decide(config, np.asarray(step.probabilities, np.float64), gains, counts, left,
                  float(step.spent_cost_s))


def vote_table(votes: Iterable[Any]) -> dict[str, dict[str, dict[int, dict[str, float]]]]:
    """episode -> modality -> sample index -> {label: probability} (the last vote of a sample wins)."""
    table: dict[str, dict[str, dict[int, dict[str, float]]]] = {}
    for vote in votes:
        table.setdefault(vote.episode_id, {}).setdefault(vote.modality, {})[int(vote.sample_index)] = dict(
            zip(vote.labels, map(float, vote.probabilities), strict=True))
    return table


def check_replay(live_bag: Path, replay_bag: Path,
                 exponents: Mapping[str, float] | None = None) -> ReplayCheck:
    """Check every recorded step of ``live_bag`` against the votes and decisions of ``replay_bag``.

    ``exponents`` are the fusion's per-modality tempering of an object's samples (its checkpoint's).
    """
    exponents = dict(exponents or {})
    steps = messages(live_bag, STEP_TYPE)
    votes = vote_table(messages(replay_bag, VOTE_TYPE))
    check = ReplayCheck(steps=len(steps), episodes=len({s.episode_id for s in steps}))
    for step in steps:
        name = f"{step.episode_id} step {step.step}"
        if redecide(step) != recorded_action(step):
            check.actions_differ.append(f"{name}: recorded {recorded_action(step)}, the policy gives "
                                        f"{redecide(step)}")
        counts = {"vision": int(step.n_vision), "touch": int(step.n_touch), "audio": int(step.n_audio)}
        episode = votes.get(step.episode_id, {})
        if any(i not in episode.get(m, {}) for m in MODALITIES for i in range(counts[m])):
            check.posteriors_unchecked += 1
            continue
        labels = list(step.labels)
        samples = [np.array([episode[m][i][label] for label in labels]) for m in MODALITIES
                   for i in range(counts[m])]
        tempering = [exponents.get(m, 1.0) for m in MODALITIES for _ in range(counts[m])]
        recomputed = posterior(samples, len(labels), tempering)
        difference = float(np.abs(recomputed - np.asarray(step.probabilities)).max())
        check.largest_difference = max(check.largest_difference, difference)
        if difference > POSTERIOR_TOLERANCE:
            check.posteriors_differ.append(f"{name}: the replay's votes give a posterior {difference:.2g} "
                                           "away")
    live = {d.episode_id: d.predicted for d in messages(live_bag, DECISION_TYPE)}
    replayed = {d.episode_id: d.predicted for d in messages(replay_bag, DECISION_TYPE)}
    for episode_id in sorted({s.episode_id for s in steps}):
        if live.get(episode_id) != replayed.get(episode_id):
            check.decisions_differ.append(f"{episode_id}: decided {live.get(episode_id)} live, "
                                          f"{replayed.get(episode_id)} in the replay")
    return check
