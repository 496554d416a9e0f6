"""Benchmark: generating the study63 object set, cold and from the mesh cache.

Reported against a baseline measured in the same run: generating one object of the set
(study63_000) on its own, so the figures read as "the set costs N single objects".
"""

import time
from pathlib import Path

import numpy as np
import pytest

from vamat_sensors.core.object_generator import generate_object
from vamat_sensors.core.object_library import load_object_set

pytestmark = pytest.mark.benchmark

TARGET_S = 5.0  # "a few seconds at most" for the whole set, cold


def seconds(function, repeats: int) -> float:
    """Median wall time of ``function()`` over ``repeats`` calls, s."""
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        function()
        times.append(time.perf_counter() - start)
    return float(np.median(times))


def test_study63_generation_time(tmp_path: Path) -> None:
    reference = load_object_set("study63", use_cache=False)["study63_000"]
    one_s = seconds(lambda: generate_object("study63_000", 0, reference.material, reference.category,
                                            (63, 0)), repeats=10)
    cold_s = seconds(lambda: load_object_set("study63", use_cache=False), repeats=3)
    cache_dir = tmp_path / "cache"
    filling_s = seconds(lambda: load_object_set("study63", cache_dir=cache_dir), repeats=1)
    cached_s = seconds(lambda: load_object_set("study63", cache_dir=cache_dir), repeats=3)
    print(f"\nstudy63 generation: one object {1e3 * one_s:.1f} ms (baseline); "
          f"set cold {cold_s:.2f} s = {cold_s / one_s:.0f}x; filling the cache {filling_s:.2f} s = "
          f"{filling_s / one_s:.0f}x; from the cache {cached_s:.2f} s = {cached_s / one_s:.0f}x "
          f"({cold_s / cached_s:.1f}x faster than cold)")
    assert cold_s < TARGET_S
    assert cached_s < cold_s
