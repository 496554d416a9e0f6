"""Write the readable report of a cell run: decisions, accuracy, confusion matrices, saliency.

Everything comes from the run's bag (and the models' own metrics), so a report can be rebuilt
from a recording at any time. Beside the accuracy per strategy it gives the recall of every true
material per decision source (the fusion and each modality's majority vote) with each source's
commonest answer, so a classifier that answers one material whatever it senses shows at a glance.
The saliency overlay of an episode is the first image the attention node published on
``attention/saliency`` between the episode's START and END; the chosen points are its
``attention/interest_points``.
"""

from __future__ import annotations

import json
import logging
from collections.abc import Sequence
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from vamat_bag.dataset import bag_sample_digests  # noqa: E402
from vamat_bag.reader import BagReader  # noqa: E402
from vamat_common.vocabulary import MODALITIES  # noqa: E402
from vamat_lab.run_results import (  # noqa: E402
    EPISODE_TYPE,
    SOURCES,
    EpisodeResult,
    RecallTable,
    accuracy_by_strategy,
    format_table,
    recall_by_material,
)

logger = logging.getLogger(__name__)

POINTS_TYPE = "vamat_msgs/msg/InterestPoints"
IMAGE_TYPE = "sensor_msgs/msg/Image"


def write_report(
    bag: Path, results: Sequence[EpisodeResult], out_dir: Path, models: Path | None = None, note: str = ""
) -> Path:
    """Write ``out_dir/report.md`` with its figures; return the Markdown file's path.

    ``note`` heads the report (a run that was interrupted says so there).
    """
    out_dir.mkdir(parents=True, exist_ok=True)
    lines = [f"# vamat cell run `{bag.name}`", "", *([f"**{note}**", ""] if note else [])]
    lines += [f"Bag: `{bag}`", ""]
    if models is not None:
        lines += [f"Models: `{models}`", ""]
    lines += [
        "## Accuracy per strategy (held-out objects)",
        "",
        "| strategy | fusion | " + " | ".join(MODALITIES) + " |",
        "|---|---|" + "---|" * len(MODALITIES),
    ]
    for strategy, fused in accuracy_by_strategy(results).items():
        per_modality = [str(accuracy_by_strategy(results, m)[strategy]) for m in MODALITIES]
        lines.append(f"| {strategy} | {fused} | " + " | ".join(per_modality) + " |")
    lines += ["", *recall_lines(recall_by_material(results)), "", "## Confusion matrices", ""]
    for figure in confusion_figures(results, out_dir):
        lines.append(f"![{figure.stem}]({figure.name})")
    lines += ["", "## Decisions", "", "```", format_table(results), "```", "", "## Where the cell looked", ""]
    for episode_id, figure in saliency_figures(bag, out_dir).items():
        lines += [f"### {episode_id}", "", f"![saliency {episode_id}]({figure.name})", ""]
    report = out_dir / "report.md"
    report.write_text("\n".join(lines) + "\n")
    (out_dir / "results.json").write_text(json.dumps([vars(r) for r in results], indent=2, default=str))
    # what the run sensed, per modality and strategy: two machines compare these
    (out_dir / "metrics.json").write_text(json.dumps({"sample_digests": bag_sample_digests(bag)}, indent=1))
    return report


def recall_lines(table: RecallTable) -> list[str]:
    """Render the recall per true material and source as a Markdown section (every strategy pooled)."""
    lines = [
        "## Recall per material (held-out objects, every strategy)",
        "",
        "Per true material: the episodes each source named it in, of all its ended episodes (one the "
        "source left unanswered is missed). Last row: each source's commonest answer and its share of "
        "all its answers; near 100 % the classifier answers one material whatever it senses.",
        "",
        "| true material | episodes | " + " | ".join(SOURCES) + " |",
        "|---|---|" + "---|" * len(SOURCES),
    ]
    for material in table.materials:
        episodes = table.recall[SOURCES[0]][material].total
        cells = [str(episodes), *(str(table.recall[source][material]) for source in SOURCES)]
        lines.append(f"| {material} | " + " | ".join(cells) + " |")
    lines.append("| commonest answer | | " + " | ".join(str(table.commonest[s]) for s in SOURCES) + " |")
    return lines


