"""Parse and check a cell config: which nodes a cell runs, how, and what it waits for.

A cell config is a YAML file with one top-level ``cell:`` mapping::

    cell:
      namespace: /                # the namespace of every node that names none
      run_dir: runs               # a run's logs go to <run_dir>/<run_id>/logs/<node>.log
      bag_dir: bags               # the recorder writes <bag_dir>/<run_id>/
      startup_timeout_s: 60       # how long to wait for every node's services and topics
      nodes:
        - name: scene
          package: vamat_sensors
          executable: scene
          parameters: [vamat_sensors/scene.yaml]
          overrides: {object_set: study63}
          wait_for_services: [scene/list_objects]

This module checks what can be checked from the text alone (types, unknown keys, names,
duplicates); ``cell_plan`` checks it against the installed packages and the file system.
Every problem is a ``CellConfigError`` whose message is one line naming the file and the node.
"""

from __future__ import annotations

import dataclasses
import re
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml

#: A ROS node name (rcl's rules: letters, digits, underscores; no leading digit).
NODE_NAME = re.compile(r"^[A-Za-z_][A-Za-z0-9_]*$")
#: An absolute ROS namespace: "/" or "/a/b" of node-name tokens.
NAMESPACE = re.compile(r"^/([A-Za-z_][A-Za-z0-9_]*(/[A-Za-z_][A-Za-z0-9_]*)*)?$")
#: A service or topic name, relative ("scene/load_object") or absolute ("/scene/load_object").
GRAPH_NAME = re.compile(r"^/?[A-Za-z_~{][A-Za-z0-9_{}]*(/[A-Za-z_{][A-Za-z0-9_{}]*)*$")


class CellConfigError(ValueError):
    """A cell config is malformed or names something that does not exist."""


@dataclass(frozen=True)
class NodeConfig:
    """One node of the cell: started as its own process unless ``external``."""

    name: str  # the ROS node name (remapped with __node:=), also its log file's name
    package: str | None = None  # the ament package holding ``executable``
    executable: str | None = None  # an executable in <package prefix>/lib/<package>/
    command: tuple[str, ...] = ()  # instead of package/executable: a command line (test nodes)
    namespace: str | None = None  # None: the cell's namespace
    parameters: tuple[str, ...] = ()  # parameter files: "<package>/<file>" or a path
    overrides: Mapping[str, Any] = field(default_factory=dict)  # -p name:=value, after the files
    respawn: bool = False  # restart the node when it exits unexpectedly
    max_respawns: int = 3  # give up (and stop the cell) after this many restarts
    respawn_delay_s: float = 1.0  # wait this long before a restart
    wait_for_services: tuple[str, ...] = ()  # names relative to the node's namespace
    wait_for_topics: tuple[str, ...] = ()  # topics that must have a publisher before the cell is up
    external: bool = False  # started by someone else (a real driver): only waited for
    exit_stops_cell: bool = False  # its exit ends the run with its exit code (the orchestrator)
    serve: bool = True  # started with --serve (False for the node that runs episodes)

    def validate(self) -> None:
        """Raise CellConfigError on the first inconsistency of this node's fields."""
        where = f"node '{self.name}'"
        if not NODE_NAME.match(self.name):
            raise CellConfigError(f"{where}: not a valid ROS node name (letters, digits, underscores)")
        launched_by_ament = self.package is not None or self.executable is not None
        if self.external:
            if launched_by_ament or self.command:
                raise CellConfigError(f"{where}: an external node has no package, executable or command")
            if self.respawn or self.exit_stops_cell:
                raise CellConfigError(f"{where}: an external node cannot respawn or stop the cell")
        elif self.command and launched_by_ament:
            raise CellConfigError(f"{where}: give either package and executable, or command")
        elif not self.command and (self.package is None or self.executable is None):
            raise CellConfigError(f"{where}: needs package and executable (or command, or external: true)")
        if self.namespace is not None and not NAMESPACE.match(self.namespace):
            raise CellConfigError(f"{where}: namespace '{self.namespace}' is not an absolute ROS namespace")
        for graph_name in (*self.wait_for_services, *self.wait_for_topics):
            if not GRAPH_NAME.match(graph_name):
                raise CellConfigError(f"{where}: '{graph_name}' is not a valid service or topic name")
        for key, value in self.overrides.items():
            check_parameter_value(f"{where}: override '{key}'", value)
        if self.max_respawns < 0 or self.respawn_delay_s < 0:
            raise CellConfigError(f"{where}: max_respawns and respawn_delay_s must be >= 0")
        if self.respawn and self.exit_stops_cell:
            raise CellConfigError(f"{where}: a node whose exit stops the cell cannot respawn")


