"""Turn raw samples into network inputs: the paper's image preprocessing and log-Mel audio.

Preprocessing is split in two steps so that training pays the deterministic part once:
``prepare`` (resize and centre-crop an image, or compute a log-Mel spectrogram) and ``finish``
(augment when training, then normalise). A ``PreprocessConfig`` is stored in every checkpoint
as a plain dict, so a node classifies exactly as the training did.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np
import torch
from torchvision.transforms import v2

from vamat_classify.core.dataset import DatasetError
from vamat_common.vocabulary import MODALITIES

IMAGENET_MEAN = (0.485, 0.456, 0.406)
IMAGENET_STD = (0.229, 0.224, 0.225)
#: Input sizes (resize, centre crop, mel bands): the paper's, a smaller one for CPU runs (same ratio)
#: and a smallest one for smoke runs of the whole pipeline.
INPUT_SIZES: dict[str, tuple[int, int, int]] = {
    "224": (256, 224, 128), "cpu": (128, 112, 64), "64": (72, 64, 32),
}


@dataclass(frozen=True)
class PreprocessConfig:
    """How one modality's raw samples become a network input."""

    modality: str
    resize_px: int = 256  # images: shorter side resized to this before the centre crop
    crop_px: int = 224  # images: side of the centre crop fed to the network
    mean: tuple[float, ...] = IMAGENET_MEAN  # per-channel mean after scaling to [0, 1]
    std: tuple[float, ...] = IMAGENET_STD
    sample_rate_hz: int = 44100  # audio: clips at other rates are resampled to this
    duration_s: float = 1.0  # audio: clips are cut or zero-padded to this length
    n_fft: int = 1024
    hop_length: int = 256
    n_mels: int = 64
    f_min_hz: float = 20.0
    time_mask_frames: int = 16  # audio augmentation: widest time mask
    freq_mask_bins: int = 8  # audio augmentation: widest frequency mask

    def validate(self) -> PreprocessConfig:
        if self.modality not in MODALITIES:
            raise DatasetError(f"unknown modality {self.modality!r}; known: {list(MODALITIES)}")
        if not 0 < self.crop_px <= self.resize_px:
            raise DatasetError(f"need 0 < crop_px <= resize_px, got {self.crop_px}, {self.resize_px}")
        if self.sample_rate_hz <= 0 or self.duration_s <= 0 or self.n_mels <= 0:
            raise DatasetError("audio settings must be positive")
        return self

    @property
    def in_channels(self) -> int:
        return 1 if self.modality == "audio" else 3

    def as_dict(self) -> dict:
        values = asdict(self)
        values["mean"], values["std"] = list(self.mean), list(self.std)
        return values

    @classmethod
    def from_dict(cls, values: dict) -> PreprocessConfig:
        values = dict(values)
        values["mean"], values["std"] = tuple(values["mean"]), tuple(values["std"])
        return cls(**values).validate()

    @classmethod
    def for_size(cls, modality: str, input_size: str) -> PreprocessConfig:
        """Return the defaults of a modality at one of the ``INPUT_SIZES``."""
        if input_size not in INPUT_SIZES:
            raise DatasetError(f"unknown input size {input_size!r}; known: {list(INPUT_SIZES)}")
        resize, crop, mels = INPUT_SIZES[input_size]
        return cls(modality, resize_px=resize, crop_px=crop, n_mels=mels).validate()


def hz_to_mel(hz: np.ndarray | float) -> np.ndarray:
    """HTK mel scale."""
    return 2595.0 * np.log10(1.0 + np.asarray(hz, dtype=np.float64) / 700.0)


def mel_to_hz(mel: np.ndarray | float) -> np.ndarray:
    return 700.0 * (10.0 ** (np.asarray(mel, dtype=np.float64) / 2595.0) - 1.0)


