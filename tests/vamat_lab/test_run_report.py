"""Run reports from bags: episodes joined with decisions and ground truth, accuracy per strategy."""

from __future__ import annotations

from pathlib import Path

import pytest
from test_playback import RunEpisode, write_run_bag

from vamat_common.vocabulary import MODALITIES, Outcome
from vamat_lab.run_report import recall_lines, write_report
from vamat_lab.run_results import (
    Accuracy,
    Commonest,
    EpisodeResult,
    Recall,
    accuracy_by_strategy,
    episode_results,
    format_table,
    interruption_line,
    recall_by_material,
    with_unstarted,
)

EPISODES = [
    RunEpisode("mug_1", "attention", "ceramic", "ceramic", ("ceramic", "plastic", "ceramic")),
    RunEpisode("mug_1", "random", "ceramic", "plastic", ("plastic", "plastic", "ceramic")),
    RunEpisode("pan_2", "attention", "iron", "iron", ("steel", "iron", "iron")),
    RunEpisode("pan_2", "random", "iron", None, aborted=True),
    RunEpisode("spoon_3", "attention", "wood", None),  # ended without a decision
]


@pytest.fixture
def live_bag(tmp_path: Path) -> Path:
    return write_run_bag(tmp_path / "live", EPISODES).path


def test_results_join_episodes_decisions_and_truth(live_bag: Path) -> None:
    results = episode_results([live_bag])
    assert [(r.episode_id, r.truth, r.predicted, r.outcome) for r in results] == [
        ("mug_1:attention", "ceramic", "ceramic", "decided"),
        ("mug_1:random", "ceramic", "plastic", "decided"),
        ("pan_2:attention", "iron", "iron", "decided"),
        ("pan_2:random", "iron", None, "aborted"),
        ("spoon_3:attention", "wood", None, "undecided"),
    ]
    assert results[2].modality_predictions == {"vision": "steel", "touch": "iron", "audio": "iron"}
    assert results[2].correct() and not results[2].correct("vision")


def test_accuracy_per_strategy_counts_undecided_but_not_aborted(live_bag: Path) -> None:
    results = episode_results([live_bag])
    assert accuracy_by_strategy(results) == {"attention": Accuracy(2, 2, 3), "random": Accuracy(0, 1, 1)}
    assert accuracy_by_strategy(results, "touch") == {"attention": Accuracy(1, 2, 3),
                                                      "random": Accuracy(0, 1, 1)}
    assert str(Accuracy(2, 2, 3)) == "2/2 (100.0 %), 1 undecided"
    assert Accuracy(0, 0, 1).fraction is None


def test_a_replay_takes_its_truth_from_the_replayed_bag(live_bag: Path, tmp_path: Path) -> None:
    replay = write_run_bag(tmp_path / "replay", EPISODES[:3], with_truth=False).path
    assert all(result.truth is None for result in episode_results([replay]))
    results = episode_results([replay], ground_truth_bags=[live_bag])
    assert [(r.object_id, r.truth, r.predicted) for r in results] == [
        ("mug_1", "ceramic", "ceramic"), ("mug_1", "ceramic", "plastic"), ("pan_2", "iron", "iron")]


def test_table_lists_every_episode_and_the_accuracy(live_bag: Path) -> None:
    table = format_table(episode_results([live_bag]))
    lines = table.splitlines()
    assert lines[0].split() == ["episode", "object", "strategy", "truth", "fusion", *MODALITIES]
    assert lines[3].split() == ["mug_1:random", "mug_1", "random", "ceramic", "plastic", "plastic", "plastic",
                                "ceramic", "WRONG"]
    assert "accuracy attention: fusion 2/2 (100.0 %), 1 undecided; vision 1/2" in table
    assert "aborted pan_2:random" in table


def test_the_accuracy_lines_give_probes_cost_and_why_adaptive_episodes_stopped(tmp_path: Path) -> None:
    episodes = [*EPISODES,
                RunEpisode("mug_1", "adaptive", "ceramic", "ceramic", n_samples=1, stop_reason="confident",
                           cost_s=8.0),
                RunEpisode("pan_2", "adaptive", "iron", "steel", n_samples=4, stop_reason="budget",
                           cost_s=32.0)]
    table = format_table(episode_results([write_run_bag(tmp_path / "run", episodes).path]))
    assert "accuracy adaptive: fusion 1/2 (50.0 %)" in table
    assert "; 7.5 probes, 20.0 s per episode; stopped budget 1, confident 1" in table
    assert "accuracy attention: fusion 2/2 (100.0 %), 1 undecided; vision 1/2 (50.0 %)" in table
    assert "6.0 probes, 16.0 s per episode\n" in table  # fixed plans stop by their plan: no reasons


