"""Per-modality datasets of cell bags, each bag extracted once into an on-disk cache.

``vamat_bag.dataset`` reads a bag's labelled samples; this module groups them into one
``ModalityDataset`` per modality and keeps them under a folder keyed by the bag's content, so a
second training on the same bag decodes nothing.
"""

from __future__ import annotations

import logging
from collections.abc import Sequence
from pathlib import Path

from vamat_bag.dataset import bag_digest, labelled_samples
from vamat_classify.core.dataset import ModalityDataset, with_label_set
from vamat_common.vocabulary import MODALITIES

LOGGER = logging.getLogger(__name__)
#: Bump when what ``read_bag`` extracts changes, so that older cache entries are not reused.
CACHE_FORMAT = 3


def read_bag(path: Path) -> dict[str, ModalityDataset]:
    """Extract every labelled sample of a bag, per modality."""
    datasets = {m: ModalityDataset(m) for m in MODALITIES}
    for sample in labelled_samples(path):
        datasets[sample.modality].append(
            sample.array, material=sample.material, object_id=sample.object_id, episode_id=sample.episode_id,
            strategy=sample.strategy, index=sample.index, sample_rate_hz=sample.sample_rate_hz,
            category=sample.category,
        )
    return with_label_set(datasets)


def cache_entry(cache_dir: Path, bag: Path) -> Path:
    """Return the cache folder of a bag's extracted samples: its content digest and the cache format."""
    return cache_dir / f"{bag_digest(bag)}-v{CACHE_FORMAT}"


def load_bags(paths: Sequence[Path], cache_dir: Path | None = None) -> dict[str, ModalityDataset]:
    """Return the joined datasets of several bags, extracting each bag once into ``cache_dir``."""
    joined = {m: ModalityDataset(m) for m in MODALITIES}
    for path in paths:
        entry = cache_entry(Path(cache_dir), path) if cache_dir else None
        if entry is not None and (entry / "complete").is_file():
            datasets = {m: ModalityDataset.load(entry, m) for m in MODALITIES}
            LOGGER.info("%s: from cache %s", path, entry)
        else:
            datasets = read_bag(path)
            if entry is not None:
                for dataset in datasets.values():
                    dataset.save(entry)
                (entry / "complete").write_text(str(path))
        for modality in MODALITIES:
            joined[modality].extend(datasets[modality])
    return with_label_set(joined)
