"""Repository-wide rules: core modules stay free of rclpy, and the code is ruff-clean."""

import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parent.parent
PACKAGES = ["vamat_sensors", "vamat_attention", "vamat_classify", "vamat_cell"]


@pytest.mark.parametrize("package", PACKAGES)
def test_core_modules_do_not_import_rclpy(package: str) -> None:
    core = REPO / "ros_ws" / "src" / package / package / "core"
    modules = [f"{package}.core.{path.stem}" for path in sorted(core.glob("*.py")) if path.stem != "__init__"]
    script = (
        "import importlib, sys\n"
        f"for name in {modules!r}: importlib.import_module(name)\n"
        "print('rclpy' in sys.modules)\n"
    )
    result = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, check=False)
    assert result.returncode == 0, result.stderr
    assert result.stdout.strip() == "False", f"importing {package}.core pulled in rclpy"


def test_ruff_is_clean() -> None:
    result = subprocess.run([sys.executable, "-m", "ruff", "check", "--no-cache", str(REPO)],
                            capture_output=True, text=True, check=False)
    assert result.returncode == 0, result.stdout + result.stderr