def mel_filterbank(sample_rate_hz: int, n_fft: int, n_mels: int, f_min_hz: float = 0.0,
                   f_max_hz: float | None = None) -> np.ndarray:
    """Return the (n_mels, n_fft // 2 + 1) triangular mel filterbank, each filter of unit area.

    torchaudio is not a dependency; this is its ``melscale_fbanks`` with HTK scale and Slaney
    normalisation.
    """
    f_max_hz = sample_rate_hz / 2.0 if f_max_hz is None else f_max_hz
    bins_hz = np.linspace(0.0, sample_rate_hz / 2.0, n_fft // 2 + 1)
    edges_hz = mel_to_hz(np.linspace(hz_to_mel(f_min_hz), hz_to_mel(f_max_hz), n_mels + 2))
    lower, centre, upper = edges_hz[:-2, None], edges_hz[1:-1, None], edges_hz[2:, None]
    rising = (bins_hz[None, :] - lower) / (centre - lower)
    falling = (upper - bins_hz[None, :]) / (upper - centre)
    weights = np.maximum(0.0, np.minimum(rising, falling))
    return (weights * (2.0 / (upper - lower))).astype(np.float32)


def log_mel_spectrogram(clip: np.ndarray, sample_rate_hz: int, config: PreprocessConfig) -> np.ndarray:
    """Return the (n_mels, frames) log-Mel power spectrogram (dB) of a mono clip in [-1, 1]."""
    samples = np.asarray(clip, dtype=np.float32)
    if samples.ndim == 2:
        samples = samples.mean(axis=1)
    if sample_rate_hz != config.sample_rate_hz:
        t_in = np.arange(samples.size) / sample_rate_hz
        t_out = np.arange(int(samples.size * config.sample_rate_hz / sample_rate_hz)) / config.sample_rate_hz
        samples = np.interp(t_out, t_in, samples).astype(np.float32)
    length = int(round(config.duration_s * config.sample_rate_hz))
    samples = np.pad(samples[:length], (0, max(0, length - samples.size)))
    spectrum = torch.stft(torch.from_numpy(samples), n_fft=config.n_fft, hop_length=config.hop_length,
                          window=torch.hann_window(config.n_fft), center=True, return_complex=True)
    power = spectrum.abs().pow(2).numpy()
    fbank = mel_filterbank(config.sample_rate_hz, config.n_fft, config.n_mels, config.f_min_hz)
    return (10.0 * np.log10(np.maximum(fbank @ power, 1e-10))).astype(np.float32)


class Preprocessor:
    """Apply a ``PreprocessConfig``: ``prepare`` once per sample, ``finish`` per use."""

    #: Fixed offset and scale of log-Mel dB values, so audio inputs are of order one.
    AUDIO_DB_OFFSET = -50.0
    AUDIO_DB_SCALE = 25.0

    def __init__(self, config: PreprocessConfig, *, augment: bool = False, photometric: bool = True) -> None:
        """``augment``: flips and rotations of images, masks of the log-Mel; ``photometric``: with
        it, vision also gets the paper's colour jitter, blur and grey images."""
        self.config = config.validate()
        self.augment = augment
        self._resize = v2.Compose([v2.Resize(config.resize_px, antialias=True),
                                   v2.CenterCrop(config.crop_px)])
        self._normalize = v2.Normalize(list(config.mean), list(config.std))
        geometric = [v2.RandomHorizontalFlip(), v2.RandomVerticalFlip(), v2.RandomRotation(15)]
        colour = [v2.ColorJitter(brightness=0.2, contrast=0.2, saturation=0.2, hue=0.05),
                  v2.GaussianBlur(kernel_size=3), v2.RandomGrayscale(p=0.1)]
        self._image_augment = v2.Compose([*geometric, *(colour if config.modality == "vision" and photometric
                                                         else [])])

    def prepare(self, raw: np.ndarray, sample_rate_hz: int = 0) -> torch.Tensor:
        """Return the deterministic part: a CxHxW uint8 crop, or a 1xMxT log-Mel in dB."""
        if self.config.modality == "audio":
            return torch.from_numpy(log_mel_spectrogram(raw, sample_rate_hz, self.config))[None]
        image = np.asarray(raw)
        if image.ndim == 2:
            image = np.repeat(image[:, :, None], 3, axis=2)
        if image.ndim != 3 or image.shape[2] != 3 or image.dtype != np.uint8:
            raise DatasetError(f"expected an HxWx3 uint8 image, got {image.shape} {image.dtype}")
        return self._resize(torch.from_numpy(image.copy()).permute(2, 0, 1))

    def finish(self, prepared: torch.Tensor) -> torch.Tensor:
        """Augment (when training, vision and audio as in the paper) and normalise one input."""
        if self.config.modality == "audio":
            x = (prepared - self.AUDIO_DB_OFFSET) / self.AUDIO_DB_SCALE
            return self._mask(x) if self.augment else x
        x = prepared
        if self.augment:
            x = self._image_augment(x)
        return self._normalize(x.to(torch.float32) / 255.0)

    def __call__(self, raw: np.ndarray, sample_rate_hz: int = 0) -> torch.Tensor:
        return self.finish(self.prepare(raw, sample_rate_hz))

    def _mask(self, x: torch.Tensor) -> torch.Tensor:
        """Zero one random time band and one frequency band (SpecAugment, as torchaudio's masks)."""
        x = x.clone()
        _, n_mels, n_frames = x.shape
        for axis, widest, size in ((2, self.config.time_mask_frames, n_frames),
                                   (1, self.config.freq_mask_bins, n_mels)):
            width = int(torch.randint(0, min(widest, size) + 1, (1,)))
            start = int(torch.randint(0, size - width + 1, (1,)))
            x.narrow(axis, start, width).zero_()
        return x
