"""Turn a cell config into a launch plan: exact command lines, awaited names, the run's folders.

Everything that can go wrong before a process starts goes wrong here, as a one-line
``CellConfigError``: an unknown package or executable, an executable whose Python module is not
written yet, a missing or malformed parameter file, an occupied run or bag directory. The
launcher starts nothing until a plan exists, so bad input never leaves a half-started cell.
"""

from __future__ import annotations

import contextlib
import importlib.metadata
import importlib.util
import math
import os
import re
import shutil
import string
from dataclasses import asdict, dataclass
from datetime import datetime
from pathlib import Path
from typing import Any

import yaml
from ament_index_python.packages import PackageNotFoundError, get_package_prefix, get_package_share_directory

from vamat_cell.core.cell_config import CellConfig, CellConfigError, NodeConfig

RUN_ID = re.compile(r"^[A-Za-z0-9_.-]+$")
RUN_ID_FORMAT = "%Y%m%d-%H%M%S"


@dataclass(frozen=True)
class NodeLaunch:
    """One node, resolved: how to start it and what it must serve before the cell is up."""

    name: str
    command: tuple[str, ...]  # empty for an external node
    namespace: str
    services: tuple[str, ...]  # fully qualified names
    topics: tuple[str, ...]  # fully qualified names
    external: bool
    respawn: bool
    max_respawns: int
    respawn_delay_s: float
    exit_stops_cell: bool


@dataclass(frozen=True)
class CellPlan:
    """A checked cell, ready to start: nothing in it refers to something missing."""

    run_id: str
    run_path: Path  # <run_dir>/<run_id>, absolute; holds logs/ and the resolved plan
    bag_path: Path  # <bag_dir>/<run_id>, absolute; the recorder creates it
    nodes: tuple[NodeLaunch, ...]
    startup_timeout_s: float
    sigint_timeout_s: float
    sigterm_timeout_s: float
    source: str

    def as_dict(self) -> dict[str, Any]:
        """Return the plan as plain data, to save beside the run's logs."""
        data = asdict(self)
        data["run_path"], data["bag_path"] = str(self.run_path), str(self.bag_path)
        data["nodes"] = [{**node, "command": list(node["command"]), "services": list(node["services"]),
                          "topics": list(node["topics"])} for node in data["nodes"]]
        return data


def plan_cell(config: CellConfig, run_id: str | None = None, config_dir: Path | None = None,
              now: datetime | None = None) -> CellPlan:
    """Resolve every node of ``config``; a relative parameter file is relative to ``config_dir``."""
    run_root = Path(config.run_dir).absolute()
    bag_root = Path(config.bag_dir).absolute()
    run_id = run_id if run_id is not None else new_run_id(run_root, bag_root, now or datetime.now())
    if not RUN_ID.match(run_id):
        raise CellConfigError(f"run id '{run_id}' may hold only letters, digits, '.', '_' and '-'")
    run_path, bag_path = run_root / run_id, bag_root / run_id
    for kind, path in (("run", run_path), ("bag", bag_path)):
        if path.exists():
            raise CellConfigError(f"{kind} directory {path} already exists: choose another --run-id")
    placeholders = {"run_id": run_id, "run_dir": str(run_path), "bag_dir": str(bag_root)}
    base = config_dir if config_dir is not None else Path.cwd()
    nodes = []
    for node in config.nodes:
        try:
            nodes.append(_plan_node(config, node, base, placeholders))
        except CellConfigError as error:
            raise CellConfigError(f"{config.source}: node '{node.name}': {error}") from None
    return CellPlan(run_id, run_path, bag_path, tuple(nodes), config.startup_timeout_s,
                    config.sigint_timeout_s, config.sigterm_timeout_s, config.source)


def new_run_id(run_root: Path, bag_root: Path, now: datetime) -> str:
    """Return a time-stamped run id that neither the run nor the bag directory holds yet."""
    stem = now.strftime(RUN_ID_FORMAT)
    candidate, suffix = stem, 1
    while (run_root / candidate).exists() or (bag_root / candidate).exists():
        candidate, suffix = f"{stem}-{suffix}", suffix + 1
    return candidate


