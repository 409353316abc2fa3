"""How long a dataset will take on this machine: a few samples of the plan itself, timed (``generate-dataset
--dry-run``).

The rough formula of ``generate.estimate`` was fitted once on one machine and missed by 2-5x on others (a 120-sample
MFPT grid: 44 s estimated, 17.8 s taken; the CWRU grid 30.5 min against 6.8). Here the plan's own samples are
simulated, exactly as the run would (``generate.sample_config``, ``simulate.simulate_batch``), so the estimate
follows the machine, the grid's rate and duration, and its classes:

- per class of the plan, two samples of one condition: the first pays the condition's one-off costs (the
  quasi-static force table of its speed and loads, the reference fault level of ``noise.floor_rel``), the second
  only its own;
- the run's CPU time is the sum over the plan of its class's per-sample time, plus the one-off cost once per
  distinct (speed, loads) and worker process (loky; threads share one); with speed jitter every sample builds its
  own force table, which is then part of its per-sample time;
- its wall time divides that by the speed-up of ``n_jobs`` workers on this machine now: the last probe of each
  class simulated again, all at once on as many threads as the run would use (capped at the cores), against their
  one-by-one times; plus the Parquet writing of every row, timed on a shard of the probes' rows (serial, in the
  parent).

A cold numba cache adds the compile, timed as it happens (the first probe compiles it).
"""

from __future__ import annotations

import dataclasses
import time
from collections import Counter

__all__ = ["timed_estimate"]


def _probe_ids(plan) -> dict:
    """Per fault class of the plan, the ids of the first two samples of its first condition (sample ids are
    ``condition index * samples_per_condition + k``)."""
    spc = plan.grid.samples_per_condition
    first = {}
    for i, c in enumerate(plan.conditions):
        first.setdefault(c.fault, i)
    return {f: [i * spc + k for k in range(min(2, spc))] for f, i in first.items()}


def timed_estimate(plan, n_jobs: int, *, cores: int | None = None, clock=time.perf_counter) -> dict:
    """Wall and CPU time [s] of generating ``plan`` on ``n_jobs`` workers, from its own samples timed here.

    Returns ``{"wall_s", "cpu_s", "compile_s", "per_sample_s": {fault: s}, "per_condition_s": s, "probes": n,
    "speedup": x, "write_s": s per row}``.
    Nothing is written; a probe that fails (the run would record that sample as failed) counts at its time.
    """
    from .generate import _integrator_cached, default_n_jobs, resolve_backend
    from .sampling import sample_config
    from .simulate import simulate_batch

    grid = plan.grid
    compile_s = 0.0
    if not _integrator_cached():  # the first simulation compiles: time it alone, on a sample cut short
        cfg, _ = sample_config(grid, plan.conditions, 0)
        t0 = clock()
        try:
            simulate_batch([dataclasses.replace(cfg, duration_s=min(cfg.duration_s, 0.01))], parallel=False)
        except Exception:
            pass
        compile_s = clock() - t0
    per_sample, one_off, probes, again = {}, [], 0, []
    for fault, ids in _probe_ids(plan).items():
        times = []
        for sid in ids:
            cfg, labels = sample_config(grid, plan.conditions, sid)  # the first of a condition also sets its level
            t0 = clock()
            try:
                simulate_batch([cfg], parallel=False)
            except Exception:
                pass
            times.append(clock() - t0)
            probes += 1
        per_sample[fault] = times[-1]
        again.append((cfg, labels, times[-1]))
        if len(times) == 2:
            one_off.append(max(0.0, times[0] - times[1]))
    usable = max(1, min(n_jobs, cores or default_n_jobs()))
    speedup, write_s = _speedup_and_write(grid, again, usable, clock)
    per_condition = sum(one_off) / len(one_off) if one_off else 0.0
    spc = grid.samples_per_condition
    by_fault = Counter(c.fault for c in plan.conditions)
    cpu = sum(per_sample[f] * n * spc for f, n in by_fault.items())
    # one-off costs once per distinct (speed, loads) and worker process (loky; threads share one process); with speed
    # jitter every sample builds its own force table, which its probes' times already hold
    ops = {(c.speed_rpm, c.radial_load_n, c.axial_load_n) for c in plan.conditions}
    workers = n_jobs if resolve_backend("auto", n_jobs) == "loky" else 1
    n_tables = len(ops) * workers
    cpu += per_condition * n_tables
    wall = cpu / speedup + write_s * plan.n_samples + compile_s
    return {"wall_s": wall, "cpu_s": cpu, "compile_s": compile_s, "per_sample_s": per_sample,
            "per_condition_s": per_condition, "probes": probes, "speedup": speedup, "write_s": write_s}


def _speedup_and_write(grid, again, usable: int, clock) -> tuple[float, float]:
    """The speed-up of ``usable`` thread workers on this machine now, from the last probe of each class simulated
    again all at once as the generator runs them (``generate._simulate_chunk`` on joblib threads, one sample each:
    a busy machine gives less than the cores), within [1, usable]; and the time [s] per row of writing the rows to
    Parquet as a shard is written (serial, in the parent)."""
    import io

    import joblib
    import pyarrow.parquet as pq

    from .generate import _simulate_chunk
    from .shards import rows_to_table, shard_schema

    if usable > 1 and len(again) > 1:
        t0 = clock()
        done = joblib.Parallel(n_jobs=usable, backend="threading")(
            joblib.delayed(_simulate_chunk)(0, i, [cfg], [labels]) for i, (cfg, labels, _) in enumerate(again))
        parallel = clock() - t0
        serial = sum(t for *_, t in again)
        speedup = min(float(usable), max(1.0, serial / parallel)) if parallel > 0 else 1.0
    else:
        done = [_simulate_chunk(0, i, [cfg], [labels]) for i, (cfg, labels, _) in enumerate(again)]
        speedup = 1.0
    rows = [r for *_, got in done for r in got if r.get("status") == "ok"]
    for k, r in enumerate(rows):  # the columns the shard adds (sample and condition ids, split)
        r.setdefault("sample_id", k)
        r.setdefault("condition_id", k)
        r.setdefault("split", "train")
    if not rows:
        return speedup, 0.0
    rows = (rows * -(-grid.shard_size // len(rows)))[:grid.shard_size]  # one shard's worth: its fixed costs shared
    t0 = clock()
    try:
        pq.write_table(rows_to_table(rows, None, shard_schema(grid)), io.BytesIO())
    except Exception:
        return speedup, 0.0
    return speedup, (clock() - t0) / len(rows)
