"""The study's folds and report on synthetic samples: every table, a split by object, resuming.

The samples are the synthetic ones of ``classify_synth`` (a colour and a stripe frequency per
material, decaying partials per material in audio), built in memory; the networks train one
epoch, so the test checks the study's machinery, not its accuracies.
"""

from __future__ import annotations

import csv
import json
import shutil
from pathlib import Path

import numpy as np
import pytest
from classify_synth import AUDIO_RATE_HZ, MATERIALS, synthetic_clip, synthetic_image

from vamat_classify.core.dataset import ModalityDataset
from vamat_common.vocabulary import MODALITIES
from vamat_lab.pretraining import PretrainSettings, build_prior
from vamat_lab.study import run as study_run
from vamat_lab.study.fold_store import FoldStore, TaskKey
from vamat_lab.study.report import SECTIONS, write_study_report
from vamat_lab.study.results import SUMMARY_COLUMNS, group_confusion
from vamat_lab.study.run import make_splits, run_study_folds, tasks
from vamat_lab.study.settings import StudySettings

SETTINGS = StudySettings(folds=2, epochs=1, tuned_epochs=1, fusion_epochs=2, input_size="64")
COUNTS = {"attention": 2, "random": 3}


def synthetic_datasets(objects_per_material: int = 2) -> dict[str, ModalityDataset]:
    rng = np.random.default_rng(0)
    datasets = {m: ModalityDataset(m) for m in MODALITIES}
    for material_index, material in enumerate(MATERIALS):
        for k in range(objects_per_material):
            object_id = f"synth_{material}_{k}"
            for strategy, count in COUNTS.items():
                for modality, data in datasets.items():
                    for index in range(count):
                        raw = (
                            synthetic_clip(material_index, rng)
                            if modality == "audio"
                            else synthetic_image(material_index, rng, modality == "touch")
                        )
                        data.append(
                            raw,
                            material=material,
                            object_id=object_id,
                            episode_id=f"{object_id}:{strategy}",
                            strategy=strategy,
                            index=index,
                            sample_rate_hz=AUDIO_RATE_HZ if modality == "audio" else 0,
                            category=("cup", "board")[k % 2],
                        )
    return datasets


def run(root: Path, datasets: dict[str, ModalityDataset], settings: StudySettings = SETTINGS) -> Path:
    splits = make_splits(datasets, settings)
    run_study_folds(datasets, splits, settings, FoldStore(root / "folds"), root)
    return write_study_report(
        root / "report",
        FoldStore(root / "folds"),
        splits,
        settings,
        datasets,
        world={
            "digest": "test",
            "bags": ["synthetic"],
            "objects": 12,
            "object_set": "synthetic",
            "materials": {},
        },
        stages={"folds": 1.0},
        collection={"objects": sorted(set(datasets["vision"].object_ids))},
        finishes={o: "rough" if o.endswith("_0") else "smooth" for o in datasets["touch"].object_ids},
    )


@pytest.fixture(scope="module")
def finished(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, dict[str, ModalityDataset]]:
    datasets = synthetic_datasets()
    root = tmp_path_factory.mktemp("study")
    run(root, datasets)
    return root, datasets


def test_report_holds_every_table_with_intervals(finished: tuple[Path, dict]) -> None:
    root, _ = finished
    report = (root / "report" / "report.md").read_text()
    for heading in SECTIONS:
        assert heading in report
    assert "by object (unseen objects)" in report and "by sample (seen objects)" in report
    assert "81.5" in report  # the paper's numbers stand beside vamat's
    for figure in (
        "differences.png",
        "confusion_by_object_resnet18.png",
        "confusion_by_sample_baseline.png",
        "curves_by_object.png",
        "touch_by_finish.png",
    ):
        assert (root / "report" / figure).stat().st_size > 1000 and f"]({figure})" in report


def test_touch_by_finish_counts_every_unseen_touch_sample_once(finished: tuple[Path, dict]) -> None:
    root, datasets = finished
    finishes = {o: "rough" if o.endswith("_0") else "smooth" for o in datasets["touch"].object_ids}
    store = FoldStore(root / "folds")
    matrix = group_confusion(
        store,
        SETTINGS,
        ("by_object", "random", "touch", "baseline"),
        finishes,
        ["rough", "smooth"],
        len(MATERIALS),
    )
    random_touch = np.array(datasets["touch"].strategies) == "random"
    assert matrix.shape == (2, len(MATERIALS)) and matrix.sum() == random_touch.sum()
    rough = sum(
        1
        for o, s in zip(datasets["touch"].object_ids, datasets["touch"].strategies, strict=True)
        if s == "random" and o.endswith("_0")
    )
    assert matrix[0].sum() == rough
    report = (root / "report" / "report.md").read_text()
    assert "## Touch by surface finish (unseen objects)" in report and "| rough | 6 |" in report


def test_summary_has_a_row_per_result_and_per_paired_difference(finished: tuple[Path, dict]) -> None:
    root, _ = finished
    with (root / "report" / "summary.csv").open() as stream:
        rows = list(csv.DictReader(stream))
    assert tuple(rows[0]) == SUMMARY_COLUMNS
    keys = {(r["protocol"], r["strategy"], r["modality"], r["model"], r["voted"]) for r in rows}
    for protocol in ("by_object", "by_sample"):
        for modality in (*MODALITIES, "fusion"):
            for model in ("resnet18", "baseline"):
                for strategy in ("attention", "random"):
                    assert {(protocol, strategy, modality, model, v) for v in ("1", "3", "5")} <= keys
                assert (protocol, "attention-random", modality, model, "1") in keys
    for row in rows:
        low, mean, high = float(row["ci_low"]), float(row["mean"]), float(row["ci_high"])
        assert low <= mean <= high and row["folds"] == "2"
        if row["strategy"] != "attention-random":
            assert low >= 0.0 and high <= 1.0


