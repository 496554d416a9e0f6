"""The vamat-1k benchmark: material classification on a pool, split by object 800 / 100 / 100.

The form of the ObjectFolder Benchmark's material table: one network per modality (the paper's
recipes, ResNet-18) and the feature-fusion MLP, trained on 80 % of the pool's objects, stopped
on 10 %, tested on the other 10 % (stratified by material and seeded: fold 0 of a 10-fold by
object tests, fold 1 validates). Every accuracy is of single samples of unseen objects, with a
95 % bootstrap interval over the test objects, per sampling strategy.
"""

from __future__ import annotations

import json
import time
from collections.abc import Mapping, Sequence
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

from vamat_classify.checkpoint import load_checkpoint
from vamat_classify.core.classifier import MaterialClassifier
from vamat_classify.core.dataset import ModalityDataset
from vamat_classify.core.evaluation import confusion_matrix, markdown_table, unseen
from vamat_classify.core.experiment import embedding_set
from vamat_classify.core.fusion import fused_probabilities, fusion_from_payload, sample_sets
from vamat_classify.core.plots import plot_confusion_grid
from vamat_classify.core.statistics import Interval, bootstrap_accuracy
from vamat_classify.model_store import checkpoint_path, summary_path
from vamat_classify.training_run import TrainingOptions, train_models
from vamat_common.vocabulary import MODALITIES

#: ObjectFolder Benchmark, material classification, ResNet, 1,000 objects split 800/100/100
#: (7 classes; vamat has 6): reference/benchmarks.md.
OBJECTFOLDER = {"vision": 91.89, "touch": 74.36, "audio": 94.91, "fusion": 96.28}
FUSION = "fusion"
N_SPLITS = 10  # fold 0 tests (10 %), fold 1 validates (10 %), the rest trains (80 %)


@dataclass(frozen=True)
class BenchmarkSettings:
    """What decides the benchmark's numbers once the pool's samples are fixed."""

    epochs: int = 2  # over 8,000 samples per modality: 1,000 steps of 16
    input_size: str = "cpu"
    fusion_epochs: int = 60
    seed: int = 0
    strategies: tuple[str, ...] = ("attention", "random")
    init_weights: Path | None = None  # None: from scratch, as the benchmark's table is read

    def as_dict(self) -> dict:
        values = asdict(self)
        values["strategies"] = list(self.strategies)
        values["init_weights"] = str(self.init_weights) if self.init_weights else ""
        return values


@dataclass(frozen=True)
class Score:
    """One model's single-sample accuracy on the test objects of one strategy."""

    model: str
    strategy: str
    accuracy: Interval
    samples: int
    objects: int
    confusion: np.ndarray


def object_score(
    model: str,
    strategy: str,
    probabilities: np.ndarray,
    labels: np.ndarray,
    objects: Sequence[str],
    seed: int,
) -> Score:
    """Score predictions with a bootstrap interval over objects."""
    predicted = probabilities.argmax(1)
    per_object: dict[str, list[int]] = {}
    for obj, hit in zip(objects, predicted == labels, strict=True):
        counts = per_object.setdefault(obj, [0, 0])
        counts[0] += int(hit)
        counts[1] += 1
    rng = np.random.default_rng([seed, MODALITIES.index(model) if model in MODALITIES else 3])
    interval = bootstrap_accuracy({o: (c, n) for o, (c, n) in per_object.items()}, rng)
    return Score(
        model,
        strategy,
        interval,
        len(labels),
        len(per_object),
        confusion_matrix(labels, predicted, probabilities.shape[1]),
    )


def score_run(
    run: Path, datasets: Mapping[str, ModalityDataset], settings: BenchmarkSettings
) -> tuple[list[Score], list[str]]:
    """Test every model of a training run on its unseen objects, per strategy; return them and the labels."""
    classifiers, payloads = {}, {}
    for modality in MODALITIES:
        payloads[modality] = load_checkpoint(checkpoint_path(run, modality))
        classifiers[modality] = MaterialClassifier.from_checkpoint(payloads[modality])
    fusion_payload = load_checkpoint(checkpoint_path(run, FUSION))
    scores = []
    for strategy in settings.strategies:
        for modality in MODALITIES:
            test = unseen(datasets[modality], payloads[modality], strategy)
            _, probabilities = embedding_set(classifiers[modality], test)
            scores.append(
                object_score(modality, strategy, probabilities, test.labels, test.object_ids, settings.seed)
            )
        sets = [
            embedding_set(classifiers[m], unseen(datasets[m], fusion_payload, strategy))[0]
            for m in fusion_payload["modalities"]
        ]
        features, labels, groups = sample_sets(sets, 1, np.random.default_rng(settings.seed))
        probabilities = fused_probabilities(fusion_from_payload(fusion_payload), features)
        scores.append(object_score(FUSION, strategy, probabilities, labels, groups, settings.seed))
    return scores, list(fusion_payload["labels"])


def run_benchmark(
    name: str,
    bags: Sequence[Path],
    settings: BenchmarkSettings,
    run: Path,
    output: Path,
    source: dict,
    cache_dir: Path,
) -> Path:
    """Train into ``run`` (reused when complete), test, and write the report of benchmark ``name``."""
    from vamat_classify.dataset_cache import load_bags

    started = time.perf_counter()
    options = TrainingOptions(
        bags=tuple(bags),
        epochs=settings.epochs,
        input_size=settings.input_size,
        seed=settings.seed,
        n_splits=N_SPLITS,
        fold=0,
        fusion=True,
        fusion_epochs=settings.fusion_epochs,
        init_weights=settings.init_weights,
        cache_dir=cache_dir,
    )
    summary_file = summary_path(run)
    summary = json.loads(summary_file.read_text()) if summary_file.is_file() else train_models(options, run)
    train_s = time.perf_counter() - started
    datasets = load_bags(list(bags), cache_dir)
    scores, labels = score_run(run, datasets, settings)
    return write_report(name, output, scores, labels, summary, settings, source, train_s, datasets)


