"""A yardstick for the benchmark scripts: how fast this machine is right now (imported, not run)."""

from __future__ import annotations

import time


def machine_speed_s() -> float:
    """Seconds for a fixed pure-Python loop (30 M iterations): a yardstick for this machine's speed right now.

    The shared 2-core machines this project runs on vary by tens of percent from hour to hour; this figure, printed
    with every benchmark, lets two runs be compared (about 1.9 s when the machine is quiet).
    """
    t0 = time.perf_counter()
    s = 0
    for i in range(30_000_000):
        s += i * i
    return time.perf_counter() - t0
