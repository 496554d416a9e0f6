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
