"""What a run decided, per episode, against the ground truth: read from bags, nothing else.

The episodes and decisions come from the bags of the runs (a live run, or the replay of one:
its own recording holds the replayed episode events and the new decisions); the ground truth
comes from those bags and from any others given (the replayed bag, whose ``scene/ground_truth``
the replay never republishes). Topics are found by type, so a cell in a namespace reads the same.
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field
from pathlib import Path

from vamat_bag.cell_topics import check_channels
from vamat_bag.reader import BagReader
from vamat_common.vocabulary import MODALITIES, EpisodeEventKind, Outcome

EPISODE_TYPE = "vamat_msgs/msg/EpisodeEvent"
DECISION_TYPE = "vamat_msgs/msg/MaterialDecision"
LABEL_TYPE = "vamat_msgs/msg/MaterialLabel"
FUSION = "fusion"  # the fused decision, beside the modalities' own (their majority votes)
SOURCES = (FUSION, *MODALITIES)  # every decision a run report breaks down


@dataclass(frozen=True)
class EpisodeResult:
    """One episode of a run: what it explored, what the cell decided, what is true."""

    episode_id: str
    object_id: str
    strategy: str
    truth: str | None  # the object's material; None when no bag holds its ground truth
    predicted: str | None  # the fused decision; None when none was recorded
    modality_predictions: dict[str, str] = field(default_factory=dict)  # modality -> its majority vote
    outcome: Outcome = Outcome.DECIDED  # decided, undecided (ended without decision), aborted, unfinished
    message: str = ""  # the reason of an abort
    probes: int = 0  # samples the decision used, all modalities
    cost_s: float = 0.0  # robot time of its probes (the orchestrator's costs)
    stop_reason: str = ""  # plan (every planned sample), confident, budget or exhausted

    def prediction(self, modality: str | None = None) -> str | None:
        """The fused decision (``modality`` None or ``FUSION``) or one modality's majority vote."""
        return self.predicted if modality in (None, FUSION) else self.modality_predictions.get(modality)

    def correct(self, modality: str | None = None) -> bool | None:
        """Whether the fused (or one modality's) prediction is the truth; None when either is unknown."""
        predicted = self.prediction(modality)
        if self.truth is None or predicted is None:
            return None
        return predicted == self.truth


@dataclass(frozen=True)
class Accuracy:
    """Correct decisions among the ended episodes of known truth."""

    correct: int
    decided: int  # episodes with a prediction (of the fusion or the modality)
    ended: int  # ended episodes of known truth; ended - decided went undecided

    @property
    def fraction(self) -> float | None:
        return self.correct / self.decided if self.decided else None

    def __str__(self) -> str:
        if not self.decided:
            return f"no decision ({self.ended} episodes)"
        undecided = f", {self.ended - self.decided} undecided" if self.ended > self.decided else ""
        return f"{self.correct}/{self.decided} ({100 * self.fraction:.1f} %){undecided}"


@dataclass(frozen=True)
class Recall:
    """How often one decision source named one true material, over that material's ended episodes."""

    correct: int
    total: int  # ended episodes of the material; one the source left unanswered counts as missed
    answered: int  # of those, the episodes the source answered

    @property
    def fraction(self) -> float | None:
        return self.correct / self.total if self.total else None

    def __str__(self) -> str:
        if not self.total:
            return "-"
        unanswered = f", {self.total - self.answered} unanswered" if self.answered < self.total else ""
        return f"{self.correct}/{self.total} ({100 * self.fraction:.1f} %){unanswered}"


@dataclass(frozen=True)
class Commonest:
    """A source's most frequent answer (ties: the first by name) and its share of all its answers."""

    answer: str | None
    count: int
    answered: int

    @property
    def share(self) -> float | None:
        return self.count / self.answered if self.answered else None

    def __str__(self) -> str:
        if not self.answered:
            return "-"
        return f"{self.answer} {self.count}/{self.answered} ({100 * self.share:.1f} %)"