def _plan_node(config: CellConfig, node: NodeConfig, base: Path, placeholders: dict[str, str]) -> NodeLaunch:
    namespace = config.node_namespace(node)
    command: tuple[str, ...] = ()
    if not node.external:
        program = (str(resolve_executable(node.package, node.executable)) if node.package and node.executable
                   else resolve_command(node.command[0]))
        ros_args = ["--ros-args", "-r", f"__node:={node.name}", "-r", f"__ns:={namespace}"]
        for spec in node.parameters:
            ros_args += ["--params-file", str(resolve_parameter_file(spec, base))]
        for key, value in node.overrides.items():
            ros_args += ["-p", f"{key}:={format_parameter_value(substitute(value, placeholders))}"]
        command = (program, *node.command[1:], *ros_args)
    return NodeLaunch(
        name=node.name, command=command, namespace=namespace,
        services=tuple(qualify(name, namespace, node.name) for name in node.wait_for_services),
        topics=tuple(qualify(name, namespace, node.name) for name in node.wait_for_topics),
        external=node.external, respawn=node.respawn, max_respawns=node.max_respawns,
        respawn_delay_s=node.respawn_delay_s, exit_stops_cell=node.exit_stops_cell,
    )


def resolve_executable(package: str, executable: str) -> Path:
    """Return ``<prefix>/lib/<package>/<executable>``; for a console script, check its module exists."""
    try:
        prefix = Path(get_package_prefix(package))
    except (PackageNotFoundError, ValueError):
        raise CellConfigError(f"unknown package '{package}' (not in AMENT_PREFIX_PATH; is ros_ws built?)") \
            from None
    path = prefix / "lib" / package / executable
    if not (path.is_file() and os.access(path, os.X_OK)):
        raise CellConfigError(f"package '{package}' has no executable '{executable}' (no {path})")
    module = _entry_point_module(package, executable)
    if module is not None and not _module_exists(module):
        raise CellConfigError(f"executable {package}/{executable} runs module '{module}', "
                              "which does not exist yet")
    return path


def _entry_point_module(package: str, executable: str) -> str | None:
    """Return the module of an ament_python console script, or None for other executables."""
    try:
        entry_points = importlib.metadata.distribution(package).entry_points
    except importlib.metadata.PackageNotFoundError:
        return None
    for entry_point in entry_points:
        if entry_point.group == "console_scripts" and entry_point.name == executable:
            return entry_point.module
    return None


def _module_exists(module: str) -> bool:
    """Tell whether ``module`` can be imported, without importing it (its parents are imported)."""
    try:
        return importlib.util.find_spec(module) is not None
    except ImportError:  # a parent package is missing
        return False


def resolve_command(program: str) -> str:
    """Return the absolute path of a command's program (an absolute path, or found on PATH)."""
    found = shutil.which(program)
    if found is None:
        raise CellConfigError(f"command '{program}' is not an executable file or on PATH")
    return str(Path(found).absolute())


def resolve_parameter_file(spec: str, base: Path) -> Path:
    """Resolve ``<package>/<file>`` to the package's installed config/<file>, else a path from ``base``.

    The file must hold a YAML mapping (``node_name: ros__parameters: ...``); a malformed one
    would otherwise only show as a node crashing at start.
    """
    package, _, rest = spec.partition("/")
    path = Path(spec) if Path(spec).is_absolute() else base / spec
    if not Path(spec).is_absolute() and rest:
        with contextlib.suppress(PackageNotFoundError, ValueError):
            path = Path(get_package_share_directory(package)) / "config" / rest
    if not path.is_file():
        raise CellConfigError(f"parameter file '{spec}' not found (looked for {path})")
    try:
        data = yaml.safe_load(path.read_text())
    except yaml.YAMLError as error:
        mark = getattr(error, "problem_mark", None)
        at = f" at line {mark.line + 1}" if mark else ""
        raise CellConfigError(f"parameter file {path} is malformed YAML{at}") from None
    if not isinstance(data, dict):
        raise CellConfigError(f"parameter file {path} must hold a mapping of node names to ros__parameters")
    return path


def qualify(name: str, namespace: str, node_name: str) -> str:
    """Return the fully qualified form of a service or topic name as the node would resolve it."""
    if name.startswith("/"):
        return name
    if name.startswith("~"):
        name = f"{node_name}{name[1:]}"
    return f"{namespace.rstrip('/')}/{name}"


def substitute(value: Any, placeholders: dict[str, str]) -> Any:
    """Replace ``${run_id}``, ``${run_dir}`` and ``${bag_dir}`` in string override values."""
    if isinstance(value, list):
        return [substitute(item, placeholders) for item in value]
    if not isinstance(value, str):
        return value
    try:
        return string.Template(value).substitute(placeholders)
    except (KeyError, ValueError):
        known = ", ".join(f"${{{key}}}" for key in placeholders)
        raise CellConfigError(f"override '{value}' uses an unknown placeholder (known: {known})") from None


def format_parameter_value(value: Any) -> str:
    """Format a parameter value as the YAML literal of ``-p name:=value`` (strings stay strings)."""
    text = yaml.safe_dump(value, default_flow_style=True, width=math.inf)
    return text.removesuffix("\n...\n").strip()
