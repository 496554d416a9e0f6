"""Bad input to scripts/run_cell.py: one clear line on stderr, exit code 2, nothing started."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest
import yaml

REPO = Path(__file__).resolve().parents[2]
RUN_CELL = REPO / "scripts" / "run_cell.py"
TEST_NODE = REPO / "tests" / "nodes" / "launcher_test_node.py"


def write_config(path: Path, *nodes: dict) -> Path:
    path.write_text(yaml.safe_dump({"cell": {"nodes": list(nodes)}}))
    return path


def script_node(name: str = "a", **fields: object) -> dict:
    return {"name": name, "command": [sys.executable, str(TEST_NODE)], **fields}


def run_cell(cwd: Path, *args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, str(RUN_CELL), *args], cwd=cwd, capture_output=True, text=True,
                          timeout=60, check=False)


CASES = {
    "unknown package": ([{"name": "a", "package": "no_such_pkg", "executable": "x"}], [],
                        "unknown package 'no_such_pkg'"),
    "unknown executable": ([{"name": "a", "package": "vamat_cell", "executable": "no_such_exe"}], [],
                           "package 'vamat_cell' has no executable 'no_such_exe'"),
    "missing parameter file": ([script_node(parameters=["missing.yaml"])], [],
                               "parameter file 'missing.yaml' not found"),
    "duplicate node": ([script_node(), script_node()], [], "node name 'a' appears twice"),
    "unknown key": ([script_node(respawns=2)], [], "unknown key 'respawns'"),
    "unknown --only node": ([script_node()], ["--only", "a,zz"], "no node 'zz' (the config has: a)"),
    "bad --set": ([script_node()], ["--set", "a.k={x: 1}"], "is not a ROS parameter value"),
    "bad --domain-id": ([script_node()], ["--domain-id", "999"], "is not a ROS domain id"),
    "occupied run directory": ([script_node()], ["--run-id", "taken-run"], "already exists"),
    "occupied bag directory": ([script_node()], ["--run-id", "taken-bag"], "already exists"),
}


@pytest.mark.parametrize("case", list(CASES))
def test_bad_input_fails_before_anything_starts(tmp_path: Path, case: str) -> None:
    nodes, args, message = CASES[case]
    (tmp_path / "runs" / "taken-run").mkdir(parents=True)
    (tmp_path / "bags" / "taken-bag").mkdir(parents=True)
    config = write_config(tmp_path / "cell.yaml", *nodes)
    result = run_cell(tmp_path, "--config", str(config), *args)
    assert result.returncode == 2, result.stderr
    assert result.stderr.startswith("run_cell.py: error: ") and result.stderr.count("\n") == 1, result.stderr
    assert message in result.stderr
    assert sorted(path.name for path in (tmp_path / "runs").iterdir()) == ["taken-run"], "a run was started"


def test_malformed_yaml_fails_before_anything_starts(tmp_path: Path) -> None:
    config = tmp_path / "cell.yaml"
    config.write_text("cell:\n  nodes: [\n")
    result = run_cell(tmp_path, "--config", str(config))
    assert result.returncode == 2
    assert result.stderr.startswith(f"run_cell.py: error: {config}: malformed YAML at line 3")
    assert result.stderr.count("\n") == 1 and not (tmp_path / "runs").exists()


@pytest.mark.parametrize("manifest", ["seed: abc\nobjects: []\n", "objects: [\n", "materials: 3\n"])
def test_a_bad_object_set_manifest_fails_before_anything_starts(tmp_path: Path, manifest: str) -> None:
    path = tmp_path / "objects.yaml"
    path.write_text(manifest)
    result = run_cell(tmp_path, "--object-set", str(path), "--prior", "none")
    assert result.returncode == 2, result.stderr
    assert result.stderr.startswith("run_cell.py: error: cannot read object set"), result.stderr
    assert result.stderr.count("\n") == 1, result.stderr
    assert not (tmp_path / "runs").exists(), "a run was started"