@dataclass(frozen=True)
class CellConfig:
    """A whole cell: its nodes and how long to wait for them."""

    nodes: tuple[NodeConfig, ...]  # in start order
    namespace: str = "/"  # the default namespace of the nodes
    run_dir: str = "runs"  # relative paths are relative to the working directory
    bag_dir: str = "bags"  # where the recorder writes <bag_dir>/<run_id>/
    startup_timeout_s: float = 60.0  # for every awaited service and topic to appear
    sigint_timeout_s: float = 10.0  # on shutdown, how long SIGINT may take before SIGTERM
    sigterm_timeout_s: float = 5.0  # then how long SIGTERM may take before SIGKILL
    source: str = "<cell config>"  # the file it came from, for messages

    def validate(self) -> None:
        """Raise CellConfigError naming the source on the first problem of the config."""
        try:
            if not NAMESPACE.match(self.namespace):
                raise CellConfigError(f"namespace '{self.namespace}' is not an absolute ROS namespace")
            if min(self.startup_timeout_s, self.sigint_timeout_s, self.sigterm_timeout_s) <= 0:
                raise CellConfigError("startup_timeout_s, sigint_timeout_s and sigterm_timeout_s must be > 0")
            if not self.nodes:
                raise CellConfigError("names no nodes")
            seen: set[str] = set()
            for node in self.nodes:
                if node.name in seen:
                    raise CellConfigError(f"node name '{node.name}' appears twice")
                seen.add(node.name)
                node.validate()
        except CellConfigError as error:
            raise CellConfigError(f"{self.source}: {error}") from None

    def node(self, name: str) -> NodeConfig:
        """Return the node called ``name``; raise CellConfigError naming the known ones."""
        for node in self.nodes:
            if node.name == name:
                return node
        known = ", ".join(node.name for node in self.nodes)
        raise CellConfigError(f"{self.source}: no node '{name}' (the config has: {known})")

    def node_namespace(self, node: NodeConfig) -> str:
        return node.namespace or self.namespace


def check_parameter_value(where: str, value: Any) -> None:
    """Raise unless ``value`` is a ROS parameter value: a scalar or a non-empty uniform list."""
    scalars = (bool, int, float, str)
    if isinstance(value, scalars):
        return
    if isinstance(value, list) and value and len({type(item) for item in value}) == 1 \
            and isinstance(value[0], scalars):
        return
    raise CellConfigError(f"{where}: {value!r} is not a ROS parameter value "
                          "(a bool, int, float, string or a non-empty list of one of them)")


def load_cell_config(path: Path) -> CellConfig:
    """Read, parse and validate a cell config file."""
    try:
        text = path.read_text()
    except OSError as error:
        raise CellConfigError(f"cannot read cell config {path}: {error.strerror}") from None
    try:
        data = yaml.safe_load(text)
    except yaml.YAMLError as error:
        mark = getattr(error, "problem_mark", None)
        at = f" at line {mark.line + 1}, column {mark.column + 1}" if mark else ""
        problem = getattr(error, "problem", None) or str(error).splitlines()[0]
        raise CellConfigError(f"{path}: malformed YAML{at}: {problem}") from None
    return parse_cell_config(data, source=str(path))


