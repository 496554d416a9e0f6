"""torchvision backbones with a material head: ResNet-18 (the paper's), DenseNet-121, EfficientNet-B0.

``MaterialNet.embed`` returns the backbone's pooled feature (what feature fusion concatenates),
``forward`` the class logits. A one-channel input (the audio log-Mel) replaces the first
convolution, as the paper's Audio ResNet does.
"""

from __future__ import annotations

import logging
from collections.abc import Callable
from pathlib import Path

import torch
from torch import nn
from torchvision import models

LOGGER = logging.getLogger(__name__)

#: Backbone name -> torchvision constructor.
BACKBONES: dict[str, Callable[..., nn.Module]] = {
    "resnet18": models.resnet18,
    "densenet121": models.densenet121,
    "efficientnet_b0": models.efficientnet_b0,
}


class ModelError(ValueError):
    """A model cannot be built as asked (unknown backbone, unusable weights file)."""


#: Name of the first convolution's weight and the classifier head's prefix in each backbone's state dict.
FIRST_CONV = {"resnet18": "conv1.weight", "densenet121": "features.conv0.weight",
              "efficientnet_b0": "features.0.0.weight"}
HEAD_PREFIX = {"resnet18": "fc.", "densenet121": "classifier.", "efficientnet_b0": "classifier."}


def _first_conv(net: nn.Module, backbone: str) -> tuple[nn.Module, str]:
    """Return the module holding the first convolution and its attribute name."""
    if backbone == "resnet18":
        return net, "conv1"
    if backbone == "densenet121":
        return net.features, "conv0"
    return net.features[0], "0"


def _strip_head(net: nn.Module, backbone: str) -> tuple[int, float]:
    """Replace the ImageNet classifier by identity; return the feature size and head dropout."""
    if backbone == "resnet18":
        width, net.fc = net.fc.in_features, nn.Identity()
        return width, 0.0
    if backbone == "densenet121":
        width, net.classifier = net.classifier.in_features, nn.Identity()
        return width, 0.0
    width, net.classifier = net.classifier[1].in_features, nn.Identity()
    return width, 0.2  # EfficientNet-B0's own classifier dropout


class MaterialNet(nn.Module):
    """A torchvision backbone, its pooled feature, and a linear material classifier.

    ``init_weights`` is a local torchvision state dict of the backbone (ImageNet weights, or a
    prior that ``scripts/pretrain.py`` pretrained on an object pool); its classifier head, if any,
    is left out. Without it the backbone starts from scratch.
    """

    def __init__(self, backbone: str, num_classes: int, in_channels: int = 3,
                 init_weights: Path | None = None) -> None:
        super().__init__()
        if backbone not in BACKBONES:
            raise ModelError(f"unknown backbone {backbone!r}; known: {list(BACKBONES)}")
        net = BACKBONES[backbone](weights=None)
        if in_channels != 3:
            holder, name = _first_conv(net, backbone)
            old = getattr(holder, name)
            setattr(holder, name, nn.Conv2d(in_channels, old.out_channels, old.kernel_size, old.stride,
                                            old.padding, bias=old.bias is not None))
        if init_weights is not None:
            load_init_weights(net, backbone, Path(init_weights))
        self.embedding_dim, dropout = _strip_head(net, backbone)
        self.backbone_name = backbone
        self.backbone = net
        self.head = nn.Sequential(nn.Dropout(dropout), nn.Linear(self.embedding_dim, num_classes))

    def embed(self, x: torch.Tensor) -> torch.Tensor:
        """Return the (B, embedding_dim) pooled backbone feature."""
        return self.backbone(x)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.head(self.embed(x))

    def predict(self, x: torch.Tensor, temperature: float = 1.0) -> tuple[torch.Tensor, torch.Tensor]:
        """Return (softmax(logits / temperature), embeddings) of a batch, without gradients."""
        with torch.no_grad():
            features = self.embed(x)
            return torch.softmax(self.head(features) / temperature, dim=1), features


def load_init_weights(net: nn.Module, backbone: str, path: Path) -> None:
    """Load a backbone's torchvision state dict from a local file (no download) into ``net``.

    The file's classifier head is ignored (the material head is new). A three-channel first
    convolution given to a one-channel network (ImageNet weights for the audio log-Mel) is
    averaged over colour, as the paper's Audio ResNet does; any other mismatch is refused.
    """
    try:
        state = torch.load(path, map_location="cpu", weights_only=True)
    except (OSError, RuntimeError) as error:
        raise ModelError(f"cannot read initial weights from {path}: {error}") from error
    if not isinstance(state, dict):
        raise ModelError(f"{path} is not a state dict")
    state = {k: v for k, v in state.items() if not k.startswith(HEAD_PREFIX[backbone])}
    conv = FIRST_CONV[backbone]
    wanted = net.state_dict()[conv].shape
    if conv in state and state[conv].shape[1] == 3 and wanted[1] != 3:
        state[conv] = state[conv].mean(dim=1, keepdim=True).repeat(1, wanted[1], 1, 1)
    try:
        result = net.load_state_dict(state, strict=False)
    except RuntimeError as error:
        raise ModelError(f"the weights in {path} do not fit a {backbone}: {error}") from error
    missing = [k for k in result.missing_keys if not k.startswith(HEAD_PREFIX[backbone])]
    if missing or result.unexpected_keys:
        raise ModelError(f"the weights in {path} are not a {backbone}'s: missing {missing[:3]}, "
                         f"unexpected {result.unexpected_keys[:3]}")
    LOGGER.info("initial weights from %s", path)


class FusionMLP(nn.Module):
    """The paper's feature-level fusion: concatenated backbone features -> MLP -> material.

    The input is standardised with the training features' mean and std, held as buffers so
    they travel in the state dict (the backbones' features differ in scale).
    """

    def __init__(self, input_dim: int, num_classes: int, hidden_dim: int = 256, dropout: float = 0.3) -> None:
        super().__init__()
        self.register_buffer("feature_mean", torch.zeros(input_dim))
        self.register_buffer("feature_std", torch.ones(input_dim))
        self.layers = nn.Sequential(
            nn.Linear(input_dim, hidden_dim), nn.ReLU(), nn.Dropout(dropout),
            nn.Linear(hidden_dim, num_classes),
        )

    def set_standardisation(self, features: torch.Tensor) -> None:
        self.feature_mean.copy_(features.mean(dim=0))
        self.feature_std.copy_(features.std(dim=0).clamp(min=1e-6))

    def forward(self, features: torch.Tensor) -> torch.Tensor:
        return self.layers((features - self.feature_mean) / self.feature_std)
