"""Digests of what a run sensed: the same samples give the same digest, whatever the order; any
changed byte changes its own modality's and strategy's digest and no other."""

from __future__ import annotations

import numpy as np
from test_playback import EPISODES, write_run_bag

from vamat_bag.dataset import bag_sample_digests, sample_digests


def records(rng: np.random.Generator) -> list[tuple[str, str, str, int, np.ndarray]]:
    return [(modality, strategy, f"o{k}:{strategy}", index, rng.integers(0, 255, (4, 4, 3), np.uint8))
            for modality in ("vision", "touch") for strategy in ("attention", "random")
            for k in range(2) for index in range(3)]


def test_the_same_samples_in_another_order_give_the_same_digests() -> None:
    samples = records(np.random.default_rng(0))
    digests = sample_digests(samples)
    assert digests == sample_digests(reversed(samples))
    assert digests["touch"]["random"]["samples"] == 6 and len(digests["touch"]["random"]["sha256"]) == 64


def test_one_changed_byte_changes_its_own_digest_only() -> None:
    samples = records(np.random.default_rng(0))
    before = sample_digests(samples)
    modality, strategy, episode, index, array = samples[7]
    changed = array.copy()
    changed[0, 0, 0] ^= 1
    after = sample_digests([*samples[:7], (modality, strategy, episode, index, changed), *samples[8:]])
    moved = {(m, s) for m in before for s in before[m] if before[m][s] != after[m][s]}
    assert moved == {(modality, strategy)}


def test_a_bag_digests_its_labelled_samples_per_modality_and_strategy(tmp_path) -> None:
    bag = write_run_bag(tmp_path / "run", EPISODES).path
    digests = bag_sample_digests(bag)
    assert set(digests) == {"vision", "touch", "audio"}
    assert digests == bag_sample_digests(bag)
    assert sum(entry["samples"] for entry in digests["audio"].values()) == sum(e.n_samples for e in EPISODES)
