"""Benchmark: training time per epoch and inference time per sample of every backbone.

At the paper's input (224) and the CPU size (112), as ratios to ResNet-18 at 224 measured in
the same run, with the ResNet-18 epoch time set beside the paper's Table 3 (NVIDIA T4). An
epoch is the training share of the paper's attention set: 80 % of 252 samples. Runs on CUDA
when available (VAMAT_BENCH_DEVICE overrides).
"""

import os
import time

import pytest
import torch

from vamat_classify.core.models import BACKBONES, MaterialNet

EPOCH_SAMPLES = int(0.8 * 252)
PAPER_RESNET18_TRAIN_S = {"vision": 1401, "touch": 649, "audio": 2587}  # Table 3, attention
SIZES = {"224": 224, "cpu": 112}


def side_label(size: str) -> str:
    return f"{SIZES[size]}" + (" (cpu size)" if size == "cpu" else "")


def device() -> str:
    return os.environ.get("VAMAT_BENCH_DEVICE") or ("cuda" if torch.cuda.is_available() else "cpu")


def synchronise(where: str) -> None:
    if where == "cuda":
        torch.cuda.synchronize()


def best_time(step, warmup: int, repeats: int, where: str) -> float:
    """Return the fastest of ``repeats`` timed calls after ``warmup`` calls (robust to shared CPUs)."""
    for _ in range(warmup):
        step()
    times = []
    for _ in range(repeats):
        synchronise(where)
        started = time.perf_counter()
        step()
        synchronise(where)
        times.append(time.perf_counter() - started)
    return min(times)


def time_training(model: torch.nn.Module, side: int, batch: int, repeats: int, where: str) -> float:
    """Return seconds per training sample (forward, backward, Adam step)."""
    model.train()
    optimizer = torch.optim.Adam(model.parameters(), lr=1e-4)
    x = torch.randn(batch, 3, side, side, device=where)
    y = torch.randint(0, 6, (batch,), device=where)

    def step() -> None:
        optimizer.zero_grad()
        torch.nn.functional.cross_entropy(model(x), y).backward()
        optimizer.step()

    return best_time(step, 2, repeats, where) / batch


def time_inference(model: MaterialNet, side: int, repeats: int, where: str) -> float:
    """Return seconds to classify one sample (batch of one, as a classifier node does)."""
    model.eval()
    x = torch.randn(1, 3, side, side, device=where)
    return best_time(lambda: model.predict(x), 2, repeats, where)


@pytest.mark.benchmark
def test_backbone_training_and_inference_times() -> None:
    where = device()
    batch, steps, repeats = (32, 10, 20) if where == "cuda" else (4, 3, 5)
    results: dict[tuple[str, str], tuple[float, float]] = {}
    for _ in range(2):  # two interleaved rounds, the faster kept: the first call of a process is slow
        for backbone in BACKBONES:
            for size, side in SIZES.items():
                torch.manual_seed(0)
                model = MaterialNet(backbone, 6).to(where)
                measured = (time_training(model, side, batch, steps, where) * EPOCH_SAMPLES,
                            time_inference(model, side, repeats, where))
                best = results.get((backbone, size), measured)
                results[backbone, size] = (min(best[0], measured[0]), min(best[1], measured[1]))
    base_train, base_infer = results["resnet18", "224"]
    lines = [f"device: {torch.cuda.get_device_name() if where == 'cuda' else 'cpu'} "
             f"({torch.get_num_threads()} threads), epoch = {EPOCH_SAMPLES} samples, batch {batch}",
             "| backbone | input | train s/epoch | ratio | inference ms/sample | ratio |",
             "|---|---|---|---|---|---|"]
    for (backbone, size), (train_s, infer_s) in results.items():
        lines.append(f"| {backbone} | {side_label(size)} | {train_s:.2f} | {train_s / base_train:.2f} | "
                     f"{1000 * infer_s:.2f} | {infer_s / base_infer:.2f} |")
    lines.append("ResNet-18 224 vs the paper's Table 3 (T4, whole training, attention): "
                 + ", ".join(f"{m} {t} s = {t / base_train:.0f} of our epochs" for m, t in
                             PAPER_RESNET18_TRAIN_S.items()))
    print("\n" + "\n".join(lines))
    assert all(t > 0 and i > 0 for t, i in results.values())
