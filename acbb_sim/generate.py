"""Dataset generation: grid -> plan of samples -> parallel simulation -> Parquet shards.

One sample is followed from the grid to a row like this:

1. :func:`make_plan` expands the grid (:class:`acbb_sim.grid.GridConfig`) into conditions — one per point of
   the cartesian product, healthy not multiplied by the defect lengths — numbered in grid order
   (``condition_id``), assigns every condition group to one split, and numbers the samples
   ``sample_id = condition_id * samples_per_condition + k``. Each split's samples, in id order, are cut into
   shards of balanced size. Nothing here depends on ``n_jobs`` or the backend.
2. :func:`sample_config` turns one ``sample_id`` into its :class:`~acbb_sim.simulate.SimulationConfig`. The
   sample's simulator seed is ``SeedSequence(seed, spawn_key=(sample_id,)).generate_state(1, uint64)[0] >> 1``
   (63 bits, so it fits Parquet int64 and ``acbb simulate --seed``); each of its randomised options (speed jitter,
   defect angle, SNR, floor, modulation, tones, slip, transfer path, ...) draws from its own stream
   ``SeedSequence(seed, spawn_key=(sample_id, 0, k))``, ``k`` the option's fixed key in
   :data:`acbb_sim.options.OPTIONS`, so adding an option never changes another's draws.
3. Workers (joblib: threads or loky processes locally, or a Dask cluster) simulate chunks of a shard, one thread each;
   the parent assembles each shard in sample order and writes it atomically (temporary name, fsync,
   rename). A rerun skips the shards already on disk, so an interrupted run resumes to the same bytes.
4. ``OUT/dataset_info.json`` (resolved grid, version, schema, counts, completion state, failed samples, shard
   checksums) and ``OUT/README.md`` (a Hugging Face dataset card) describe the folder. The resolved grid is a grid
   file itself (``generate-dataset --grid OUT/dataset_info.json`` rebuilds the folder).
5. A row holds every value of its simulation, so :func:`rebuild_row` (``acbb simulate --from-row``) simulates one
   stored row again from its columns (:func:`config_from_row`) and the grid's bearing (and background), bit for bit.

Checksums: ``dataset_info.json`` lists every finished shard under ``shard_checksums`` (file name -> ``{"sha256",
"bytes"}``: the SHA-256 of the file and its size, taken from the temporary file before it is renamed into place; the
shard's bytes are what they were without it). A rerun (resume) checks every shard on disk against it, in one
streaming pass, and writes again a shard that differs (damaged after it was written) as it does one that is truncated
or not a shard of the grid; a shard with no record (a folder written before the checksums, or a run killed between a
shard and the next rewrite of ``dataset_info.json``) is taken as it is and recorded. The trainer
(``training.data.scan_split``) checks the shards against the list before it reads them; a folder with no list is
read as before.

Splits: the conditions are grouped by ``splits.group_by``; groups are stratified by fault class (when the
fault is part of the grouping), shuffled with ``SeedSequence(seed)`` and allotted to splits by largest
remainder, giving every split at least one group of every class where there are enough groups. So no
condition (group) is in two splits.
"""

from __future__ import annotations

import contextlib
import json
import math
import os
import re
import sys
import time
from collections import Counter
from dataclasses import dataclass
from pathlib import Path
from string import Template

import numpy as np

from . import DATA_FORMAT_VERSION, __version__
from .checks import check_output_folder, folder_lock, held_lock, sha256_file, warn
from .grid import CHANNELS, DATASET_FORMAT, GRID_AXES, GridConfig
from .options import arrow_kind, column_docs, column_options, option, option_rng
from .sensor import random_modes
from .simulate import FAULTS, ROW_COLUMNS, SimulationConfig, simulate_batch

__all__ = [
    "FORMAT",
    "EXTRA_COLUMNS",
    "DatasetFolderError",
    "DiskSpaceError",
    "Condition",
    "Shard",
    "Plan",
    "make_plan",
    "sample_seed",
    "sample_config",
    "load_row",
    "config_from_row",
    "rebuild_row",
    "shard_schema",
    "rows_to_table",
    "write_rows",
    "generate",
    "dry_run",
    "estimate",
]

FORMAT = DATASET_FORMAT  # "acbb-sim dataset"
FORMAT_VERSION = DATA_FORMAT_VERSION  # acbb_sim.DATA_FORMAT_VERSION: bumped whenever a seed's rows change
INFO_FILE = "dataset_info.json"
CARD_FILE = "README.md"
DATA_DIR = "data"
CHUNK_SAMPLES = 8  # samples per worker task: small enough for a smooth progress bar, big enough to be cheap
INFO_EVERY_S = 2.0  # rewrite dataset_info.json at most this often while running
MAX_FAILED_SHARE = 0.1
"""A run in which more than this share of the planned samples failed is marked ``state: failed`` (not
``complete``) and ends in an error (exit status 2): such a dataset is missing whole regions of its grid."""

EXTRA_COLUMNS = ("sample_id", "condition_id", "split", "nominal_speed_rpm")
"""Columns the generator adds to the row schema of :mod:`acbb_sim.simulate`."""

BACKGROUND_COLUMNS = ("background_recording", "background_start_s", "background_speed_ratio",
                      "background_floor_rel")
"""Provenance columns of a grid with a measured ``background`` (hybrid dataset, :mod:`acbb_sim.background`)."""

COLUMN_DOCS = {
    "accel_y_m_s2": "ring acceleration along the radial load (y) [m/s^2], float32 list",
    "accel_x_m_s2": "ring acceleration across the load (x) [m/s^2], float32 list",
    "fs_hz": "sample rate [Hz]",
    "duration_s": "duration [s]",
    "fault": "class label: " + ", ".join(FAULTS),
    "defect_length_mm": "defect length along the rolling direction [mm] (0 for healthy)",
    "speed_rpm": "shaft speed of this sample [rpm] (nominal + jitter)",
    "radial_load_n": "radial load [N]",
    "axial_load_n": "axial load [N]",
    "bearing": "bearing name",
    "model": "dynamic model",
    "seed": "simulator seed: with the other columns, `acbb simulate --from-row DATASET:SAMPLE_ID` rebuilds the row",
    **column_docs(),  # the per-sample options (acbb_sim.options.OPTIONS)
    "bpfo_hz": "ball-pass frequency, outer race [Hz]",
    "bpfi_hz": "ball-pass frequency, inner race [Hz]",
    "bsf_hz": "ball spin frequency [Hz]",
    "ftf_hz": "fundamental train (cage) frequency [Hz]",
    "shaft_hz": "shaft frequency [Hz]",
    "status": "simulation status (always ok in the shards; failures are listed in dataset_info.json)",
    "acbb_sim_version": "package version that simulated the row",
    "sample_id": "sample number, unique in the dataset (condition_id * samples_per_condition + k)",
    "condition_id": "grid point number (order of the grid's cartesian product)",
    "split": "split of the sample's condition",
    "nominal_speed_rpm": "grid speed of the condition [rpm]",
    "background_recording": "hybrid datasets: the measured healthy recording under the sample (<file>:<signal_key>, "
                            "listed with its checksum in dataset_info.json grid.background)",
    "background_start_s": "hybrid datasets: where the background read starts in the recording's file [s] (a "
                          "warped segment's first 64 output samples are filter margin, cut)",
    "background_speed_ratio": "hybrid datasets: sample speed / recording speed, the time warp of the segment [-] "
                              "(1: used as recorded)",
    "background_floor_rel": "hybrid datasets: the segment's RMS as a share of the grid's reference fault's at this "
                            "condition [-] (null: a healthy sample, the background alone)",
}

LICENSE = "mit"
"""The license of the generated data: the project's (MIT, ``LICENSE``), as a Hugging Face license id."""
HOMEPAGE = "https://github.com/acbb-sim/acbb-sim"
CITATION = """\
@article{qin2020fault,
  author  = {Qin, Yi and Li, Chen and Cao, Fenfen and Chen, Haizhou},
  title   = {A fault dynamic model of high-speed angular contact ball bearings},
  journal = {Mechanism and Machine Theory},
  volume  = {143},
  pages   = {103627},
  year    = {2020},
  doi     = {10.1016/j.mechmachtheory.2019.103627}
}
@software{acbb_sim,
  author  = {{acbb-sim contributors}},
  title   = {acbb-sim: physics-based synthetic vibration data for high-speed angular contact ball bearing fault
             diagnosis},
  version = {$version},
  url     = {https://github.com/acbb-sim/acbb-sim},
  license = {MIT}
}"""
"""BibTeX of the model the data comes from and of this package (``$version``: the package version)."""
TASK_CATEGORIES = ("tabular-classification", "tabular-regression")
"""Hugging Face task categories: the fault class from a row, and the defect size (``defect_length_mm``). The Hub's
list has no time-series classification category; the card's tags say ``time-series-classification``."""

_STRING_COLUMNS = {"fault", "bearing", "model", "status", "acbb_sim_version", "split", "background_recording"}
_INT_COLUMNS = {"seed", "sample_id", "condition_id"}
_KNOWN_COLUMNS = {*ROW_COLUMNS, *EXTRA_COLUMNS, *BACKGROUND_COLUMNS}


class DatasetFolderError(ValueError):
    """The output folder cannot be used as asked (different grid, foreign content, ...)."""


