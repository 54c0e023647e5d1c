"""Small timing helpers shared by the benchmark scripts."""

from __future__ import annotations

import statistics
import time
from collections.abc import Callable


def median_time(func: Callable[[], object], repeat: int = 21, min_time: float = 0.05) -> float:
    """Median wall time of ``func()`` in seconds over ``repeat`` rounds.

    Each round calls ``func`` as many times as needed to last ``min_time``
    seconds, so that very fast calls are timed reliably.
    """
    func()  # warm up
    t0 = time.perf_counter()
    func()
    once = max(time.perf_counter() - t0, 1e-9)
    inner = max(1, int(min_time / once))
    samples = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        for _ in range(inner):
            func()
        samples.append((time.perf_counter() - t0) / inner)
    return statistics.median(samples)
