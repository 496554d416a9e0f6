"""The simulated world's ground truth of an object set, asked of the simulator in a process of its own.

vamat_cell never imports the simulator, so that a cell with real drivers runs without it
installed. The main job and the study plan their episodes from the objects' materials and report
touch by surface finish, which only the world knows; that truth is read once per object set, as
JSON, from ``python -m vamat_sensors.object_set_info``.
"""

from __future__ import annotations

import functools
import json
import subprocess
import sys
from collections.abc import Sequence

#: The module that prints an object set's truth (vamat_sensors, the simulated world).
TRUTH_MODULE = "vamat_sensors.object_set_info"


class WorldTruthError(RuntimeError):
    """The object set's truth cannot be had: the simulator is missing or refused the set."""


@functools.cache
def world_truth(object_set: str) -> dict[str, dict[str, str]]:
    """Return object id -> {"material", "category", "finish"} of ``object_set``."""
    result = subprocess.run(
        [sys.executable, "-m", TRUTH_MODULE, object_set], capture_output=True, text=True, check=False
    )
    if result.returncode != 0:
        detail = result.stderr.strip().splitlines()[-1:] or [f"exit code {result.returncode}"]
        raise WorldTruthError(f"cannot read object set {object_set!r} from the simulated world: {detail[0]}")
    return json.loads(result.stdout)


def object_materials(object_set: str, objects_per_material: int = 0) -> dict[str, str]:
    """Return the material of every object of ``object_set`` (or of the first N of each material)."""
    materials = {object_id: truth["material"] for object_id, truth in world_truth(object_set).items()}
    if objects_per_material <= 0:
        return materials
    kept: dict[str, int] = {}
    subset = {}
    for object_id in sorted(materials):
        material = materials[object_id]
        if kept.get(material, 0) < objects_per_material:
            kept[material] = kept.get(material, 0) + 1
            subset[object_id] = material
    return subset


def object_finishes(object_set: str, objects: Sequence[str]) -> dict[str, str]:
    """Return the surface finish of each of ``objects``: the world's truth, which only reports may read."""
    truth = world_truth(object_set)
    return {object_id: truth[object_id]["finish"] for object_id in objects}
