"""Benchmark: training samples per second against this machine's limit, and the prepared-input cache.

A training step (forward, backward, the recipe's optimiser step; batch 16, channels_last, as
many torch threads as the process may use) cannot run faster than its FLOPs at the speed of a
float32 matrix product. The limit of a model is that speed (GFLOP/s of 1024x1024 matmuls,
measured in the same run) over its training FLOPs per sample: 3 x its forward FLOPs
(torch's ``FlopCounterMode`` on one sample). Issue 36's goal is at least half of it for the
backbones made of dense convolutions. EfficientNet-B0's depthwise convolutions and squeeze-
excitation are bound by memory, not by FLOPs: its rows are printed, not held to the goal.
"""

import os
import time
from collections.abc import Callable
from dataclasses import dataclass
from functools import partial

import numpy as np
import pytest
import torch
from torch.utils.flop_counter import FlopCounterMode

from vamat_classify.core.dataset import ModalityDataset
from vamat_classify.core.models import MaterialNet
from vamat_classify.core.preprocess import PreprocessConfig, Preprocessor
from vamat_classify.core.training import make_optimizer, recipe
from vamat_classify.tensor_cache import content_key, prepare_all
from vamat_common.vocabulary import MODALITIES

BATCH = 16
SIZES = ("64", "cpu")
#: Backbones measured by default; VAMAT_BENCH_BACKBONES (comma-separated) names others, e.g.
#: "resnet18,densenet121,efficientnet_b0" (about four times as long).
DEFAULT_BACKBONES = ("resnet18",)
#: Backbones held to the goal (the others are bound by memory traffic, not by FLOPs).
GOAL_BACKBONES = ("resnet18", "densenet121")
GOAL = 0.5
CAMERA_SHAPE = (240, 320, 3)
AUDIO_RATE_HZ = 44100


@dataclass
class Row:
    """One modality, size and backbone: input shape, forward FLOPs, and its best measurement.

    ``step_s`` is the fastest training step seen and ``gflops`` the matmul speed measured just
    before it: the load of a shared machine changes within a run, so each step is set against
    the machine as it was at that moment.
    """

    modality: str
    size: str
    backbone: str
    shape: tuple[int, ...]
    forward_flops: int
    step_s: float = float("inf")
    gflops: float = 0.0

    @property
    def samples_per_s(self) -> float:
        return BATCH / self.step_s

    @property
    def limit_samples_per_s(self) -> float:
        """Samples per second if the training FLOPs (3 x forward) ran at matmul speed."""
        return self.gflops * 1e9 / (3 * self.forward_flops)

    @property
    def ratio(self) -> float:
        return self.samples_per_s / self.limit_samples_per_s


def best_s(function: Callable[[], object], warmup: int, repeats: int) -> float:
    """Return the fastest of ``repeats`` timed calls after ``warmup``: the machine is shared."""
    for _ in range(warmup):
        function()
    times = []
    for _ in range(repeats):
        started = time.perf_counter()
        function()
        times.append(time.perf_counter() - started)
    return min(times)


def matmul_gflops() -> float:
    """Return the float32 GFLOP/s of 1024x1024 matrix products on this machine now."""
    a, b = torch.randn(1024, 1024), torch.randn(1024, 1024)
    out = torch.empty(1024, 1024)
    return 2 * 1024**3 / best_s(lambda: torch.mm(a, b, out=out), 3, 10) / 1e9


def raw_sample(modality: str) -> tuple[np.ndarray, int]:
    """Return a zero camera image or a one-second clip, as a bag holds them, with its rate."""
    if modality == "audio":
        return np.zeros(AUDIO_RATE_HZ, np.float32), AUDIO_RATE_HZ
    return np.zeros(CAMERA_SHAPE, np.uint8), 0


def network_input_shape(config: PreprocessConfig) -> tuple[int, ...]:
    """Return the CxHxW a network sees, from the preprocessor itself (1 x n_mels x frames for audio)."""
    return tuple(Preprocessor(config)(*raw_sample(config.modality)).shape)


def build(row: Row) -> MaterialNet:
    torch.manual_seed(0)
    model = MaterialNet(row.backbone, 6, in_channels=row.shape[0])
    return model.to(memory_format=torch.channels_last)


def forward_flops(model: MaterialNet, shape: tuple[int, ...]) -> int:
    """Count the forward FLOPs of one sample (a multiply-add counts two)."""
    model.eval()
    with FlopCounterMode(display=False) as counter, torch.no_grad():
        model(torch.zeros(1, *shape).to(memory_format=torch.channels_last))
    return counter.get_total_flops()


def make_step(row: Row) -> Callable[[], None]:
    """Return one training step of ``BATCH`` samples with the modality's recipe (its optimiser)."""
    model = build(row)
    model.train()
    optimizer = make_optimizer(model, recipe(row.modality, backbone=row.backbone, batch_size=BATCH))
    criterion = torch.nn.CrossEntropyLoss()
    generator = torch.Generator().manual_seed(0)
    x = torch.randn(BATCH, *row.shape, generator=generator).to(memory_format=torch.channels_last)
    y = torch.randint(0, 6, (BATCH,), generator=generator)

    def step() -> None:
        optimizer.zero_grad()
        criterion(model(x), y).backward()
        optimizer.step()

    return step


