"""Cell config parsing, validation, --only/--set, and resolution into a launch plan (no ROS graph)."""

from __future__ import annotations

import os
import stat
import sys
from datetime import datetime
from pathlib import Path
from typing import Any

import pytest
import yaml

from vamat_cell.core.cell_config import (
    CellConfigError,
    apply_settings,
    load_cell_config,
    parse_cell_config,
    select_nodes,
)
from vamat_cell.core.cell_plan import format_parameter_value, plan_cell, qualify

REPO = Path(__file__).resolve().parents[2]


def make_prefix(root: Path, package: str = "fakepkg", executable: str = "tool",
                module: str | None = None) -> Path:
    """Make an ament prefix with one package, an executable and config/params.yaml.

    With ``module``, the executable is also a console script of a Python distribution whose
    entry point runs ``module`` (the dist-info goes to ``root/site``).
    """
    (root / "share" / "ament_index" / "resource_index" / "packages").mkdir(parents=True)
    (root / "share" / "ament_index" / "resource_index" / "packages" / package).write_text("")
    (root / "share" / package / "config").mkdir(parents=True)
    (root / "share" / package / "config" / "params.yaml").write_text("tool:\n  ros__parameters: {a: 1}\n")
    program = root / "lib" / package / executable
    program.parent.mkdir(parents=True)
    program.write_text("#!/bin/sh\nexec sleep 30\n")
    program.chmod(program.stat().st_mode | stat.S_IXUSR)
    if module is not None:
        dist = root / "site" / f"{package}-0.1.0.dist-info"
        dist.mkdir(parents=True)
        dist.joinpath("METADATA").write_text(f"Metadata-Version: 2.1\nName: {package}\nVersion: 0.1.0\n")
        dist.joinpath("entry_points.txt").write_text(f"[console_scripts]\n{executable} = {module}:main\n")
    return root