SHARD_NAME = re.compile(r"^[a-z][a-z0-9_]*-\d{5}-of-\d{5}\.parquet$")
"""The name of a shard (``Shard.name``) of any split and shard count: what the generator may remove from
``data/`` (a user's other files there are left alone)."""
TEMPORARY_NAME = re.compile(r"^\..+\.tmp-\d+$")
"""The temporary name of a file being written (``_atomic_write_bytes``), left behind by a run that was killed."""


class GenerationFailedError(ValueError):
    """More than ``MAX_FAILED_SHARE`` of the samples failed; the folder's state is ``failed``."""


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


def _conditions(grid: GridConfig) -> list[tuple]:
    g = grid.grid
    out = []
    for speed in g.speed_rpm:
        for radial in g.radial_load_n:
            for axial in g.axial_load_n:
                for fault in g.fault:
                    for length in (g.defect_length_mm if fault != "healthy" else (0.0,)):
                        out.append((speed, radial, axial, fault, length))
    return out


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


def _assign_splits(grid: GridConfig, points: list[tuple]) -> tuple[list[str], list[str]]:
    names = grid.splits.names
    fractions = np.array([f for _, f in grid.splits.fractions])
    pos = [GRID_AXES.index(a) for a in grid.splits.group_by]
    groups: dict[tuple, list[int]] = {}
    for i, p in enumerate(points):
        groups.setdefault(tuple(p[j] for j in pos), []).append(i)
    keys = list(groups)
    by_fault = "fault" in grid.splits.group_by
    fault_pos = grid.splits.group_by.index("fault") if by_fault else None
    strata: dict[str, list[tuple]] = {}
    for k in keys:
        strata.setdefault(k[fault_pos] if by_fault else "all", []).append(k)
    rng = np.random.default_rng(np.random.SeedSequence(grid.seed))  # the root stream: only the split shuffle
    split_of = [""] * len(points)
    so_far = np.zeros(len(names), dtype=int)
    notes = []
    for stratum in sorted(strata, key=lambda s: FAULTS.index(s) if s in FAULTS else -1):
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
        if missing:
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

    points = _conditions(grid)
    spc = grid.samples_per_condition
    n = len(points) * spc  # before any list of them is built: a plan of 1e8 samples is refused, not swapped
    check_memory(PLAN_BYTES_PER_SAMPLE * n, f"the plan of {n:,} samples ({len(points):,} conditions x {spc:,})",
                 "split the grid into several datasets (fewer conditions or samples_per_condition each)")
    split_of, notes = _assign_splits(grid, points)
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


# ----------------------------------------------------------------------------------------------
# One sample


def sample_seed(root_seed: int, sample_id: int) -> int:
    """The simulator seed of a sample: 63 bits of ``SeedSequence(root_seed, spawn_key=(sample_id,))``."""
    state = np.random.SeedSequence(root_seed, spawn_key=(sample_id,)).generate_state(1, np.uint64)[0]
    return int(state >> np.uint64(1))


_REFERENCE_LEVELS: dict = {}


def reference_level_m_s2(grid: GridConfig, speed_rpm: float, radial_load_n: float, axial_load_n: float) -> float:
    """RMS [m/s^2] of the grid's reference fault at one condition: the level ``noise.floor_rel`` is relative to.

    The reference is a noiseless outer-race defect of the geometric mean of the grid's defect lengths (the
    grid's width, depth, excitation, cap and angle), 8 shaft revolutions (at least 0.05 s) at the grid's ``fs_hz``,
    seen through one mode at the geometric centre of the transfer-path frequency range (damping at its middle;
    no path when the grid has none), seed 0. It follows the machine: at 51.2 kHz the simulated OR level of a
    6205 grows 5.5x from 600 to 1797 rpm, at 12 kHz 2.2x (``scripts/realism_levels.py``), so a floor fixed in
    m/s^2 buries faults at one speed and not at another. Deterministic; cached per process.
    """
    from .sensor import Mode
    from .simulate import simulate

    key = (grid.fingerprint(), float(speed_rpm), float(radial_load_n), float(axial_load_n))
    if key not in _REFERENCE_LEVELS:
        tp, d = grid.transfer_path, grid.defect
        lengths = [v for v in grid.grid.defect_length_mm if v > 0] or [0.3]
        modes = (Mode(math.sqrt(tp.frequency_hz.low * tp.frequency_hz.high),
                      0.5 * (tp.damping_ratio.low + tp.damping_ratio.high)),) if tp.enabled else ()
        cfg = SimulationConfig(
            bearing=grid.bearing, speed_rpm=float(speed_rpm), radial_load_n=float(radial_load_n),
            axial_load_n=float(axial_load_n), fault="outer_race",
            defect_length_mm=float(np.exp(np.mean(np.log(lengths)))), defect_width_mm=d.width_mm,
            defect_depth_mm=d.depth_mm, excitation=d.excitation, cap=d.cap, coupling=d.coupling,
            defect_angle_deg=0.5 * (d.angle_deg.low + d.angle_deg.high), model=grid.model,
            duration_s=max(0.05, 8 * 60.0 / speed_rpm), fs_hz=grid.signal.fs_hz, transfer_modes=modes, seed=0,
            race_control=grid.solver.race_control, gyro_sign=grid.solver.gyro_sign,
            steps_per_transit=grid.solver.steps_per_transit, settle_s=grid.solver.settle_s,
            channels=("accel_y_m_s2",))
        x = np.asarray(simulate(cfg)["accel_y_m_s2"], dtype=np.float64)
        _REFERENCE_LEVELS[key] = float(x.std())
    return _REFERENCE_LEVELS[key]


FAULT_LINE_HARMONICS = 3  # the harmonics of each fault frequency an envelope diagnosis reads (envelope_diagnosis)


def fault_line_orders(bearing, speed_rpm: float, n_harmonics: int = FAULT_LINE_HARMONICS) -> np.ndarray:
    """Orders of the fault lines of a bearing: 1..n_harmonics x BPFO, BPFI and 2xBSF over the shaft rate, shape
    (3 n_harmonics,) [-]. Textbook kinematics at the free contact angle (``kinematic_frequencies``; Harris & Kotzalas
    2007, Sec. 1.4): the lines the floor's interference keeps clear of (``interference.clear_orders``)."""
    from .kinematics import kinematic_frequencies

    f = kinematic_frequencies(bearing, speed_rpm)
    base = np.array([f["bpfo"], f["bpfi"], f["two_bsf"]]) / f["shaft"]  # (3,)
    return (np.arange(1, n_harmonics + 1)[:, None] * base[None, :]).ravel()


def min_distance(orders: np.ndarray, lines: np.ndarray) -> float:
    """Smallest |order - line| over ``orders (k,)`` and ``lines (m,)`` [shaft orders]."""
    return float(np.min(np.abs(np.asarray(orders)[:, None] - np.asarray(lines)[None, :])))


