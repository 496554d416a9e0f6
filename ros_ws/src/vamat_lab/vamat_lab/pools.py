"""Object pools: their sharded collection, their merged bag and the prior pretrained on them.

A pool (``pool1k``: 1,000 generated objects disjoint from study63) is collected by
``scripts/collect.py`` in chunks of :data:`POOL_CHUNK_SIZE` objects and merged into one bag,
``bags/<pool>-<digest>/``. ``scripts/pretrain.py`` pretrains a prior on that bag into
``models/priors/<pool>-<key>/``; the key covers the bag (and so the world it was recorded in)
and the pretraining settings, so the main job and the study find the default prior exactly when
it was built for this world with the default settings.
"""

from __future__ import annotations

import dataclasses
import logging
from pathlib import Path

from vamat_cell import launcher
from vamat_classify import model_store
from vamat_lab.study.collection import StudyCollection, world_digest
from vamat_lab.world_truth import object_materials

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


def pool_source(pool: str, bags: list[Path] | None = None) -> tuple[list[Path], dict]:
    """Return the bags to learn from (``bags``, or the pool's merged bag) and what they are."""
    if bags:
        return list(bags), {"bags": [str(b) for b in bags]}
    collection, materials = pool_collection(pool)
    bag = merged_bag(collection, materials, bag_root())
    if not (bag / "metadata.yaml").is_file():
        raise FileNotFoundError(
            f"{bag}: the pool's merged bag is missing; collect it first: "
            f"python3 scripts/collect.py --object-set {pool} --merge"
        )
    return [bag], {"pool": pool, "objects": len(collection.objects), "bags": [bag.name]}


def prior_folder(models_dir: Path, bag: Path, settings: dict) -> Path:
    """Return the folder of the prior pretrained on ``bag`` with ``settings``."""
    name = model_store.keyed_name(bag.name.rsplit("-", 1)[0], {"bag": bag.name, "settings": settings})
    return model_store.prior_folder(name, models_dir)


def default_prior(models_dir: Path, pool: str = DEFAULT_POOL) -> Path | None:
    """Return the default prior (``pool``, default collection and settings) if it was built for this world."""
    from vamat_classify.core.priors import PRIOR_INFO
    from vamat_lab.pretraining import PretrainSettings

    if not any(model_store.priors_dir(models_dir).glob(f"{Path(pool).stem}-*/{PRIOR_INFO}")):
        return None  # nothing pretrained: no need to load the pool to find its key
    collection, materials = pool_collection(pool)
    folder = prior_folder(
        models_dir, merged_bag(collection, materials, bag_root()), PretrainSettings().as_dict()
    )
    if (folder / PRIOR_INFO).is_file():
        return folder
    logger.warning(
        "no prior in %s fits this world and the default settings", model_store.priors_dir(models_dir)
    )
    return None
