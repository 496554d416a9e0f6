"""Object pools: their sharded collection, their merged bag and the prior pretrained on them.

A pool (``pool1k``: 1,000 generated objects disjoint from study63) is collected by
``scripts/collect.py`` in chunks of :data:`POOL_CHUNK_SIZE` objects and merged into one bag,
``bags/<pool>-<digest>/``. ``scripts/pretrain.py`` pretrains a prior on that bag into
``models/priors/<pool>-<key>/``; the key covers the bag and the pretraining settings, so priors
built in several worlds lie side by side. A prior is not locked to its world: its ``prior.json``
records its pool, its settings and the world digest it was built in, and the main job and the
study find the default prior by pool and settings, preferring one built in this world; one built
in another world is used with a warning. A prior whose inputs do not fit is refused
(``vamat_classify.core.priors.fit_prior``).
"""

from __future__ import annotations

import dataclasses
import json
import logging
from pathlib import Path

from vamat_cell import launcher
from vamat_classify import model_store
from vamat_lab.study.collection import StudyCollection, world_digest
from vamat_lab.world_truth import WorldTruthError, object_materials

logger = logging.getLogger(__name__)

DEFAULT_POOL = "pool1k"
POOL_CHUNK_SIZE = 50  # objects per cell run and chunk bag


def pool_collection(
    object_set: str = DEFAULT_POOL,
    objects: int = 0,
    chunk_size: int = POOL_CHUNK_SIZE,
    strategies: tuple[str, ...] = ("attention", "random"),
    seed: int = 0,
    name: str | None = None,
) -> tuple[StudyCollection, dict[str, str]]:
    """Return the collection of a pool's first ``objects`` objects (0: all), and their materials."""
    materials = object_materials(object_set)
    kept = sorted(materials)[: objects or None]
    collection = StudyCollection(
        name or Path(object_set).stem,
        object_set,
        tuple(kept),
        strategies=strategies,
        seed=seed,
        chunk_size=chunk_size,
    )
    return collection, {o: materials[o] for o in kept}


def bag_root(base: launcher.LaunchOptions | None = None) -> Path:
    """Return the folder the cell records bags into."""
    base = base or launcher.LaunchOptions(config_path=launcher.default_config_path())
    return launcher.prepare(dataclasses.replace(base, run_id=None)).bag_path.parent


def merged_bag(collection: StudyCollection, materials: dict[str, str], root: Path) -> Path:
    """Return where the merge of a pool's chunk bags is (or will be)."""
    return root / f"{collection.name}-{world_digest(collection, materials)[:12]}"


def pool_world(pool: str) -> str | None:
    """Return the digest of the world ``pool`` is collected in now (its merged bag is named by it).

    None, with a warning, when the simulator cannot say: a prior fits any world, so no one needs it.
    """
    try:
        return world_digest(*pool_collection(pool))
    except WorldTruthError as error:
        logger.warning("cannot tell the world the pool %s is in now: %s", pool, error)
        return None


def pool_source(pool: str, bags: list[Path] | None = None) -> tuple[list[Path], dict]:
    """Return the bags to learn from (``bags``, or the pool's merged bag) and what they are.

    A pool's source names the pool, its objects, its bag and the world digest the bag was recorded in.
    """
    if bags:
        return list(bags), {"bags": [str(b) for b in bags]}
    collection, materials = pool_collection(pool)
    bag = merged_bag(collection, materials, bag_root())
    if not (bag / "metadata.yaml").is_file():
        raise FileNotFoundError(
            f"{bag}: the pool's merged bag is missing; collect it first: "
            f"python3 scripts/collect.py --object-set {pool} --merge"
        )
    world = world_digest(collection, materials)
    return [bag], {"pool": pool, "objects": len(collection.objects), "bags": [bag.name], "world": world}


def prior_folder(models_dir: Path, bag: Path, settings: dict) -> Path:
    """Return the folder a prior pretrained on ``bag`` with ``settings`` is written to."""
    name = model_store.keyed_name(bag.name.rsplit("-", 1)[0], {"bag": bag.name, "settings": settings})
    return model_store.prior_folder(name, models_dir)


def pool_priors(models_dir: Path, pool: str, settings: dict) -> list[tuple[Path, dict]]:
    """Return every prior of ``pool`` pretrained with ``settings``, whatever its world, newest first.

    Found by what their ``prior.json`` says, not by their folder names; an unreadable one is skipped.
    """
    from vamat_classify.core.priors import PRIOR_INFO

    found = []
    for path in model_store.priors_dir(models_dir).glob(f"*/{PRIOR_INFO}"):
        try:
            info = json.loads(path.read_text())
        except (OSError, ValueError) as error:
            logger.warning("skipping the prior %s: %s", path.parent, error)
            continue
        if info.get("source", {}).get("pool") == pool and info.get("settings") == settings:
            found.append((path.stat().st_mtime_ns, path.parent, info))
    return [(folder, info) for _, folder, info in sorted(found, key=lambda item: item[0], reverse=True)]


def default_prior(models_dir: Path, pool: str = DEFAULT_POOL, input_size: str = "cpu") -> Path | None:
    """Return the default prior (``pool``, default settings at ``input_size``) from any world, or None.

    One built in this world wins, else the newest; a prior from another world is used with a
    warning naming both worlds, one whose files or inputs do not fit is refused (``PriorError``).
    """
    from vamat_classify.core.priors import PRIOR_INFO, WORLD_DIGITS, fit_prior, prior_world
    from vamat_lab.pretraining import PretrainSettings

    settings = dataclasses.replace(PretrainSettings(), input_size=input_size).as_dict()
    found = pool_priors(models_dir, pool, settings)
    if not found:
        if any(model_store.priors_dir(models_dir).glob(f"*/{PRIOR_INFO}")):
            logger.warning("no prior of %s in %s has the default settings (input size %s)",
                           pool, model_store.priors_dir(models_dir), input_size)
        return None
    world = pool_world(pool)
    here = [(folder, info) for folder, info in found if world and prior_world(info) == world[:WORLD_DIGITS]]
    folder, _ = (here or found)[0]
    fit_prior(folder, input_size=input_size, world=world)
    return folder


def checked_prior(folder: Path, input_size: str | None) -> Path:
    """Return a prior named by hand once it fits networks of ``input_size`` (``PriorError`` if not).

    A prior of a pool built in another world than the pool's present one is used with a warning.
    """
    from vamat_classify.core.priors import fit_prior, prior_info

    pool = prior_info(folder).get("source", {}).get("pool")
    fit_prior(folder, input_size=input_size, world=pool_world(pool) if pool else None)
    return Path(folder)