def sample_config(grid: GridConfig, conditions: tuple[Condition, ...], sample_id: int) -> tuple[SimulationConfig, dict]:
    """The simulation of one sample and the label columns the generator adds to its row.

    Parameters
    ----------
    grid : GridConfig
    conditions : tuple of Condition
        ``Plan.conditions``.
    sample_id : int
        ``condition_id * samples_per_condition + k``.

    Returns
    -------
    config : SimulationConfig
    labels : dict
        ``sample_id``, ``condition_id``, ``split``, ``nominal_speed_rpm`` (and a hybrid grid's background columns).
    """
    cond = conditions[sample_id // grid.samples_per_condition]

    def rng(name: str) -> np.random.Generator:  # the option's own stream
        return option_rng(grid.seed, sample_id, option(name))

    values = {}  # the SimulationConfig fields of the option columns
    for o in column_options():
        v = getattr(getattr(grid, o.section), o.key)
        if o.draw == "fixed" and o.column_kind != "modes":
            values[o.attr] = v
        elif o.draw == "uniform":  # a Range, or None: the column's off value
            values[o.attr] = o.off if v is None else float(v.draw(rng(o.name).random()))
    jitter = grid.variation.speed_jitter_rpm
    speed = cond.speed_rpm + jitter * (2.0 * rng("variation.speed_jitter_rpm").random() - 1.0)
    if grid.noise.floor_rel is not None:  # the floor as a share of the reference fault at this condition
        values["noise_rms_m_s2"] = float(grid.noise.floor_rel.draw(rng("noise.floor_rel").random())) \
            * reference_level_m_s2(grid, cond.speed_rpm, cond.radial_load_n, cond.axial_load_n)
    tp = grid.transfer_path
    values["transfer_modes"] = random_modes(rng("transfer_path.enabled"), tp.n_modes, (tp.frequency_hz.low,
                                            tp.frequency_hz.high), (tp.damping_ratio.low, tp.damping_ratio.high)) \
        if tp.enabled else ()
    values["tones"] = _tones(grid, sample_id, speed)
    itf = grid.interference
    if itf.clear_orders > 0:  # after the draws: clearing changes values, never a stream
        lines = fault_line_orders(grid.bearing, speed)
        orders = np.array([2.0, 4.0]) * itf.line_hz / (speed / 60.0)
        if values["line_am"] and min_distance(orders, lines) < itf.clear_orders:
            values["line_am"] = 0.0
        values["tones"] = tuple(t for t in values["tones"]
                                if min_distance(np.array([t[0] / (speed / 60.0)]), lines) >= itf.clear_orders)
    config = SimulationConfig(
        bearing=grid.bearing, speed_rpm=float(speed), radial_load_n=cond.radial_load_n,
        axial_load_n=cond.axial_load_n, fault=cond.fault, defect_length_mm=cond.defect_length_mm, model=grid.model,
        duration_s=grid.signal.duration_s, fs_hz=grid.signal.fs_hz, seed=sample_seed(grid.seed, sample_id),
        channels=grid.signal.channels, **values)
    labels = {"sample_id": sample_id, "condition_id": cond.condition_id, "split": cond.split,
              "nominal_speed_rpm": cond.speed_rpm}
    if grid.background is not None:
        labels |= _background_labels(grid, cond, sample_id, float(speed))
    return config, labels


def _tones(grid: GridConfig, sample_id: int, speed_rpm: float) -> tuple[tuple[float, float], ...]:
    """The floor's AM tones of a sample, ``((frequency_hz, depth), ...)``: the random tones (count, frequencies and
    depths, each from its option's stream), then the mains and the shaft harmonics (their depths likewise)."""
    itf = grid.interference

    def rng(key: str) -> np.random.Generator:
        return option_rng(grid.seed, sample_id, option(f"interference.{key}"))

    tones = ()
    if itf.tone_count is not None:
        k = int(rng("tone_count").integers(itf.tone_count[0], itf.tone_count[1], endpoint=True))
        f = np.exp(rng("tone_hz").uniform(math.log(itf.tone_hz.low), math.log(itf.tone_hz.high), size=k))
        depth = rng("tone_am").uniform(itf.tone_am.low, itf.tone_am.high, size=k)
        tones = tuple((float(a), float(b)) for a, b in zip(f, depth, strict=True))
    if itf.line_harmonics:
        depth = rng("line_harmonic_am").uniform(itf.line_harmonic_am.low, itf.line_harmonic_am.high,
                                                size=len(itf.line_harmonics))
        tones += tuple((float(h * itf.line_hz), float(b)) for h, b in zip(itf.line_harmonics, depth, strict=True))
    if itf.shaft_harmonics:
        depth = rng("shaft_harmonic_am").uniform(itf.shaft_harmonic_am.low, itf.shaft_harmonic_am.high,
                                                 size=len(itf.shaft_harmonics))
        tones += tuple((float(h * speed_rpm / 60.0), float(b)) for h, b in zip(itf.shaft_harmonics, depth,
                                                                              strict=True))
    return tones


def _background_labels(grid: GridConfig, cond: Condition, sample_id: int, speed_rpm: float) -> dict:
    """A hybrid sample's background draw, from its own stream ``SeedSequence(seed, spawn_key=(i, 1))`` (so the
    other draws of the sample are those of the same grid without a background): the provenance columns, and under
    ``_mix`` what the worker needs to lay the simulated signal on the segment (``_simulate_chunk``)."""
    from .background import draw

    bg = grid.background
    rng = np.random.default_rng(np.random.SeedSequence(grid.seed, spawn_key=(sample_id, 1)))
    d = draw(rng, bg.recordings, speed_rpm, grid.signal.duration_s, grid.signal.fs_hz, bg.speed_tolerance,
             bg.order_resample, bg.floor_rel)
    return _background_columns(grid, cond, d)


def _background_columns(grid: GridConfig, cond: Condition, d) -> dict:
    """The provenance columns and the ``_mix`` spec of a background draw ``d`` (``background.Draw``)."""
    bg = grid.background
    add = cond.fault != "healthy" or bg.healthy_bearing
    reference = reference_level_m_s2(grid, cond.speed_rpm, cond.radial_load_n, cond.axial_load_n) if add else 1.0
    return {"background_recording": bg.recordings[d.index].name, "background_start_s": d.start_s,
            "background_speed_ratio": d.ratio, "background_floor_rel": d.floor_rel if add else None,
            "_mix": {"recording": bg.recordings[d.index], "draw": d, "n_samples": grid.signal.n_samples,
                     "fs_hz": grid.signal.fs_hz, "channel": grid.signal.channels[0], "reference_rms": reference,
                     "units_scale": bg.units_scale, "add_simulated": add}}


def _lay_on_background(row: dict, mix_spec: dict) -> None:
    """Replace the row's channel by the simulated signal laid on its background segment (in place)."""
    from .background import mix, segment

    if row.get("status") != "ok":
        return
    m = mix_spec
    seg = segment(m["recording"], m["draw"], m["n_samples"], m["fs_hz"]) * m["units_scale"]
    x = np.asarray(row[m["channel"]], dtype=np.float64)
    row[m["channel"]] = mix(x, seg, m["draw"].floor_rel, m["reference_rms"], m["add_simulated"]).astype(np.float32)


def _failed_row(cfg: SimulationConfig, status: str) -> dict:
    return {"fault": cfg.fault, "seed": cfg.seed, "status": status[:300]}


def _simulate_chunk(shard_pos: int, chunk_pos: int, configs: list, labels: list) -> tuple[int, int, list[dict]]:
    """Worker task: simulate a chunk in the calling thread (the workers are the parallelism; the compiled
    integration releases the GIL, so thread workers run in parallel too); an exception fails only its own sample."""
    try:
        rows = simulate_batch(configs, parallel=False)
    except Exception:  # find the culprit; the others still count
        rows = []
        for cfg in configs:
            try:
                rows.append(simulate_batch([cfg], parallel=False)[0])
            except Exception as exc:
                rows.append(_failed_row(cfg, f"exception: {type(exc).__name__}: {exc}"))
    for k, (row, lab) in enumerate(zip(rows, labels, strict=True)):
        lab = dict(lab)
        mix_spec = lab.pop("_mix", None)
        if mix_spec is not None:
            try:
                _lay_on_background(row, mix_spec)
            except Exception as exc:  # a failed background fails its own sample only
                rows[k] = row = _failed_row(configs[k], f"exception: background: {type(exc).__name__}: {exc}")
        row.update(lab)
    return shard_pos, chunk_pos, rows


# ----------------------------------------------------------------------------------------------
# Rebuilding one row from its columns


def load_row(dataset: str | Path, sample_id: int, where: str = "--from-row",
             real_dir: str | Path | None = None) -> tuple[dict, GridConfig]:
    """One stored row of a dataset folder and the dataset's grid (from its ``dataset_info.json``).

    Parameters
    ----------
    dataset : str or Path
        A folder written by :func:`generate`.
    sample_id : int
        The row's ``sample_id``.
    where : str
        What the errors name (the command-line flag).
    real_dir : str or Path, optional
        The real-data root (``--real-dir``) of a hybrid dataset's background manifest (``grid_from_dict``).

    Returns
    -------
    row : dict
        The row as stored (every column of the shard).
    grid : GridConfig
        The grid of ``dataset_info.json`` (its ``grid``: a grid file's mapping), validated.

    Raises
    ------
    DatasetFolderError
        If ``dataset`` is not a dataset folder of this data format, its grid does not load (a hybrid dataset's
        background manifest or recording is missing: the message names the file), or it holds no row
        ``sample_id`` (unknown id, a failed sample, a shard not written yet).
    """
    import pyarrow.parquet as pq

    from .checks import warn
    from .grid import grid_from_dict
    from .validate import GridError

    folder = Path(dataset)
    info_path = folder / INFO_FILE
    if not info_path.is_file():
        raise DatasetFolderError(f"{where}: {folder} is not an acbb-sim dataset folder (no {INFO_FILE}); give a "
                                 f"folder written by generate-dataset")
    try:
        info = json.loads(info_path.read_text())
        ok = info.get("format") == FORMAT
    except (ValueError, OSError, AttributeError):
        ok = False
    if not ok:
        raise DatasetFolderError(f"{where}: {info_path} is not an acbb-sim dataset description")
    if info.get("format_version") != FORMAT_VERSION:
        raise DatasetFolderError(f"{where}: {folder} was written in data format {info.get('format_version')} "
                                 f"(acbb-sim {info.get('acbb_sim_version')}); this code writes format "
                                 f"{FORMAT_VERSION} and cannot rebuild its rows: rebuild them with the code that "
                                 f"writes format {info.get('format_version')}, or regenerate the dataset")
    try:
        grid = grid_from_dict(info["grid"], real_dir=real_dir)
    except GridError as exc:
        raise DatasetFolderError(f"{where}: the grid in {info_path} does not load: {exc}") from None
    if grid.fingerprint() != info.get("grid_sha256") and info.get("acbb_sim_version") == __version__:
        warn(f"{where}: the grid in {info_path} gives another fingerprint than the dataset's "
             f"({grid.fingerprint()[:12]}... != {str(info.get('grid_sha256'))[:12]}...): the rebuilt row may differ")
    plan = make_plan(grid)
    if not (isinstance(sample_id, int) and 0 <= sample_id < plan.n_samples):
        raise DatasetFolderError(f"{where}: no sample {sample_id} in {folder}: its sample ids are 0 to "
                                 f"{plan.n_samples - 1}")
    failed = {f["sample_id"]: f for f in info.get("failed_samples", [])}
    if sample_id in failed:
        raise DatasetFolderError(f"{where}: sample {sample_id} of {folder} failed when it was generated (status "
                                 f"{failed[sample_id]['status']!r}): it has no signal to rebuild")
    shard = next(s for s in plan.shards if sample_id in s.sample_ids)
    path = folder / DATA_DIR / shard.name
    if not path.is_file():
        raise DatasetFolderError(f"{where}: sample {sample_id} belongs to shard {shard.name}, which {folder} does not "
                                 f"hold yet (state {info.get('state')!r}): rerun generate-dataset to finish it")
    table = pq.read_table(path, filters=[("sample_id", "==", sample_id)])
    if table.num_rows != 1:
        raise DatasetFolderError(f"{where}: {path} holds no row with sample_id {sample_id}")
    return table.to_pylist()[0], grid


def config_from_row(row: dict, grid: GridConfig) -> tuple[SimulationConfig, dict]:
    """The simulation of a stored row and the columns the generator adds, as :func:`sample_config` gave them.

    The row's own columns give the :class:`~acbb_sim.simulate.SimulationConfig`
    (:func:`acbb_sim.simulate.config_from_row`); the grid gives the bearing's definition and, for a hybrid grid, the
    background recording named by ``background_recording`` and the reference level of the row's condition.

    Parameters
    ----------
    row : dict
        A row of a shard of ``grid`` (:func:`load_row`).
    grid : GridConfig

    Returns
    -------
    config : SimulationConfig
    labels : dict
        As :func:`sample_config` returns them (with the ``_mix`` spec of a hybrid row).
    """
    from .background import Draw
    from .simulate import config_from_row as simulation_of

    config = simulation_of(row, grid.bearing)
    labels = {k: row[k] for k in EXTRA_COLUMNS}
    if grid.background is not None:
        names = [r.name for r in grid.background.recordings]
        if row["background_recording"] not in names:
            raise DatasetFolderError(f"the row's background recording {row['background_recording']!r} is not one of "
                                     f"the grid's ({', '.join(names)})")
        cond = Condition(row["condition_id"], row["nominal_speed_rpm"], row["radial_load_n"], row["axial_load_n"],
                         row["fault"], row["defect_length_mm"], row["split"])
        floor_rel = row["background_floor_rel"]  # null: the background alone, the level unused
        d = Draw(names.index(row["background_recording"]), row["background_start_s"],
                 row["background_speed_ratio"], math.nan if floor_rel is None else floor_rel)
        labels |= _background_columns(grid, cond, d)
    return config, labels


def rebuild_row(dataset: str | Path, sample_id: int, where: str = "--from-row",
                real_dir: str | Path | None = None) -> tuple[dict, dict]:
    """Simulate a stored row again from its columns, as the generator did (``acbb simulate --from-row``).

    Parameters
    ----------
    dataset : str or Path
        A folder written by :func:`generate`.
    sample_id : int
        The row's ``sample_id``.
    where : str
        What the errors name.
    real_dir : str or Path, optional
        The real-data root of a hybrid dataset's background manifest (:func:`load_row`).

    Returns
    -------
    rebuilt : dict
        The new row: the row schema of :mod:`acbb_sim.simulate` and the generator's columns; a signal column the
        grid does not keep is None. Its signals equal the stored ones bit for bit.
    stored : dict
        The row as stored.
    """
    stored, grid = load_row(dataset, sample_id, where, real_dir=real_dir)
    config, labels = config_from_row(stored, grid)
    _, _, (row,) = _simulate_chunk(0, 0, [config], [labels])
    for name in set(CHANNELS) - set(grid.signal.channels):
        row[name] = None
    return row, stored


# ----------------------------------------------------------------------------------------------
# Shards


def _columns(grid: GridConfig) -> list[str]:
    dropped = set(CHANNELS) - set(grid.signal.channels)
    return [c for c in ROW_COLUMNS if c not in dropped] + list(EXTRA_COLUMNS) \
        + (list(BACKGROUND_COLUMNS) if grid.background is not None else [])


def _arrow_type(name: str):
    """The Arrow type of a known column (the row's, the generator's extras, the background's); None for another."""
    import pyarrow as pa

    if name.startswith("accel_"):
        return pa.list_(pa.float32())
    kind = arrow_kind(name)  # an option column: by its table entry
    if kind is not None:
        return {"string": pa.string(), "int64": pa.int64(), "bool": pa.bool_(), "float64": pa.float64()}[kind]
    if name in _STRING_COLUMNS:
        return pa.string()
    if name in _INT_COLUMNS:
        return pa.int64()
    if name in _KNOWN_COLUMNS:
        return pa.float64()
    return None


def shard_schema(grid: GridConfig):
    """The Arrow schema of every shard of a grid (the same in all shards, empty ones included)."""
    import pyarrow as pa

    return pa.schema([pa.field(c, _arrow_type(c)) for c in _columns(grid)])


def _rows_schema(rows: list[dict]):
    """The schema of rows that no grid describes (``acbb simulate``): ``ROW_COLUMNS`` by their known types, then any
    other keys of the first row, typed from their values."""
    import pyarrow as pa

    extra = [k for k in (rows[0] if rows else {}) if k not in ROW_COLUMNS]
    return pa.schema([pa.field(c, _arrow_type(c) or pa.array([r.get(c) for r in rows]).type)
                      for c in (*ROW_COLUMNS, *extra)])


def rows_to_table(rows: list[dict], metadata: dict | None = None, schema=None):
    """Rows -> pyarrow Table: the one table builder of the shards and of ``acbb simulate --out``.

    Signals become float32 lists, every other column the type of ``schema`` (a grid's :func:`shard_schema`; None: the
    row columns' known types, see :func:`_rows_schema`); a column a row lacks is null. The key-value metadata is
    ``acbb_sim_version`` and ``metadata`` (values that are not strings as JSON).
    """
    import pyarrow as pa

    schema = _rows_schema(rows) if schema is None else schema
    arrays = []
    for fld in schema:
        values = [r.get(fld.name) for r in rows]
        if fld.name.startswith("accel_") and all(v is not None for v in values):
            signals = [np.asarray(v, dtype=np.float32) for v in values]
            offsets = np.zeros(len(rows) + 1, dtype=np.int32)
            offsets[1:] = np.cumsum([len(v) for v in signals])
            flat = np.concatenate(signals) if signals else np.zeros(0, np.float32)
            arrays.append(pa.ListArray.from_arrays(pa.array(offsets), pa.array(flat, type=pa.float32())))
        else:
            arrays.append(pa.array(values, type=fld.type))
    meta = {"acbb_sim_version": __version__, **(metadata or {})}
    meta = {k: v if isinstance(v, str) else json.dumps(v, sort_keys=True) for k, v in meta.items()}
    return pa.Table.from_arrays(arrays, schema=schema.with_metadata(meta))


def _atomic_write_bytes(path: Path, write, checksum: bool = False) -> dict | None:
    """Write via ``write(file)`` to a hidden temporary name, fsync, then rename over ``path``. With ``checksum``:
    returns ``{"sha256", "bytes"}`` of the file as written, read back before the rename."""
    tmp = path.with_name(f".{path.name}.tmp-{os.getpid()}")
    try:
        with open(tmp, "wb") as f:
            write(f)
            f.flush()
            os.fsync(f.fileno())
        digest = None
        if checksum:
            sha, size = sha256_file(tmp)
            digest = {"sha256": sha, "bytes": size}
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(OSError):
            tmp.unlink()
        raise
    return digest


def _atomic_write_text(path: Path, text: str) -> None:
    _atomic_write_bytes(path, lambda f: f.write(text.encode()))


def write_rows(path, rows: list[dict], metadata: dict | None = None) -> None:
    """Write simulated rows (``acbb simulate --out``) to one Parquet file, through the shards' atomic writer
    (``_atomic_write_bytes``: a temporary name, fsync, then rename; removed on failure)."""
    import pyarrow.parquet as pq

    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    table = rows_to_table(rows, metadata)
    _atomic_write_bytes(path, lambda f: pq.write_table(table, f))


def stored_schema(grid: GridConfig):
    """The Arrow schema as a reader sees it in the Parquet shards (list items are named ``element`` there, not
    ``item`` as in :func:`shard_schema`): what the card's type column and ``dataset_info.json`` show."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    buf = pa.BufferOutputStream()
    pq.write_table(shard_schema(grid).empty_table(), buf)
    return pq.read_schema(pa.BufferReader(buf.getvalue())).remove_metadata()


def _dataset_meta(plan: Plan) -> dict:
    """The dataset-level description stored in every shard's schema metadata (``acbb_dataset``): the same in all
    shards and in every state of the run (``acbb_shard`` holds each shard's own summary)."""
    grid = plan.grid
    return {"format": FORMAT, "format_version": FORMAT_VERSION, "dataset_id": grid.dataset_id,
            "description": grid.description, "acbb_sim_version": __version__, "grid_sha256": grid.fingerprint(),
            "license": LICENSE, "homepage": HOMEPAGE, "citation": Template(CITATION).substitute(version=__version__),
            "labels": {"fault": list(FAULTS)}, "samples_planned": plan.n_samples,
            "splits": {name: sum(len(s.sample_ids) for s in plan.shards if s.split == name)
                       for name in plan.split_names() if any(s.split == name for s in plan.shards)},
            "shards": [s.name for s in plan.shards]}


def _write_shard(path: Path, plan: Plan, shard: Shard, rows: list[dict]) -> dict:
    import pyarrow.parquet as pq

    grid = plan.grid
    ok = [r for r in rows if r.get("status") == "ok"]
    failed = [{"sample_id": r["sample_id"], "condition_id": r["condition_id"], "split": r["split"],
               "fault": r["fault"], "seed": r["seed"], "status": r["status"]} for r in rows if r.get("status") != "ok"]
    summary = {
        "dataset_id": grid.dataset_id, "grid_sha256": grid.fingerprint(), "acbb_sim_version": __version__,
        "file": shard.name, "split": shard.split, "shard_index": shard.index, "shard_count": shard.count,
        "sample_ids": list(shard.sample_ids), "n_rows": len(ok),
        "counts_by_fault": {f: n for f, n in sorted(Counter(r["fault"] for r in ok).items())},
        "failed_samples": failed,
    }
    table = rows_to_table(ok, {"acbb_dataset": _dataset_meta(plan), "acbb_shard": summary,
                               "acbb_grid": grid.to_dict()}, shard_schema(grid))  # acbb_sim_version: added there
    # Dictionary encoding only for the label strings: on float signals it costs ~50 % more disk for nothing.
    labels = [f.name for f in table.schema if str(f.type) == "string"]
    checksum = _atomic_write_bytes(path, lambda f: pq.write_table(table, f, use_dictionary=labels), checksum=True)
    return {**summary, "checksum": checksum}  # the checksum: for dataset_info.json, not in the shard


def _read_summary(path: Path, fingerprint: str, shard: Shard) -> dict | None:
    """The summary of a finished shard, or None if the file is not a complete shard of this grid."""
    import pyarrow.parquet as pq

    try:
        meta = pq.read_schema(path).metadata or {}
        summary = json.loads(meta[b"acbb_shard"] if b"acbb_shard" in meta else meta[b"acbb_dataset"])  # or older
    except Exception:
        return None
    if summary.get("grid_sha256") != fingerprint or summary.get("sample_ids") != list(shard.sample_ids):
        return None
    return summary


# ----------------------------------------------------------------------------------------------
# Folder description


def _info(plan: Plan, summaries: dict[str, dict], state: str) -> dict:
    grid = plan.grid
    spc = grid.samples_per_condition
    splits = {}
    for name in plan.split_names():
        shards = [s for s in plan.shards if s.split == name]
        if not shards:
            continue
        done = [summaries[s.name] for s in shards if s.name in summaries]
        counts = Counter()
        for d in done:
            counts.update(d["counts_by_fault"])
        conds = [c for c in plan.conditions if c.split == name]
        splits[name] = {
            "conditions": len(conds),
            "samples_planned": len(conds) * spc,
            "samples_planned_by_fault": dict(sorted(Counter(c.fault for c in conds for _ in range(spc)).items())),
            "samples_written": sum(d["n_rows"] for d in done),
            "counts_by_fault": dict(sorted(counts.items())),
            "shards": [s.name for s in shards],
        }
    failed = sorted((f for d in summaries.values() for f in d["failed_samples"]), key=lambda f: f["sample_id"])
    total = Counter()
    for s in splits.values():
        total.update(s["counts_by_fault"])
    return {
        "format": FORMAT,
        "format_version": FORMAT_VERSION,
        "dataset_id": grid.dataset_id,
        "description": grid.description,
        "acbb_sim_version": __version__,
        "grid_sha256": grid.fingerprint(),
        "state": state,
        "progress": {"shards_total": len(plan.shards), "shards_done": len(summaries),
                     "samples_planned": plan.n_samples,
                     "samples_written": sum(d["n_rows"] for d in summaries.values()),
                     "samples_failed": len(failed)},
        "counts_by_fault": dict(sorted(total.items())),
        "splits": splits,
        # SHA-256 and size of each finished shard: checked by a rerun and by the trainer before they read it
        "shard_checksums": {s.name: summaries[s.name]["checksum"] for s in plan.shards
                            if "checksum" in summaries.get(s.name, {})},
        "failed_samples": failed,
        "schema": [{"name": f.name, "type": str(f.type), "description": COLUMN_DOCS.get(f.name, "")}
                   for f in stored_schema(grid)],
        "seeding": "sample i: simulator seed = SeedSequence(seed, spawn_key=(i,)).generate_state(1, uint64)[0] >> 1; "
                   "each randomised option from SeedSequence(seed, spawn_key=(i, 0, k)), k its stream in "
                   "acbb_sim.options.OPTIONS; a background segment "
                   "(hybrid grids) from SeedSequence(seed, spawn_key=(i, 1)); split shuffle from SeedSequence(seed)",
        "notes": list(plan.notes),
        "conditions": [c.as_dict() for c in plan.conditions],
        "grid": grid.to_dict(),
        # the training keys the grid recommends (its realism profile's and its own `training:`), which
        # `acbb train` applies under --config and --set
        "training": dict(grid.training),
    }


def _size_category(n: int) -> str:
    for limit, label in ((1_000, "n<1K"), (10_000, "1K<n<10K"), (100_000, "10K<n<100K"),
                         (1_000_000, "100K<n<1M"), (10_000_000, "1M<n<10M")):
        if n < limit:
            return label
    return "10M<n<100M"


_CARD = Template("""\
---
$front_matter---

# $dataset_id

Synthetic vibration of a ball bearing ($bearing, model `$model`) simulated with
acbb-sim $version, the physics-based fault model of Qin, Li, Cao & Chen,
*A fault dynamic model of high-speed angular contact ball bearings*, Mechanism and Machine Theory 143 (2020)
103627, with the paper's errors corrected.

$description

State: **$state** ($shards_done of $shards_total shards, $written of $planned samples written, $failed failed).

## Contents

One row per sample: the signals $channels at $fs_hz Hz for $duration_s s, the class label `fault`
(healthy, outer_race, inner_race, ball), the defect and the operating condition, and the characteristic
frequencies. Splits are assigned by condition (grouped by $group_by), so no condition appears in two splits.

| split | conditions | $fault_header |
|---|---|$fault_rule
$count_rows

$notes
## Loading

```python
import datasets
ds = datasets.load_dataset("path/to/this/folder")  # the card's features: `fault` a ClassLabel (0-3, named)
raw = datasets.load_dataset("parquet", data_dir="path/to/this/folder")  # the shards alone: `fault` as text

import pandas as pd
train = pd.read_parquet("path/to/this/folder/data", filters=[("split", "==", "train")])
```

## Columns

| column | type | meaning |
|---|---|---|
$column_rows

`fault` is stored as text; the front matter above declares it a `ClassLabel` ($class_names, in this order), so
`datasets.load_dataset("path/to/this/folder")` (the first form above) gives it as integers 0-3 with those names.

## Uses and limitations

Intended uses: training and testing fault classifiers (`fault`) and defect-size regressors (`defect_length_mm`)
before, or beside, measured data; studying what a model learns from physics that is known exactly (every row's
parameters are in its columns); teaching and benchmarking signal-processing methods (envelope analysis) against
ground truth.

Limitations: the signals are simulated, not measured. The model is a rigid inner ring on quasi-static balls with a
geometric defect drop; it has no housing or shaft dynamics beyond the random damped modes of the transfer path, no
lubricant film, no wear or spall growth, no thermal effects, and one defect per bearing. Noise, modulation and
transfer path are statistical stand-ins chosen by the grid, not a model of any particular machine, so absolute
levels and the accuracy a model reaches here say little about real recordings: score a model on measured data
(`acbb benchmark`) before trusting it. A dataset made without a noise floor (`noise.rms_m_s2` / `floor_rel` or
`realism: standard`) has healthy rows of near-zero level, separable by level alone. Not intended for safety-critical
decisions about a real machine.

## License

The data is released under the MIT license, the license of acbb-sim ($homepage).

## Citation

The physics is that of Qin, Li, Cao & Chen (2020), corrected; please cite the paper and acbb-sim:

```bibtex
$citation
```

## Reproducing

Every row holds every value that was drawn or set for it (its simulator `seed`, speed, defect angle, noise,
modulation, transfer path, solver settings), so

```bash
acbb simulate --from-row path/to/this/folder:SAMPLE_ID --out row.parquet
```

rebuilds any row bit for bit from its columns and the bearing's definition in `dataset_info.json` (a hybrid row
also reads its background recording, at the path listed there). The whole dataset is rebuilt bit for bit by
`generate-dataset --grid path/to/this/folder/dataset_info.json --out OUT` (the `grid` it holds is a grid file, of
grid SHA-256 `$grid_sha256`) with acbb-sim $version, whatever `--n-jobs` or backend.
""")


def _card(plan: Plan, info: dict) -> str:
    import yaml

    grid = plan.grid
    splits = info["splits"]
    front = {
        "pretty_name": f"acbb-sim {grid.dataset_id}",
        "license": LICENSE,
        "task_categories": list(TASK_CATEGORIES),
        "tags": ["synthetic", "vibration", "bearing", "fault-diagnosis", "time-series", "time-series-classification"],
        "size_categories": [_size_category(plan.n_samples)],
        "dataset_info": {"features": _card_features(grid)},
        "configs": [{"config_name": "default",
                     "data_files": [{"split": name, "path": f"{DATA_DIR}/{name}-*"} for name in splits]}],
    }
    faults = [f for f in FAULTS if f in grid.grid.fault]
    rows = []
    for name, s in splits.items():
        cells = " | ".join(str(s["counts_by_fault"].get(f, 0)) for f in faults)
        rows.append(f"| {name} | {s['conditions']} | {cells} |")
    notes = "".join(f"Note: {n}\n\n" for n in plan.notes)
    columns = "\n".join(f"| `{c['name']}` | {_cell(c['type'])} | {_cell(c['description'])} |"
                        for c in info["schema"])
    prog = info["progress"]
    return _CARD.substitute(
        front_matter=yaml.safe_dump(front, sort_keys=False), dataset_id=grid.dataset_id,
        bearing=grid.bearing.name, model=grid.model, version=__version__,
        description=grid.description.strip(), state=info["state"], shards_done=prog["shards_done"],
        shards_total=prog["shards_total"], written=prog["samples_written"], planned=prog["samples_planned"],
        failed=prog["samples_failed"], channels=", ".join(f"`{c}`" for c in grid.signal.channels),
        fs_hz=f"{grid.signal.fs_hz:g}", duration_s=f"{grid.signal.duration_s:g}",
        group_by=", ".join(grid.splits.group_by), fault_header=" | ".join(faults),
        fault_rule="---|" * len(faults), count_rows="\n".join(rows), notes=notes, column_rows=columns,
        class_names=", ".join(f"`{f}`" for f in FAULTS), homepage=HOMEPAGE,
        citation=Template(CITATION).substitute(version=__version__), grid_sha256=grid.fingerprint())


def _cell(text: str) -> str:
    """Text for one Markdown table cell: a ``|`` would end the cell."""
    return str(text).replace("|", "\\|").replace("\n", " ")


def _card_features(grid: GridConfig) -> list[dict]:
    """The card's ``dataset_info.features`` (Hugging Face YAML form), one per shard column: ``fault`` a
    ``ClassLabel`` of ``FAULTS`` in their order, the signals lists of float32, the rest their Arrow type."""
    import pyarrow as pa

    dtype = {pa.string(): "string", pa.int64(): "int64", pa.float64(): "float64", pa.float32(): "float32",
             pa.bool_(): "bool"}
    out = []
    for f in shard_schema(grid):
        if f.name == "fault":
            out.append({"name": f.name, "dtype": {"class_label": {"names": {str(i): n for i, n in enumerate(FAULTS)}}}})
        elif pa.types.is_list(f.type):
            out.append({"name": f.name, "list": dtype[f.type.value_type]})
        else:
            out.append({"name": f.name, "dtype": dtype[f.type]})
    return out


def _background_card(grid: GridConfig) -> str:
    """The card's section on a hybrid dataset's measured background: the protocol and every recording."""
    bg = grid.background
    if bg is None:
        return ""
    rows = "\n".join(f"| `{r.name}` | {r.speed_rpm:g} | {r.fs_hz:g} | {r.start_s:.4g}-{r.end_s:.4g} | `{r.sha256}` |"
                      for r in bg.recordings)
    return f"""
## Measured background (hybrid dataset)

Every sample lies on a segment of a measured healthy recording of manifest `{Path(bg.manifest).name}` (unit
{bg.units}), warped in time to the sample's speed{'' if bg.order_resample else ' (off: segments used as recorded)'},
with the simulated bearing vibration added so that the segment's RMS is {bg.floor_rel.low:g} to {bg.floor_rel.high:g}
times that of the grid's reference fault at the sample's condition. Healthy samples are the
segment alone{' plus the simulated healthy bearing' if bg.healthy_bearing else ''}. The columns `background_*`
say which recording, where, and at what level (`acbb simulate --from-row` rebuilds a whole row while these files are
at the paths listed in `dataset_info.json`). A model trained on this dataset must
not be scored on these time ranges of these files (`acbb benchmark` refuses):

| recording | speed [rpm] | fs [Hz] | time range [s] | SHA-256 of the file |
|---|---|---|---|---|
{rows}
"""


def _write_description(out: Path, plan: Plan, summaries: dict, state: str) -> dict:
    info = _info(plan, summaries, state)
    _atomic_write_text(out / INFO_FILE, json.dumps(info, indent=1) + "\n")
    _atomic_write_text(out / CARD_FILE, _card(plan, info) + _background_card(plan.grid))
    return info


# ----------------------------------------------------------------------------------------------
# Output folder


def _folder_state(out: Path, grid: GridConfig) -> tuple[str, str]:
    """``("new", "")`` (absent or empty), ``("same", "")`` (this grid) or ``("different", why)``.

    Raises
    ------
    DatasetFolderError
        If ``out`` is a file, or a non-empty folder that is not an acbb-sim dataset (never deleted).
    """
    if out.exists() and not out.is_dir():
        raise DatasetFolderError(f"--out: {out} exists and is not a folder")
    if not out.exists() or not any(out.iterdir()):
        return "new", ""
    info_path = out / INFO_FILE
    if not info_path.is_file():
        raise DatasetFolderError(f"--out: {out} is not empty and has no {INFO_FILE}: not an acbb-sim dataset "
                                 f"folder; choose a new or empty folder")
    try:
        info = json.loads(info_path.read_text())
        ok = info.get("format") == FORMAT
    except (ValueError, OSError, AttributeError):
        ok = False
    if not ok:
        raise DatasetFolderError(f"--out: {info_path} is not an acbb-sim dataset description; "
                                 f"choose another folder (nothing is deleted)")
    if info.get("grid_sha256") == grid.fingerprint():
        return "same", ""
    if info.get("format_version") != FORMAT_VERSION:
        source = f"another data format version ({info.get('format_version')}; this acbb-sim writes {FORMAT_VERSION})"
    elif info.get("acbb_sim_version") != __version__:
        source = "another acbb-sim version"
    else:
        source = "a different grid"
    return "different", (f"{out} holds dataset {info.get('dataset_id')!r} made from {source} (grid_sha256 "
                         f"{str(info.get('grid_sha256'))[:12]}... != {grid.fingerprint()[:12]}...)")


def _clear(out: Path) -> None:
    """``--overwrite``: remove the dataset's own files (its shards, temporary files, description and card); a file
    anyone else put in the folder or in ``data/`` stays, and ``data/`` with it."""
    data = out / DATA_DIR
    if data.is_dir():
        for p in data.iterdir():
            if (SHARD_NAME.match(p.name) or TEMPORARY_NAME.match(p.name)) and p.is_file():
                p.unlink()
        with contextlib.suppress(OSError):
            data.rmdir()  # only when nothing else is left in it
    for name in (INFO_FILE, CARD_FILE):
        with contextlib.suppress(FileNotFoundError):
            (out / name).unlink()


# ----------------------------------------------------------------------------------------------
# Estimates


def estimate(plan: Plan, n_jobs: int) -> dict:
    """Rough CPU and wall time [s] and disk size [bytes] of a plan on ``n_jobs`` workers.

    Time per sample: 5 ms + 2.2 us per recorded step (``k fs_hz duration_s`` of them, defect windows included on
    average) + 0.2 ms per shaft revolution, plus 0.15 s per distinct (speed, loads) for the quasi-static force
    table (per worker process with loky; once with threads); fitted on one core of a quiet 2-core machine at
    1.8-30 krpm (qin2020, skf6205). Disk: 4 bytes per signal value (noisy float32 barely compresses) + 400 bytes of
    labels per row.
    """
    grid = plan.grid
    spc = grid.samples_per_condition
    dur = grid.signal.duration_s
    steps = grid.signal.internal_rate_hz * dur
    cpu = sum(spc * (0.005 + 2.2e-6 * steps + 2e-4 * c.speed_rpm / 60.0 * dur) for c in plan.conditions)
    if grid.variation.speed_jitter_rpm > 0:
        tables = plan.n_samples  # every sample has its own speed
    else:
        per_op = Counter((c.speed_rpm, c.radial_load_n, c.axial_load_n) for c in plan.conditions)
        workers = n_jobs if resolve_backend("auto", n_jobs) == "loky" else 1
        tables = sum(min(workers, max(1, math.ceil(n * spc / CHUNK_SAMPLES))) for n in per_op.values())
    cpu += 0.15 * tables
    nbytes = plan.n_samples * (4 * grid.signal.n_samples * len(grid.signal.channels) + 400)
    return {"cpu_s": cpu, "wall_s": cpu / max(1, n_jobs) + 2.0, "disk_bytes": nbytes}


class DiskSpaceError(ValueError):
    """The dataset would not fit on the disk it is written to."""


def disk_space_error(plan: Plan, out: Path, n_jobs: int, overwrite: bool = False) -> str | None:
    """Why the rest of ``plan`` would not fit in ``out``'s file system (None: it fits): the estimate of ``estimate``
    less the shards already in ``out`` (a resumed run; none with ``overwrite``), against the free space with a 2 %
    margin."""
    import shutil

    from .checks import _existing_ancestor

    total = estimate(plan, n_jobs)["disk_bytes"]
    done = 0
    data = out / DATA_DIR
    if data.is_dir() and not overwrite:
        done = sum(f.stat().st_size for f in data.glob("*.parquet"))
    need = max(0.0, total - done)
    try:
        free = shutil.disk_usage(_existing_ancestor(out)).free
    except OSError:
        return None
    if need > 0.98 * free:
        return (f"--out: the dataset needs about {_fmt_bytes(need)} more, {_fmt_bytes(free)} are free on the disk "
                f"of {out}: free space, or generate fewer or shorter samples")
    return None


def _fmt_bytes(n: float) -> str:
    for unit in ("B", "kB", "MB", "GB", "TB"):
        if n < 1000 or unit == "TB":
            return f"{n:.0f} {unit}" if unit == "B" else f"{n:.1f} {unit}"
        n /= 1000.0
    return f"{n:.1f} TB"


def _fmt_time(s: float) -> str:
    if s < 90:
        return f"{s:.0f} s"
    if s < 5400:
        return f"{s / 60:.1f} min"
    return f"{s / 3600:.1f} h"


def default_n_jobs() -> int:
    """The number of cores this process may use."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # not on Linux
        return os.cpu_count() or 1


def dry_run(grid: GridConfig, out: str | Path, n_jobs: int | None = None, overwrite: bool = False,
            timer=None) -> str:
    """What :func:`generate` would do, as text; reads ``out`` but writes nothing. The same errors and warnings as
    a real run (``check_plan``) come first. ``timer``: a function ``(plan, n_jobs) -> dict`` that estimates the
    time from a few of the plan's own samples simulated here (``acbb_sim.timing.timed_estimate``, which
    ``generate-dataset --dry-run`` passes: two per class, a few seconds); None: the rough formula of ``estimate``
    alone, nothing simulated."""
    plan = make_plan(grid)
    n_jobs = n_jobs or default_n_jobs()
    check_plan(plan, n_jobs)
    est = estimate(plan, n_jobs)
    out = Path(out)
    lines = [f"dataset {grid.dataset_id}: {len(plan.conditions)} conditions x {grid.samples_per_condition} "
             f"samples = {plan.n_samples} samples, {len(plan.shards)} shards (at most {grid.shard_size} samples)"]
    by_fault = Counter(c.fault for c in plan.conditions)
    lines.append("conditions by class: " + ", ".join(f"{f} {by_fault[f]}" for f in FAULTS if by_fault[f]))
    for name in grid.splits.names:
        conds = [c for c in plan.conditions if c.split == name]
        n_sh = sum(1 for s in plan.shards if s.split == name)
        lines.append(f"  {name}: {len(conds)} conditions, {len(conds) * grid.samples_per_condition} samples, "
                     f"{n_sh} shards")
    lines.extend(f"note: {n}" for n in plan.notes)
    lines.append(f"estimated disk size: {_fmt_bytes(est['disk_bytes'])}")
    disk = disk_space_error(plan, out, n_jobs, overwrite)
    if disk:
        lines.append(f"would refuse: {disk.removeprefix('--out: ')}")
    if timer is not None:
        t = timer(plan, n_jobs)
        each = ", ".join(f"{f} {v:.2g} s" for f, v in t["per_sample_s"].items())
        lines.append(f"estimated time: {_fmt_time(t['wall_s'])} on {n_jobs} worker(s), from {t['probes']} of its "
                     f"samples simulated here ({each} each"
                     + (f"; the integrator's compile {t['compile_s']:.0f} s included" if t["compile_s"] else "")
                     + f"; the rough formula: {_fmt_time(est['wall_s'])})")
    else:
        lines.append(f"estimated time: {_fmt_time(est['wall_s'])} on {n_jobs} worker(s) (rough)")
    state, why = _folder_state(out, grid)
    if state == "new":
        lines.append(f"{out}: new dataset folder")
    elif state == "same" and not overwrite:
        data = out / DATA_DIR
        done = sum(1 for s in plan.shards if _read_summary(data / s.name, grid.fingerprint(), s) is not None)
        lines.append(f"{out}: same grid, {done} of {len(plan.shards)} shards done; a run resumes")
    elif overwrite:
        lines.append(f"{out}: would be replaced (--overwrite)")
    else:
        lines.append(f"{out}: would refuse: {why}; use --overwrite")
    lines.append("dry run: nothing written")
    return "\n".join(lines)


# ----------------------------------------------------------------------------------------------
# Running


BACKENDS = ("auto", "threads", "loky", "dask")
DASK_WORKER_WAIT_S = 5.0  # how long a scheduler without workers is given to get one
AUTO_THREADS_MAX = 4
"""``auto`` uses threads up to this many jobs and loky processes above. Per sample, about 15 % of the work (setup,
sensor path, resampling) holds the GIL; the integration does not. Threads skip the worker start-up (imports, numba
cache, force tables per process), which dominates small grids, but the GIL share caps them at a few cores."""


def resolve_backend(backend: str, n_jobs: int) -> str:
    """The backend ``generate`` runs: ``auto`` becomes ``threads`` or ``loky`` by ``n_jobs``."""
    if backend not in BACKENDS:
        raise ValueError(f"--backend: must be one of {', '.join(BACKENDS)}, got {backend!r}")
    if backend == "auto":
        return "threads" if n_jobs <= AUTO_THREADS_MAX else "loky"
    return backend


@contextlib.contextmanager
def _backend(backend: str, scheduler: str | None):
    """joblib settings for the run; with Dask, connect first so that a bad address writes nothing."""
    if backend in ("threads", "loky"):
        if scheduler is not None:
            raise ValueError("--scheduler: only used with --backend dask")
        yield {"backend": "threading" if backend == "threads" else "loky"}
    elif backend == "dask":
        if not scheduler:
            raise ValueError("--scheduler: required with --backend dask (e.g. tcp://127.0.0.1:8786)")
        import joblib
        from distributed import Client

        try:
            client = Client(scheduler, timeout="10s")
        except (OSError, TimeoutError, ValueError) as exc:
            raise ValueError(f"--scheduler: cannot connect to the Dask scheduler at {scheduler!r}: {exc}") from None
        if not client.scheduler_info().get("workers"):  # else joblib waits 10 s and fails with a raw TimeoutError
            try:
                client.wait_for_workers(1, timeout=DASK_WORKER_WAIT_S)
            except Exception:
                client.close()
                raise ValueError(f"--scheduler: the Dask scheduler at {scheduler!r} has no workers (waited "
                                 f"{DASK_WORKER_WAIT_S:g} s); start some (dask worker {scheduler}) and rerun; nothing "
                                 f"was written") from None
        with client, joblib.parallel_config(backend="dask"):
            yield {}
    else:
        raise ValueError(f"--backend: must be one of {', '.join(BACKENDS)}, got {backend!r}")


def generate(grid: GridConfig, out: str | Path, *, n_jobs: int | None = None, backend: str = "auto",
             scheduler: str | None = None, overwrite: bool = False, progress: bool = True, lock: bool = True) -> dict:
    """Simulate a grid into a dataset folder, resuming whatever is already there.

    Parameters
    ----------
    grid : GridConfig
        The validated grid (apply ``--shard-size`` with ``grid.with_shard_size`` first).
    out : str or Path
        Dataset folder: ``data/{split}-{index:05d}-of-{count:05d}.parquet``, ``dataset_info.json``, ``README.md``.
    n_jobs : int, optional
        Local workers, threads or processes (default: all usable cores). Results do not depend on it.
    backend : {"auto", "threads", "loky", "dask"}
        ``"threads"``: worker threads in this process (the integration runs without the GIL); ``"loky"``: worker
        processes; ``"auto"`` (default): threads up to ``AUTO_THREADS_MAX`` jobs, loky above. ``"dask"`` runs the
        tasks on the cluster at ``scheduler``; the parent process writes the files. Results do not depend on it.
    scheduler : str, optional
        Dask scheduler address (``tcp://host:port``).
    overwrite : bool
        Replace a dataset folder made from another grid (or this one) instead of refusing / resuming.
    progress : bool
        Show a tqdm progress bar (samples, rate, ETA) on stderr.
    lock : bool
        Take the folder's writer lock (``checks.folder_lock``) for the run. False only where the caller holds it
        exclusively already (``acbb sim2real``, which hands it on to its training: ``FolderLock.share``).

    Returns
    -------
    dict
        The final ``dataset_info.json`` content.

    Raises
    ------
    DatasetFolderError
        If ``out`` holds another grid's dataset (without ``overwrite``) or foreign files.
    """
    if n_jobs is not None and (isinstance(n_jobs, bool) or not isinstance(n_jobs, int) or n_jobs < 1):
        raise ValueError(f"--n-jobs: must be an integer >= 1, got {n_jobs!r}")
    out = Path(out)
    plan = make_plan(grid)
    jobs = n_jobs or default_n_jobs()
    backend = resolve_backend(backend, jobs)
    check_plan(plan, jobs if backend != "dask" else None)
    check_output_folder(out, "--out")
    if not lock:
        held = held_lock(out)
        if held is None or held.shared:
            raise ValueError(f"generate(lock=False): the caller must hold folder_lock({str(out)!r}) exclusively")
    with folder_lock(out, "--out") if lock else contextlib.nullcontext(), _backend(backend, scheduler) as parallel_kw:
        msg = disk_space_error(plan, out, jobs, overwrite)  # (one writer per dataset folder: the lock above)
        if msg:
            raise DiskSpaceError(msg)
        summaries = _open_folder(out, plan, overwrite)
        for note in plan.notes:
            print(f"acbb: note: {note}", file=sys.stderr)
        todo = [s for s in plan.shards if s.name not in summaries]
        if todo:
            jobs = jobs if backend != "dask" else -1  # dask: every worker of the cluster
            try:
                _run_shards(out, plan, todo, summaries, joblib_kw={"n_jobs": jobs, **parallel_kw}, progress=progress)
            except BaseException:  # interrupted or failed: record the shards finished so far, checksums included
                with contextlib.suppress(Exception):
                    _write_description(out, plan, summaries, "running")
                raise
        n_failed = sum(len(d["failed_samples"]) for d in summaries.values())
        if n_failed > MAX_FAILED_SHARE * plan.n_samples:
            _write_description(out, plan, summaries, "failed")
            first = min((f for d in summaries.values() for f in d["failed_samples"]), key=lambda f: f["sample_id"])
            raise GenerationFailedError(
                f"{n_failed} of {plan.n_samples} samples failed (more than {MAX_FAILED_SHARE:.0%}); {out} is marked "
                f"'failed' (see failed_samples in {INFO_FILE}; sample {first['sample_id']}: {first['status']})")
        return _write_description(out, plan, summaries, "complete")


def check_plan(plan: Plan, n_jobs: int | None) -> None:
    """Before any simulation: errors for impossible conditions (a defect longer than its part, a speed beyond the
    solver), warnings for doubtful ones (loads beyond the static load rating, fs below ``FS_MARGIN`` x 3 x BPFI),
    and a memory estimate for ``n_jobs`` local workers (None: remote workers, not checked)."""
    from .checks import (
        check_memory,
        defect_size_error,
        defect_size_warning,
        load_warning,
        sample_rate_warning,
        simulation_bytes,
        warn,
    )
    from .quasi_static import speed_limit_error

    grid = plan.grid
    bearing = grid.bearing
    top_speed = max(c.speed_rpm for c in plan.conditions) + grid.variation.speed_jitter_rpm
    msg = speed_limit_error(bearing, top_speed)
    if msg:
        raise ValueError(f"grid.{msg}")
    for fault, length in sorted({(c.fault, c.defect_length_mm) for c in plan.conditions}):
        msg = defect_size_error(bearing, fault, length)
        if msg:
            raise ValueError(f"grid.{msg} ({fault})")

    for length in sorted({c.defect_length_mm for c in plan.conditions if c.fault != "healthy"}):
        msg = defect_size_warning("a fault", length)  # once per length, for every fault class alike
        if msg:
            warn(f"grid.{msg}")
    for fr, fa in sorted({(c.radial_load_n, c.axial_load_n) for c in plan.conditions}):
        msg = load_warning(bearing, fr, fa)
        if msg:
            warn(msg)
    msg = sample_rate_warning(bearing, top_speed, grid.signal.fs_hz)
    if msg:
        warn(f"signal.{msg}")
    if grid.noise.floor_rel is not None or (grid.background is not None):  # the per-condition reference fault
        slowest = min(c.speed_rpm for c in plan.conditions)
        ref_s = max(0.05, 8 * 60.0 / slowest)  # reference_level_m_s2: 8 revolutions
        check_memory(simulation_bytes(ref_s, grid.signal.fs_hz), f"the reference-level simulation of the floor "
                     f"({ref_s:.3g} s: 8 revolutions at {slowest:g} rpm, at fs_hz {grid.signal.fs_hz:g})",
                     "raise the lowest speed, or give the floor absolutely (noise.rms_m_s2)")
    if n_jobs is not None:
        check_memory(n_jobs * CHUNK_SAMPLES * simulation_bytes(grid.signal.duration_s, grid.signal.fs_hz),
                     f"{n_jobs} worker(s) x {CHUNK_SAMPLES} samples of signal.duration_s {grid.signal.duration_s:g} "
                     f"at fs_hz {grid.signal.fs_hz:g}", "use fewer --n-jobs or a shorter signal.duration_s")


def _open_folder(out: Path, plan: Plan, overwrite: bool) -> dict[str, dict]:
    """Check, clear or resume the folder; return the summaries of the shards already complete."""
    grid = plan.grid
    state, why = _folder_state(out, grid)
    if state == "different" and not overwrite:
        raise DatasetFolderError(f"--out: {why}; use --overwrite to replace it or choose another folder")
    if overwrite and state != "new":
        _clear(out)
    recorded = _recorded_checksums(out) if state == "same" and not overwrite else {}
    data = out / DATA_DIR
    data.mkdir(parents=True, exist_ok=True)
    for stale in data.iterdir():  # left by an interrupted run
        if TEMPORARY_NAME.match(stale.name) and stale.is_file():
            stale.unlink()
    planned = {shard.name for shard in plan.shards}
    for stray in sorted(data.glob("*.parquet")):
        if stray.name in planned:
            continue
        if SHARD_NAME.match(stray.name):  # a shard of another shard count: a Hugging Face loader would read it
            stray.unlink()
        else:
            warn(f"--out: {stray} is not a shard of this dataset; left in place (a Parquet reader of {data} "
                 f"reads it too)")
    summaries = {}
    for shard in plan.shards:
        path = data / shard.name
        if path.exists():
            summary = _read_summary(path, grid.fingerprint(), shard)
            if summary is not None:
                digest, size = sha256_file(path)
                want = recorded.get(shard.name)
                if isinstance(want, dict) and (want.get("sha256"), want.get("bytes")) != (digest, size):
                    print(f"acbb: note: {path} differs from the checksum recorded when it was written ({size} "
                          f"bytes, SHA-256 {digest[:12]}...; recorded {want.get('bytes')} bytes, "
                          f"{str(want.get('sha256'))[:12]}...): damaged; writing it again", file=sys.stderr)
                    summary = None
                else:
                    summary["checksum"] = {"sha256": digest, "bytes": size}
            if summary is None:
                path.unlink()  # not a complete, intact shard of this grid: redo it
            else:
                summaries[shard.name] = summary
    _write_description(out, plan, summaries, "running")
    return summaries


def _recorded_checksums(out: Path) -> dict:
    """The ``shard_checksums`` of the folder's ``dataset_info.json`` ({} where it records none)."""
    try:
        sums = json.loads((out / INFO_FILE).read_text()).get("shard_checksums")
    except (OSError, ValueError, AttributeError):
        return {}
    return sums if isinstance(sums, dict) else {}


def _integrator_cached() -> bool:
    """Whether the compiled integrator is loaded in this process or in numba's on-disk cache (else the first
    simulation compiles it: 1-2 min on two cores)."""
    from .dynamics import _integrate_serial

    if _integrate_serial.signatures:
        return True
    try:  # numba's cache index of the function; a private attribute, so any surprise means "not known to be cached"
        return Path(_integrate_serial._cache._cache_file._index_path).is_file()
    except AttributeError:
        return False


def _warm_up(plan: Plan, sample_id: int) -> None:
    """Compile the integrator (or load it from numba's cache) in this process before the progress bar's clock
    starts: one short simulation of a sample of the plan, thrown away. Says so on stderr when it compiles."""
    import dataclasses

    cold = not _integrator_cached()
    if cold:
        print("acbb: compiling the integrator (first run only, 1-2 min on two cores)...", file=sys.stderr, flush=True)
    t0 = time.monotonic()
    cfg, _ = sample_config(plan.grid, plan.conditions, sample_id)
    try:
        simulate_batch([dataclasses.replace(cfg, duration_s=min(cfg.duration_s, 0.01))], parallel=False)
    except Exception:  # the run itself records this sample's failure, as for any other
        pass
    if cold:
        print(f"acbb: compiled in {time.monotonic() - t0:.3g} s; later runs load it from the cache",
              file=sys.stderr, flush=True)


def _run_shards(out: Path, plan: Plan, todo: list[Shard], summaries: dict, *, joblib_kw: dict,
                progress: bool) -> None:
    """Simulate the shards in ``todo`` chunk by chunk in parallel; write each shard as soon as it is whole."""
    import joblib
    from tqdm import tqdm

    grid = plan.grid
    chunks = [[shard.sample_ids[i:i + CHUNK_SAMPLES] for i in range(0, len(shard.sample_ids), CHUNK_SAMPLES)]
              for shard in todo]

    def tasks():  # lazily: the parent holds only the configurations being dispatched
        for pos, shard_chunks in enumerate(chunks):
            for ci, ids in enumerate(shard_chunks):
                specs = [sample_config(grid, plan.conditions, i) for i in ids]
                yield joblib.delayed(_simulate_chunk)(pos, ci, [s[0] for s in specs], [s[1] for s in specs])

    parts: dict[int, dict[int, list]] = {}  # shard position -> chunk position -> rows
    last_info = time.monotonic()
    n_done = sum(len(s.sample_ids) for s in plan.shards if s.name in summaries)
    runner = joblib.Parallel(return_as="generator_unordered", batch_size=1, pre_dispatch="2*n_jobs", **joblib_kw)
    if joblib_kw.get("backend") in ("threading", "loky"):  # local workers: compile here, out of the bar's ETA
        _warm_up(plan, todo[0].sample_ids[0])
    with tqdm(total=plan.n_samples, initial=n_done, unit="sample", desc=grid.dataset_id, disable=not progress,
              file=sys.stderr, dynamic_ncols=True, smoothing=0.05) as bar:
        for pos, ci, rows in runner(tasks()):
            bar.update(len(rows))
            got = parts.setdefault(pos, {})
            got[ci] = rows
            if len(got) < len(chunks[pos]):
                continue
            shard = todo[pos]
            done = parts.pop(pos)
            shard_rows = [r for c in range(len(chunks[pos])) for r in done[c]]
            summaries[shard.name] = _write_shard(out / DATA_DIR / shard.name, plan, shard, shard_rows)
            if time.monotonic() - last_info > INFO_EVERY_S:
                _write_description(out, plan, summaries, "running")
                last_info = time.monotonic()