@dataclass(frozen=True)
class RecallTable:
    """Recall per true material and decision source: a classifier that answers one material shows."""

    materials: tuple[str, ...]  # the true materials of the counted episodes, sorted
    recall: dict[str, dict[str, Recall]]  # source (``SOURCES``) -> true material -> its recall
    commonest: dict[str, Commonest]  # source -> its most frequent answer


def recall_by_material(results: Iterable[EpisodeResult], strategy: str | None = None) -> RecallTable:
    """Count, per true material and source, the ended episodes of known truth it named right.

    As :func:`accuracy_by_strategy`, aborted and unstarted episodes are left out; ``strategy``
    None pools every strategy.
    """
    counted = [r for r in results if r.truth is not None and r.outcome in (Outcome.DECIDED, Outcome.UNDECIDED)
               and strategy in (None, r.strategy)]
    materials = tuple(sorted({r.truth for r in counted}))
    recall: dict[str, dict[str, Recall]] = {}
    commonest: dict[str, Commonest] = {}
    for source in SOURCES:
        answers = [(r.truth, r.prediction(source)) for r in counted]
        recall[source] = {
            material: Recall(sum(t == material and p == material for t, p in answers),
                             sum(t == material for t, _ in answers),
                             sum(t == material and p is not None for t, p in answers))
            for material in materials
        }
        given = Counter(p for _, p in answers if p is not None)
        answer, count = min(given.items(), key=lambda item: (-item[1], item[0]), default=(None, 0))
        commonest[source] = Commonest(answer, count, sum(given.values()))
    return RecallTable(materials, recall, commonest)


def ground_truth(bags: Iterable[Path]) -> dict[str, str]:
    """Map object id to material from every ``MaterialLabel`` of the bags (the last one wins)."""
    truth: dict[str, str] = {}
    for bag in bags:
        with BagReader(bag) as reader:
            topics = [topic for topic, type_name in reader.topics.items() if type_name == LABEL_TYPE]
            check_channels(reader.channels(), topics, exact=False)
            for message in reader.messages(topics) if topics else ():
                truth[message.message.object_id] = message.message.material
    return truth


def episode_results(bag_dirs: Sequence[Path], ground_truth_bags: Sequence[Path] = ()) -> list[EpisodeResult]:
    """Return one result per episode of ``bag_dirs``, in the order the episodes started.

    The truth of an object is looked up in ``bag_dirs`` and ``ground_truth_bags``; the fused
    decision of an episode is its last recorded ``MaterialDecision``.
    """
    truth = ground_truth([*bag_dirs, *ground_truth_bags])
    episodes: dict[str, dict] = {}
    for bag in bag_dirs:
        with BagReader(bag) as reader:
            wanted = {topic: type_name for topic, type_name in reader.topics.items()
                      if type_name in (EPISODE_TYPE, DECISION_TYPE)}
            check_channels(reader.channels(), wanted, exact=False)
            for message in reader.messages(list(wanted)) if wanted else ():
                msg = message.message
                episode = episodes.setdefault(msg.episode_id, {"outcome": Outcome.UNFINISHED})
                if message.type_name == DECISION_TYPE:
                    episode["decision"] = msg
                    continue
                episode.update(object_id=msg.object_id, strategy=msg.strategy)
                if msg.event == EpisodeEventKind.ABORT:
                    episode.update(outcome=Outcome.ABORTED, message=msg.message)
                elif msg.event == EpisodeEventKind.END:
                    episode["outcome"] = Outcome.ENDED
    results = []
    for episode_id, episode in episodes.items():
        if "object_id" not in episode:  # a decision whose episode events were not recorded
            continue
        decision = episode.get("decision")
        outcome = episode["outcome"]
        if outcome == Outcome.ENDED or (decision is not None and outcome == Outcome.UNFINISHED):
            outcome = Outcome.DECIDED if decision is not None else Outcome.UNDECIDED
        results.append(EpisodeResult(
            episode_id=episode_id, object_id=episode["object_id"], strategy=episode["strategy"],
            truth=truth.get(episode["object_id"]),
            predicted=decision.predicted if decision is not None else None,
            modality_predictions=(dict(zip(decision.modalities, decision.modality_predictions, strict=False))
                                  if decision is not None else {}),
            outcome=outcome, message=episode.get("message", ""),
            **({"probes": int(sum(decision.samples_used)), "cost_s": float(decision.cost_s),
                "stop_reason": decision.stop_reason} if decision is not None else {})))
    return results


