"""The tiny study end to end: collected through the real cell, both protocols, every table, reused bags."""

from __future__ import annotations

import csv
import json
import os
import signal
import subprocess
import sys
from pathlib import Path

import pytest

from vamat_lab.study.report import SECTIONS

REPO = Path(__file__).resolve().parents[2]
RUN_STUDY = REPO / "scripts" / "run_study.py"
TIMEOUT_S = 900


def run_study(cwd: Path, *args: str) -> subprocess.CompletedProcess:
    """Run run_study.py in ``cwd`` (its bags, runs and results land there); kill its cell on time-out."""
    process = subprocess.Popen(
        [sys.executable, str(RUN_STUDY), *args],
        cwd=cwd,
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
        start_new_session=True,
    )
    try:
        output, _ = process.communicate(timeout=TIMEOUT_S)
    except subprocess.TimeoutExpired:
        os.killpg(process.pid, signal.SIGKILL)
        output, _ = process.communicate()
        pytest.fail(f"run_study.py did not finish within {TIMEOUT_S} s:\n{output[-5000:]}")
    return subprocess.CompletedProcess(process.args, process.returncode, output)


@pytest.mark.graph
@pytest.mark.timeout(2 * TIMEOUT_S)
def test_tiny_study_runs_end_to_end_and_resumes_from_its_bags_and_folds(tmp_path: Path) -> None:
    first = run_study(tmp_path, "--preset", "tiny")
    assert first.returncode == 0, first.stdout[-5000:]
    results = tmp_path / "results" / "study63-tiny"
    report = (results / "report.md").read_text()
    for heading in SECTIONS:
        assert heading in report
    assert "12 objects" in report and "[" in report  # intervals
    split = json.loads((results / "split.json").read_text())
    assert len(split["by_object"]) == 2 and not set(split["by_object"][0]) & set(split["by_object"][1])
    with (results / "summary.csv").open() as stream:
        rows = list(csv.DictReader(stream))
    assert {r["protocol"] for r in rows} == {"by_object", "by_sample"}
    assert {r["strategy"] for r in rows} == {"attention", "random", "attention-random"}
    bags = sorted(p.name for p in (tmp_path / "bags").iterdir())
    assert len(bags) == 1 and bags[0].startswith("study63-tiny-") and bags[0].endswith("-e0")

    second = run_study(tmp_path, "--preset", "tiny")
    assert second.returncode == 0, second.stdout[-5000:]
    assert "reusing" in second.stdout and "collecting" not in second.stdout
    assert sorted(p.name for p in (tmp_path / "bags").iterdir()) == bags
    with (results / "summary.csv").open() as stream:
        assert list(csv.DictReader(stream)) == rows


@pytest.mark.parametrize(
    "flags, message",
    [
        (("--folds", "1"), "at least 2 folds"),
        (
            ("--adaptive-max-probes", "0"),
            "run_study.py: error: adaptive_max_probes must be >= 1: an episode without a probe cannot decide",
        ),
    ],
)
def test_bad_study_settings_exit_2_before_anything_starts(tmp_path: Path, flags, message) -> None:
    result = run_study(tmp_path, "--preset", "tiny", *flags)
    assert result.returncode == 2
    assert message in result.stdout
    assert not (tmp_path / "bags").exists()
