"""The bag as a dataset: every labelled sample a cell bag holds, as plain arrays.

Every ``cell/samples/<modality>`` message becomes a sample labelled through its episode: an
EpisodeEvent START names the episode's object, ``scene/ground_truth`` (MaterialLabel) names the
object's material and ``scene/object`` (ObjectInfo) its household category, the label of
material-free pretraining. Only this offline path reads ground truth; no node does. Nothing here
needs rclpy: the reader decodes vamat types from the bag's own schemas, once ``cell_topics`` has
checked them against the installed interfaces (found through the ament index).
"""

from __future__ import annotations

import hashlib
import logging
from collections.abc import Iterable
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from vamat_bag.cell_topics import check_channels, topic_role
from vamat_bag.reader import BagReader
from vamat_common.conversions import sample_array
from vamat_common.vocabulary import EpisodeEventKind, Modality

LOGGER = logging.getLogger(__name__)


@dataclass(frozen=True)
class LabelledSample:
    """One recorded sample with its ground truth and provenance."""

    modality: Modality
    array: np.ndarray  # HxWx3 uint8 image (vision, touch) or (N,) float32 mono clip in [-1, 1] (audio)
    sample_rate_hz: int  # 0 for images
    material: str
    object_id: str
    episode_id: str
    strategy: str
    index: int
    category: str  # the object's household category ("" if the bag does not say)


def labelled_samples(path: Path) -> list[LabelledSample]:
    """Return every sample of a bag whose episode names a labelled object, in recording order.

    Raise ForeignChannelError before decoding anything when a cell topic carries another type.
    """
    episodes: dict[str, str] = {}
    materials: dict[str, str] = {}
    categories: dict[str, str] = {}
    pending = []
    with BagReader(Path(path)) as reader:
        wanted = [topic for topic in reader.topics if topic_role(topic)]
        check_channels(reader.channels(), wanted, exact=False)  # decoded with the bag's own schemas
        for message in reader.messages(wanted):
            msg, role = message.message, topic_role(message.topic)
            if role == "episode":
                if msg.event == EpisodeEventKind.START:
                    episodes[msg.episode_id] = msg.object_id
            elif role == "label":
                materials[msg.object_id] = msg.material
            elif role == "object":
                categories[msg.object_id] = msg.category
            else:
                pending.append((Modality(role), msg, *sample_array(msg)))
    samples, skipped = [], 0
    for modality, msg, array, rate in pending:
        object_id = episodes.get(msg.episode_id)
        if object_id is None or object_id not in materials:
            skipped += 1
            continue
        samples.append(LabelledSample(modality, array, rate, materials[object_id], object_id, msg.episode_id,
                                      msg.strategy, int(msg.index), categories.get(object_id, "")))
    if skipped:
        LOGGER.warning("%s: %d samples without a labelled episode were skipped", path, skipped)
    return samples


#: What a sample's digest covers: (modality, strategy, episode id, index, the sensed array).
SampleRecord = tuple[str, str, str, int, np.ndarray]


def sample_digests(records: Iterable[SampleRecord]) -> dict[str, dict[str, dict[str, object]]]:
    """Return modality -> strategy -> {"samples": n, "sha256": hex} over what was sensed.

    Each sample counts by its episode, index, dtype, shape and bytes, in (episode, index) order,
    so two machines (or two runs) that sensed the same compare equal whatever order the bag holds.
    """
    grouped: dict[tuple[str, str], list[SampleRecord]] = {}
    for record in records:
        grouped.setdefault((str(record[0]), str(record[1])), []).append(record)
    digests: dict[str, dict[str, dict[str, object]]] = {}
    for (modality, strategy), group in sorted(grouped.items()):
        digest = hashlib.sha256()
        for _, _, episode_id, index, array in sorted(group, key=lambda record: (record[2], record[3])):
            array = np.ascontiguousarray(array)
            digest.update(f"{episode_id}/{index}/{array.dtype.str}/{array.shape}".encode())
            digest.update(array.tobytes())
        digests.setdefault(modality, {})[strategy] = {"samples": len(group), "sha256": digest.hexdigest()}
    return digests


def bag_sample_digests(path: Path) -> dict[str, dict[str, dict[str, object]]]:
    """``sample_digests`` of every labelled sample of a bag."""
    samples = labelled_samples(path)
    return sample_digests((s.modality, s.strategy, s.episode_id, s.index, s.array) for s in samples)


def bag_digest(path: Path) -> str:
    """Return a sha256 over the bag's file names and contents (what a cache of its samples is keyed by)."""
    digest = hashlib.sha256()
    files = sorted(p for p in Path(path).rglob("*") if p.is_file()) if Path(path).is_dir() else [Path(path)]
    for file in files:
        digest.update(file.name.encode())
        with file.open("rb") as stream:
            for block in iter(lambda: stream.read(1 << 20), b""):
                digest.update(block)
    return digest.hexdigest()
