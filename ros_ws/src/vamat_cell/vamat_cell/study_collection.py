"""Collect a study's episodes through the real cell, once per world and settings.

A study needs every object of its set explored with every strategy, ``episodes_per_object``
times. Each repetition is one collection run (``collection.collect``) recorded to
``bags/<study>-<digest>-e<k>/``; the digest covers the world (object set, materials, the
simulators' and the attention model's code and parameters) and the collection settings, so a
bag is reused exactly when it would be recorded again the same way. Repetition ``k`` seeds its
episodes with ``seed + 1000 k``; repetition 0 is what the main job's collection records.
"""

from __future__ import annotations

import ast
import dataclasses
import hashlib
import importlib.util
import json
import logging
from collections import Counter
from dataclasses import asdict, dataclass
from pathlib import Path

import yaml
from ament_index_python.packages import get_package_share_directory

from vamat_cell import launcher
from vamat_cell.collection import collect, episode_settings

logger = logging.getLogger(__name__)

#: Packages whose code and configs make the world the study samples (what a bag depends on).
WORLD_PACKAGES = ("vamat_sensors", "vamat_attention", "vamat_msgs")
#: The orchestrator's parameters decide the samples too (counts, forces, seeds).
SAMPLING_CONFIG = ("vamat_cell", "orchestrator.yaml")
REPETITION_SEED_STRIDE = 1000


class CollectionError(RuntimeError):
    """A collection run of the cell failed; the message says where its logs are."""


@dataclass(frozen=True)
class StudyCollection:
    """Which episodes a study records."""

    name: str  # the study's name: bags are bags/<name>-<digest>-e<k>/
    object_set: str
    objects: tuple[str, ...]
    strategies: tuple[str, ...] = ("attention", "random")
    episodes_per_object: int = 1
    seed: int = 0

    def settings(self) -> dict:
        return {
            key: list(value) if isinstance(value, tuple) else value
            for key, value in asdict(self).items()
            if key != "name"
        }


def world_parameters(collection: StudyCollection, materials: dict[str, str]) -> dict:
    """Return what the world is: object set and materials, simulator and sampling parameters, code digest."""
    configs = {}
    for package in (*WORLD_PACKAGES[:2], SAMPLING_CONFIG[0]):
        folder = Path(get_package_share_directory(package)) / "config"
        names = (
            [SAMPLING_CONFIG[1]]
            if package == SAMPLING_CONFIG[0]
            else sorted(p.name for p in folder.glob("*.yaml"))
        )
        configs.update({f"{package}/{name}": yaml.safe_load((folder / name).read_text()) for name in names})
    return {
        "object_set": collection.object_set,
        "objects": len(collection.objects),
        "materials": dict(sorted(Counter(materials[o] for o in collection.objects).items())),
        "parameters": configs,
        "code_digest": code_digest(WORLD_PACKAGES),
    }


def code_digest(packages: tuple[str, ...]) -> str:
    """Return a sha256 over what the Python sources and interface files of ``packages`` do.

    Each file counts by ``source_fingerprint``, so that editing a comment or a docstring does
    not make a study collect its bags or train its folds again.
    """
    digest = hashlib.sha256()
    for package in packages:
        spec = importlib.util.find_spec(package)
        roots = list(spec.submodule_search_locations or []) if spec else []
        roots.append(get_package_share_directory(package))
        for root in roots:
            for path in sorted(Path(root).resolve().rglob("*")):
                if path.suffix in (".py", ".msg", ".srv", ".yaml") and "__pycache__" not in path.parts:
                    digest.update(f"{package}/{path.relative_to(Path(root).resolve())}".encode())
                    digest.update(source_fingerprint(path))
    return digest.hexdigest()


def module_digest(module: str) -> str:
    """Return a sha256 over ``module`` and every module of its package that it imports, transitively.

    That is the code a computation in ``module`` can depend on (a study's folds depend on
    ``vamat_classify.study_run``, not on the report written from them).
    """
    digest = hashlib.sha256()
    for name, path in sorted(imported_modules(module).items()):
        digest.update(name.encode())
        digest.update(source_fingerprint(path))
    return digest.hexdigest()


