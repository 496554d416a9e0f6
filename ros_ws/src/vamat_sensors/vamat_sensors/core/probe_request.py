"""Validate a contact request against an object's surface: where, in which direction, how hard.

Shared by the contact simulators (tactile probe, impact strike) so that both answer bad input
the same way: a point off the surface, NaN, a direction that leaves the surface, a force out of
the sensor's range. Every rejection is a :class:`ProbeError` whose message says why.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import trimesh

from vamat_common.surface import SurfaceError, surface_contact

#: Directions shorter than this are "zero": the contact then follows the inward surface normal.
ZERO_DIRECTION = 1e-9


class ProbeError(ValueError):
    """A contact request cannot be served; the message is the reason for the caller."""


@dataclass(frozen=True)
class ValidatedProbe:
    """A contact request on the surface, in the object frame (metres, newtons)."""

    point_m: np.ndarray  # (3,) closest surface point to the requested one
    direction: np.ndarray  # (3,) unit approach direction, into the surface
    normal: np.ndarray  # (3,) unit outward surface normal at the point
    force_n: float  # requested force, in (0, max_force_n]
    distance_m: float  # how far the requested point was from the surface


def validate_probe(mesh: trimesh.Trimesh, point_m: np.ndarray, direction: np.ndarray, force_n: float,
                   max_force_n: float, tolerance_m: float, min_force_n: float = 0.0) -> ValidatedProbe:
    """Check a contact request and snap it onto the surface, or raise ProbeError with the reason.

    The force must lie in [min_force_n, max_force_n] (and be positive); the point must lie
    within ``tolerance_m`` of the surface (a point farther than that from the mesh's bounding box
    is refused before any search); a zero direction means "along the inward normal"; any other
    direction, of any finite length, must point into the surface (vamat_common.surface: into the
    face the point lies on, or into any of the faces of an edge it lies on) and is normalised.
    """
    point = np.asarray(point_m, dtype=np.float64).reshape(-1)
    approach = np.asarray(direction, dtype=np.float64).reshape(-1)
    if point.shape != (3,) or approach.shape != (3,):
        raise ProbeError("point and direction must have three components")
    if not (np.all(np.isfinite(point)) and np.all(np.isfinite(approach)) and np.isfinite(force_n)):
        raise ProbeError("point, direction and force must be finite numbers (got NaN or infinity)")
    if force_n <= 0.0 or force_n < min_force_n:
        raise ProbeError(f"force must be positive and at least {min_force_n:g} N, got {force_n:g} N")
    if force_n > max_force_n:
        raise ProbeError(f"force {force_n:g} N exceeds the sensor's range of {max_force_n:g} N")
    scale = float(np.abs(approach).max())
    zero = scale < ZERO_DIRECTION
    try:
        contact = surface_contact(mesh, point, None if zero else approach, tolerance_m)
    except SurfaceError as error:
        raise ProbeError(str(error)) from None
    normal = contact.normal
    if zero:
        approach = -normal
    else:
        approach = approach / scale  # scaled first: the norm of (1e300, 0, 0) overflows
        approach = approach / float(np.linalg.norm(approach))
    return ValidatedProbe(point_m=contact.point_m, direction=approach, normal=normal, force_n=float(force_n),
                          distance_m=contact.distance_m)