@pytest.fixture
def fake_prefix(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Path:
    root = make_prefix(tmp_path / "prefix")
    monkeypatch.setenv("AMENT_PREFIX_PATH", f"{root}{os.pathsep}{os.environ.get('AMENT_PREFIX_PATH', '')}")
    return root


def cell(*nodes: dict[str, Any], **settings: Any) -> dict[str, Any]:
    return {"cell": {**settings, "nodes": list(nodes)}}


def fake_node(name: str = "tool", **fields: Any) -> dict[str, Any]:
    return {"name": name, "package": "fakepkg", "executable": "tool", **fields}


def test_a_full_node_parses_with_defaults() -> None:
    config = parse_cell_config(cell(fake_node(parameters=["fakepkg/params.yaml"], overrides={"seed": 3},
                                              wait_for_services=["tool/get"])))
    node = config.node("tool")
    assert (config.namespace, config.run_dir, config.bag_dir) == ("/", "runs", "bags")
    assert node.parameters == ("fakepkg/params.yaml",) and node.wait_for_services == ("tool/get",)
    assert (node.respawn, node.external, node.exit_stops_cell, node.serve) == (False, False, False, True)


@pytest.mark.parametrize(("data", "message"), [
    ({"nodes": []}, "top-level mapping 'cell:'"),
    (cell(), "names no nodes"),
    ({"cell": {"nodes": {"a": 1}}}, "must be a list"),
    (cell(fake_node(), fake_node()), "node name 'tool' appears twice"),
    (cell(fake_node(colour="red")), "unknown key 'colour'"),
    (cell(fake_node(respawn="yes")), "'respawn' must be bool"),
    (cell(fake_node(max_respawns=True)), "'max_respawns' must be int"),
    (cell(fake_node(parameters="fakepkg/params.yaml")), "'parameters' must be list"),
    (cell(fake_node("bad-name")), "not a valid ROS node name"),
    (cell({"name": "a", "package": "fakepkg"}), "needs package and executable"),
    (cell(fake_node(command=["/bin/true"])), "either package and executable, or command"),
    (cell(fake_node(external=True)), "external node has no package"),
    (cell(fake_node(namespace="relative")), "not an absolute ROS namespace"),
    (cell(fake_node(wait_for_services=["bad name"])), "not a valid service or topic name"),
    (cell(fake_node(overrides={"k": {"nested": 1}})), "not a ROS parameter value"),
    (cell(fake_node(overrides={"k": [1, "a"]})), "not a ROS parameter value"),
    (cell(fake_node(respawn=True, exit_stops_cell=True)), "cannot respawn"),
    (cell(fake_node(), sigint_timeout_s=0), "must be > 0"),
])
def test_structural_errors_are_one_line_naming_the_problem(data: Any, message: str) -> None:
    with pytest.raises(CellConfigError, match=message) as error:
        parse_cell_config(data, source="x.yaml")
    assert str(error.value).startswith("x.yaml: ") and "\n" not in str(error.value)


def test_malformed_yaml_names_file_and_line(tmp_path: Path) -> None:
    path = tmp_path / "cell.yaml"
    path.write_text("cell:\n  nodes:\n    - name: a\n     package: b\n")
    with pytest.raises(CellConfigError, match=r"cell.yaml: malformed YAML at line 4"):
        load_cell_config(path)


def test_missing_config_file(tmp_path: Path) -> None:
    with pytest.raises(CellConfigError, match="cannot read cell config"):
        load_cell_config(tmp_path / "none.yaml")


def test_select_nodes_keeps_order_and_drops_serve_false() -> None:
    config = parse_cell_config(cell(fake_node("a"), fake_node("b"), fake_node("c", serve=False)))
    assert [node.name for node in select_nodes(config, ["c", "a"]).nodes] == ["a", "c"]
    assert [node.name for node in select_nodes(config, serve=True).nodes] == ["a", "b"]
    with pytest.raises(CellConfigError, match=r"no node 'z' \(the config has: a, b, c\)"):
        select_nodes(config, ["z"])
    with pytest.raises(CellConfigError, match="no node left"):
        select_nodes(config, ["c"], serve=True)


@pytest.mark.parametrize(("setting", "expected"), [
    ("a.seed=3", 3), ("a.rate=0.5", 0.5), ("a.on=true", True), ("a.ids=[1, 2]", [1, 2]),
    ("a.name=study63", "study63"), ("a.text=", ""), ("a.camera.width=320", 320),
])
def test_settings_become_typed_overrides(setting: str, expected: Any) -> None:
    config = apply_settings(parse_cell_config(cell(fake_node("a", overrides={"keep": 1}))), [setting])
    key = setting.split("=")[0].split(".", 1)[1]
    assert config.node("a").overrides == {"keep": 1, key: expected}


@pytest.mark.parametrize(("setting", "message"), [
    ("a=3", "expected node.parameter=value"), ("z.seed=1", "no node 'z'"),
    ("a.x={b: 1}", "not a ROS parameter"),
])
def test_bad_settings_are_refused(setting: str, message: str) -> None:
    with pytest.raises(CellConfigError, match=message):
        apply_settings(parse_cell_config(cell(fake_node("a"))), [setting])


@pytest.mark.parametrize(("value", "literal"), [
    (3, "3"), (0.5, "0.5"), (True, "true"), ("study63", "study63"), ("123", "'123'"), ("true", "'true'"),
    ([1, 2], "[1, 2]"), (["a", "b c"], "[a, b c]"),
])
def test_parameter_values_keep_their_type_on_the_command_line(value: Any, literal: str) -> None:
    assert format_parameter_value(value) == literal
    assert yaml.safe_load(literal) == value


@pytest.mark.parametrize(("name", "namespace", "qualified"), [
    ("scene/load_object", "/", "/scene/load_object"),
    ("scene/load_object", "/cell", "/cell/scene/load_object"),
    ("/abs/name", "/cell", "/abs/name"), ("~/trigger", "/cell", "/cell/a/trigger"),
])
def test_awaited_names_are_qualified_like_the_node_does(name: str, namespace: str, qualified: str) -> None:
    assert qualify(name, namespace, "a") == qualified


def test_plan_resolves_commands_parameter_files_and_placeholders(fake_prefix: Path, tmp_path: Path,
                                                                 monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.chdir(tmp_path)
    (tmp_path / "local.yaml").write_text("tool:\n  ros__parameters: {b: 2}\n")
    config = parse_cell_config(cell(
        fake_node(parameters=["fakepkg/params.yaml", "local.yaml"],
                  overrides={"out": "${bag_dir}", "id": "${run_id}"},
                  wait_for_services=["~/get"], namespace="/ns"),
        {"name": "driver", "external": True, "wait_for_topics": ["camera/image_raw"]},
        {"name": "script", "command": [sys.executable, "-c", "pass"]},
    ))
    plan = plan_cell(config, "r1", config_dir=tmp_path)
    tool, driver, script = plan.nodes
    assert tool.command == (
        str(fake_prefix / "lib" / "fakepkg" / "tool"), "--ros-args", "-r", "__node:=tool", "-r", "__ns:=/ns",
        "--params-file", str(fake_prefix / "share" / "fakepkg" / "config" / "params.yaml"),
        "--params-file", str(tmp_path / "local.yaml"),
        "-p", f"out:={tmp_path / 'bags'}", "-p", "id:=r1",
    )
    assert tool.services == ("/ns/tool/get",)
    assert driver.command == () and driver.topics == ("/camera/image_raw",)
    assert script.command[:3] == (sys.executable, "-c", "pass")
    assert (plan.run_path, plan.bag_path) == (tmp_path / "runs" / "r1", tmp_path / "bags" / "r1")
    assert yaml.safe_load(yaml.safe_dump(plan.as_dict()))["nodes"][0]["services"] == ["/ns/tool/get"]
    assert not (tmp_path / "runs").exists(), "planning must not create anything"


@pytest.mark.parametrize(("node", "message"), [
    (fake_node(package="nopkg"), "unknown package 'nopkg'"),
    (fake_node(executable="nothere"), "package 'fakepkg' has no executable 'nothere'"),
    (fake_node(parameters=["fakepkg/none.yaml"]), "parameter file 'fakepkg/none.yaml' not found"),
    (fake_node(parameters=["nopkg/none.yaml"]), "parameter file 'nopkg/none.yaml' not found"),
    (fake_node(parameters=["broken.yaml"]), "broken.yaml is malformed YAML at line 3"),
    (fake_node(parameters=["list.yaml"]), "must hold a mapping"),
    (fake_node(overrides={"x": "${nope}"}), "unknown placeholder"),
    ({"name": "script", "command": ["no-such-program-here"]}, "'no-such-program-here' is not an executable"),
])
def test_plan_refuses_what_does_not_exist(fake_prefix: Path, tmp_path: Path, node: dict[str, Any],
                                          message: str) -> None:
    (tmp_path / "broken.yaml").write_text("a:\n b: [1\n")
    (tmp_path / "list.yaml").write_text("- 1\n")
    config = parse_cell_config(cell(node), source="c.yaml")
    with pytest.raises(CellConfigError, match=message) as error:
        plan_cell(config, "r1", config_dir=tmp_path)
    assert str(error.value).startswith(f"c.yaml: node '{node['name']}': ") and "\n" not in str(error.value)


def test_plan_refuses_a_console_script_whose_module_is_missing(tmp_path: Path,
                                                              monkeypatch: pytest.MonkeyPatch) -> None:
    root = make_prefix(tmp_path / "prefix", package="ghostpkg", module="ghostpkg.tool_node")
    monkeypatch.setenv("AMENT_PREFIX_PATH", str(root))
    monkeypatch.syspath_prepend(str(root / "site"))
    config = parse_cell_config(cell({"name": "tool", "package": "ghostpkg", "executable": "tool"}))
    with pytest.raises(CellConfigError, match="runs module 'ghostpkg.tool_node', which does not exist yet"):
        plan_cell(config, "r1", config_dir=tmp_path)


@pytest.mark.parametrize("occupied", ["runs", "bags"])
def test_plan_never_reuses_a_run_or_bag_directory(fake_prefix: Path, tmp_path: Path, occupied: str) -> None:
    (tmp_path / occupied / "r1").mkdir(parents=True)
    config = parse_cell_config(cell(fake_node(), run_dir=str(tmp_path / "runs"),
                                    bag_dir=str(tmp_path / "bags")))
    with pytest.raises(CellConfigError, match=f"{occupied[:-1]} directory .*r1 already exists"):
        plan_cell(config, "r1")
    now = datetime(2026, 5, 4, 3, 2, 1)
    (tmp_path / occupied / "20260504-030201").mkdir()
    assert plan_cell(config, now=now).run_id == "20260504-030201-1"
    with pytest.raises(CellConfigError, match="may hold only"):
        plan_cell(config, "a/b")


def test_default_cell_config_is_valid_and_lists_the_whole_cell() -> None:
    config = load_cell_config(REPO / "ros_ws" / "src" / "vamat_cell" / "config" / "cell.yaml")
    names = [node.name for node in config.nodes]
    assert names[0] == "recorder" and names[-1] == "orchestrator"
    assert {"scene", "camera", "tactile", "impact_audio", "attention", "fusion"} <= set(names)
    orchestrator = config.node("orchestrator")
    assert orchestrator.exit_stops_cell and not orchestrator.serve
    assert "orchestrator" not in [node.name for node in select_nodes(config, serve=True).nodes]