def measure_rows(backbones: tuple[str, ...], rounds: int = 3) -> list[Row]:
    """Return every row with its best step and the matmul speed beside it, over ``rounds``.

    Rows are measured round-robin and the best ratio of each is kept: on a shared machine the
    fastest run is the cost, and a matmul timed next to the step saw the same neighbours.
    """
    rows, steps = [], []
    for modality in MODALITIES:
        for size in SIZES:
            shape = network_input_shape(PreprocessConfig.for_size(modality, size))
            for backbone in backbones:
                row = Row(modality, size, backbone, shape, 0)
                row.forward_flops = forward_flops(build(row), shape)
                rows.append(row)
                steps.append(make_step(row))
    for _ in range(rounds):
        for row, step in zip(rows, steps, strict=True):
            gflops, step_s = matmul_gflops(), best_s(step, 1, 3)
            if gflops * step_s < row.gflops * row.step_s or not row.gflops:
                row.gflops, row.step_s = gflops, step_s
    return rows


def render(rows: list[Row]) -> str:
    lines = [f"cpu: {torch.backends.cpu.get_cpu_capability()}, {torch.get_num_threads()} threads, "
             f"batch {BATCH}, channels_last, the recipes' optimisers; limit = matmul GFLOP/s (measured "
             "beside each row) / (3 x forward GFLOP)",
             "| modality | size | input | backbone | fwd GFLOP/sample | train samples/s | matmul GFLOP/s "
             "| limit samples/s | ratio |", "|---|---|---|---|---|---|---|---|---|"]
    for row in rows:
        goal = "" if row.backbone in GOAL_BACKBONES else " (not held to the goal)"
        lines.append(f"| {row.modality} | {row.size} | {'x'.join(map(str, row.shape))} | {row.backbone} | "
                     f"{row.forward_flops / 1e9:.3f} | {row.samples_per_s:.1f} | {row.gflops:.0f} | "
                     f"{row.limit_samples_per_s:.1f} | {row.ratio:.2f}{goal} |")
    return "\n".join(lines)


@pytest.mark.benchmark
def test_training_reaches_half_the_matmul_limit() -> None:
    previous = torch.get_num_threads()
    torch.set_num_threads(len(os.sched_getaffinity(0)))
    chosen = os.environ.get("VAMAT_BENCH_BACKBONES")
    try:
        rows = measure_rows(tuple(chosen.split(",")) if chosen else DEFAULT_BACKBONES)
    finally:
        torch.set_num_threads(previous)
    print("\n" + render(rows))
    slow = [f"{r.modality}/{r.size}/{r.backbone}: {r.ratio:.2f}" for r in rows
            if r.backbone in GOAL_BACKBONES and r.ratio < GOAL]
    assert not slow, f"below {GOAL} of the matmul limit: {slow}"


def synthetic_dataset(modality: str, count: int) -> ModalityDataset:
    """Return ``count`` seeded random camera images or one-second clips."""
    rng = np.random.default_rng(0)
    data = ModalityDataset(modality)
    for i in range(count):
        raw, rate = raw_sample(modality)
        raw = (rng.integers(0, 256, raw.shape, dtype=np.uint8) if modality != "audio"
               else rng.uniform(-1, 1, raw.shape).astype(np.float32))
        data.append(raw, material="wood", object_id=f"o{i}", episode_id="e", strategy="random", index=i,
                    sample_rate_hz=rate)
    return data


@pytest.mark.benchmark
def test_cache_key_costs_less_than_preparing_audio() -> None:
    """Hashing the samples (the cache key) against preparing them, per sample.

    630 camera images (the study's vision set) and 16 one-second clips (the log-Mel is slow;
    per-sample figures do not depend on the count). Only audio is held to it: torch's uint8
    resize and crop takes about as long as sha256 over the image (about 0.1 ms), so for images
    the cache saves nothing and costs little; a log-Mel costs a hundred times its key.
    """
    lines = ["| modality | size | samples | sha256 key ms/sample | prepare ms/sample | key/prepare |",
             "|---|---|---|---|---|---|"]
    ratios = {}
    for modality, count in (("vision", 630), ("audio", 16)):
        data = synthetic_dataset(modality, count)
        for size in SIZES:
            preprocessor = Preprocessor(PreprocessConfig.for_size(modality, size))
            key_s = best_s(partial(content_key, data, preprocessor), 1, 3) / count
            prepare_s = best_s(partial(prepare_all, data, preprocessor), 1, 1) / count
            ratios[modality, size] = key_s / prepare_s
            lines.append(f"| {modality} | {size} | {count} | {1e3 * key_s:.3f} | {1e3 * prepare_s:.3f} | "
                         f"{key_s / prepare_s:.2f} |")
    print("\n" + "\n".join(lines))
    assert all(ratios["audio", size] < 0.1 for size in SIZES)
