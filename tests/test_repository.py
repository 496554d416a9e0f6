"""Repository-wide rules: core modules and bags stay free of rclpy, only the simulator needs the
simulator, nothing below the lab imports the lab, package.xml files declare what the code imports,
and the code is ruff-clean."""

import ast
import subprocess
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parent.parent
PACKAGES = ["vamat_common", "vamat_bag", "vamat_sensors", "vamat_attention", "vamat_classify", "vamat_cell",
            "vamat_lab"]
#: The packages a cell with real drivers runs: none of them may need the simulator.
DRIVER_SIDE = ["vamat_common", "vamat_bag", "vamat_attention", "vamat_classify", "vamat_cell"]
#: Everything below the lab: the lab runs experiments on these, none of them knows the lab.
BELOW_THE_LAB = ["vamat_msgs", "vamat_common", "vamat_bag", "vamat_sensors", "vamat_attention",
                 "vamat_classify", "vamat_cell"]
#: What the simulator brings, which the driver side must never load.
SIMULATOR_MODULES = ("vamat_sensors", "pybullet")
#: Top-level imports -> the package.xml key that provides them (rosdep keys for third-party modules).
IMPORT_KEYS = {
    "numpy": "python3-numpy", "scipy": "python3-scipy", "cv2": "python3-opencv", "trimesh": "python3-trimesh",
    "torch": "python3-torch", "torchvision": "python3-torchvision", "sklearn": "python3-sklearn",
    "matplotlib": "python3-matplotlib", "yaml": "python3-yaml", "tqdm": "python3-tqdm",
    "shapely": "python3-shapely", "threadpoolctl": "python3-threadpoolctl", "skimage": "python3-skimage",
}


def core_folder(package: str) -> Path:
    return REPO / "ros_ws" / "src" / package / package / "core"


@pytest.mark.parametrize("package", [p for p in PACKAGES if core_folder(p).is_dir()])
def test_core_modules_do_not_import_rclpy(package: str) -> None:
    core = core_folder(package)
    modules = [f"{package}.core.{path.stem}" for path in sorted(core.glob("*.py")) if path.stem != "__init__"]
    script = (
        "import importlib, sys\n"
        f"for name in {modules!r}: importlib.import_module(name)\n"
        "print('rclpy' in sys.modules)\n"
    )
    result = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, check=False)
    assert result.returncode == 0, result.stderr
    assert result.stdout.strip() == "False", f"importing {package}.core pulled in rclpy"


def package_modules(package: str) -> list[str]:
    root = REPO / "ros_ws" / "src" / package / package
    return sorted(".".join((package, *path.relative_to(root).with_suffix("").parts)).removesuffix(".__init__")
                  for path in root.rglob("*.py"))


def test_bags_read_in_a_plain_python_session() -> None:
    """Every vamat_bag module imports where rclpy, torch and pybullet cannot be imported at all."""
    modules = package_modules("vamat_bag")
    script = (
        "import importlib, sys\n"
        "for blocked in ('rclpy', 'torch', 'pybullet'): sys.modules[blocked] = None\n"
        f"for name in {modules!r}: importlib.import_module(name)\n"
        "from vamat_bag import BagReader\n"
        "print(BagReader.__name__)\n"
    )
    result = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, check=False)
    assert result.returncode == 0, result.stderr
    assert result.stdout.strip() == "BagReader"
    assert len(modules) > 5, modules


def test_the_driver_side_never_loads_the_simulator() -> None:
    modules = [name for package in DRIVER_SIDE for name in package_modules(package)]
    script = (
        "import importlib, sys\n"
        f"for name in {modules!r}: importlib.import_module(name)\n"
        f"print(sorted({{m.split('.')[0] for m in sys.modules}} & {set(SIMULATOR_MODULES)!r}))\n"
    )
    result = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, check=False)
    assert result.returncode == 0, result.stderr
    print(f"imported {len(modules)} modules of {', '.join(DRIVER_SIDE)}")
    assert result.stdout.strip() == "[]", f"importing the driver side loaded {result.stdout.strip()}"


def imported_top_levels(package: str) -> set[str]:
    names = set()
    for path in (REPO / "ros_ws" / "src" / package / package).rglob("*.py"):
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.Import):
                names.update(alias.name.split(".")[0] for alias in node.names)
            elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
                names.add(node.module.split(".")[0])
    return names


@pytest.mark.parametrize("package", [p for p in BELOW_THE_LAB if p != "vamat_msgs"])
def test_nothing_below_the_lab_imports_the_lab(package: str) -> None:
    assert "vamat_lab" not in imported_top_levels(package), f"{package} imports vamat_lab"


@pytest.mark.parametrize("package", [*PACKAGES, "vamat_msgs"])
def test_package_xml_declares_what_the_package_imports(package: str) -> None:
    manifest = ET.parse(REPO / "ros_ws" / "src" / package / "package.xml").getroot()
    declared = {element.text for element in manifest if element.tag.endswith("depend")}
    if package in DRIVER_SIDE:
        assert "vamat_sensors" not in declared, f"{package} must not depend on the simulator"
    if not (REPO / "ros_ws" / "src" / package / package).is_dir():
        return  # an interface package
    imported = imported_top_levels(package) - {package}
    vamat = {name for name in imported if name.startswith("vamat_")}
    third_party = {IMPORT_KEYS[name] for name in imported if name in IMPORT_KEYS}
    missing = sorted((vamat | third_party) - declared)
    assert not missing, f"{package}/package.xml does not declare {missing}"


def test_ruff_is_clean() -> None:
    result = subprocess.run([sys.executable, "-m", "ruff", "check", "--no-cache", str(REPO)],
                            capture_output=True, text=True, check=False)
    assert result.returncode == 0, result.stdout + result.stderr
