"""Episode planning: one episode per object and strategy, with seeds that depend only on identity."""

import pytest

from vamat_cell.core.episodes import SampleCounts, derive_seed, plan_episodes

COUNTS = {"attention": SampleCounts(4, 4), "random": SampleCounts(6, 6)}


def test_one_episode_per_object_and_strategy() -> None:
    episodes = plan_episodes(["a", "b"], ["attention", "random"], COUNTS, run_seed=3)
    assert [(e.object_id, e.strategy) for e in episodes] == [
        ("a", "attention"), ("a", "random"), ("b", "attention"), ("b", "random")]
    assert len({e.episode_id for e in episodes}) == 4
    assert episodes[1].counts == SampleCounts(6, 6)


def test_seeds_depend_on_identity_not_on_order() -> None:
    alone = plan_episodes(["b"], ["random"], COUNTS, run_seed=3)[0]
    among = plan_episodes(["a", "b"], ["attention", "random"], COUNTS, run_seed=3)[3]
    assert alone == among
    other_run = plan_episodes(["b"], ["random"], COUNTS, run_seed=4)[0]
    assert other_run.seed != alone.seed
    assert alone.sample_seed("vision", 0) != alone.sample_seed("vision", 1)
    assert alone.sample_seed("vision", 0) != alone.sample_seed("touch", 0)


def test_derive_seed_is_stable_and_32_bit() -> None:
    assert derive_seed(0, "x", "random") == derive_seed(0, "x", "random")
    assert 0 <= derive_seed("anything") < 2**32


@pytest.mark.parametrize(("objects", "strategies", "match"), [
    ([], ["random"], "no objects"),
    (["a"], ["greedy"], "unknown strategies"),
])
def test_bad_plans_are_refused(objects: list[str], strategies: list[str], match: str) -> None:
    with pytest.raises(ValueError, match=match):
        plan_episodes(objects, strategies, COUNTS, run_seed=0)


def test_zero_counts_are_refused() -> None:
    with pytest.raises(ValueError, match="positive"):
        plan_episodes(["a"], ["random"], {"random": SampleCounts(0, 6)}, run_seed=0)


def test_adaptive_probes_the_attention_plan_with_the_attention_episodes_seeds() -> None:
    counts = {**COUNTS, "adaptive": SampleCounts(4, 4)}
    attention, adaptive = plan_episodes(["a"], ["attention", "adaptive"], counts, run_seed=3)
    assert adaptive.episode_id == "a:adaptive" and adaptive.plan_strategy == "attention"
    assert adaptive.seed == attention.seed
    assert adaptive.sample_seed("touch", 2) == attention.sample_seed("touch", 2)
    assert attention.plan_strategy == "attention"
