"""Feature-level fusion: train the MLP over concatenated vision, touch and audio embeddings.

The paper concatenates the three backbones' features of an object and classifies them with an
MLP. Training examples are sample sets of one object: each of the object's samples of every
modality is used in turn (cyclically, after a seeded shuffle), so an object with six views,
six touches and six strikes gives six (vision, touch, audio) triples per round. Trained on the
training objects only; the modality classifiers that made the embeddings are frozen.
"""

from __future__ import annotations

import logging
from collections.abc import Sequence
from dataclasses import asdict, dataclass

import numpy as np
import torch
from torch import nn

from vamat_classify.core.models import FusionMLP
from vamat_classify.core.training import deterministic

LOGGER = logging.getLogger(__name__)


@dataclass(frozen=True)
class EmbeddingSet:
    """Embeddings of one modality's samples with their labels and objects."""

    embeddings: np.ndarray  # (N, D) float32
    labels: np.ndarray  # (N,) label indices
    object_ids: Sequence[str]


@dataclass(frozen=True)
class FusionConfig:
    hidden_dim: int = 256
    dropout: float = 0.3
    epochs: int = 60
    batch_size: int = 32
    lr: float = 1e-3
    rounds: int = 3  # training triples per object: rounds x its largest per-modality sample count
    seed: int = 0

    def as_dict(self) -> dict:
        return asdict(self)


def sample_sets(sets: Sequence[EmbeddingSet], rounds: int,
                rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray, list[str]]:
    """Concatenate one sample of every modality per row, for objects present in all modalities.

    Returns (features (M, sum D), labels (M,), object id per row).
    """
    common = sorted(set.intersection(*(set(s.object_ids) for s in sets)))
    rows, labels, groups = [], [], []
    for object_id in common:
        members = [np.flatnonzero(np.asarray(s.object_ids) == object_id) for s in sets]
        count = rounds * max(len(m) for m in members)
        orders = [np.concatenate([rng.permutation(m) for _ in range(-(-count // len(m)))])[:count]
                  for m in members]
        for t in range(count):
            rows.append(np.concatenate([s.embeddings[o[t]] for s, o in zip(sets, orders, strict=True)]))
            labels.append(int(sets[0].labels[orders[0][t]]))
            groups.append(object_id)
    width = sum(s.embeddings.shape[1] for s in sets)
    features = np.stack(rows).astype(np.float32) if rows else np.zeros((0, width), np.float32)
    return features, np.array(labels, dtype=np.int64), groups


def train_fusion(features: np.ndarray, labels: np.ndarray, num_classes: int,
                 config: FusionConfig) -> tuple[FusionMLP, list[dict]]:
    """Train a FusionMLP on (features, labels); return it (eval mode) and its per-epoch history."""
    if not len(features):
        raise ValueError("no training sample sets: no object has samples of every modality")
    with deterministic(config.seed) as generator:
        x, y = torch.from_numpy(features), torch.from_numpy(labels)
        model = FusionMLP(x.shape[1], num_classes, config.hidden_dim, config.dropout)
        model.set_standardisation(x)
        optimizer = torch.optim.Adam(model.parameters(), lr=config.lr)
        criterion = nn.CrossEntropyLoss()
        history = []
        for epoch in range(1, config.epochs + 1):
            model.train()
            order = torch.randperm(len(x), generator=generator)
            total, correct = 0.0, 0
            for start in range(0, len(x), config.batch_size):
                batch = order[start:start + config.batch_size]
                optimizer.zero_grad()
                logits = model(x[batch])
                loss = criterion(logits, y[batch])
                loss.backward()
                optimizer.step()
                total += loss.item() * len(batch)
                correct += int((logits.argmax(1) == y[batch]).sum())
            history.append({"epoch": epoch, "train_loss": total / len(x), "train_accuracy": correct / len(x)})
        return model.eval(), history


def fused_probabilities(model: FusionMLP, features: np.ndarray) -> np.ndarray:
    """Return the MLP's softmax probabilities for rows of concatenated embeddings."""
    with torch.no_grad():
        return torch.softmax(model(torch.from_numpy(np.asarray(features, np.float32))), dim=1).numpy()


def fusion_from_payload(payload: dict) -> FusionMLP:
    """Rebuild the fusion MLP of a fusion checkpoint payload (eval mode)."""
    model = FusionMLP(sum(payload["embedding_dims"]), len(payload["labels"]), payload["hidden_dim"],
                      float(payload["config"].get("dropout", 0.3)))
    model.load_state_dict(payload["model_state"])
    return model.eval()
