"""Collect episodes into a bag with the cell that has no classifiers (the main job's and the study's).

A collection run is a real cell run through the launcher: the simulators, the attention node,
the orchestrator and the recorder, each its own process, in a private ROS domain. It records
every message to ``<bag_dir>/<run_id>/`` and ends when the orchestrator has run every episode.
"""

from __future__ import annotations

import dataclasses
import json
import logging
from collections.abc import Sequence
from pathlib import Path

from vamat_cell import launcher

logger = logging.getLogger(__name__)

#: The nodes of the default cell that collect training data (no classifiers, no fusion).
COLLECTION_NODES = ("recorder", "scene", "camera", "tactile", "impact_audio", "attention", "orchestrator")
SIMULATORS = ("scene", "camera", "tactile", "impact_audio")


def episode_settings(
    object_set: str, objects: Sequence[str], strategies: Sequence[str], seed: int
) -> tuple[str, ...]:
    """Return the --set overrides that make the cell explore ``objects`` of ``object_set``, seeded."""
    return (
        *(f"{node}.object_set={object_set}" for node in SIMULATORS),
        f"orchestrator.object_ids={json.dumps(list(objects))}",
        f"orchestrator.strategies={json.dumps(list(strategies))}",
        f"orchestrator.run_seed={seed}",
    )


def collect(
    base: launcher.LaunchOptions, settings: Sequence[str], run_id: str | None = None
) -> tuple[int, Path]:
    """Run the collection cell with ``settings`` (after the base's own); return (exit code, bag path).

    A run stopped by a signal exits 130, so that its partial bag is never taken for a finished one.
    """
    options = dataclasses.replace(
        base,
        only=COLLECTION_NODES,
        run_id=run_id,
        settings=(*settings, "orchestrator.wait_for_decision=false", *base.settings),
        interrupted_code=launcher.EXIT_INTERRUPTED,
    )
    plan = launcher.prepare(options)
    code = launcher.launch(dataclasses.replace(options, run_id=plan.run_id))
    if code == launcher.EXIT_INTERRUPTED:
        logger.warning("interrupted: the collection run was stopped; logs: %s", plan.run_path / "logs")
    elif code != launcher.EXIT_OK:
        logger.error("the collection run failed (exit %d); logs: %s", code, plan.run_path / "logs")
    return code, plan.bag_path
