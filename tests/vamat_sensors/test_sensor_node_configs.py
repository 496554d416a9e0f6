"""The sensor nodes' configs: one described() field per parameter, shared fields once (no ROS graph)."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import pytest
import yaml

from vamat_common.parameters import config_from_parameters, parameter_table
from vamat_sensors.camera_node import CameraNodeConfig
from vamat_sensors.core.impact_sound import StrikeConfig
from vamat_sensors.core.renderer import RendererConfig
from vamat_sensors.impact_audio_node import ImpactAudioNodeConfig
from vamat_sensors.scene_node import SceneNodeConfig
from vamat_sensors.sensor_node import SimulatedSensorConfig
from vamat_sensors.tactile_node import TactileNodeConfig

CONFIG_DIR = Path(__file__).resolve().parents[2] / "ros_ws" / "src" / "vamat_sensors" / "config"
SENSOR_CONFIGS = [CameraNodeConfig, TactileNodeConfig, ImpactAudioNodeConfig]
#: Node name in the YAML files -> its config.
NODE_CONFIGS = {"camera": CameraNodeConfig, "tactile": TactileNodeConfig,
                "impact_audio": ImpactAudioNodeConfig, "scene": SceneNodeConfig}


@pytest.mark.parametrize("config_class", SENSOR_CONFIGS)
def test_every_simulated_sensor_declares_the_common_parameters_first(config_class: type) -> None:
    common = parameter_table(SimulatedSensorConfig)
    table = parameter_table(config_class)
    assert list(table)[:len(common)] == list(common)
    assert {name: table[name] for name in common} == common


@pytest.mark.parametrize("config_class", [*SENSOR_CONFIGS, SceneNodeConfig])
def test_every_field_is_a_described_parameter(config_class: type) -> None:
    assert set(parameter_table(config_class)) == {item.name for item in dataclasses.fields(config_class)}
    config_class()  # the defaults are valid


@pytest.mark.parametrize("config_class", SENSOR_CONFIGS)
def test_an_unknown_introspection_setting_is_refused_with_the_choices(config_class: type) -> None:
    with pytest.raises(ValueError, match="service_introspection must be one of metadata, contents, off, "
                                         "not 'everything'"):
        config_class(service_introspection="everything")


def test_the_sub_configs_are_built_from_the_parameters() -> None:
    assert CameraNodeConfig().renderer == RendererConfig()
    assert ImpactAudioNodeConfig().strike == StrikeConfig()
    assert ImpactAudioNodeConfig().modal_cache_dir is None
    assert ImpactAudioNodeConfig(cache_dir="~/modes").modal_cache_dir == Path("~/modes").expanduser()
    tactile = TactileNodeConfig(image_width=240, image_height=320, noise_std=3.0)
    assert (tactile.sensor.gel.width_px, tactile.sensor.gel.height_px) == (240, 320)
    assert tactile.sensor.shading.noise_std == 3.0
    with pytest.raises(ValueError, match="need 0 < near_m < far_m"):
        CameraNodeConfig(near_m=0.0)


@pytest.mark.parametrize("path", sorted(CONFIG_DIR.glob("*.yaml")), ids=lambda path: path.name)
def test_the_shipped_yaml_sets_only_parameters_the_nodes_declare(path: Path) -> None:
    for node, section in yaml.safe_load(path.read_text()).items():
        values = section["ros__parameters"] or {}
        assert set(values) <= set(parameter_table(NODE_CONFIGS[node])), path.name
        config_from_parameters(NODE_CONFIGS[node], values)  # and their values are valid
