"""Prepared network inputs of a dataset, computed once and kept on disk by content.

Preparing a sample (resize and centre-crop an image, or a log-Mel spectrogram of a clip) is the
deterministic, costly half of preprocessing; each training run on the same bag would redo it.
``prepared_inputs`` keeps the prepared tensors of one dataset as one ``.npy`` named by a digest of
the raw samples and of the preprocessing settings, so an entry is reused exactly when neither
changed, and is simply rebuilt when it is missing or unreadable.
"""

from __future__ import annotations

import hashlib
import json
import logging
import os
import tempfile
from pathlib import Path

import numpy as np
import torch

from vamat_classify.core.dataset import ModalityDataset
from vamat_classify.core.preprocess import Preprocessor

LOGGER = logging.getLogger(__name__)
#: Bump when what ``Preprocessor.prepare`` computes changes for the same settings, so that older
#: entries are not reused.
CACHE_FORMAT = 1


def content_key(data: ModalityDataset, preprocessor: Preprocessor) -> str:
    """Return the sha256 of the samples (bytes, shape, dtype, rate, order) and the settings.

    Every sample's header (dtype, shape, rate) comes before its bytes, so two different sample
    lists never feed the digest the same stream. hashlib reads the arrays' buffers in place.
    """
    digest = hashlib.sha256()
    header = {"format": CACHE_FORMAT, "modality": data.modality, "count": len(data),
              "preprocess": preprocessor.config.as_dict()}
    digest.update(json.dumps(header, sort_keys=True).encode())
    for raw, rate in zip(data.inputs, data.sample_rates_hz, strict=True):
        array = np.ascontiguousarray(raw)
        digest.update(f"|{array.dtype.str}{array.shape}@{int(rate)}|".encode())
        digest.update(array.reshape(-1).view(np.uint8))
    return digest.hexdigest()


def prepare_all(data: ModalityDataset, preprocessor: Preprocessor) -> list[torch.Tensor]:
    """Return ``preprocessor.prepare`` of every sample, in order."""
    return [preprocessor.prepare(raw, rate) for raw, rate in
            zip(data.inputs, data.sample_rates_hz, strict=True)]


def read_entry(path: Path, count: int) -> np.ndarray | None:
    """Return the stacked array of a cache entry, or None if it is missing or unusable.

    A damaged file (truncated, foreign, wrong length) is only a cache miss: it is rebuilt.
    """
    if not path.is_file():
        return None
    try:
        stacked = np.load(path, allow_pickle=False)
    except (OSError, ValueError, EOFError) as error:
        LOGGER.warning("unreadable prepared-input cache %s (%s); rebuilding it", path, error)
        return None
    if not isinstance(stacked, np.ndarray) or stacked.ndim < 1 or stacked.shape[0] != count:
        LOGGER.warning("prepared-input cache %s does not hold %d samples; rebuilding it", path, count)
        return None
    return stacked


def write_entry(path: Path, stacked: np.ndarray) -> None:
    """Write an entry atomically: a reader sees no file or a whole one, never a partial one.

    The temporary file has a unique name beside the entry (same file system, so ``os.replace``
    is atomic), so concurrent writers of one entry do not interfere; the last one wins.
    """
    path.parent.mkdir(parents=True, exist_ok=True)
    handle, name = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    temporary = Path(name)
    try:
        with os.fdopen(handle, "wb") as stream:
            np.save(stream, stacked, allow_pickle=False)
        os.replace(temporary, path)
    finally:
        temporary.unlink(missing_ok=True)


def prepared_inputs(data: ModalityDataset, preprocessor: Preprocessor,
                    cache_dir: Path | None) -> list[torch.Tensor]:
    """Return the prepared tensors of ``data``, read from ``cache_dir`` when an entry is there.

    ``cache_dir`` None prepares without a cache. A cache that cannot be written (read-only
    folder, full disk) costs only the reuse: the prepared tensors are returned all the same.
    """
    if cache_dir is None or not len(data):
        return prepare_all(data, preprocessor)
    path = Path(cache_dir) / f"{data.modality}-{content_key(data, preprocessor)}.npy"
    stacked = read_entry(path, len(data))
    if stacked is not None:
        LOGGER.info("%d prepared %s inputs from %s", len(data), data.modality, path)
        return list(torch.from_numpy(stacked).unbind(0))
    prepared = prepare_all(data, preprocessor)
    if len({tuple(x.shape) for x in prepared}) != 1:
        LOGGER.warning("prepared %s inputs differ in shape; not caching them", data.modality)
        return prepared
    try:
        write_entry(path, torch.stack(prepared).numpy())
    except OSError as error:
        LOGGER.warning("cannot write prepared-input cache %s: %s", path, error)
    return prepared