def with_unstarted(results: Sequence[EpisodeResult],
                   planned: Sequence[tuple[str, str]]) -> list[EpisodeResult]:
    """``results``, then one ``not started`` result for each planned (object, strategy) episode
    that the run did not start (it was stopped first), in the plan's order."""
    started = {result.episode_id for result in results}
    unstarted = [EpisodeResult(f"{object_id}:{strategy}", object_id, strategy, None, None,
                               outcome=Outcome.NOT_STARTED)
                 for object_id, strategy in planned if f"{object_id}:{strategy}" not in started]
    return [*results, *unstarted]


def interruption_line(results: Sequence[EpisodeResult]) -> str:
    """``interrupted: N of M episodes decided``, M the episodes of the run's plan."""
    decided = sum(1 for result in results if result.outcome == Outcome.DECIDED)
    return f"interrupted: {decided} of {len(results)} episodes decided"


def accuracy_by_strategy(results: Iterable[EpisodeResult],
                         modality: str | None = None) -> dict[str, Accuracy]:
    """Return the accuracy of the fusion (or of one modality) per strategy, strategies sorted."""
    counts: dict[str, list[int]] = {}
    for result in results:
        if result.truth is None or result.outcome not in (Outcome.DECIDED, Outcome.UNDECIDED):
            continue
        correct = result.correct(modality)
        tally = counts.setdefault(result.strategy, [0, 0, 0])
        tally[0] += bool(correct)
        tally[1] += correct is not None
        tally[2] += 1
    return {strategy: Accuracy(*counts[strategy]) for strategy in sorted(counts)}


def format_table(results: Sequence[EpisodeResult]) -> str:
    """Return a fixed-width text table: one row per episode, then the accuracy per strategy."""
    header = ("episode", "object", "strategy", "truth", "fusion", *MODALITIES, "")
    rows = [header]
    for result in results:
        undecided = result.outcome if result.outcome != Outcome.DECIDED else "?"
        mark = {True: "ok", False: "WRONG", None: undecided}
        rows.append((result.episode_id, result.object_id, result.strategy, result.truth or "?",
                     result.predicted or "-", *(result.modality_predictions.get(m, "-") for m in MODALITIES),
                     mark[result.correct()]))
    widths = [max(len(row[column]) for row in rows) for column in range(len(header))]
    lines = ["  ".join(cell.ljust(width) for cell, width in zip(row, widths, strict=True)).rstrip()
             for row in rows]
    lines.insert(1, "  ".join("-" * width for width in widths).rstrip())
    lines.append("")
    for strategy, accuracy in accuracy_by_strategy(results).items():
        per_modality = ", ".join(f"{m} {accuracy_by_strategy(results, m)[strategy]}" for m in MODALITIES)
        probes = probe_summary(results, strategy)
        lines.append(f"accuracy {strategy}: fusion {accuracy}; {per_modality}{probes}")
    aborted = [result for result in results if result.outcome == Outcome.ABORTED]
    for result in aborted:
        lines.append(f"aborted {result.episode_id}: {result.message}")
    return "\n".join(lines)


def probe_summary(results: Sequence[EpisodeResult], strategy: str) -> str:
    """Mean probes and cost of a strategy's decided episodes, and why they stopped (adaptive)."""
    decided = [r for r in results if r.strategy == strategy and r.predicted is not None]
    if not decided:
        return ""
    reasons = Counter(r.stop_reason for r in decided if r.stop_reason and r.stop_reason != "plan")
    stops = f"; stopped {', '.join(f'{k} {n}' for k, n in sorted(reasons.items()))}" if reasons else ""
    return (f"; {sum(r.probes for r in decided) / len(decided):.1f} probes, "
            f"{sum(r.cost_s for r in decided) / len(decided):.1f} s per episode{stops}")
