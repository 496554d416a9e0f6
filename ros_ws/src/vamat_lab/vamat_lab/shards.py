"""Split a collection into chunks (one cell run and bag each) and deal the chunks to shards.

Chunks depend on the objects and the chunk size only, never on the number of shards, so a
chunk's bag is the same whichever shard records it and however many shards there are: a
collection resumes with any shard count, and sharded and unsharded runs give the same bags.
Shard ``K/N`` (``K`` from 0) takes chunks ``K, K + N, K + 2N, ...``: a Slurm array task's
``$SLURM_ARRAY_TASK_ID/$SLURM_ARRAY_TASK_COUNT``.
"""

from __future__ import annotations

import re
from collections.abc import Sequence
from dataclasses import dataclass


@dataclass(frozen=True)
class Shard:
    """Shard ``index`` of ``count``."""

    index: int = 0
    count: int = 1

    def __post_init__(self) -> None:
        if self.count < 1 or not 0 <= self.index < self.count:
            raise ValueError(f"a shard is K/N with 0 <= K < N, got {self.index}/{self.count}")

    @classmethod
    def parse(cls, text: str) -> Shard:
        """Parse ``"K/N"``."""
        match = re.fullmatch(r"\s*(\d+)\s*/\s*(\d+)\s*", text)
        if not match:
            raise ValueError(f"a shard is K/N (e.g. 0/4), got {text!r}")
        return cls(int(match[1]), int(match[2]))

    def takes(self, chunk: int) -> bool:
        return chunk % self.count == self.index

    def __str__(self) -> str:
        return f"{self.index}/{self.count}"


def chunk_objects(objects: Sequence[str], chunk_size: int) -> list[tuple[str, ...]]:
    """Cut ``objects`` (in their order) into runs of ``chunk_size``; 0 keeps them in one chunk."""
    if chunk_size < 0:
        raise ValueError(f"chunk size must not be negative, got {chunk_size}")
    if not objects:
        return []
    size = chunk_size or len(objects)
    return [tuple(objects[start : start + size]) for start in range(0, len(objects), size)]
