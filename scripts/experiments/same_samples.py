"""Do two grids simulate the same samples? Compares what every sample of two grids would be simulated from.

    python scripts/experiments/same_samples.py GRID_A GRID_B

For each sample id of the plans (``acbb_sim.dataset.plan.make_plan``, which must have the same conditions), the
``SimulationConfig`` and label columns ``acbb_sim.dataset.sampling.sample_config`` builds: the simulator is
deterministic
in its config (its random streams come from the config's seed), so equal configs give byte-identical signals, and
a grid change that leaves every config equal changes no row's signal. Prints the number of samples that differ, the
first few with the fields that differ, and exits 1 when any does. Nothing is simulated but each condition's
reference fault (the noise floor's scale, ``generate.reference_level_m_s2``).
"""

from __future__ import annotations

import argparse
import dataclasses
import sys


def differing_fields(a, b) -> list[str]:
    """The names of the fields (dataclass configs or dicts) whose values differ."""
    da = dataclasses.asdict(a) if dataclasses.is_dataclass(a) else dict(a)
    db = dataclasses.asdict(b) if dataclasses.is_dataclass(b) else dict(b)
    return sorted(k for k in da.keys() | db.keys() if da.get(k) != db.get(k))


def compare(grid_a, grid_b, show: int = 5) -> tuple[int, int, list[str]]:
    """Samples of two grids compared: ``(n_samples, n_differing, lines describing the first differences)``."""
    from acbb_sim.dataset.grid import load_grid
    from acbb_sim.dataset.plan import make_plan
    from acbb_sim.dataset.sampling import sample_config

    a, b = load_grid(grid_a), load_grid(grid_b)
    pa, pb = make_plan(a), make_plan(b)
    if pa.conditions != pb.conditions or a.samples_per_condition != b.samples_per_condition:
        raise SystemExit(f"{grid_a} and {grid_b} plan other conditions or sample counts: nothing to compare")
    n = len(pa.conditions) * a.samples_per_condition
    differ, lines = 0, []
    for i in range(n):
        (ca, la), (cb, lb) = sample_config(a, pa.conditions, i), sample_config(b, pb.conditions, i)
        fields = differing_fields(ca, cb) + [f"label:{k}" for k in differing_fields(la, lb)]
        if fields:
            differ += 1
            if len(lines) < show:
                lines.append(f"sample {i}: {', '.join(fields)}")
    return n, differ, lines


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("grid_a")
    p.add_argument("grid_b")
    args = p.parse_args(argv)
    n, differ, lines = compare(args.grid_a, args.grid_b)
    print(f"{n} samples, {differ} simulated from other configs")
    for line in lines:
        print("  " + line)
    return 1 if differ else 0


if __name__ == "__main__":
    sys.exit(main())
