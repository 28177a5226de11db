"""Benchmark harness: several runs per case, medians, a baseline in the same run.

A case times ``run`` (after an untimed ``setup``); when it has a ``baseline``,
that is timed in the same process and run, and ``ratio`` is
``baseline_median_s / median_s`` (how many times faster the product is). A
baseline that raises is reported as failed, never dropped.
"""

import statistics
import time
from dataclasses import dataclass
from typing import Callable, Optional


@dataclass
class BenchCase:
    name: str
    run: Callable[[], object]
    baseline: Optional[Callable[[], object]] = None
    setup: Optional[Callable[[], object]] = None
    repeats: Optional[int] = None
    target_s: Optional[float] = None


def _median_time(func, setup, repeats):
    times = []
    for _ in range(repeats):
        if setup is not None:
            setup()
        start = time.perf_counter()
        func()
        times.append(time.perf_counter() - start)
    return statistics.median(times), times


def run_case(case, repeats):
    """Time one case (and its baseline); return its row for the report."""
    repeats = case.repeats or repeats
    row = {'name': case.name, 'median_s': None, 'baseline_median_s': None,
           'ratio': None, 'runs': repeats, 'target_s': case.target_s}
    try:
        row['median_s'], _ = _median_time(case.run, case.setup, repeats)
    except Exception as exc:  # a failing case is a result of the benchmark
        row['error'] = f'{type(exc).__name__}: {exc}'
        return row
    if case.baseline is not None:
        try:
            row['baseline_median_s'], _ = _median_time(case.baseline, case.setup, repeats)
            row['ratio'] = row['baseline_median_s'] / row['median_s']
        except Exception as exc:
            row['baseline_failed'] = f'{type(exc).__name__}: {exc}'
    if case.target_s is not None:
        row['meets_target'] = row['median_s'] <= case.target_s
    return row
