"""Many trials: scenarios x seeds x planners, in this process or in `workers` processes.

Every planner drives the same worlds (trial i of every scenario uses seed `first_seed + i`), so the
comparison is paired. A worker builds each Segmenter once and keeps it; the ONNX graph is exported
by the parent first, so workers never race to write the cache.
"""
from __future__ import annotations

import contextlib
import multiprocessing
import signal
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

from ..errors import GanavError
from ..groups import Grouping
from ..sim.world import SCENARIOS
from .config import PLANNERS, SEGFORMER, SEGMENTING, TrialConfig
from .loop import TrialResult, run_trial


@dataclass(frozen=True)
class SegmenterSpec:
    """How a worker builds the Segmenter of a segmenting planner."""

    checkpoint: str
    backend: str = "onnxruntime"
    threads: int = 1
    input_size: tuple[int, int] | None = None  # (H, W); None: the checkpoint's

    def build(self):
        from ..inference import Segmenter

        return Segmenter(self.checkpoint, backend=self.backend, threads=self.threads, input_size=self.input_size)


@dataclass
class BenchmarkRun:
    scenarios: list[str]
    trials: int
    robot: str
    planners: list[str]
    first_seed: int
    config: TrialConfig
    segmenters: dict[str, SegmenterSpec] = field(default_factory=dict)
    results: list[TrialResult] = field(default_factory=list)
    wall_time_s: float = 0.0
    workers: int = 1
    checkpoint_variants: dict[str, str] = field(default_factory=dict)
    truth_grouping: Grouping | None = None  # the ground-truth planner's; None: rugd_6


_worker_segmenters: dict = {}  # per process: SegmenterSpec -> Segmenter


def _limit_threads(threads: int) -> None:
    import cv2
    import torch

    cv2.setNumThreads(1)
    torch.set_num_threads(max(1, threads))


def _run_task(task) -> TrialResult:
    scenario, seed, robot, planner, spec, config, truth_grouping = task
    segmenter = None
    if spec is not None:
        if spec not in _worker_segmenters:
            _worker_segmenters[spec] = spec.build()
        segmenter = _worker_segmenters[spec]
    return run_trial(scenario, seed, robot, planner, segmenter, config, truth_grouping)


@contextlib.contextmanager
def _terminate_as_interrupt():
    """SIGTERM unwinds like Ctrl-C, so leaving the pool's `with` stops its workers too."""
    def interrupt(signum, frame):
        raise KeyboardInterrupt

    if threading.current_thread() is not threading.main_thread():
        yield
        return
    previous = signal.signal(signal.SIGTERM, interrupt)
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, previous)


def check_choices(scenarios: list[str], planners: list[str], trials: int, workers: int) -> None:
    for s in scenarios:
        if s not in SCENARIOS:
            raise GanavError(f"--scenarios: {s!r} is not a scenario; use {', '.join(SCENARIOS)}")
    for p in planners:
        if p not in PLANNERS:
            raise GanavError(f"--planners: {p!r} is not a planner; use {', '.join(PLANNERS)}")
    if trials < 1 or workers < 1:
        raise GanavError("--trials and --workers must be at least 1")


def run_benchmark(scenarios: list[str], trials: int, robot: str = "jackal", planners: list[str] | None = None,
                  segmenters: dict[str, SegmenterSpec] | None = None, config: TrialConfig = TrialConfig(),
                  first_seed: int = 1, workers: int = 1,
                  progress: Callable[[int, int, TrialResult], None] | None = None,
                  truth_grouping: Grouping | None = None) -> BenchmarkRun:
    """Run every (scenario, seed, planner) trial; results in scenario, seed, planner order.

    `truth_grouping` (a RUGD grouping; None: rugd_6) is what the ground-truth planner drives on:
    give it the GA-Nav checkpoint's grouping so that row is that segmentation's upper bound.
    """
    if truth_grouping is not None and truth_grouping.dataset != "rugd":
        raise GanavError(f"truth grouping {truth_grouping.name} groups {truth_grouping.dataset} classes; "
                         "the synthetic worlds render RUGD classes")
    planners = list(planners or [p for p in PLANNERS if p not in SEGMENTING or p in (segmenters or {})])
    segmenters = dict(segmenters or {})
    check_choices(scenarios, planners, trials, workers)
    for p in planners:
        if p in SEGMENTING and p not in segmenters:
            raise GanavError(f"planner {p!r} needs a checkpoint")
    run = BenchmarkRun(list(scenarios), trials, robot, planners, first_seed, config,
                       {p: s for p, s in segmenters.items() if p in planners}, workers=workers,
                       truth_grouping=truth_grouping)
    for planner, spec in run.segmenters.items():
        if not Path(spec.checkpoint).is_file():
            raise GanavError(f"{spec.checkpoint}: checkpoint for planner {planner!r} not found")
        seg = spec.build()  # validates the checkpoint and exports the ONNX graph once, here
        variant = str(seg.meta.get("variant", "?"))
        run.checkpoint_variants[planner] = variant
        wanted = "segformer-b0" if planner == SEGFORMER else "ganav-"
        if not variant.startswith(wanted):
            raise GanavError(f"{spec.checkpoint}: a {variant} checkpoint cannot stand for planner {planner!r} "
                             f"(it needs {wanted}{'...' if wanted.endswith('-') else ''})")
        if "forbidden" not in seg.grouping.group_names:
            raise GanavError(f"{spec.checkpoint}: its grouping has no 'forbidden' group to score")
        del seg
    # Segmenting trials are the slowest: hand them out first so the last worker is not left with one.
    order = {p: i for i, p in enumerate(sorted(planners, key=lambda p: p not in SEGMENTING))}
    tasks = [(s, first_seed + i, robot, p, run.segmenters.get(p), config, truth_grouping)
             for s in scenarios for i in range(trials) for p in planners]
    tasks.sort(key=lambda t: order[t[3]])
    start = time.perf_counter()
    results = []
    threads = next(iter(run.segmenters.values())).threads if run.segmenters else 1
    if workers == 1:
        _limit_threads(threads)
        for task in tasks:
            results.append(_run_task(task))
            if progress:
                progress(len(results), len(tasks), results[-1])
    else:
        ctx = multiprocessing.get_context("forkserver")
        with _terminate_as_interrupt(), ctx.Pool(workers, initializer=_limit_threads, initargs=(threads,)) as pool:
            for result in pool.imap_unordered(_run_task, tasks):
                results.append(result)
                if progress:
                    progress(len(results), len(tasks), result)
    run.wall_time_s = time.perf_counter() - start
    rank = {(s, first_seed + i, p): k for k, (s, i, p) in enumerate(
        (s, i, p) for s in scenarios for i in range(trials) for p in planners)}
    run.results = sorted(results, key=lambda r: rank[(r.scenario, r.seed, r.planner)])
    return run
