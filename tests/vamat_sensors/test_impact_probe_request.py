"""Validation of contact requests: on-surface snapping, default direction and every rejection."""

from __future__ import annotations

import numpy as np
import pytest
import trimesh

from vamat_sensors.core.probe_request import ProbeError, validate_probe

BOX = trimesh.creation.box((0.1, 0.06, 0.04))
LIMITS = {"max_force_n": 100.0, "tolerance_m": 0.002}


def test_zero_direction_follows_the_inward_normal() -> None:
    probe = validate_probe(BOX, np.array([0.01, 0.0, 0.0205]), np.zeros(3), 5.0, **LIMITS)
    assert probe.point_m == pytest.approx([0.01, 0.0, 0.02])
    assert probe.normal == pytest.approx([0.0, 0.0, 1.0])
    assert probe.direction == pytest.approx([0.0, 0.0, -1.0])
    assert probe.distance_m == pytest.approx(0.0005)


def test_oblique_direction_is_normalised() -> None:
    probe = validate_probe(BOX, np.array([0.05, 0.01, 0.0]), np.array([-3.0, 0.0, 4.0]), 1.0, **LIMITS)
    assert probe.direction == pytest.approx([-0.6, 0.0, 0.8])
    assert probe.normal == pytest.approx([1.0, 0.0, 0.0])


@pytest.mark.parametrize(("point", "direction", "force_n", "reason"), [
    ([0.0, 0.0, 0.03], [0, 0, 0], 5.0, "from the surface"),
    ([0.0, 0.0, 0.0], [0, 0, 0], 5.0, "from the surface"),  # the centre of the solid
    ([np.nan, 0.0, 0.02], [0, 0, 0], 5.0, "finite"),
    ([0.0, 0.0, 0.02], [0, np.inf, 0], 5.0, "finite"),
    ([0.0, 0.0, 0.02], [0, 0, 0], float("nan"), "finite"),
    ([0.0, 0.0, 0.02], [0, 0, 0], 0.0, "positive"),
    ([0.0, 0.0, 0.02], [0, 0, 0], -1.0, "positive"),
    ([0.0, 0.0, 0.02], [0, 0, 0], 100.5, "range"),
    ([0.0, 0.0, 0.02], [0, 0, 1], 5.0, "away from the surface"),
    ([0.0, 0.0, 0.02], [1, 0, 0], 5.0, "away from the surface"),  # tangent
])
def test_bad_requests_are_rejected_with_a_reason(point, direction, force_n, reason) -> None:
    with pytest.raises(ProbeError, match=reason):
        validate_probe(BOX, np.array(point, dtype=float), np.array(direction, dtype=float), force_n, **LIMITS)


@pytest.mark.parametrize("force_n", [5e-324, 1e-310, 1e-50, 1e-30, 0.009])
def test_a_force_below_the_sensors_range_is_refused(force_n: float) -> None:
    with pytest.raises(ProbeError, match="at least 0.01 N"):
        validate_probe(BOX, np.array([0.0, 0.0, 0.02]), np.zeros(3), force_n, min_force_n=0.01, **LIMITS)


@pytest.mark.parametrize("point", [[0.0, 0.0, 1e9], [1e12, 0.0, 0.0], [-1e300, 1e300, 0.0]])
def test_a_point_far_from_the_object_is_refused_before_any_search(point) -> None:
    with pytest.raises(ProbeError, match="outside the object's bounding box"):
        validate_probe(BOX, np.array(point), np.zeros(3), 5.0, **LIMITS)


def test_directions_of_any_finite_length_are_judged_by_their_direction() -> None:
    on_the_side = np.array([0.05, 0.01, 0.0])
    huge = validate_probe(BOX, on_the_side, np.array([-1e300, 0.0, 1e300]), 5.0, **LIMITS)
    assert huge.direction == pytest.approx([-np.sqrt(0.5), 0.0, np.sqrt(0.5)])
    with pytest.raises(ProbeError, match="away from the surface"):
        validate_probe(BOX, on_the_side, np.array([1e300, 0.0, 0.0]), 5.0, **LIMITS)
    tiny = validate_probe(BOX, on_the_side, np.array([1e-300, 0.0, 0.0]), 5.0, **LIMITS)
    assert tiny.direction == pytest.approx([-1.0, 0.0, 0.0])  # zero: along the inward normal
