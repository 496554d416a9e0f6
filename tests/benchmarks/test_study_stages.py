"""Benchmark: the study's wall time per stage, and its training time against the paper's on a T4.

Runs ``scripts/run_study.py`` in a fresh folder (so the collection runs through the cell) at the
preset named by VAMAT_STUDY_PRESET (default: tiny; ``default`` is the full study, about 55 min
on 2 cores). Prints the stages as the study measured them, each as a share of the whole, and the
mean per-fold training time of every ResNet-18 with its ratio to the paper's Table 3 time for the
same modality and strategy (one fold's time scaled to the strategy's whole sample count).
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import time
from pathlib import Path

import pytest

from vamat_lab.study.paper_numbers import PAPER_TABLE_3

REPO = Path(__file__).resolve().parents[2]


@pytest.mark.benchmark
@pytest.mark.timeout(4 * 3600)
def test_study_wall_time_per_stage(tmp_path: Path) -> None:
    preset = os.environ.get("VAMAT_STUDY_PRESET", "tiny")
    started = time.perf_counter()
    result = subprocess.run(
        [
            sys.executable,
            str(REPO / "scripts" / "run_study.py"),
            "--preset",
            preset,
            "--output",
            str(tmp_path / "report"),
        ],
        cwd=tmp_path,
        capture_output=True,
        text=True,
    )
    total_s = time.perf_counter() - started
    assert result.returncode == 0, result.stderr[-5000:]
    metrics = json.loads((tmp_path / "report" / "metrics.json").read_text())
    print(f"\nstudy preset {preset}: {total_s:.0f} s in all")
    for stage, seconds in metrics["stages_s"].items():
        print(f"  {stage:40s} {seconds:8.1f} s  {seconds / total_s:6.1%}")
    counts = metrics["samples"]
    for r in metrics["results"]:
        if r["model"] != "resnet18" or r["modality"] == "fusion":
            continue
        index = metrics["settings"]["strategies"].index(r["strategy"])
        paper_s = PAPER_TABLE_3["resnet18"][r["modality"]][1][index]
        train_s = sum(r["train_time_s"]) / len(r["train_time_s"])
        scaled_s = (
            train_s
            * counts[r["modality"]][r["strategy"]]
            / (sum(r["train_samples"]) / len(r["train_samples"]))
        )
        print(
            f"  {r['protocol']:9s} {r['strategy']:9s} {r['modality']:6s} train {train_s:7.1f} s per fold; "
            f"scaled to all samples / paper's T4 {paper_s} s = {scaled_s / paper_s:.3f}"
        )
