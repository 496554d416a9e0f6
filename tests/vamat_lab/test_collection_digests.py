"""What a tiny collection senses does not depend on the cache or the thread count.

The same episodes are collected twice through the real cell: with an empty cache (meshes and
modal analyses computed) and one thread per pool, then with the cache the first run filled and
two threads. Their sample digests (``vamat_bag.dataset``), per modality and strategy, are equal.
"""

from __future__ import annotations

import os
from pathlib import Path

import pytest
from cell_runs import CellRun, collection_config, episode_settings

from vamat_bag.dataset import bag_sample_digests

pytestmark = [pytest.mark.graph, pytest.mark.timeout(600)]

OBJECTS = ["study63_004"]  # plastic: every modality senses it
STRATEGIES = ["attention", "random"]


def test_a_tiny_collection_senses_the_same_from_a_cold_and_a_warm_cache_and_other_thread_counts(
        tmp_path: Path) -> None:
    config = collection_config(tmp_path / "collect.yaml")
    cache = tmp_path / "cache"
    digests = {}
    for run_id, threads in (("cold", "1"), ("warm", "2")):
        env = {**os.environ, "VAMAT_CACHE_DIR": str(cache), "OMP_NUM_THREADS": threads}
        run = CellRun(tmp_path, ["--config", str(config), "--run-id", run_id,
                                 *episode_settings(OBJECTS, STRATEGIES)], env=env)
        assert run.finish(300.0) == 0, run.output()
        digests[run_id] = bag_sample_digests(tmp_path / "bags" / run_id)
        if run_id == "cold":
            assert any(cache.rglob("*")), "the first run fills the cache"
    assert set(digests["cold"]) == {"vision", "touch", "audio"}
    assert all(set(by_strategy) == set(STRATEGIES) for by_strategy in digests["cold"].values())
    assert digests["cold"] == digests["warm"]
