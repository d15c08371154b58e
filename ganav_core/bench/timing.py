"""Interleaved timing: every candidate runs once per round, so drift on a noisy machine hits all alike."""
from __future__ import annotations

import statistics
import time
from collections.abc import Callable


def interleaved_rates(candidates: dict[str, Callable[[], object]], rounds: int, iterations: int,
                      warmup: int = 1) -> dict[str, dict[str, float]]:
    """Calls per second for each candidate: median over rounds, plus the min and max round."""
    for fn in candidates.values():
        for _ in range(warmup):
            fn()
    per_round: dict[str, list[float]] = {name: [] for name in candidates}
    for _ in range(rounds):
        for name, fn in candidates.items():
            start = time.perf_counter()
            for _ in range(iterations):
                fn()
            per_round[name].append(iterations / (time.perf_counter() - start))
    return {name: {"median": statistics.median(r), "min": min(r), "max": max(r)} for name, r in per_round.items()}
