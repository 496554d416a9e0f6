"""How the study's report writes its numbers: percentages, signed points, intervals, CSV tables.

One place for it, so that every table of the report (and of its calibration and adaptive
sections) writes a number the same way: "-" where there is none, a mean alone where a single
fold gives no interval.
"""

from __future__ import annotations

import csv
from collections.abc import Iterable, Mapping, Sequence
from pathlib import Path

import numpy as np

from vamat_classify.core.statistics import Interval
from vamat_common.vocabulary import MODALITIES
from vamat_lab.study.results import Difference, Result
from vamat_lab.study.settings import FUSION

PROTOCOL_NAMES = {"by_object": "by object (unseen objects)", "by_sample": "by sample (seen objects)"}
#: The report's columns of results: the three modalities, then their fusion.
COLUMNS = (*MODALITIES, FUSION)


def pct(value: float) -> str:
    """Write a fraction as a percentage with one decimal ("-" for nan)."""
    return "-" if not np.isfinite(value) else f"{100.0 * value:.1f}"


def signed(value: float) -> str:
    """Write a difference of fractions in signed percentage points ("-" for nan)."""
    return "-" if not np.isfinite(value) else f"{100.0 * value:+.1f}"


def interval_text(interval: Interval, digits: int = 1, scale: float = 1.0) -> str:
    """Write ``mean [low, high]`` of ``scale`` times the interval; the mean alone without bounds."""
    mean, low, high = (scale * value for value in (interval.mean, interval.low, interval.high))
    if not np.isfinite(mean):
        return "-"
    if not np.isfinite(low):
        return f"{mean:.{digits}f}"
    return f"{mean:.{digits}f} [{low:.{digits}f}, {high:.{digits}f}]"


def with_interval(result: Result | None, voted: int = 1) -> str:
    """Write a result's accuracy (%) of ``voted`` samples with its interval over folds."""
    return "-" if result is None else interval_text(result.accuracy(voted), 1, 100.0)


def difference_cell(d: Difference) -> str:
    """Write a paired difference over folds in signed points, with its interval when there is one."""
    folds = d.over_folds
    bounds = f" [{signed(folds.low)}, {signed(folds.high)}]" if np.isfinite(folds.low) else ""
    return f"{signed(folds.mean)}{bounds}"


def write_csv(path: Path, columns: Sequence[str], rows: Iterable[Mapping[str, object]]) -> None:
    """Write ``rows`` as a CSV table with a header of ``columns``."""
    with path.open("w", newline="") as stream:
        writer = csv.DictWriter(stream, fieldnames=columns)
        writer.writeheader()
        writer.writerows(rows)
