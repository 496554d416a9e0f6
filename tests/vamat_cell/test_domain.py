"""The environment every cell node gets: a private domain on this host and the cell's DDS transports."""

from __future__ import annotations

import os
import time
import xml.etree.ElementTree as ElementTree
from pathlib import Path

import pytest
from conftest import TEST_NODES

from vamat_cell.core.domain import DDS_PROFILE_VARIABLES, isolated_environment
from vamat_cell.launcher import installed_config

PROFILE = installed_config("fastdds.xml")
NAMESPACE = {"dds": "http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles"}
CAPTURE_BYTES = 256 * 256 * 3 + 256 * 256 * 4  # one rgb8 colour and one 32FC1 depth image


def shm_segment_size() -> int:
    root = ElementTree.parse(PROFILE).getroot()
    return int(root.find(".//dds:transport_descriptor[dds:type='SHM']/dds:segment_size", NAMESPACE).text)


def test_the_environment_is_private_to_this_host_and_uses_the_cell_profile() -> None:
    env = isolated_environment(42, {"ROS_STATIC_PEERS": "10.0.0.1", "PATH": "/bin"}, PROFILE)
    assert env["ROS_DOMAIN_ID"] == "42" and env["ROS_AUTOMATIC_DISCOVERY_RANGE"] == "LOCALHOST"
    assert "ROS_STATIC_PEERS" not in env and env["PATH"] == "/bin"
    assert all(env[name] == str(PROFILE) for name in DDS_PROFILE_VARIABLES)


@pytest.mark.parametrize("name", DDS_PROFILE_VARIABLES)
def test_a_profile_the_user_chose_is_kept(name: str) -> None:
    env = isolated_environment(42, {name: "/etc/my_dds.xml"}, PROFILE)
    assert env[name] == "/etc/my_dds.xml"
    assert not any(env.get(other) == str(PROFILE) for other in DDS_PROFILE_VARIABLES)


def test_the_shared_memory_segment_holds_several_captures_in_flight() -> None:
    # Each capture crosses the graph four times (response, its service event, two camera topics).
    assert shm_segment_size() >= 8 * CAPTURE_BYTES


@pytest.mark.graph
def test_a_node_started_in_the_cell_environment_maps_the_large_segment(start_node) -> None:
    node = start_node(script=TEST_NODES / "msgs_sample_talker.py")
    maps = Path(f"/proc/{node.process.pid}/maps")
    deadline = time.monotonic() + 20
    segments: set[Path] = set()
    while not segments and time.monotonic() < deadline and node.alive():
        segments = {Path(line.split()[-1]) for line in maps.read_text().splitlines()
                    if "/dev/shm/fastrtps_" in line and not line.endswith("_el")}
        time.sleep(0.1)
    assert segments, f"no Fast DDS shared-memory segment mapped:\n{node.log()}"
    assert max(os.path.getsize(segment) for segment in segments) >= shm_segment_size()
