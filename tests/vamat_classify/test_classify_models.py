"""Backbones, preprocessing and the log-Mel front end: shapes, one-batch training smoke tests."""

from pathlib import Path

import numpy as np
import pytest
import torch
from torchvision import models

from vamat_classify.core.models import MaterialNet, ModelError
from vamat_classify.core.preprocess import PreprocessConfig, Preprocessor, log_mel_spectrogram, mel_filterbank

EMBEDDING = {"resnet18": 512, "densenet121": 1024, "efficientnet_b0": 1280}


@pytest.mark.parametrize("backbone", list(EMBEDDING))
@pytest.mark.parametrize("in_channels", [3, 1])
def test_one_batch_trains_every_backbone(backbone: str, in_channels: int) -> None:
    torch.manual_seed(0)
    model = MaterialNet(backbone, 6, in_channels)
    x, y = torch.randn(2, in_channels, 64, 64), torch.tensor([0, 5])  # DenseNet needs > 32 px
    assert model.embed(x).shape == (2, EMBEDDING[backbone]) == (2, model.embedding_dim)
    optimizer = torch.optim.SGD(model.parameters(), lr=0.01)
    loss = torch.nn.functional.cross_entropy(model(x), y)
    loss.backward()
    optimizer.step()
    assert torch.isfinite(loss)
    probabilities, _ = model.eval().predict(x)
    assert torch.allclose(probabilities.sum(1), torch.ones(2))


def test_imagenet_weights_load_from_a_local_file(tmp_path: Path) -> None:
    reference = models.resnet18(weights=None)
    torch.save(reference.state_dict(), tmp_path / "resnet18.pth")
    model = MaterialNet("resnet18", 6, 1, init_weights=tmp_path / "resnet18.pth")
    expected = reference.conv1.weight.mean(dim=1, keepdim=True)
    assert torch.allclose(model.backbone.conv1.weight, expected)
    assert torch.equal(model.backbone.layer4[1].conv2.weight, reference.layer4[1].conv2.weight)
    with pytest.raises(ModelError):
        MaterialNet("densenet121", 6, init_weights=tmp_path / "resnet18.pth")


def test_unknown_backbone_names_the_known_ones() -> None:
    with pytest.raises(ModelError, match="resnet18"):
        MaterialNet("vgg11", 6)


@pytest.mark.parametrize(("size", "crop"), [("224", 224), ("cpu", 112)])
def test_images_follow_the_seeds_preprocessing(size: str, crop: int) -> None:
    config = PreprocessConfig.for_size("vision", size)
    image = np.full((256, 320, 3), 255, np.uint8)
    x = Preprocessor(config)(image)
    assert x.shape == (3, crop, crop)
    expected = (1.0 - np.array(config.mean)) / np.array(config.std)
    assert np.allclose(x.mean(dim=(1, 2)).numpy(), expected, atol=1e-4)


def test_vision_augmentation_is_seeded() -> None:
    preprocessor = Preprocessor(PreprocessConfig("vision", resize_px=36, crop_px=32), augment=True)
    image = np.random.default_rng(0).integers(0, 255, (40, 40, 3), dtype=np.uint8)
    torch.manual_seed(3)
    first = preprocessor(image)
    torch.manual_seed(3)
    assert torch.equal(first, preprocessor(image))


def test_mel_filterbank_covers_the_spectrum() -> None:
    bank = mel_filterbank(16000, 512, 40, f_min_hz=0.0)
    assert bank.shape == (40, 257) and (bank >= 0).all()
    peaks_hz = bank.argmax(axis=1) * 16000 / 512
    assert np.all(np.diff(peaks_hz) >= 0) and peaks_hz[-1] > 6000


def test_log_mel_peaks_at_the_tone() -> None:
    config = PreprocessConfig("audio", sample_rate_hz=16000, duration_s=0.5, n_fft=512, hop_length=128,
                              n_mels=40)
    t = np.arange(8000) / 16000
    low = log_mel_spectrogram(np.sin(2 * np.pi * 300 * t), 16000, config).mean(axis=1).argmax()
    high = log_mel_spectrogram(np.sin(2 * np.pi * 3000 * t), 16000, config).mean(axis=1).argmax()
    assert high > low
    resampled = log_mel_spectrogram(np.sin(2 * np.pi * 300 * np.arange(4000) / 8000), 8000, config)
    assert resampled.shape == (40, 8000 // 128 + 1)


def test_audio_masks_zero_bands_when_training() -> None:
    config = PreprocessConfig("audio", sample_rate_hz=16000, duration_s=0.25, n_fft=256, hop_length=64,
                              n_mels=32, time_mask_frames=8, freq_mask_bins=6)
    clip = np.random.default_rng(1).normal(0, 0.3, 4000).astype(np.float32)
    plain = Preprocessor(config)(clip, 16000)
    torch.manual_seed(0)
    masked = torch.stack([Preprocessor(config, augment=True)(clip, 16000) for _ in range(8)])
    assert plain.shape == (1, 32, 63)
    assert (masked == 0).sum() > 0 and not (plain == 0).any()
