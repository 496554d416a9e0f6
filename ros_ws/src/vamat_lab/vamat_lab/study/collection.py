"""Collect a study's episodes through the real cell, once per world and settings.

A study needs every object of its set explored with every strategy, ``episodes_per_object``
times. Each repetition is one collection run (``collection.collect``) recorded to
``bags/<study>-<digest>-e<k>/``, or, for a pool too large for one run, one run per chunk of
objects (``-c<j>``), dealt to shards that may run at once (:mod:`vamat_lab.shards`). The
digest covers the world (object set, materials, the simulators' and the attention model's code
and parameters) and the collection settings, so a bag is reused exactly when it would be
recorded again the same way. Repetition ``k`` seeds its episodes with ``seed + 1000 k``;
repetition 0 is what the main job's collection records. Every episode's seeds derive from the
run seed, its object and its strategy, so chunking does not change a sample.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import logging
from collections import Counter
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import NamedTuple

import yaml
from ament_index_python.packages import get_package_share_directory
from tqdm import tqdm

from vamat_cell import launcher
from vamat_lab.collection import collect, episode_settings
from vamat_lab.shards import Shard, chunk_objects
from vamat_lab.study.code_digest import code_digest, module_digest

logger = logging.getLogger(__name__)

#: Packages whose code makes the world the study samples (what a bag depends on) ...
WORLD_PACKAGES = ("vamat_sensors", "vamat_attention", "vamat_common", "vamat_msgs")
#: ... and those whose parameter files do.
CONFIG_PACKAGES = ("vamat_sensors", "vamat_attention")
#: The orchestrator's parameters decide the samples too (counts, forces, seeds): the file that sets
#: them in the cell, and the module that holds their defaults.
SAMPLING_CONFIG = ("vamat_cell", "orchestrator.yaml")
SAMPLING_DEFAULTS = "vamat_cell.core.orchestrator_config"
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
    chunk_size: int = 0  # objects per cell run and bag; 0: all objects in one run per repetition

    def settings(self) -> dict:
        """Return what decides the bags' content; an unchunked collection has no ``chunk_size`` in it."""
        return {
            key: list(value) if isinstance(value, tuple) else value
            for key, value in asdict(self).items()
            if key != "name" and not (key == "chunk_size" and not value)
        }


def world_parameters(collection: StudyCollection, materials: dict[str, str]) -> dict:
    """Return what the world is: object set and materials, simulator and sampling parameters, code digest."""
    files = [
        (package, path.name)
        for package in CONFIG_PACKAGES
        for path in sorted((Path(get_package_share_directory(package)) / "config").glob("*.yaml"))
    ]
    configs = {
        f"{package}/{name}": yaml.safe_load(
            (Path(get_package_share_directory(package)) / "config" / name).read_text()
        )
        for package, name in (*files, SAMPLING_CONFIG)
    }
    return {
        "object_set": collection.object_set,
        "objects": len(collection.objects),
        "materials": dict(sorted(Counter(materials[o] for o in collection.objects).items())),
        "parameters": configs,
        "code_digest": code_digest(WORLD_PACKAGES),
        "sampling_code_digest": module_digest(SAMPLING_DEFAULTS),
    }


def world_digest(collection: StudyCollection, materials: dict[str, str]) -> str:
    """Identify the world and the collection settings (what the bags' content depends on)."""
    identity = {
        "world": world_parameters(collection, materials),
        "collection": collection.settings(),
        "object_materials": {o: materials[o] for o in collection.objects},
    }
    return hashlib.sha256(json.dumps(identity, sort_keys=True).encode()).hexdigest()


class PlannedBag(NamedTuple):
    """One collection run: its id (the bag's folder name), its objects and its run seed."""

    run_id: str
    objects: tuple[str, ...]
    seed: int


def planned_bags(collection: StudyCollection, materials: dict[str, str]) -> list[PlannedBag]:
    """Return every bag of the collection, in order.

    Unchunked: ``<name>-<digest>-e<k>``; chunked: ``<name>-<digest>-e<k>-c<j>``.
    """
    digest = world_digest(collection, materials)[:12]
    chunks = chunk_objects(collection.objects, collection.chunk_size)
    width = len(str(max(len(chunks) - 1, 0)))
    return [
        PlannedBag(
            f"{collection.name}-{digest}-e{repetition}"
            + (f"-c{j:0{width}d}" if collection.chunk_size else ""),
            chunk,
            collection.seed + REPETITION_SEED_STRIDE * repetition,
        )
        for repetition in range(collection.episodes_per_object)
        for j, chunk in enumerate(chunks)
    ]


def study_bags(
    collection: StudyCollection,
    materials: dict[str, str],
    base: launcher.LaunchOptions,
    shard: Shard | None = None,
    progress: bool = False,
) -> list[Path]:
    """Return the bags of ``shard``, collecting through the cell those that are missing or incomplete.

    Every chunk of objects is one cell run and one bag, so an interrupted collection resumes at
    its first unfinished chunk. A bag without ``metadata.yaml`` (an interrupted run) and its logs
    are moved aside, never deleted. ``progress`` shows a bar with the objects per minute and the
    time left.
    """
    probe = launcher.prepare(dataclasses.replace(base, run_id=None))  # where the cell keeps runs and bags
    shard = shard or Shard()
    mine = [entry for j, entry in enumerate(planned_bags(collection, materials)) if shard.takes(j)]
    done = [(probe.bag_path.parent / run_id / "metadata.yaml").is_file() for run_id, _, _ in mine]
    total = sum(len(objects) for _, objects, _ in mine)
    initial = sum(len(objects) for (_, objects, _), finished in zip(mine, done, strict=True) if finished)
    bags = []
    with tqdm(
        total=total, initial=initial, desc=f"collect {shard}", unit="object", disable=not progress
    ) as bar:
        for (run_id, objects, seed), finished in zip(mine, done, strict=True):
            bag = probe.bag_path.parent / run_id
            if finished:
                logger.info("reusing %s (same world and settings)", bag)
            else:
                collect_chunk(collection, objects, seed, base, run_id, probe)
                bar.update(len(objects))
            bags.append(bag)
    return bags


def collect_chunk(
    collection: StudyCollection,
    objects: tuple[str, ...],
    seed: int,
    base: launcher.LaunchOptions,
    run_id: str,
    probe: launcher.CellPlan,
) -> Path:
    """Record one bag of ``objects`` x strategies through the cell; raise CollectionError if it fails."""
    bag = probe.bag_path.parent / run_id
    for leftover in (bag, probe.run_path.parent / run_id):
        if leftover.exists():
            aside = next(
                leftover.with_name(f"{leftover.name}.interrupted-{n}")
                for n in range(1, 1000)
                if not leftover.with_name(f"{leftover.name}.interrupted-{n}").exists()
            )
            logger.warning("%s is left from an interrupted collection: moved to %s", leftover, aside)
            leftover.rename(aside)
    logger.info("collecting %d objects x %s into %s", len(objects), "/".join(collection.strategies), bag)
    settings = episode_settings(collection.object_set, objects, collection.strategies, seed)
    code, bag = collect(base, settings, run_id)
    if code != launcher.EXIT_OK or not (bag / "metadata.yaml").is_file():
        raise CollectionError(
            f"collecting {bag} failed (exit {code}); logs: {probe.run_path.parent / run_id}"
        )
    return bag
