"""One source for every parameter default: core config dataclasses whose fields carry descriptions.

A core config (no rclpy) declares each field with ``described(default, description)``; its node
declares the ROS parameters from that table, so the default exists once and ``ros2 param
describe`` shows the description.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from typing import Any


def described(default: Any, description: str) -> Any:
    """A dataclass field that is a node parameter: its default and what it means (with units)."""
    if isinstance(default, list | dict | set):
        raise TypeError("a parameter default must be immutable (use a tuple)")
    return dataclasses.field(default=default, metadata={"description": description})


def parameter_table(config_class: type) -> dict[str, tuple[object, str]]:
    """Return name -> (default, description) of a core config dataclass's fields that carry a description.

    A node declares its parameters from its core config, so that each default exists once (in the
    dataclass) and ``ros2 param describe`` shows the field's ``metadata["description"]``.
    Tuples become lists, the form ROS parameters take.
    """
    table = {}
    for item in dataclasses.fields(config_class):
        if "description" not in item.metadata:
            continue
        default = item.default_factory() if item.default is dataclasses.MISSING else item.default
        table[item.name] = (
            list(default) if isinstance(default, tuple) else default,
            item.metadata["description"],
        )
    return table


def config_from_parameters(config_class: type, values: Mapping[str, Any], **fields: Any) -> Any:
    """Build ``config_class`` from parameter values (lists back to tuples) and further ``fields``."""
    kinds = {item.name: item for item in dataclasses.fields(config_class)}
    converted = {
        name: tuple(value) if isinstance(value, list) else value
        for name, value in values.items()
        if name in kinds
    }
    return config_class(**converted, **fields)