def imported_modules(module: str) -> dict[str, Path]:
    """Return the source file of ``module`` and of every module of its package it imports, transitively."""
    package = module.split(".")[0]
    found: dict[str, Path] = {}
    todo = [module]
    while todo:
        name = todo.pop()
        spec = importlib.util.find_spec(name) if name not in found else None
        if spec is None or not spec.origin or not spec.origin.endswith(".py"):
            continue
        found[name] = Path(spec.origin)
        for node in ast.walk(ast.parse(found[name].read_text())):
            if isinstance(node, ast.ImportFrom) and node.module and node.module.split(".")[0] == package:
                todo.append(node.module)
                todo += [
                    f"{node.module}.{alias.name}"
                    for alias in node.names
                    if is_module(f"{node.module}.{alias.name}")
                ]
            elif isinstance(node, ast.Import):
                todo += [alias.name for alias in node.names if alias.name.split(".")[0] == package]
    return found


def is_module(name: str) -> bool:
    """Tell whether ``name`` is an importable module (``from package import name`` may name either)."""
    try:
        return importlib.util.find_spec(name) is not None
    except ModuleNotFoundError:
        return False


def source_fingerprint(path: Path) -> bytes:
    """Return a file's content without its comments: a Python module's syntax tree without
    docstrings, a YAML file's data, an interface file's lines without comments."""
    text = path.read_text()
    if path.suffix == ".py":
        tree = ast.parse(text)
        for node in ast.walk(tree):
            body = getattr(node, "body", None)
            if (
                isinstance(body, list)
                and body
                and isinstance(body[0], ast.Expr)
                and isinstance(body[0].value, ast.Constant)
                and isinstance(body[0].value.value, str)
            ):
                node.body = body[1:] or [ast.Pass()]
        return ast.dump(tree).encode()
    if path.suffix == ".yaml":
        return json.dumps(yaml.safe_load(text), sort_keys=True).encode()
    lines = (line.split("#", 1)[0].strip() for line in text.splitlines())
    return "\n".join(line for line in lines if line).encode()


def world_digest(collection: StudyCollection, materials: dict[str, str]) -> str:
    """Identify the world and the collection settings (what the bags' content depends on)."""
    identity = {
        "world": world_parameters(collection, materials),
        "collection": collection.settings(),
        "object_materials": {o: materials[o] for o in collection.objects},
    }
    return hashlib.sha256(json.dumps(identity, sort_keys=True).encode()).hexdigest()


def study_bags(
    collection: StudyCollection, materials: dict[str, str], base: launcher.LaunchOptions
) -> list[Path]:
    """Return the study's bags, collecting through the cell those that are missing or incomplete.

    A bag without ``metadata.yaml`` (an interrupted collection) and its logs are moved aside,
    never deleted.
    """
    digest = world_digest(collection, materials)[:12]
    probe = launcher.prepare(dataclasses.replace(base, run_id=None))  # where the cell keeps runs and bags
    bags = []
    for repetition in range(collection.episodes_per_object):
        run_id = f"{collection.name}-{digest}-e{repetition}"
        bag = probe.bag_path.parent / run_id
        if (bag / "metadata.yaml").is_file():
            logger.info("reusing %s (same world and settings)", bag)
            bags.append(bag)
            continue
        for leftover in (bag, probe.run_path.parent / run_id):
            if leftover.exists():
                aside = next(
                    leftover.with_name(f"{leftover.name}.interrupted-{n}")
                    for n in range(1, 1000)
                    if not leftover.with_name(f"{leftover.name}.interrupted-{n}").exists()
                )
                logger.warning("%s is left from an interrupted collection: moved to %s", leftover, aside)
                leftover.rename(aside)
        seed = collection.seed + REPETITION_SEED_STRIDE * repetition
        logger.info(
            "collecting %d objects x %s into %s",
            len(collection.objects),
            "/".join(collection.strategies),
            bag,
        )
        settings = episode_settings(collection.object_set, collection.objects, collection.strategies, seed)
        code, bag = collect(base, settings, run_id)
        if code != launcher.EXIT_OK or not (bag / "metadata.yaml").is_file():
            raise CollectionError(
                f"collecting {bag} failed (exit {code}); logs: {probe.run_path.parent / run_id}"
            )
        bags.append(bag)
    return bags
