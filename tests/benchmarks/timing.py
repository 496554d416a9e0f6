"""Timing helpers shared by the benchmarks."""

import time
from collections.abc import Callable


def best_of_ms(function: Callable[[], object], repeats: int) -> float:
    """Return the fastest of ``repeats`` runs, ms: the machine is shared, the minimum is the cost."""
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        function()
        times.append(time.perf_counter() - start)
    return 1e3 * min(times)
