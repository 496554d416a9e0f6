"""The bootstrap: steps keyed by content digests, and a no-op when nothing changed."""

import os
import subprocess
import sys
from pathlib import Path

import bootstrap

REPO = Path(__file__).resolve().parents[2]


def test_digest_follows_content(tmp_path: Path, monkeypatch) -> None:
    monkeypatch.setattr(bootstrap, "ROOT", tmp_path)
    source = tmp_path / "a.txt"
    source.write_text("one")
    first = bootstrap.digest_files([source])
    assert bootstrap.digest_files([source]) == first
    source.write_text("two")
    assert bootstrap.digest_files([source]) != first
    assert bootstrap.digest_files([source], extra="python3.12") != bootstrap.digest_files([source])


def test_stamps_mark_a_step_current(tmp_path: Path, monkeypatch) -> None:
    monkeypatch.setenv("VAMAT_VENV", str(tmp_path / "venv"))
    assert not bootstrap.is_current("colcon", "abc")
    bootstrap.mark_current("colcon", "abc")
    assert bootstrap.is_current("colcon", "abc")
    assert not bootstrap.is_current("colcon", "abd")


def test_workspace_sources_skip_bytecode() -> None:
    sources = bootstrap.workspace_sources()
    assert any(path.name == "package.xml" for path in sources)
    assert not [path for path in sources if path.suffix == ".pyc" or "__pycache__" in path.parts]


def test_env_script_reuses_the_prepared_environment() -> None:
    """From outside the environment, env.py neither reinstalls nor rebuilds when nothing changed."""
    env = {key: value for key, value in os.environ.items()
           if key not in (bootstrap.READY_VARIABLE, "PYTHONPATH", "_ROS_WHEELS_BOOTSTRAP_COMPLETE")}
    command = [sys.executable, str(REPO / "scripts" / "env.py"), "--", "python", "-c",
               "import os, rclpy, vamat_msgs.msg; print(os.environ['AMENT_PREFIX_PATH'])"]
    result = subprocess.run(command, capture_output=True, text=True, env=env, check=False)
    assert result.returncode == 0, result.stderr
    assert "installing" not in result.stderr and "building" not in result.stderr
    assert str(bootstrap.INSTALL) in result.stdout


def test_env_script_reports_a_missing_command() -> None:
    command = [sys.executable, str(REPO / "scripts" / "env.py"), "--", "no-such-command-vamat"]
    result = subprocess.run(command, capture_output=True, text=True, check=False)
    assert result.returncode == 127
    assert "command not found" in result.stderr


def test_numerics_pin_threads_everywhere_and_avx2_kernels_where_the_cpu_has_them() -> None:
    assert bootstrap.numerics(set()) == {"OMP_NUM_THREADS": "2"}  # another architecture, an old CPU
    pinned = bootstrap.numerics({"sse4_2", "avx", "avx2", "fma", "avx512f"})
    assert pinned["OPENBLAS_CORETYPE"] == "Haswell" and pinned["ONEDNN_MAX_CPU_ISA"] == "AVX2"
    assert pinned["ATEN_CPU_CAPABILITY"] == "avx2" and pinned["OMP_NUM_THREADS"] == "2"


PINNED = ("OMP_NUM_THREADS", *bootstrap.AVX2_KERNELS)
PRINT_NUMERICS = """
import os, sys
sys.path.insert(0, {scripts!r})
import bootstrap
bootstrap.enter(pinned_numerics={pinned})
import torch
print(os.environ.get("OMP_NUM_THREADS", "-"), torch.get_num_threads(),
      os.environ.get("ONEDNN_MAX_CPU_ISA", "-"))
"""


def numerics_seen(tmp_path: Path, pinned: bool, **env_vars: str) -> list[str]:
    """What a script entering the environment (with pinned numerics or not) runs with."""
    script = tmp_path / f"numerics_{pinned}.py"
    script.write_text(PRINT_NUMERICS.format(scripts=str(REPO / "scripts"), pinned=pinned))
    outside = (bootstrap.READY_VARIABLE, "PYTHONPATH", "_ROS_WHEELS_BOOTSTRAP_COMPLETE", *PINNED)
    env = {key: value for key, value in os.environ.items() if key not in outside}
    result = subprocess.run([sys.executable, str(script)], capture_output=True, text=True,
                            env={**env, **env_vars}, check=False)
    assert result.returncode == 0, result.stderr
    return result.stdout.split()


def test_the_study_runs_with_pinned_numerics_unless_the_caller_set_them(tmp_path: Path) -> None:
    expected = bootstrap.numerics(bootstrap.cpu_flags()).get("ONEDNN_MAX_CPU_ISA", "-")
    assert numerics_seen(tmp_path, pinned=True) == ["2", "2", expected]
    assert numerics_seen(tmp_path, pinned=True, OMP_NUM_THREADS="1")[:2] == ["1", "1"]
    unpinned = numerics_seen(tmp_path, pinned=False)
    assert unpinned[0] == "-" and unpinned[2] == "-"  # the cell and the main job: the machine's own
