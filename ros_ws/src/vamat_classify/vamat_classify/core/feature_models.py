"""Classifiers of hand-made features: the better of a linear model and a tree ensemble, as tensors.

scikit-learn fits them; a checkpoint may hold only tensors and plain types (it loads with
``weights_only``), so a fitted model is exported as arrays and predicted from them here: the
standardisation, multinomial logistic regression's coefficients, and the extremely randomised
trees' nodes (children, split feature, threshold, leaf class fractions). ``predict_log_proba``
gives the same probabilities as scikit-learn's ``predict_proba`` of the fitted model.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import torch
from sklearn.ensemble import ExtraTreesClassifier
from sklearn.linear_model import LogisticRegression
from sklearn.preprocessing import StandardScaler

#: The two model families tried on every fold; the validation objects choose one.
FAMILIES = ("linear", "trees")
TREES = 300  # enough that the ensemble's probabilities no longer move between seeds
LEAF = -1  # scikit-learn's child index of a leaf


@dataclass(frozen=True)
class FeatureModel:
    """A fitted feature classifier in arrays; ``classes`` are the label indices it was trained on."""

    family: str
    mean: np.ndarray
    scale: np.ndarray
    classes: np.ndarray
    n_labels: int
    arrays: dict[str, np.ndarray]

    def standardise(self, features: np.ndarray) -> np.ndarray:
        return ((np.asarray(features, np.float64) - self.mean) / self.scale).astype(np.float32)

    def predict_log_proba(self, features: np.ndarray) -> np.ndarray:
        """Return (N, n_labels) log-probabilities; a label absent from training gets log(1e-12)."""
        x = self.standardise(features)
        fitted = linear_proba(self.arrays, x) if self.family == "linear" else trees_proba(self.arrays, x)
        out = np.full((len(x), self.n_labels), 1e-12)
        out[:, self.classes] = np.maximum(fitted, 1e-12)
        return np.log(out / out.sum(1, keepdims=True))

    def state(self) -> dict[str, torch.Tensor]:
        """The model as a tensor dict (a checkpoint's ``feature_state``)."""
        tensors = {"mean": self.mean, "scale": self.scale, "classes": self.classes, **self.arrays}
        return {key: torch.from_numpy(np.ascontiguousarray(value)) for key, value in tensors.items()}

    @classmethod
    def from_state(cls, family: str, n_labels: int, state: dict[str, torch.Tensor]) -> FeatureModel:
        arrays = {key: value.numpy() for key, value in state.items()}
        mean, scale, classes = arrays.pop("mean"), arrays.pop("scale"), arrays.pop("classes")
        return cls(family, mean, scale, classes, n_labels, arrays)


def fit_feature_model(family: str, features: np.ndarray, labels: np.ndarray, n_labels: int,
                      seed: int) -> FeatureModel:
    """Fit one family on standardised features; refuse an unknown family."""
    if family not in FAMILIES:
        raise ValueError(f"unknown feature model family {family!r}; known: {list(FAMILIES)}")
    scaler = StandardScaler().fit(features)
    x = scaler.transform(features).astype(np.float32)
    if family == "linear":
        model = LogisticRegression(C=1.0, max_iter=5000, random_state=seed).fit(x, labels)
        arrays = {"coef": model.coef_, "intercept": model.intercept_}
    else:
        model = ExtraTreesClassifier(n_estimators=TREES, max_features="sqrt", random_state=seed, n_jobs=1)
        arrays = tree_arrays(model.fit(x, labels))
    scale = np.where(scaler.scale_ > 0, scaler.scale_, 1.0)
    return FeatureModel(family, scaler.mean_, scale, model.classes_.astype(np.int64), n_labels, arrays)


def linear_proba(arrays: dict[str, np.ndarray], x: np.ndarray) -> np.ndarray:
    """scikit-learn's multinomial (or, with two classes, binary) logistic probabilities."""
    scores = x.astype(np.float64) @ arrays["coef"].T + arrays["intercept"]
    if scores.shape[1] == 1:  # binary: one score column for the second class
        scores = np.hstack([np.zeros_like(scores), scores])
    scores -= scores.max(1, keepdims=True)
    p = np.exp(scores)
    return p / p.sum(1, keepdims=True)


def tree_arrays(forest: ExtraTreesClassifier) -> dict[str, np.ndarray]:
    """Every tree's nodes in one array, children shifted by the tree's offset; ``roots`` index them."""
    names = ("left", "right", "feature", "threshold", "value")
    parts: dict[str, list[np.ndarray]] = {name: [] for name in names}
    roots, offset = [], 0
    for estimator in forest.estimators_:
        tree = estimator.tree_
        roots.append(offset)
        for name, children in (("left", tree.children_left), ("right", tree.children_right)):
            parts[name].append(np.where(children == LEAF, LEAF, children + offset))
        parts["feature"].append(tree.feature)
        parts["threshold"].append(tree.threshold)
        value = tree.value[:, 0, :]
        parts["value"].append(value / value.sum(1, keepdims=True))
        offset += tree.node_count
    arrays = {name: np.concatenate(values) for name, values in parts.items()}
    arrays["roots"] = np.asarray(roots, np.int64)
    return arrays


def trees_proba(arrays: dict[str, np.ndarray], x: np.ndarray) -> np.ndarray:
    """Mean leaf class fractions over the trees: all samples walk all trees at once, one level per step."""
    node = np.broadcast_to(arrays["roots"], (len(x), len(arrays["roots"]))).copy()
    rows = np.arange(len(x))[:, None]
    while True:
        inner = arrays["left"][node] != LEAF
        if not inner.any():
            break
        go_left = x[rows, np.maximum(arrays["feature"][node], 0)] <= arrays["threshold"][node]
        child = np.where(go_left, arrays["left"][node], arrays["right"][node])
        node = np.where(inner, child, node)
    return arrays["value"][node].mean(axis=1)


def best_feature_model(train: tuple[np.ndarray, np.ndarray], val: tuple[np.ndarray, np.ndarray],
                       n_labels: int, seed: int) -> tuple[FeatureModel, dict[str, float]]:
    """Fit both families on ``train``; keep the one with the higher accuracy on ``val``.

    Ties, and a fold without validation samples, keep the tree ensemble. Returns the model and
    each family's validation accuracy.
    """
    fitted = {family: fit_feature_model(family, *train, n_labels, seed) for family in FAMILIES}
    scores = {family: validation_score(model, *val) for family, model in fitted.items()}
    best = "linear" if scores["linear"] > scores["trees"] else "trees"  # nan > x is False
    return fitted[best], {f"val_accuracy_{family}": scores[family] for family in FAMILIES}


def validation_score(model: FeatureModel, features: np.ndarray, labels: np.ndarray) -> float:
    if not len(labels):
        return float("nan")
    return float((model.predict_log_proba(features).argmax(1) == labels).mean())
