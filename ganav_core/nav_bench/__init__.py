"""The navigation benchmark (`ganav bench nav`): closed-loop trials in the synthetic worlds, in the core.

    from ganav_core.nav_bench import TrialConfig, run_trial, run_benchmark
    result = run_trial("trail", 3, "jackal", "truth")           # one trial -> TrialResult
    report = run_benchmark(["trail"], trials=3, planners=["elevation", "truth"], workers=2)

Planners differ only in the cost source of the semantic layer (config.PLANNERS); the costmap,
planner and controller are the stack's own.
"""
from .config import ELEVATION, GANAV, PLANNER_LABELS, PLANNERS, SEGFORMER, TRUTH, TrialConfig, TrialOutcome
from .loop import TrialResult, run_trial
from .runner import BenchmarkRun, SegmenterSpec, run_benchmark

__all__ = [
           "ELEVATION",
           "GANAV",
           "PLANNERS",
           "PLANNER_LABELS",
           "SEGFORMER",
           "TRUTH",
           "BenchmarkRun",
           "SegmenterSpec",
           "TrialConfig",
           "TrialOutcome",
           "TrialResult",
           "run_benchmark",
           "run_trial",
]
