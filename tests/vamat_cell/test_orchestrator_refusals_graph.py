"""An orchestrator given a bad parameter refuses to start in one line (exit 2), before any episode."""

from __future__ import annotations

import os
import subprocess

import pytest
from conftest import executable_path

pytestmark = pytest.mark.graph


@pytest.mark.parametrize(("params", "reason"), [
    (["-p", "strategies:=[adaptive]", "-p", "adaptive_max_probes:=0"],
     "adaptive_max_probes must be >= 1: an episode without a probe cannot decide (got 0)"),
    (["-p", "cost_touch_s:=-4.0"], "probe costs must be positive seconds, got {'touch': -4.0}"),
    (["-p", "strategies:=[adaptive]", "-p", "wait_for_decision:=false"],
     "the adaptive strategy needs wait_for_decision"),
])
def test_a_bad_adaptive_setting_is_refused_in_one_line(params: list[str], reason: str,
                                                       ros_domain: int) -> None:
    objects = ["-p", "object_ids:=[study63_000]"]  # as the launcher gives them
    command = [str(executable_path("vamat_cell", "orchestrator")), "--ros-args", *objects, *params]
    result = subprocess.run(command,
                            capture_output=True, text=True, timeout=120,
                            env={**os.environ, "ROS_DOMAIN_ID": str(ros_domain)})
    output = result.stdout + result.stderr
    assert result.returncode == 2, output
    assert f"refusing to start: {reason}" in output and "Traceback" not in output, output