def confusion_figures(results: Sequence[EpisodeResult], out_dir: Path) -> list[Path]:
    """Plot one confusion matrix per strategy and decision source (fusion, then each modality)."""
    from vamat_classify.core.calibration import confusion_matrix
    from vamat_classify.core.plots import plot_confusion_matrix
    labels = sorted({r.truth for r in results if r.truth} | {r.predicted for r in results if r.predicted})
    index = {label: i for i, label in enumerate(labels)}
    figures = []
    for strategy in sorted({r.strategy for r in results}):
        for source in ("fusion", *MODALITIES):
            pairs = [
                (r.truth, r.predicted if source == "fusion" else r.modality_predictions.get(source))
                for r in results
                if r.strategy == strategy
            ]
            pairs = [(t, p) for t, p in pairs if t in index and p in index]
            if not pairs:
                continue
            matrix = confusion_matrix(
                [index[t] for t, _ in pairs], [index[p] for _, p in pairs], len(labels)
            )
            figures.append(
                plot_confusion_matrix(
                    matrix,
                    labels,
                    f"{source}, {strategy} sampling",
                    out_dir / f"confusion_{strategy}_{source}.png",
                )
            )
    return figures


def saliency_figures(bag: Path, out_dir: Path) -> dict[str, Path]:
    """Draw, per attention episode, its first saliency overlay beside its chosen 3D points."""
    from vamat_common.conversions import msg_to_image

    windows: dict[str, list[int]] = {}
    overlays: list[tuple[int, object]] = []
    points: dict[str, object] = {}
    with BagReader(bag) as reader:
        topics = [
            t
            for t, kind in reader.topics.items()
            if kind in (EPISODE_TYPE, POINTS_TYPE)
            or (kind == IMAGE_TYPE and t.endswith("attention/saliency"))
        ]
        for message in reader.messages(topics) if topics else ():
            msg = message.message
            if message.type_name == EPISODE_TYPE and msg.strategy == "attention":
                window = windows.setdefault(msg.episode_id, [message.log_time_ns, message.log_time_ns])
                window[1] = message.log_time_ns
            elif message.type_name == POINTS_TYPE and msg.strategy == "attention":
                points[msg.episode_id] = msg
            elif message.type_name == IMAGE_TYPE:
                overlays.append((message.log_time_ns, msg))
    figures = {}
    for episode_id, (start, end) in windows.items():
        overlay = next((image for stamp, image in overlays if start <= stamp <= end), None)
        if overlay is None or episode_id not in points:
            continue
        path = out_dir / f"saliency_{episode_id.replace(':', '_').replace('/', '_')}.png"
        draw_saliency(msg_to_image(overlay), points[episode_id], episode_id, path)
        figures[episode_id] = path
    return figures


def draw_saliency(overlay: np.ndarray, interest_points: object, title: str, path: Path) -> None:
    figure = plt.figure(figsize=(8, 4))
    axis = figure.add_subplot(1, 2, 1)
    axis.imshow(overlay)
    axis.set_title("saliency, first exploration view")
    axis.axis("off")
    axis3d = figure.add_subplot(1, 2, 2, projection="3d")
    xyz = np.array([[p.x, p.y, p.z] for p in interest_points.points]).reshape(-1, 3)
    saliency = np.asarray(interest_points.saliency, dtype=float)
    axis3d.scatter(*xyz.T, c=saliency if len(saliency) == len(xyz) else None, cmap="inferno", s=40)
    axis3d.set_title("chosen points (object frame, m)")
    figure.suptitle(title)
    figure.tight_layout()
    figure.savefig(path, dpi=90)
    plt.close(figure)
