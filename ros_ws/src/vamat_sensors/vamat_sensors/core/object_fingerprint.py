"""Fingerprints of what an object gives the sensors, to prove two object sets share nothing.

A pool that pretrains priors or benchmarks models must not hold a study object in disguise:
the same mesh under another id, the same texture image or the same surface relief. Each is
fingerprinted on its content, never on its id or name.
"""

from __future__ import annotations

import hashlib
from collections.abc import Mapping

import numpy as np

from vamat_sensors.core.scene_object import SceneObject

#: The parts of an object that are compared.
PARTS = ("mesh", "texture", "relief")


def _sha(*arrays: np.ndarray) -> str:
    digest = hashlib.sha256()
    for array in arrays:
        digest.update(np.ascontiguousarray(array).tobytes())
    return digest.hexdigest()


def fingerprint(scene_object: SceneObject) -> dict[str, str]:
    """Return a content hash of the object's mesh, texture image and relief pattern."""
    surface = scene_object.surface
    relief = (surface.kind, surface.roughness_rms_m, surface.wavelength_m, surface.anisotropy, surface.seed)
    return {
        "mesh": _sha(scene_object.mesh.vertices, scene_object.mesh.faces),
        "texture": _sha(scene_object.appearance.texture_rgb),
        "relief": hashlib.sha256(repr(relief).encode()).hexdigest(),
    }


def shared_parts(
    first: Mapping[str, SceneObject], second: Mapping[str, SceneObject]
) -> list[tuple[str, str, str]]:
    """Return every (part, id in first, id in second) whose content is identical in both sets."""
    seen = {part: {} for part in PARTS}
    for object_id, scene_object in second.items():
        for part, value in fingerprint(scene_object).items():
            seen[part][value] = object_id
    return [
        (part, object_id, seen[part][value])
        for object_id, scene_object in first.items()
        for part, value in fingerprint(scene_object).items()
        if value in seen[part]
    ]
