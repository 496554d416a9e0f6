"""Build per-modality datasets from the cell's MCAP bags, with an on-disk cache.

Every ``cell/samples/<modality>`` message becomes a sample labelled through its episode: an
EpisodeEvent START names the episode's object, ``scene/ground_truth`` (MaterialLabel) names
the object's material and ``scene/object`` (ObjectInfo) its household category, the label of
material-free pretraining. Only this offline path reads ground truth; no node does. Bags are read
with ``vamat_common.bag_reader`` (no ROS install needed), which decodes vamat types from the
bag's own schemas.
"""

from __future__ import annotations

import hashlib
import logging
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from vamat_classify.conversions import sample_array
from vamat_classify.core.dataset import MODALITIES, ModalityDataset, with_label_set
from vamat_common.bag_reader import BagReader

LOGGER = logging.getLogger(__name__)
EPISODE_START = 0
#: Bump when what ``read_bag`` extracts changes, so that older cache entries are not reused.
CACHE_FORMAT = 3


def _topic_role(topic: str) -> str | None:
    """Return "episode", "label" or a modality for the topics datasets need, whatever the namespace."""
    name = "/" + topic.strip("/")
    if name.endswith("/cell/episode"):
        return "episode"
    if name.endswith("/scene/ground_truth"):
        return "label"
    if name.endswith("/scene/object"):
        return "object"
    for modality in MODALITIES:
        if name.endswith(f"/cell/samples/{modality}"):
            return modality
    return None


def read_bag(path: Path) -> dict[str, ModalityDataset]:
    """Extract every labelled sample of a bag, per modality."""
    episodes: dict[str, str] = {}
    materials: dict[str, str] = {}
    categories: dict[str, str] = {}
    pending: list[tuple[str, Any, np.ndarray, int]] = []
    with BagReader(Path(path)) as reader:
        wanted = [topic for topic in reader.topics if _topic_role(topic)]
        for message in reader.messages(wanted):
            msg, role = message.message, _topic_role(message.topic)
            if role == "episode":
                if msg.event == EPISODE_START:
                    episodes[msg.episode_id] = msg.object_id
            elif role == "label":
                materials[msg.object_id] = msg.material
            elif role == "object":
                categories[msg.object_id] = msg.category
            else:
                array, rate = sample_array(msg)
                pending.append((role, msg, array, rate))
    datasets = {m: ModalityDataset(m) for m in MODALITIES}
    skipped = 0
    for modality, msg, array, rate in pending:
        object_id = episodes.get(msg.episode_id)
        if object_id is None or object_id not in materials:
            skipped += 1
            continue
        datasets[modality].append(array, material=materials[object_id], object_id=object_id,
                                  episode_id=msg.episode_id, strategy=msg.strategy, index=msg.index,
                                  sample_rate_hz=rate, category=categories.get(object_id, ""))
    if skipped:
        LOGGER.warning("%s: %d samples without a labelled episode were skipped", path, skipped)
    return with_label_set(datasets)


def bag_digest(path: Path) -> str:
    """Return a sha256 over the bag's file names and contents (the cache key)."""
    digest = hashlib.sha256()
    files = sorted(p for p in Path(path).rglob("*") if p.is_file()) if Path(path).is_dir() else [Path(path)]
    for file in files:
        digest.update(file.name.encode())
        with file.open("rb") as stream:
            for block in iter(lambda: stream.read(1 << 20), b""):
                digest.update(block)
    return digest.hexdigest()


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
