"""The prepared-input cache: reused while the samples and settings stay, rebuilt when they change."""

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import torch
from classify_synth import AUDIO_RATE_HZ, synthetic_clip, synthetic_image, tiny_preprocess

from vamat_classify.core.dataset import ModalityDataset
from vamat_classify.core.preprocess import PreprocessConfig, Preprocessor
from vamat_classify.tensor_cache import content_key, prepared_inputs


def tiny_dataset(modality: str, count: int = 3, seed: int = 0) -> ModalityDataset:
    """A few 40x40 images (vision) or one short clip (audio), seeded."""
    rng = np.random.default_rng(seed)
    data = ModalityDataset(modality)
    for i in range(1 if modality == "audio" else count):
        raw = synthetic_clip(i, rng) if modality == "audio" else synthetic_image(i, rng)
        data.append(raw, material="wood", object_id=f"o{i}", episode_id="e0", strategy="random", index=i,
                    sample_rate_hz=AUDIO_RATE_HZ if modality == "audio" else 0)
    return data


def forbid_prepare(monkeypatch: pytest.MonkeyPatch) -> None:
    """Make any preparation fail, so that a call that returns must have read the cache."""

    def refuse(*_: object, **__: object) -> torch.Tensor:
        raise AssertionError("prepare was called although the cache holds the entry")

    monkeypatch.setattr(Preprocessor, "prepare", refuse)


def assert_same(first: list[torch.Tensor], second: list[torch.Tensor]) -> None:
    assert len(first) == len(second)
    for a, b in zip(first, second, strict=True):
        assert a.dtype == b.dtype and torch.equal(a, b)


@pytest.mark.parametrize("modality", ["vision", "audio"])
def test_second_call_reads_the_cache(modality: str, tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    data, preprocessor = tiny_dataset(modality), Preprocessor(tiny_preprocess(modality))
    first = prepared_inputs(data, preprocessor, tmp_path)
    assert_same(first, prepared_inputs(data, preprocessor, None))
    assert len(list(tmp_path.glob("*.npy"))) == 1 and not list(tmp_path.glob(".*"))
    forbid_prepare(monkeypatch)
    assert_same(first, prepared_inputs(data, preprocessor, tmp_path))


def test_changed_pixels_rebuild(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    data, preprocessor = tiny_dataset("vision"), Preprocessor(tiny_preprocess("vision"))
    prepared_inputs(data, preprocessor, tmp_path)
    changed = data.subset(range(len(data)))
    changed.inputs[1] = changed.inputs[1].copy()
    changed.inputs[1][5, 7, 2] ^= 1
    calls = count_prepares(monkeypatch)
    rebuilt = prepared_inputs(changed, preprocessor, tmp_path)
    assert calls == [len(data)] and len(list(tmp_path.glob("*.npy"))) == 2
    assert_same(rebuilt, prepared_inputs(changed, preprocessor, None))


def test_changed_order_or_setting_changes_the_key() -> None:
    data, preprocessor = tiny_dataset("vision"), Preprocessor(tiny_preprocess("vision"))
    key = content_key(data, preprocessor)
    assert content_key(tiny_dataset("vision"), preprocessor) == key
    assert content_key(data.subset([1, 0, 2]), preprocessor) != key
    assert content_key(data.subset([0, 1]), preprocessor) != key
    reshaped = data.subset(range(3))
    reshaped.inputs[0] = reshaped.inputs[0].reshape(20, 80, 3)
    assert content_key(reshaped, preprocessor) != key
    wider = PreprocessConfig.from_dict({**tiny_preprocess("vision").as_dict(), "resize_px": 40})
    assert content_key(data, Preprocessor(wider)) != key


def test_changed_setting_rebuilds(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    config = tiny_preprocess("audio")
    data = tiny_dataset("audio")
    prepared_inputs(data, Preprocessor(config), tmp_path)
    other = Preprocessor(PreprocessConfig.from_dict({**config.as_dict(), "n_mels": 16}))
    calls = count_prepares(monkeypatch)
    rebuilt = prepared_inputs(data, other, tmp_path)
    assert calls == [1] and rebuilt[0].shape[1] == 16


@pytest.mark.parametrize("damage", ["truncate", "garbage", "empty", "wrong_count"])
def test_damaged_entry_is_rebuilt(damage: str, tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    data, preprocessor = tiny_dataset("vision"), Preprocessor(tiny_preprocess("vision"))
    expected = prepared_inputs(data, preprocessor, tmp_path)
    (entry,) = tmp_path.glob("*.npy")
    content = entry.read_bytes()
    if damage == "wrong_count":
        np.save(entry, np.zeros((2, 3, 32, 32), np.uint8))
    else:
        entry.write_bytes({"truncate": content[: len(content) // 2], "garbage": b"\x93NUMPY nonsense",
                           "empty": b""}[damage])
    calls = count_prepares(monkeypatch)
    assert_same(expected, prepared_inputs(data, preprocessor, tmp_path))
    assert calls == [len(data)] and entry.read_bytes() == content
    forbid_prepare(monkeypatch)
    assert_same(expected, prepared_inputs(data, preprocessor, tmp_path))


def test_unwritable_cache_still_prepares(tmp_path: Path) -> None:
    blocked = tmp_path / "file"
    blocked.write_text("not a folder")
    data, preprocessor = tiny_dataset("vision"), Preprocessor(tiny_preprocess("vision"))
    unwritten = prepared_inputs(data, preprocessor, blocked / "cache")
    assert_same(unwritten, prepared_inputs(data, preprocessor, None))


def count_prepares(monkeypatch: pytest.MonkeyPatch) -> list[int]:
    """Count calls of ``Preprocessor.prepare`` (one counter, in a list the caller reads)."""
    calls = [0]
    original = Preprocessor.prepare

    def counting(self: Preprocessor, raw: np.ndarray, sample_rate_hz: int = 0) -> torch.Tensor:
        calls[0] += 1
        return original(self, raw, sample_rate_hz)

    monkeypatch.setattr(Preprocessor, "prepare", counting)
    return calls


def test_importing_the_cache_leaves_rclpy_out() -> None:
    code = "import sys, vamat_classify.tensor_cache; sys.exit('rclpy' in sys.modules)"
    assert subprocess.run([sys.executable, "-c", code], check=False).returncode == 0