def test_by_object_folds_of_the_saved_split_share_no_object(finished: tuple[Path, dict]) -> None:
    root, datasets = finished
    split = json.loads((root / "report" / "split.json").read_text())
    folds = [set(fold) for fold in split["by_object"]]
    assert not folds[0] & folds[1]
    assert folds[0] | folds[1] == set(datasets["vision"].object_ids)
    store = FoldStore(root / "folds")
    for key in tasks(SETTINGS):
        if key.protocol == "by_object" and key.modality != "fusion":
            _, info = store.load(key)
            assert not set(info["train"]["objects"]) & set(info["test"]["objects"])
            assert set(info["test"]["objects"]) == folds[key.fold]


def test_a_report_written_again_from_the_same_folds_is_byte_identical(
    finished: tuple[Path, dict], tmp_path: Path
) -> None:
    root, datasets = finished
    shutil.copytree(root / "folds", tmp_path / "folds")  # every task is done: only the report is written
    run(tmp_path, datasets)
    first, again = root / "report", tmp_path / "report"
    names = sorted(p.name for p in first.iterdir())
    assert names == sorted(p.name for p in again.iterdir())
    assert {"report.md", "summary.csv", "metrics.json", "split.json", "budget_curve.csv"} <= set(names)
    for name in names:
        assert (again / name).read_bytes() == (first / name).read_bytes(), name


def test_an_interrupted_study_resumes_to_the_same_numbers(
    finished: tuple[Path, dict], tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    root, datasets = finished
    settings = StudySettings(
        folds=2, epochs=1, tuned_epochs=1, fusion_epochs=2, input_size="64", protocols=("by_object",)
    )
    real_run_task = study_run.run_task
    done: list[TaskKey] = []

    def interrupted(key: TaskKey, *args: object) -> None:
        if len(done) == 7:
            raise KeyboardInterrupt
        real_run_task(key, *args)
        done.append(key)

    monkeypatch.setattr(study_run, "run_task", interrupted)
    with pytest.raises(KeyboardInterrupt):
        run(tmp_path, datasets, settings)
    monkeypatch.setattr(study_run, "run_task", real_run_task)
    finished_before = [key for key in tasks(settings) if FoldStore(tmp_path / "folds").has(key)]
    companions = [key for key in finished_before if key not in done]  # tuned's task stores hybrid too
    assert set(done) <= set(finished_before) and {key.model for key in companions} == {"hybrid"}
    run(tmp_path, datasets, settings)
    resumed = (tmp_path / "report" / "summary.csv").read_text()
    assert resumed == run(tmp_path / "fresh", datasets, settings).with_name("summary.csv").read_text()


def test_repeated_episodes_of_several_bags_stay_apart(tmp_path: Path) -> None:
    from classify_synth import write_synthetic_bag

    bags = [tmp_path / f"e{k}" for k in range(2)]
    for k, bag in enumerate(bags):
        write_synthetic_bag(
            bag, objects_per_material=2, samples_per_modality=2, seed=k, strategies=("attention", "random")
        )
    datasets = study_run.load_study_datasets(bags, tmp_path / "cache")
    vision = datasets["vision"]
    assert len(vision) == 2 * 12 * 2 * 2
    assert {e.rsplit("@", 1)[-1] for e in vision.episode_ids if "@" in e} == {"1"}
    splits = make_splits(datasets, StudySettings(folds=2))  # by sample: every key is unique
    keys = [k for fold in splits.by_sample["random"]["vision"] for k in fold]
    assert len(keys) == len(set(keys)) == len(vision.select(strategy="random"))


def test_a_study_with_a_prior_compares_it_with_scratch_for_every_modality_and_strategy(
    finished: tuple[Path, dict], tmp_path: Path
) -> None:
    root, datasets = finished
    shutil.copytree(root / "folds", tmp_path / "folds")  # the scratch networks are done: only the prior's run
    prior = tmp_path / "tinypool-0123"
    build_prior(
        datasets,
        PretrainSettings(epochs=1, input_size="64", samples_per_object=2, val_share=0.2),
        prior,
        {"pool": "tinypool", "objects": 12},
    )
    settings = StudySettings(
        folds=2,
        epochs=1,
        tuned_epochs=1,
        fusion_epochs=2,
        input_size="64",
        protocols=("by_object",),
        prior=str(prior),
    )
    kinds = ("tuned", "features", "hybrid", "prior_tuned", "prior_linear")
    assert settings.models == ("resnet18", *kinds, "selected")
    report = run(tmp_path, datasets, settings).read_text()
    section = report.split("## Scratch against the pool prior", 1)[1].split("\n## ", 1)[0]
    assert "`tinypool`" in section and "2 categories" in section
    rows = [line for line in section.splitlines() if line.startswith("| by object")]
    assert len(rows) == 2 * 3  # strategies x the three modalities: prior_tuned against tuned
    _, info = FoldStore(tmp_path / "folds").load(
        TaskKey("by_object", "random", 0, "vision", "prior_tuned")
    )
    assert info["init"] == f"prior {prior.name}"
    with (tmp_path / "report" / "summary.csv").open() as stream:
        compared = [row for row in csv.DictReader(stream) if row["init"] == "prior-scratch"]
    assert {(row["strategy"], row["modality"]) for row in compared} == {
        (s, m) for s in ("attention", "random") for m in MODALITIES
    }
