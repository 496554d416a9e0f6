"""Plan the episodes of a cell run: which object, which strategy, how many samples, which seeds.

An episode explores one object with one sampling strategy. Every seed of an episode derives
from the run seed and the episode's identity alone, so an episode's data does not depend on
which other episodes ran before it (a retried or re-run episode reproduces itself).
"""

from __future__ import annotations

import hashlib
from dataclasses import dataclass

from vamat_common.vocabulary import STRATEGIES, Strategy


@dataclass(frozen=True)
class SampleCounts:
    """How many samples a strategy takes per object (the study: attention 4, random 6)."""

    n_views: int
    n_points: int

    def validate(self) -> None:
        if self.n_views < 1 or self.n_points < 1:
            raise ValueError(f"sample counts must be positive, got {self}")


@dataclass(frozen=True)
class EpisodeSpec:
    """Everything needed to run one episode reproducibly."""

    episode_id: str
    object_id: str
    strategy: str
    counts: SampleCounts  # adaptive: its pool of candidates
    seed: int

    @property
    def plan_strategy(self) -> Strategy:
        """The strategy the planner is asked for: adaptive chooses among the attention plan's
        candidates, with the attention episode's seeds, so its samples are the ones attention takes."""
        return Strategy(self.strategy).traits.planned_as

    def sample_seed(self, modality: str, index: int) -> int:
        """Seed of one capture or probe (lighting, sensor noise)."""
        return derive_seed(self.seed, modality, index)


def derive_seed(*parts: object) -> int:
    """Return a stable 32-bit seed for a tuple of values (same values, same seed, any machine)."""
    digest = hashlib.sha256("/".join(str(part) for part in parts).encode()).digest()
    return int.from_bytes(digest[:4], "little")


def plan_episodes(object_ids: list[str], strategies: list[str], counts: dict[str, SampleCounts],
                  run_seed: int) -> list[EpisodeSpec]:
    """Return one episode per (object, strategy), objects in the given order, strategies inner."""
    unknown = [strategy for strategy in strategies if strategy not in STRATEGIES]
    if unknown:
        raise ValueError(f"unknown strategies {unknown}; valid: {list(STRATEGIES)}")
    if not object_ids:
        raise ValueError("no objects to explore")
    episodes = []
    for object_id in object_ids:
        for strategy in strategies:
            counts[strategy].validate()
            episodes.append(EpisodeSpec(
                episode_id=f"{object_id}:{strategy}",
                object_id=object_id,
                strategy=strategy,
                counts=counts[strategy],
                seed=derive_seed(run_seed, object_id, Strategy(strategy).traits.planned_as),
            ))
    return episodes
