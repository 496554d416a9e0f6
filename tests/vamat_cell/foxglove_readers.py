"""Run Foxglove's own MCAP reader and ROS 2 decoders (npm packages pinned in tests/foxglove/) on a bag.

Foxglove opens a bag with @mcap/core, parses each schema with @foxglove/rosmsg and decodes CDR
with @foxglove/rosmsg2-serialization; tests/foxglove/check_bag.js does the same for every message.
The packages are installed once per lock file into the user's cache (``npm ci``); without node
and npm, or when npm cannot reach its registry, the check is skipped with the reason.
"""

from __future__ import annotations

import hashlib
import json
import os
import shutil
import subprocess
from pathlib import Path

import pytest

FOXGLOVE = Path(__file__).resolve().parents[1] / "foxglove"
PACKAGE_FILES = ("package.json", "package-lock.json")


def installed_readers() -> tuple[str, Path]:
    """Return node and the folder holding check_bag.js with its packages; skip when they cannot be had."""
    node, npm = shutil.which("node"), shutil.which("npm")
    if node is None or npm is None:
        pytest.skip("node and npm are needed to run Foxglove's readers")
    lock = hashlib.sha256(b"".join((FOXGLOVE / name).read_bytes() for name in PACKAGE_FILES)).hexdigest()
    cache = Path(os.environ.get("XDG_CACHE_HOME", Path.home() / ".cache")) / "vamat" / f"foxglove-{lock[:16]}"
    installed = cache / "installed"
    if not installed.exists():
        cache.mkdir(parents=True, exist_ok=True)
        for name in PACKAGE_FILES:
            shutil.copy(FOXGLOVE / name, cache / name)
        command = [npm, "ci", "--no-audit", "--no-fund", "--fetch-retries=2", "--fetch-timeout=30000"]
        try:
            result = subprocess.run(command, cwd=cache, capture_output=True, text=True, timeout=300)
        except subprocess.TimeoutExpired:
            pytest.skip("npm could not install Foxglove's readers within 300 s (no registry?)")
        if result.returncode != 0:
            pytest.skip("npm could not install Foxglove's readers: "
                        + " / ".join(result.stderr.strip().splitlines()[:3]))
        installed.touch()
    shutil.copy(FOXGLOVE / "check_bag.js", cache / "check_bag.js")
    return node, cache


def decode_bag(mcap: Path) -> tuple[int, dict]:
    """Decode every message of ``mcap`` as Foxglove does; return the exit code and the report."""
    node, folder = installed_readers()
    result = subprocess.run([node, str(folder / "check_bag.js"), str(mcap)], capture_output=True,
                            text=True, timeout=600)
    assert result.stdout, f"check_bag.js printed nothing (exit {result.returncode}): {result.stderr}"
    return result.returncode, json.loads(result.stdout)
