"""Per-node health figures for /diagnostics: rate, latencies, drops, bad inputs by kind, input age.

Pure Python so it is tested without ROS; nodes turn `snapshot()` into a DiagnosticStatus at a
`DiagnosticLevel`.
"""
from __future__ import annotations

import time
from collections import Counter, deque
from enum import IntEnum

import numpy as np


class DiagnosticLevel(IntEnum):
    """diagnostic_msgs/DiagnosticStatus levels: the message's `level` byte."""

    OK = 0
    WARN = 1
    ERROR = 2
    STALE = 3


class LatencyWindow:
    """The last `size` samples of one latency, in seconds."""

    def __init__(self, size: int = 200) -> None:
        self.values: deque[float] = deque(maxlen=size)

    def add(self, seconds: float) -> None:
        self.values.append(float(seconds))

    def summary_ms(self) -> dict[str, float]:
        if not self.values:
            return {}
        a = np.fromiter(self.values, dtype=np.float64) * 1e3
        return {"median_ms": float(np.median(a)), "p95_ms": float(np.percentile(a, 95)), "max_ms": float(a.max())}


class StreamHealth:
    """What one node saw: inputs received, outputs produced, frames dropped, malformed inputs."""

    def __init__(self, window: int = 200, clock=time.monotonic) -> None:
        self.clock = clock
        self.window = window  # samples behind each latency figure and the output rate
        self.received = 0
        self.processed = 0
        self.dropped = 0  # replaced by a newer input before processing started
        self.lost = 0  # never reached the node: gaps in the publisher's sequence numbers
        self._last_sequence: int | None = None
        self.bad: Counter[str] = Counter()
        self.last_bad: dict[str, str] = {}
        self.latencies: dict[str, LatencyWindow] = {}
        self._done_times: deque[float] = deque(maxlen=window)
        self._last_input: float | None = None

    def on_input(self, sequence: int | None = None) -> None:
        """One input arrived; `sequence` (the publisher's sequence number) reveals inputs lost on the way."""
        self.received += 1
        self._last_input = self.clock()
        if sequence is not None:
            if self._last_sequence is not None and sequence > self._last_sequence + 1:
                self.lost += sequence - self._last_sequence - 1
            self._last_sequence = sequence  # a restarted publisher (smaller number) starts over

    def on_drop(self, count: int = 1) -> None:
        self.dropped += count

    def on_bad(self, kind: str, detail: str) -> bool:
        """Count a malformed input; True the first time this kind is seen (log it once)."""
        first = kind not in self.bad
        self.bad[kind] += 1
        self.last_bad[kind] = detail
        return first

    def on_output(self, **latencies_s: float) -> None:
        self.processed += 1
        self._done_times.append(self.clock())
        for name, value in latencies_s.items():
            self.add_latency(name, value)

    def add_latency(self, name: str, seconds: float) -> None:
        """One sample of a latency that is not tied to an output (a publish, a control step)."""
        self.latencies.setdefault(name, LatencyWindow(self.window)).add(seconds)

    def rate_hz(self) -> float:
        t = self._done_times
        if len(t) < 2 or t[-1] <= t[0]:
            return 0.0
        return (len(t) - 1) / (t[-1] - t[0])

    def input_age_s(self) -> float | None:
        return None if self._last_input is None else self.clock() - self._last_input

    def snapshot(self) -> dict:
        out: dict = {"received": self.received, "processed": self.processed, "dropped": self.dropped, "lost": self.lost,
                     "bad_messages": sum(self.bad.values()), "rate_hz": self.rate_hz()}
        age = self.input_age_s()
        if age is not None:
            out["input_age_s"] = age
        for kind, count in sorted(self.bad.items()):
            out[f"bad.{kind}"] = count
        for name, window in self.latencies.items():
            for key, value in window.summary_ms().items():
                out[f"{name}.{key}"] = value
        return out