def test_an_interrupted_run_lists_the_episodes_it_never_started(live_bag: Path) -> None:
    results = episode_results([live_bag])
    started = [(r.object_id, r.strategy) for r in results]
    planned = [*started, ("never_1", "attention"), ("never_1", "random")]
    listed = with_unstarted(results, planned)
    assert listed[:len(results)] == results
    assert [(r.episode_id, r.outcome) for r in listed[len(results):]] == [
        ("never_1:attention", "not started"), ("never_1:random", "not started")]
    decided = sum(r.outcome == "decided" for r in results)
    assert interruption_line(listed) == f"interrupted: {decided} of {len(planned)} episodes decided"
    assert format_table(listed).count("not started") == 2


def held_out(object_id: str, truth: str | None, fused: str | None, votes: tuple[str | None, ...],
             outcome: Outcome = Outcome.DECIDED, strategy: str = "attention") -> EpisodeResult:
    """One held-out episode: its fused decision and the vision, touch and audio majority votes."""
    predictions = {m: v for m, v in zip(MODALITIES, votes, strict=True) if v is not None}
    return EpisodeResult(f"{object_id}:{strategy}", object_id, strategy, truth, fused, predictions, outcome)


# touch answers wood whatever it senses; audio missed one episode; one episode went undecided
COLLAPSED_TOUCH = [
    held_out("cup_1", "ceramic", "ceramic", ("ceramic", "wood", "ceramic")),
    held_out("cup_2", "ceramic", "steel", ("ceramic", "wood", "steel"), strategy="random"),
    held_out("pan_1", "steel", "steel", ("steel", "wood", "steel")),
    held_out("pan_2", "steel", "steel", ("wood", "wood", None)),
    held_out("board_1", "wood", "wood", ("wood", "wood", "ceramic")),
    held_out("board_2", "wood", None, (None, None, None), outcome=Outcome.UNDECIDED),
    held_out("cup_3", "ceramic", None, (None, None, None), outcome=Outcome.ABORTED),  # left out
    held_out("odd_1", None, "wood", ("wood", "wood", "wood")),  # truth unknown: left out
]


def test_recall_per_material_and_source_shows_a_collapsed_classifier() -> None:
    table = recall_by_material(COLLAPSED_TOUCH)
    assert table.materials == ("ceramic", "steel", "wood")
    recalls = {source: [(r.correct, r.total, r.answered) for r in table.recall[source].values()]
               for source in table.recall}
    assert recalls == {
        "fusion": [(1, 2, 2), (2, 2, 2), (1, 2, 1)],
        "vision": [(2, 2, 2), (1, 2, 2), (1, 2, 1)],
        "touch": [(0, 2, 2), (0, 2, 2), (1, 2, 1)],
        "audio": [(1, 2, 2), (1, 2, 1), (0, 2, 1)],
    }
    assert table.commonest == {
        "fusion": Commonest("steel", 3, 5),
        "vision": Commonest("ceramic", 2, 5),  # a tie with wood: the first by name
        "touch": Commonest("wood", 5, 5),
        "audio": Commonest("ceramic", 2, 4),
    }
    assert table.commonest["touch"].share == 1.0
    assert table.recall["touch"]["ceramic"].fraction == 0.0
    assert str(table.recall["audio"]["steel"]) == "1/2 (50.0 %), 1 unanswered"
    assert str(Recall(0, 0, 0)) == "-" and str(Commonest(None, 0, 0)) == "-"
    random_only = recall_by_material(COLLAPSED_TOUCH, strategy="random")
    assert random_only.materials == ("ceramic",)
    assert random_only.recall["fusion"]["ceramic"] == Recall(0, 1, 1)


def test_the_report_renders_recall_as_a_material_by_source_table() -> None:
    lines = recall_lines(recall_by_material(COLLAPSED_TOUCH))
    assert "| true material | episodes | fusion | vision | touch | audio |" in lines
    assert "| ceramic | 2 | 1/2 (50.0 %) | 2/2 (100.0 %) | 0/2 (0.0 %) | 1/2 (50.0 %) |" in lines
    assert lines[-1] == ("| commonest answer | | steel 3/5 (60.0 %) | ceramic 2/5 (40.0 %) "
                         "| wood 5/5 (100.0 %) | ceramic 2/4 (50.0 %) |")


def test_the_written_report_has_the_recall_table(live_bag: Path, tmp_path: Path) -> None:
    report = write_report(live_bag, episode_results([live_bag]), tmp_path / "report").read_text()
    assert "## Recall per material (held-out objects, every strategy)" in report
    assert "| iron | 1 | 1/1 (100.0 %) | 0/1 (0.0 %) | 1/1 (100.0 %) | 1/1 (100.0 %) |" in report
    assert report.index("## Recall per material") < report.index("## Confusion matrices")
