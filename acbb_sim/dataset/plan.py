"""The plan of a dataset, before any simulation: conditions, splits and shards (:func:`make_plan`).

The grid's cartesian product becomes numbered conditions (healthy not multiplied by the defect lengths but
repeated ``grid.healthy_copies`` times, the copies numbered after the product), the condition groups are allotted
to splits (stratified by fault class, shuffled with the root seed; a healthy point's copies are groups of their own
where the defect length is a grouping axis, as the lengths of a fault are, allotted after the product's groups),
and each split's samples, in id order, are cut into shards of balanced size. Nothing here depends on ``n_jobs`` or
the backend (:mod:`acbb_sim.dataset.generate` runs the plan).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .grid import GRID_AXES, GridConfig
from .simulate import FAULTS

__all__ = [
    "Condition",
    "Shard",
    "Plan",
    "make_plan",
]


# ----------------------------------------------------------------------------------------------
# Plan


@dataclass(frozen=True)
class Condition:
    """One grid point: an operating condition and a defect, with the split it belongs to."""

    condition_id: int
    speed_rpm: float
    radial_load_n: float
    axial_load_n: float
    fault: str
    defect_length_mm: float
    split: str

    def as_dict(self) -> dict:
        return {"condition_id": self.condition_id, "split": self.split, "speed_rpm": self.speed_rpm,
                "radial_load_n": self.radial_load_n, "axial_load_n": self.axial_load_n, "fault": self.fault,
                "defect_length_mm": self.defect_length_mm}


@dataclass(frozen=True)
class Shard:
    """One Parquet file of a split: its position and the ids of the samples planned in it."""

    split: str
    index: int
    count: int
    sample_ids: tuple[int, ...]

    @property
    def name(self) -> str:
        return f"{self.split}-{self.index:05d}-of-{self.count:05d}.parquet"


@dataclass(frozen=True)
class Plan:
    """The whole dataset, before any simulation: conditions, splits and shards."""

    grid: GridConfig
    conditions: tuple[Condition, ...]
    shards: tuple[Shard, ...]
    notes: tuple[str, ...]

    @property
    def n_samples(self) -> int:
        return len(self.conditions) * self.grid.samples_per_condition

    def split_names(self) -> tuple[str, ...]:
        return self.grid.splits.names


def _conditions(grid: GridConfig) -> tuple[list[tuple], list[int]]:
    """The grid points ``(speed, radial, axial, fault, length)`` in condition order, and each one's copy index.

    The cartesian product first (healthy once per operating point, copy 0), then the further copies of the healthy
    points (``grid.healthy_copies`` > 1), copy by copy: the conditions of the product keep their ids, and so their
    samples, whatever the number of copies."""
    g = grid.grid
    out = []
    for speed in g.speed_rpm:
        for radial in g.radial_load_n:
            for axial in g.axial_load_n:
                for fault in g.fault:
                    for length in (g.defect_length_mm if fault != "healthy" else (0.0,)):
                        out.append((speed, radial, axial, fault, length))
    healthy = [p for p in out if p[3] == "healthy"]
    copy = [0] * len(out)
    for k in range(1, g.healthy_copies):
        out += healthy
        copy += [k] * len(healthy)
    return out, copy


def _allocate(n: int, fractions: np.ndarray, so_far: np.ndarray) -> np.ndarray:
    """Split n groups by fractions: largest remainder, ties to the split with the fewest groups so far
    (so small classes spread over the splits); every split gets one when n allows."""
    exact = n * fractions
    counts = np.floor(exact).astype(int)
    order = sorted(range(len(fractions)), key=lambda s: (-(exact[s] - counts[s]), so_far[s], s))
    counts[order[: n - counts.sum()]] += 1
    if n >= len(fractions):
        for s in range(len(fractions)):
            if counts[s] == 0:
                donor = int(np.argmax(counts))
                counts[donor] -= 1
                counts[s] += 1
    return counts


def _assign_splits(grid: GridConfig, points: list[tuple], copy: list[int]) -> tuple[list[str], list[str]]:
    names = grid.splits.names
    fractions = np.array([f for _, f in grid.splits.fractions])
    pos = [GRID_AXES.index(a) for a in grid.splits.group_by]
    by_length = "defect_length_mm" in grid.splits.group_by  # a healthy point's copies stand where lengths do
    groups: dict[tuple, list[int]] = {}
    for i, p in enumerate(points):
        key = tuple(p[j] for j in pos) + ((copy[i],) if by_length and copy[i] else ())
        groups.setdefault(key, []).append(i)
    keys = list(groups)
    by_fault = "fault" in grid.splits.group_by
    fault_pos = grid.splits.group_by.index("fault") if by_fault else None
    strata: dict[str, list[tuple]] = {}
    copies = "healthy copies"  # allotted last, so the product's groups keep the splits they have without copies
    for k in keys:
        stratum = copies if len(k) > len(pos) else k[fault_pos] if by_fault else "all"
        strata.setdefault(stratum, []).append(k)
    rng = np.random.default_rng(np.random.SeedSequence(grid.seed))  # the root stream: only the split shuffle
    split_of = [""] * len(points)
    so_far = np.zeros(len(names), dtype=int)
    notes = []
    for stratum in sorted(strata, key=["all", *FAULTS, copies].index):
        members = strata[stratum]
        counts = _allocate(len(members), fractions, so_far)
        so_far += counts
        perm = rng.permutation(len(members))
        bounds = np.concatenate([[0], np.cumsum(counts)])
        for s, name in enumerate(names):
            for m in perm[bounds[s]:bounds[s + 1]]:
                for i in groups[members[m]]:
                    split_of[i] = name
        missing = [name for name, c in zip(names, counts, strict=True) if c == 0]
        if missing and stratum != copies:  # the copies add to a class present already
            what = f"class {stratum!r}" if by_fault else "the grid"
            notes.append(f"{what} has {len(members)} condition group(s), too few for {len(names)} splits; "
                         f"it is absent from: {', '.join(missing)}")
    return split_of, notes


PLAN_BYTES_PER_SAMPLE = 200
"""Memory a plan holds per sample while it is built and run [bytes]: its id in a shard tuple and the summaries
(a Python int and its slots, with a margin)."""


def make_plan(grid: GridConfig) -> Plan:
    """Expand a grid into conditions, splits and shards (deterministic; independent of n_jobs).

    Parameters
    ----------
    grid : GridConfig

    Returns
    -------
    Plan
    """
    from .checks import check_memory

    points, copy = _conditions(grid)
    spc = grid.samples_per_condition
    n = len(points) * spc  # before any list of them is built: a plan of 1e8 samples is refused, not swapped
    check_memory(PLAN_BYTES_PER_SAMPLE * n, f"the plan of {n:,} samples ({len(points):,} conditions x {spc:,})",
                 "split the grid into several datasets (fewer conditions or samples_per_condition each)")
    split_of, notes = _assign_splits(grid, points, copy)
    conditions = tuple(Condition(i, *p, split=s) for i, (p, s) in enumerate(zip(points, split_of, strict=True)))
    shards = []
    for name in grid.splits.names:
        ids = [c.condition_id * spc + k for c in conditions if c.split == name for k in range(spc)]
        if not ids:
            notes.append(f"split {name!r} received no conditions and is not written")
            continue
        count = math.ceil(len(ids) / grid.shard_size)
        base, extra = divmod(len(ids), count)  # balanced shards: sizes differ by at most one
        start = 0
        for i in range(count):
            size = base + (1 if i < extra else 0)
            shards.append(Shard(name, i, count, tuple(ids[start:start + size])))
            start += size
    return Plan(grid, conditions, tuple(shards), tuple(notes))
