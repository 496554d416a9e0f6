"""The vamat-1k benchmark's command on a tiny synthetic pool: an 80/10/10 split by object and its table."""

import json
from pathlib import Path

import numpy as np
import pytest
from classify_synth import write_synthetic_bag
from run_benchmark import get_args_parser, main

from vamat_lab.benchmark import OBJECTFOLDER, object_score


@pytest.fixture(scope="module")
def benchmark(tmp_path_factory: pytest.TempPathFactory) -> Path:
    root = tmp_path_factory.mktemp("benchmark")
    bag = root / "pool"
    write_synthetic_bag(
        bag, objects_per_material=5, samples_per_modality=1, strategies=("attention", "random")
    )
    args = get_args_parser().parse_args(
        [
            "--bags",
            str(bag),
            "--name",
            "tiny-1k",
            "--epochs",
            "1",
            "--fusion-epochs",
            "5",
            "--input-size",
            "64",
            "--models-dir",
            str(root / "models"),
            "--output",
            str(root / "results"),
        ]
    )
    assert main(args) == 0
    return root / "results"


def test_the_split_is_80_10_10_by_object(benchmark: Path) -> None:
    split = json.loads((benchmark / "metrics.json").read_text())["split"]
    train, val, test = (set(split[k]) for k in ("train_objects", "val_objects", "test_objects"))
    assert (len(train), len(val), len(test)) == (24, 3, 3)
    assert not (train & val or train & test or val & test)


def test_the_report_sets_every_modality_and_strategy_beside_objectfolder(benchmark: Path) -> None:
    report = (benchmark / "report.md").read_text()
    assert "|  | vision | touch | audio | fusion |" in report
    assert "vamat-1k, attention sampling" not in report  # the name is the command's
    assert "tiny-1k" in report and "attention sampling" in report and "random sampling" in report
    assert f"{OBJECTFOLDER['fusion']:.1f}" in report
    scores = json.loads((benchmark / "metrics.json").read_text())["scores"]
    assert {(s["model"], s["strategy"]) for s in scores} == {
        (m, s) for m in ("vision", "touch", "audio", "fusion") for s in ("attention", "random")
    }
    assert all(s["objects"] == 3 for s in scores)
    assert (benchmark / "confusion.png").stat().st_size > 1000


def test_object_scores_bootstrap_over_objects() -> None:
    probabilities = np.eye(3)[[0, 1, 2, 0]]
    score = object_score("vision", "random", probabilities, np.array([0, 1, 1, 0]), ["a", "a", "b", "c"], 0)
    assert score.accuracy.mean == pytest.approx(0.75)
    assert score.accuracy.low <= 0.75 <= score.accuracy.high
    assert score.objects == 3 and score.confusion.sum() == 4