@dataclass(frozen=True)
class ReportFacts:
    """What the report says besides the scores: the pool, its split, its samples, the training times."""

    pool: str  # the pool's name, or its bags' names
    split_counts: tuple[int, int, int]  # train / validation / test objects
    samples: dict[str, int]  # per modality, both strategies
    train_times_s: dict[str, float]  # per model that the training run timed (modalities, then fusion)


def report_facts(summary: dict, source: dict, datasets: Mapping[str, ModalityDataset]) -> ReportFacts:
    """Gather the training run's and the pool's facts the report states."""
    split, models = summary["split"], summary["models"]
    train, val, test = (len(split[k]) for k in ("train_objects", "val_objects", "test_objects"))
    return ReportFacts(
        pool=source.get("pool") or ", ".join(Path(b).name for b in source["bags"]),
        split_counts=(train, val, test),
        samples={m: len(d) for m, d in datasets.items()},
        train_times_s={m: models[m]["train_time_s"] for m in (*MODALITIES, FUSION) if m in models},
    )


def accuracy_cell(score: Score) -> str:
    """Write a score's accuracy (%) with its bootstrap interval over the test objects."""
    a = score.accuracy
    return f"{100 * a.mean:.1f} [{100 * a.low:.1f}, {100 * a.high:.1f}]"


def report_lines(
    name: str,
    facts: ReportFacts,
    scores: Sequence[Score],
    summary: dict,
    settings: BenchmarkSettings,
    train_s: float,
) -> list[str]:
    """The report's Markdown: the split, the table per strategy beside ObjectFolder's, the training."""
    rows = []
    for strategy in settings.strategies:
        mine = {s.model: s for s in scores if s.strategy == strategy}
        rows.append(
            [
                f"{name}, {strategy} sampling (ResNet-18, {summary['initialisation']})",
                *(accuracy_cell(mine[m]) for m in (*MODALITIES, FUSION)),
            ]
        )
    rows.append(
        [
            "ObjectFolder Benchmark (ResNet, ImageNet-pretrained, 7 classes)",
            *(f"{OBJECTFOLDER[m]:.1f}" for m in (*MODALITIES, FUSION)),
        ]
    )
    times = ", ".join(f"{m} {seconds:.0f} s" for m, seconds in facts.train_times_s.items())
    counts, pool = facts.split_counts, facts.pool
    return [
        f"# The {name} benchmark: material classification on `{pool}`",
        f"{sum(counts)} objects of `{pool}` split by object {counts[0]} / {counts[1]} / "
        f"{counts[2]} (train / validation / test, stratified by material, seed {settings.seed}), as the "
        "ObjectFolder Benchmark splits its 1,000 objects. Accuracy % of one sample of an unseen object "
        "[95 % bootstrap interval over the test objects]. Samples per modality (both strategies): "
        f"{json.dumps(facts.samples)}.",
        markdown_table(["", *MODALITIES, FUSION], rows),
        f"Training: {settings.epochs} epoch(s) per network (the paper's recipes, {settings.input_size} "
        f"input), fusion MLP {settings.fusion_epochs} epochs; {times} on this machine's CPU, "
        f"{train_s:.0f} s in all. ObjectFolder's numbers are its paper's: other objects (real scans "
        "rendered by neural fields), 7 materials, ImageNet-pretrained networks; the rows share the form "
        "of the experiment, not its world.",
        "![confusion matrices](confusion.png)",
    ]


def score_metrics(score: Score) -> dict:
    """A score as ``metrics.json`` holds it."""
    return {
        "model": score.model,
        "strategy": score.strategy,
        "accuracy": asdict(score.accuracy),
        "samples": score.samples,
        "objects": score.objects,
        "confusion": score.confusion.tolist(),
    }


def write_report(
    name: str,
    output: Path,
    scores: Sequence[Score],
    labels: list[str],
    summary: dict,
    settings: BenchmarkSettings,
    source: dict,
    train_s: float,
    datasets: Mapping[str, ModalityDataset],
) -> Path:
    """Write report.md, metrics.json and confusion.png."""
    output.mkdir(parents=True, exist_ok=True)
    lines = report_lines(name, report_facts(summary, source, datasets), scores, summary, settings, train_s)
    (output / "report.md").write_text("\n\n".join(lines) + "\n")
    panels = [
        [(f"{s.model} ({s.strategy})", s.confusion) for s in scores if s.strategy == strategy]
        for strategy in settings.strategies
    ]
    plot_confusion_grid(panels, labels, f"{name}: unseen test objects", output / "confusion.png")
    metrics = {
        "source": source,
        "settings": settings.as_dict(),
        "split": summary["split"],
        "initialisation": summary["initialisation"],
        "train_time_s": train_s,
        "scores": [score_metrics(s) for s in scores],
        "objectfolder": OBJECTFOLDER,
    }
    (output / "metrics.json").write_text(json.dumps(metrics, indent=1))
    return output / "report.md"