def parse_cell_config(data: Any, source: str = "<cell config>") -> CellConfig:
    """Build a validated CellConfig from the YAML data of a cell config."""
    if not isinstance(data, dict) or set(data) != {"cell"} or not isinstance(data["cell"], dict):
        raise CellConfigError(f"{source}: expected one top-level mapping 'cell:'")
    cell = dict(data["cell"])
    nodes = cell.pop("nodes", None)
    if not isinstance(nodes, list):
        raise CellConfigError(f"{source}: 'cell.nodes' must be a list of nodes")
    try:
        parsed = []
        for index, node in enumerate(nodes):
            if not isinstance(node, dict) or not isinstance(node.get("name"), str):
                raise CellConfigError(f"cell.nodes[{index}] must be a mapping with a string 'name'")
            parsed.append(_build(NodeConfig, node, f"node '{node['name']}'"))
        config = _build(CellConfig, {**cell, "nodes": tuple(parsed), "source": source}, "cell")
    except CellConfigError as error:
        raise CellConfigError(f"{source}: {error}") from None
    config.validate()
    return config


def select_nodes(config: CellConfig, only: Sequence[str] = (), serve: bool = False) -> CellConfig:
    """Keep the nodes named in ``only`` (all when empty); with ``serve`` drop ``serve: false`` ones."""
    names = [config.node(name).name for name in only]
    nodes = tuple(node for node in config.nodes
                  if (not names or node.name in names) and (node.serve or not serve))
    if not nodes:
        raise CellConfigError(f"{config.source}: no node left to start (--only {','.join(only)})")
    return dataclasses.replace(config, nodes=nodes)


def apply_settings(config: CellConfig, settings: Sequence[str]) -> CellConfig:
    """Apply ``node.param=value`` settings (value in YAML: 3, 0.5, true, [1, 2], text) as overrides."""
    nodes = {node.name: node for node in config.nodes}
    for setting in settings:
        key, equals, text = setting.partition("=")
        name, dot, parameter = key.partition(".")
        if not equals or not dot or not name or not parameter:
            raise CellConfigError(f"--set {setting!r}: expected node.parameter=value")
        node = nodes.get(name) or config.node(name)
        try:
            value = yaml.safe_load(text) if text else ""
        except yaml.YAMLError:
            value = text
        check_parameter_value(f"--set {setting!r}", value)
        nodes[name] = dataclasses.replace(node, overrides={**node.overrides, parameter: value})
    return dataclasses.replace(config, nodes=tuple(nodes.values()))


#: The Python types a YAML value may have for a field of each declared type.
_FIELD_TYPES: dict[str, tuple[type, ...]] = {
    "str": (str,), "str | None": (str, type(None)), "bool": (bool,), "int": (int,),
    "float": (int, float), "tuple[str, ...]": (list,), "Mapping[str, Any]": (dict,),
    "tuple[NodeConfig, ...]": (tuple,),
}


def _build(cls: type, data: dict[str, Any], where: str) -> Any:
    """Construct dataclass ``cls`` from YAML data, rejecting unknown keys and wrong types."""
    fields = {item.name: item for item in dataclasses.fields(cls)}
    unknown = sorted(set(data) - set(fields))
    if unknown:
        raise CellConfigError(f"{where}: unknown key '{unknown[0]}' (known: {', '.join(sorted(fields))})")
    values: dict[str, Any] = {}
    for key, value in data.items():
        declared = str(fields[key].type)
        allowed = _FIELD_TYPES[declared]
        if not isinstance(value, allowed) or (isinstance(value, bool) and bool not in allowed):
            raise CellConfigError(f"{where}: '{key}' must be {declared.replace('tuple', 'list')}, "
                                  f"not {value!r}")
        if declared == "tuple[str, ...]":
            if not all(isinstance(item, str) for item in value):
                raise CellConfigError(f"{where}: '{key}' must be a list of strings")
            value = tuple(value)
        elif declared == "float":
            value = float(value)
        values[key] = value
    missing = [item.name for item in fields.values()
               if item.default is dataclasses.MISSING and item.default_factory is dataclasses.MISSING
               and item.name not in values]
    if missing:
        raise CellConfigError(f"{where}: missing key '{missing[0]}'")
    return cls(**values)
