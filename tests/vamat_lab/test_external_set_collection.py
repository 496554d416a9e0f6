"""A collection run on an external object set: no episode aborts, every planned contact is served.

The set is pybullet_random18 (18 of pybullet_data's random objects, 3 per material), explored
with both strategies at the study's sample counts through the collection cell. Before meshes
were made one solid and the planners checked what they plan with the sensors' check, random
episodes aborted with "direction points away from the surface".
"""

from __future__ import annotations

from pathlib import Path

import pytest
from cell_runs import ABORT, END, START, collection_config, read_bag, run_cell

from vamat_lab.collection import episode_settings
from vamat_sensors.core.object_library import load_object_set

pytestmark = [pytest.mark.graph, pytest.mark.timeout(900)]

OBJECT_SET = "pybullet_random18"
STRATEGIES = ["attention", "random"]


def test_a_collection_run_on_the_external_set_aborts_no_episode(tmp_path: Path) -> None:
    objects = sorted(load_object_set(OBJECT_SET))
    config = collection_config(tmp_path / "collect.yaml")
    settings = [flag for setting in episode_settings(OBJECT_SET, objects, STRATEGIES, 0)
                for flag in ("--set", setting)]
    run = run_cell(tmp_path, ["--config", str(config), "--run-id", "external", *settings], 600.0)
    contents = read_bag(tmp_path / "bags" / "external")
    expected = [f"{object_id}:{strategy}" for object_id in objects for strategy in STRATEGIES]
    assert contents.episode_ids() == expected, run.output()
    aborted = {episode_id: events[-1].message for episode_id in expected
               if (events := contents.events_of(episode_id))[-1].event == ABORT}
    print(f"\n{len(expected)} episodes on {OBJECT_SET}, {len(aborted)} aborted: {aborted}")
    assert not aborted
    for episode_id in expected:
        assert [event.event for event in contents.events_of(episode_id)] == [START, END]
