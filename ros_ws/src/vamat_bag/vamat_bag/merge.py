"""Merge finished bags into one rosbag2 bag of several MCAP files, without copying a message.

A sharded collection records one bag per chunk of objects. Their union is written the way
rosbag2 writes a split bag: one folder holding every MCAP file (hard links where the file
system allows, copies otherwise) and one ``metadata.yaml`` that lists them, with the topics'
counts summed (a topic offered with other QoS in another file is listed once per QoS).
rosbags' ``Reader`` and ``ros2 bag info`` read it as one bag; the sources stay as they are.
"""

from __future__ import annotations

import os
import shutil
from collections.abc import Sequence
from pathlib import Path

import yaml

INFO = "rosbag2_bagfile_information"


class BagMergeError(RuntimeError):
    """The bags cannot be merged; the message says which and why."""


def read_metadata(bag: Path) -> dict:
    """Return a finished bag's ``rosbag2_bagfile_information``; refuse an unfinished bag."""
    path = Path(bag) / "metadata.yaml"
    if not path.is_file():
        raise BagMergeError(f"{bag}: no metadata.yaml (missing or unfinished bag)")
    return yaml.safe_load(path.read_text())[INFO]


def merged_metadata(infos: Sequence[dict], file_names: Sequence[Sequence[str]]) -> dict:
    """Return the metadata of the union of bags; ``file_names[i]`` are bag i's files in the merged folder."""
    first = infos[0]
    if len({info["storage_identifier"] for info in infos}) != 1:
        raise BagMergeError("the bags use different storage formats")
    topics: dict[tuple[str, str], dict] = {}
    types: dict[str, str] = {}
    for info in infos:
        for entry in info["topics_with_message_count"]:
            metadata = entry["topic_metadata"]
            if types.setdefault(metadata["name"], metadata["type"]) != metadata["type"]:
                raise BagMergeError(f"topic {metadata['name']} has type {types[metadata['name']]} "
                                    f"and {metadata['type']}")
            # One entry per way the topic was offered: a reader (rosbags) matches each file's
            # channel to the entry of its topic, type and offered QoS, and drops unmatched messages.
            key = (metadata["name"], repr(metadata.get("offered_qos_profiles", [])))
            known = topics.setdefault(key, {"topic_metadata": metadata, "message_count": 0})
            known["message_count"] += entry["message_count"]
    files = [
        {**entry, "path": name}
        for info, names in zip(infos, file_names, strict=True)
        for entry, name in zip(info["files"], names, strict=True)
    ]
    start = min(info["starting_time"]["nanoseconds_since_epoch"] for info in infos)
    end = max(
        info["starting_time"]["nanoseconds_since_epoch"] + info["duration"]["nanoseconds"] for info in infos
    )
    return {
        **first,
        "duration": {"nanoseconds": end - start},
        "starting_time": {"nanoseconds_since_epoch": start},
        "message_count": sum(info["message_count"] for info in infos),
        "topics_with_message_count": list(topics.values()),
        "relative_file_paths": [name for names in file_names for name in names],
        "files": files,
    }


def merge_bags(sources: Sequence[Path], target: Path) -> Path:
    """Write the union of ``sources`` to ``target`` (a new folder) and return it.

    A finished ``target`` of the same sources is returned as it is; any other existing target
    is refused, so that a merge never mixes two collections.
    """
    if not sources:
        raise BagMergeError("no bags to merge")
    infos = [read_metadata(source) for source in sources]
    names = [
        [f"{Path(source).name}__{Path(p).name}" for p in info["relative_file_paths"]]
        for source, info in zip(sources, infos, strict=True)
    ]
    document = {INFO: merged_metadata(infos, names)}
    text = yaml.safe_dump(document, sort_keys=False, default_flow_style=False)
    target = Path(target)
    if target.exists():
        if (target / "metadata.yaml").is_file() and (target / "metadata.yaml").read_text() == text:
            return target
        raise BagMergeError(f"{target} exists and is not the merge of these bags")
    partial = target.with_name(f".{target.name}.partial")
    shutil.rmtree(partial, ignore_errors=True)
    partial.mkdir(parents=True)
    for source, info, files in zip(sources, infos, names, strict=True):
        for relative, name in zip(info["relative_file_paths"], files, strict=True):
            link(Path(source) / Path(relative).name, partial / name)
    (partial / "metadata.yaml").write_text(text)
    partial.rename(target)  # the merged bag appears whole or not at all
    return target


def link(source: Path, target: Path) -> None:
    """Hard-link ``source`` to ``target``, or copy it across file systems."""
    try:
        os.link(source, target)
    except OSError:
        shutil.copy2(source, target)
