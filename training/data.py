"""Parquet shards -> fixed-length, normalised windows, streamed one row group at a time.

A dataset folder ``DIR`` holds ``DIR/dataset_info.json`` and ``DIR/data/{split}-{index:05d}-of-{count:05d}.parquet``
(split in train/validation/test), one simulated measurement per row (``acbb_sim.dataset.simulate.ROW_COLUMNS`` plus
``sample_id``, ``condition_id``, ``split``). Reading never holds more than one row group (plus a bounded shuffle
buffer), so memory does not grow with the dataset.

One row of ``n`` samples gives ``1 + (n - window_length) // hop`` windows. Each window is z-scored per channel
before it becomes a model input (``training.features.represent``), so absolute amplitude cannot leak labels.

Nothing is read that is not what was written, and nothing from two datasets at once:

- ``scan_split`` checks each shard against the SHA-256 and size that ``dataset_info.json`` records for it
  (``shard_checksums``, written by ``acbb generate``; one streaming pass per file, kept for the process while the
  file stays the same) and each shard's own grid fingerprint against the folder's, and names a damaged or foreign
  shard with what to do (rerun ``generate-dataset``, which regenerates it). A folder written before the checksums
  records none and is read as before.
- Under the dataset's lock (``acbb_sim.dataset.checks.folder_lock``, which ``acbb train`` holds for the whole run)
  the first scan remembers the dataset's identity (``dataset_id``, grid fingerprint, shard checksums) and every later
  scan of the run (the other splits, the other members of an ensemble) must find the same, so a folder regenerated
  between two scans is an error, not a model trained on one dataset and tested on another.
- ``ShardWindows`` checks, before and after every pass over its shards, that each file is the one it was given
  (device, inode, size, modification time), and under the dataset's lock that every shard the run's scans read, of
  every split, is still the one they read: a shard replaced or changed while training is an error at the end of the
  pass it happened in, at the latest at the validation pass the trainer makes just before it writes the model.
- A file that pyarrow cannot read is one ``DatasetError``-like line naming it (``acbb_sim.dataset.checks.reading``).
"""

from __future__ import annotations

import contextlib
import json
import math
import os
import re
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq
import torch
from torch.utils.data import IterableDataset, get_worker_info

from acbb_sim import DATA_FORMAT_VERSION
from acbb_sim.dataset.checks import held_lock, reading, sha256_file
from acbb_sim.dataset.simulate import FAULTS, _random_modulation

from .features import REPRESENTATIONS, WHITEN_MODES, represent
from .windows import window_starts

__all__ = ["LABELS", "SPLITS", "DatasetError", "WindowSpec", "Augment", "SplitSummary", "read_dataset_info",
           "split_files", "verify_shards", "scan_split", "iter_rows", "ShardWindows"]

LABELS = FAULTS  # label vocabulary, index = class id: healthy, outer_race, inner_race, ball
SPLITS = ("train", "validation", "test")
INFO_KEYS = ("dataset_id", "format_version", "splits")  # as written by acbb_sim.dataset.generate
# Columns the trainer reads, with the Arrow type each must have (signals are list<float32>).
SCALAR_COLUMNS = {
    "fs_hz": pa.types.is_floating, "duration_s": pa.types.is_floating, "speed_rpm": pa.types.is_floating,
    "defect_length_mm": pa.types.is_floating, "bpfo_hz": pa.types.is_floating, "bpfi_hz": pa.types.is_floating,
    "bsf_hz": pa.types.is_floating, "fault": pa.types.is_string, "status": pa.types.is_string,
    "sample_id": pa.types.is_integer, "condition_id": pa.types.is_integer,
}
META_COLUMNS = ("fault", "status", "fs_hz", "speed_rpm", "defect_length_mm", "sample_id", "bpfo_hz", "bpfi_hz",
                "bsf_hz")
_SHARD = re.compile(r"^(?P<split>[a-z]+)-(?P<index>\d{5})-of-(?P<count>\d{5})\.parquet$")


class DatasetError(ValueError):
    """The dataset folder does not match what the trainer expects; the message names the file and the problem."""


@dataclass(frozen=True)
class WindowSpec:
    """How rows become model inputs."""

    window_length: int = 2048  # samples; 40 ms at 51.2 kHz, >= 5 ball passes at 10 krpm
    hop: int | None = None  # samples between window starts; None = window_length (no overlap)
    channels: tuple[str, ...] = ("accel_y_m_s2",)  # y is the radial-load direction
    representation: str = "raw"  # raw | envelope_order
    max_order: float = 32.0  # envelope_order: covers 3 x BPFI (~10.8 orders) of the Table 1 bearing
    n_orders: int = 512  # envelope_order: 1/16 order per bin
    envelope_band: tuple[float, float] | None = None  # envelope_order: band-pass before demodulation [x fs]
    amplitude: bool = False  # one more input channel per signal channel: log10 of the window's RMS (``represent``)
    envelope_log: bool = False  # envelope_order: log1p(SES / median) before the z-score (``envelope_order``)
    envelope_whiten: str = "none"  # envelope_order: cepstrum pre-whitening: none | whitened | both (``represent``)
    low_order_floor: float = 0.0  # envelope_order: the orders below it read the spectrum's floor (0: none)
    envelope_segments: int = 1  # envelope_order: the mean spectrum of this many segments of a window (Welch; 1: none)
    # Windows in shaft revolutions: each row's (recording's) window is window_revolutions * fs * 60 / speed_rpm
    # samples, so the envelope-order resolution (1 / window_revolutions orders) is the same at every speed and fs;
    # None: window_length samples whatever the speed.
    window_revolutions: float | None = None
    overlap: float = 0.0  # revolution windows: share of a window that the next one overlaps (training: 0.5)
    # raw + revolution windows: each window is resampled to this many samples per revolution (computed order
    # tracking), so a raw model is speed-invariant too
    samples_per_revolution: int = 512

    def __post_init__(self):
        if self.representation not in REPRESENTATIONS:
            raise ValueError(f"representation: must be one of {', '.join(REPRESENTATIONS)}, "
                             f"got {self.representation!r}")
        if self.window_length < 16:
            raise ValueError(f"window_length: must be >= 16, got {self.window_length}")
        if self.hop is not None and self.hop < 1:
            raise ValueError(f"hop: must be >= 1 or null, got {self.hop}")
        if self.envelope_whiten not in WHITEN_MODES:
            raise ValueError(f"envelope_whiten: must be one of {', '.join(WHITEN_MODES)}, "
                             f"got {self.envelope_whiten!r}")
        if self.window_revolutions is not None and not (self.window_revolutions > 0):
            raise ValueError(f"window_revolutions: must be > 0 or null, got {self.window_revolutions}")
        if not 0.0 <= self.overlap < 1.0:
            raise ValueError(f"overlap: must be in [0, 1), got {self.overlap}")
        if not 0.0 <= self.low_order_floor < self.max_order:
            raise ValueError(f"low_order_floor: must be in [0, max_order), got {self.low_order_floor}")
        if not (isinstance(self.envelope_segments, int) and self.envelope_segments >= 1):
            raise ValueError(f"envelope_segments: must be an integer >= 1, got {self.envelope_segments!r}")
        if self.samples_per_revolution < 8:
            raise ValueError(f"samples_per_revolution: must be >= 8, got {self.samples_per_revolution}")
        bad = [c for c in self.channels if not c.startswith("accel_")]
        if not self.channels or bad:
            raise ValueError(f"channels: must be a non-empty list of accel_* columns, got {list(self.channels)}")

    @property
    def step(self) -> int:
        """Samples between window starts of a sample-count spec (``window_revolutions`` None)."""
        return self.hop or self.window_length

    def length_for(self, fs_hz: float, speed_rpm: float) -> int:
        """Window length [samples] for a signal at ``fs_hz`` [Hz] from a shaft at ``speed_rpm`` [rev/min]."""
        if self.window_revolutions is None:
            return self.window_length
        return int(round(self.window_revolutions * fs_hz * 60.0 / speed_rpm))

    def step_for(self, fs_hz: float, speed_rpm: float) -> int:
        """Samples between window starts at ``fs_hz``, ``speed_rpm``."""
        if self.window_revolutions is None:
            return self.step
        return max(1, int(round(self.length_for(fs_hz, speed_rpm) * (1.0 - self.overlap))))

    def n_windows(self, n_samples, fs_hz, speed_rpm) -> np.ndarray:
        """Windows of rows of ``n_samples`` at ``fs_hz``, ``speed_rpm`` (arrays broadcast, shape (R,))."""
        n, fs, rpm = np.broadcast_arrays(np.asarray(n_samples), np.asarray(fs_hz, float), np.asarray(speed_rpm, float))
        pairs = list(zip(fs.ravel(), rpm.ravel(), strict=True))
        length = np.array([self.length_for(f, r) for f, r in pairs], dtype=np.int64).reshape(n.shape)
        step = np.array([self.step_for(f, r) for f, r in pairs], dtype=np.int64).reshape(n.shape)
        return np.maximum(0, 1 + (n - length) // step) * (n >= length)

    def cut(self, signal: np.ndarray, fs_hz: float, speed_rpm: float, shift: int = 0) -> np.ndarray:
        """One row's windows: signal ``(C, n)`` -> ``(W, C, length_for(fs_hz, speed_rpm))``, starts delayed by
        ``shift`` samples (W may be 0)."""
        length = self.length_for(fs_hz, speed_rpm)
        starts = window_starts(signal.shape[-1], length, self.step_for(fs_hz, speed_rpm), shift)
        return signal[:, starts[:, None] + np.arange(length)].transpose(1, 0, 2)  # (C, W, n) -> (W, C, n)

    def inputs(self, windows: np.ndarray, fs_hz, speed_rpm) -> np.ndarray:
        """Windows ``(B, C, n)`` [m/s^2] at ``fs_hz``, ``speed_rpm`` (each ``(B,)``) -> model input ``(B, C or 2C, L)``
        float32 (``features.represent`` with this spec's representation options).

        ``raw`` with revolution windows: each window is first resampled (Fourier method,
        :func:`scipy.signal.resample`) to ``input_length`` samples, i.e. ``samples_per_revolution`` per shaft turn:
        computed order tracking at constant speed within the window.
        """
        if self.representation == "raw" and self.window_revolutions is not None \
                and windows.shape[-1] != self.input_length:
            from scipy.signal import resample

            windows = resample(np.asarray(windows, dtype=np.float64), self.input_length, axis=-1)
        return represent(windows, self.representation, fs_hz, speed_rpm, self.max_order, self.n_orders,
                         self.envelope_band, self.amplitude, self.envelope_log, self.envelope_whiten,
                         self.low_order_floor, self.envelope_segments)

    @property
    def input_channels(self) -> int:
        """Model input channels: one per signal channel and view (``envelope_whiten="both"``: two), plus one per
        signal channel with ``amplitude``."""
        views = 2 if self.representation == "envelope_order" and self.envelope_whiten == "both" else 1
        return len(self.channels) * (views + (1 if self.amplitude else 0))

    @property
    def input_length(self) -> int:
        if self.representation != "raw":
            return self.n_orders
        if self.window_revolutions is None:
            return self.window_length
        return int(round(self.window_revolutions * self.samples_per_revolution))


SLOW_AM_ORDERS = 0.5  # bandwidth of Augment.slow_am [shaft orders]: the envelope's lowest bins, below the cage line


def slow_modulation(n: int, fs_hz: float, speed_rpm: float, bound: float, seed: int, sample_id: int) -> np.ndarray:
    """The slow random amplitude modulation of one training row (``Augment.slow_am``), shape (n,), mean 1.

    ``exp(s g - s^2 / 2)``: ``s`` [-] drawn from U(0, ``bound``), ``g`` unit-variance Gaussian noise band-limited
    to ``SLOW_AM_ORDERS`` times the shaft rate ``speed_rpm / 60`` [Hz]
    (``acbb_sim.dataset.simulate._random_modulation``, log-normal so the level stays positive), both from the row's
    own stream ``SeedSequence(seed, spawn_key=(sample_id, 1))``: the same row gets the same modulation in every
    epoch and run. ``fs_hz`` [Hz], ``n`` samples.
    """
    rng = np.random.default_rng(np.random.SeedSequence(seed, spawn_key=(sample_id, 1)))
    s = bound * rng.random()
    return _random_modulation(n, fs_hz, SLOW_AM_ORDERS * speed_rpm / 60.0, s, rng)


BROAD_AM_ORDERS = 12.0  # bandwidth of Augment.broad_am [shaft orders]: where a measured healthy envelope floor slopes
BROAD_AM_BANDS = ("measured", "below_lines")  # Augment.broad_am_band: BROAD_AM_ORDERS, or clear of the fault lines


def broad_modulation(n: int, fs_hz: float, speed_rpm: float, bound: float, seed: int, sample_id: int,
                     band_orders: float = BROAD_AM_ORDERS) -> np.ndarray:
    """The broadband random amplitude modulation of one training row (``Augment.broad_am``), shape (n,), mean 1.

    ``exp(s g - s^2 / 2)``: ``s`` [-] drawn from U(0, ``bound``) times sqrt(``band_orders`` /
    ``BROAD_AM_ORDERS``) (a narrower band is the same modulation low-passed), ``g`` unit-variance Gaussian noise
    band-limited to ``band_orders`` times the shaft rate ``speed_rpm / 60`` [Hz]
    (``acbb_sim.dataset.simulate._random_modulation``), from the row's own stream
    ``SeedSequence(seed, spawn_key=(sample_id, 4))``: the same in every epoch. In the squared-envelope spectrum
    (Randall & Antoni, MSSP 25 (2011) 485: the SES of a modulated carrier is the carrier's floor plus the
    modulation's spectrum) this raises the floor below ``band_orders`` over the floor above: white noise with ``s`` =
    0.3 and 12 orders reads +2.1 to +2.6 dB at 0.6-12 orders over 16-32 orders, against medians of +2.2 to +3.2 dB on
    the measured healthy records of the development sets and +0.4 to +0.7 dB on the simulated healthy rows
    (``scripts/experiments/healthy_gap.py``, ``slope_db``; measured and not kept, docs/experiments.md).
    ``fs_hz`` [Hz], ``n`` samples.
    """
    rng = np.random.default_rng(np.random.SeedSequence(seed, spawn_key=(sample_id, 4)))
    # a narrower band keeps the spectral density of the BROAD_AM_ORDERS one: the same modulation, low-passed
    s = bound * rng.random() * math.sqrt(band_orders / BROAD_AM_ORDERS)
    return _random_modulation(n, fs_hz, band_orders * speed_rpm / 60.0, s, rng)


def broad_am_orders(band: str, meta: dict) -> float:
    """The bandwidth [shaft orders] of a row's ``broad_modulation`` under ``Augment.broad_am_band``: ``measured``,
    ``BROAD_AM_ORDERS``; ``below_lines``, up to ``SHAFT_LINE_CLEAR`` orders short of the row's lowest fault line
    (BPFO, BPFI or 2 x BSF, ``row_fault_orders``), so the modulation puts no energy at any class's line."""
    if band == "measured":
        return BROAD_AM_ORDERS
    if band == "below_lines":
        return max(float(row_fault_orders(meta, 1).min()) - SHAFT_LINE_CLEAR, SLOW_AM_ORDERS)
    raise ValueError(f"broad_am_band: one of {', '.join(BROAD_AM_BANDS)}, got {band!r}")


SHAFT_LINE_ORDERS = 16  # Augment.shaft_lines: the shaft harmonics that may be present, 1x .. 16x
SHAFT_LINE_CLEAR = 0.25  # [shaft orders]: a harmonic this close to a fault line is left out (realism.CLEAR_ORDERS)


def shaft_modulation(n: int, fs_hz: float, speed_rpm: float, bound: float, seed: int, sample_id: int,
                     fault_orders: np.ndarray) -> np.ndarray:
    """The shaft-synchronous random amplitude modulation of one training row (``Augment.shaft_lines``), shape (n,).

    ``exp(s g - s^2 / 2)`` with ``g(t) = sum_k w_k cos(2 pi k f_r t + phi_k)`` scaled to unit variance: ``f_r =
    speed_rpm / 60`` [Hz] the shaft rate, each harmonic ``k = 1 .. SHAFT_LINE_ORDERS`` present with probability
    1/2, ``w_k`` ~ U(0, 1), ``phi_k`` ~ U(0, 2 pi), ``s`` [-] ~ U(0, ``bound``). A harmonic within
    ``SHAFT_LINE_CLEAR`` orders of ``fault_orders`` (the row's fault lines, shape (m,), [shaft orders]) is left out,
    as the generator's floor lines are (``interference.clear_orders``). In the squared-envelope spectrum this puts
    lines at whole shaft orders into every class, as a real machine's unbalance, misalignment, looseness and
    coupling put them into a healthy one's (Randall, "Vibration-based Condition Monitoring", Wiley 2011, sec. 2.2.1
    and 5.5: shaft harmonics and their modulation of the broadband floor), and shaft sidebands beside a fault's
    lines. From the row's own stream ``SeedSequence(seed, spawn_key=(sample_id, 2))``: the same in every epoch.
    """
    rng = np.random.default_rng(np.random.SeedSequence(seed, spawn_key=(sample_id, 2)))
    s = bound * rng.random()
    k = np.arange(1, SHAFT_LINE_ORDERS + 1, dtype=np.float64)
    present = rng.random(k.size) < 0.5
    w = rng.random(k.size)
    phi = 2.0 * np.pi * rng.random(k.size)
    fault_orders = np.asarray(fault_orders, dtype=np.float64).ravel()
    if fault_orders.size:
        present &= np.min(np.abs(k[:, None] - fault_orders[None, :]), axis=1) >= SHAFT_LINE_CLEAR
    if not present.any() or s == 0.0:
        return np.ones(n)
    t = np.arange(n) / fs_hz
    g = np.cos(2.0 * np.pi * speed_rpm / 60.0 * k[present, None] * t[None, :] + phi[present, None])
    g = (w[present, None] * g).sum(axis=0)
    g /= g.std()
    return np.exp(s * g - 0.5 * s**2)


KNOCK_PEAK = (2.0, 6.0)  # Augment.knocks: each knock's peak over the row's standard deviation, log-uniform [-]
KNOCK_DAMPING = (0.01, 0.05)  # and its ring's damping ratio [-], uniform
KNOCK_BAND = (0.15, 0.45)  # and its ring's frequency over the sample rate [-]: the demodulation band's


def knock_signal(n: int, fs_hz: float, speed_rpm: float, bound: float, seed: int, sample_id: int,
                 level: float) -> np.ndarray:
    """Impacts that belong to no bearing, added to one training row (``Augment.knocks``): shape (n,) [the row's
    units].

    A Poisson train of ``r`` knocks per shaft revolution on average, ``r`` ~ U(0, ``bound``), at times uniform
    over the row (so no line at any order); each knock a decaying ring ``a exp(-2 pi f zeta t) sin(2 pi f t)``
    [Harris & Piersol, "Shock and Vibration Handbook", 5th ed., ch. 2: the impulse response of one mode] with ``f /
    fs_hz`` ~ U(``KNOCK_BAND``), ``zeta`` ~ U(``KNOCK_DAMPING``) and the peak ``a`` log-uniform in ``KNOCK_PEAK``
    times ``level`` (the row's standard deviation). A measured machine knocks and clicks (loose parts, the other
    machine elements, the electrical drive: Randall, "Vibration-based Condition Monitoring", Wiley 2011, sec.
    5.5), which makes a healthy record impulsive (kurtosis of the HIT-SM MFS healthy windows 3.5-4.1 against 3.0
    for a simulated floor, docs/experiments.md): without it, any impulsiveness in a window is evidence of a fault.
    From the row's own stream ``SeedSequence(seed, spawn_key=(sample_id, 3))``: the same in every epoch.
    """
    rng = np.random.default_rng(np.random.SeedSequence(seed, spawn_key=(sample_id, 3)))
    rate = bound * rng.random() * speed_rpm / 60.0  # [1/s]
    k = int(rng.poisson(rate * n / fs_hz))
    out = np.zeros(n)
    if k == 0 or level <= 0.0:
        return out
    start = rng.integers(0, n, size=k)
    f = rng.uniform(*KNOCK_BAND, size=k) * fs_hz  # [Hz]
    zeta = rng.uniform(*KNOCK_DAMPING, size=k)
    peak = level * np.exp(rng.uniform(np.log(KNOCK_PEAK[0]), np.log(KNOCK_PEAK[1]), size=k))
    for i0, fi, zi, ai in zip(start, f, zeta, peak, strict=True):
        m = min(n - i0, int(math.ceil(7.0 * fs_hz / (2.0 * math.pi * fi * zi))))  # ~7 time constants: e^-7
        t = np.arange(m) / fs_hz
        ring = np.exp(-2.0 * math.pi * fi * zi * t) * np.sin(2.0 * math.pi * fi * t)
        out[i0:i0 + m] += ai * ring / np.abs(ring).max()
    return out


def row_fault_orders(meta: dict, n_harmonics: int = 3) -> np.ndarray:
    """The fault lines of a row's bearing at its speed: 1..n_harmonics x BPFO, BPFI and 2 x BSF over the shaft rate
    (the row's ``bpfo_hz``, ``bpfi_hz``, ``bsf_hz`` and ``speed_rpm``), shape (3 n_harmonics,) [shaft orders]."""
    fr = meta["speed_rpm"] / 60.0
    base = np.array([meta["bpfo_hz"], meta["bpfi_hz"], 2.0 * meta["bsf_hz"]]) / fr
    return (np.arange(1, n_harmonics + 1)[:, None] * base[None, :]).ravel()


@dataclass(frozen=True)
class Augment:
    """Train-time augmentation of the un-normalised window (all off by default)."""

    noise_std: float = 0.0  # additive white noise, relative to the window's standard deviation
    gain: float = 0.0  # gain drawn from U(1 - gain, 1 + gain); matters only together with noise
    max_shift: int = 0  # random delay of every window start by 0..max_shift samples
    # relative error of the shaft speed a row's windows are cut and order-tracked with, from U(-e, e), drawn once
    # per row (from the seed and sample_id, not the epoch, so the inputs can still be computed once and cached):
    # a real recording's fault lines sit off their kinematic orders by the tachometer's error and the bearing's
    # slip (1-2 %, Randall & Antoni 2011, MSSP 25, sec. 2.1), which the simulated rows' exact speed never shows
    speed_error: float = 0.0
    # log-amplitude std bound of a slow random amplitude modulation of the whole row, exp(s g - s^2 / 2) with
    # s ~ U(0, slow_am) and g unit Gaussian noise band-limited to SLOW_AM_ORDERS shaft orders, drawn once per row
    # (its own stream; cached like speed_error): a measured machine's vibration level wanders from one revolution to
    # the next with its load and speed, in every class, which puts energy at the lowest orders of a healthy
    # machine's envelope; a simulated floor is stationary, and only a ball fault's on-and-off contacts show it
    slow_am: float = 0.0
    # log-amplitude std bound of a shaft-synchronous modulation of the whole row (shaft_modulation), drawn once per
    # row: a measured healthy machine's envelope holds lines at whole shaft orders (unbalance, misalignment,
    # looseness); a simulated healthy floor holds none, so lines at shaft orders had become evidence of a fault
    shaft_lines: float = 0.0
    # upper bound of the mean number per shaft revolution of impacts that belong to no bearing (knock_signal),
    # drawn once per row: a measured machine's record is impulsive in every class, a simulated floor is Gaussian
    knocks: float = 0.0
    # log-amplitude std bound of a broadband random amplitude modulation of the whole row (broad_modulation), drawn
    # once per row: a measured machine's envelope floor slopes down over its first dozen shaft orders in every class,
    # a simulated floor is flat, and among the simulated classes only the ball fault's raises its low orders
    broad_am: float = 0.0
    broad_am_band: str = "measured"  # its bandwidth (broad_am_orders)

    @property
    def enabled(self) -> bool:
        return (self.per_epoch or self.speed_error > 0 or self.slow_am > 0 or self.shaft_lines > 0 or self.knocks > 0
                or self.broad_am > 0)

    @property
    def per_epoch(self) -> bool:
        """Draws anew every epoch (noise, gain, delay): the model inputs cannot be cached."""
        return self.noise_std > 0 or self.gain > 0 or self.max_shift > 0


@dataclass(frozen=True)
class SplitSummary:
    """What a metadata-only pass over one split found."""

    split: str
    files: tuple[Path, ...]
    n_rows: int
    n_windows: int
    class_counts: dict  # label -> windows
    size_mean_mm: float  # over faulty windows
    size_std_mm: float


def read_dataset_info(data_dir) -> dict:
    """``DIR/dataset_info.json``, checked for ``dataset_id``, ``format_version`` and ``splits``."""
    path = Path(data_dir) / "dataset_info.json"
    if not Path(data_dir).is_dir():
        raise DatasetError(f"{data_dir}: not a dataset folder (no such directory)")
    if not path.is_file():
        raise DatasetError(f"{path}: missing; is {data_dir} a dataset folder written by `acbb generate`?")
    try:
        info = json.loads(path.read_text())
    except json.JSONDecodeError as exc:
        raise DatasetError(f"{path}: not valid JSON ({exc})") from None
    missing = [k for k in INFO_KEYS if k not in info]
    if missing:
        raise DatasetError(f"{path}: missing key(s) {', '.join(missing)} (required: {', '.join(INFO_KEYS)})")
    version = info["format_version"]
    if isinstance(version, bool) or not isinstance(version, int):
        raise DatasetError(f"{path}: format_version must be an integer, got {version!r}")
    if version > DATA_FORMAT_VERSION:  # its columns may mean what this code does not know: never guessed at
        raise DatasetError(f"{path}: written in data format {version} by a newer acbb-sim; this one reads formats up "
                           f"to {DATA_FORMAT_VERSION}: upgrade acbb-sim, or regenerate the dataset with this one")
    return info


def split_files(data_dir, split: str) -> list[Path]:
    """The shards of one split, in index order; checks that the ``-of-{count}`` set is complete."""
    if split not in SPLITS:
        raise ValueError(f"split: must be one of {', '.join(SPLITS)}, got {split!r}")
    files = sorted(Path(data_dir, "data").glob(f"{split}-*-of-*.parquet"))
    files = [f for f in files if _SHARD.match(f.name)]
    if not files:
        raise DatasetError(f"{data_dir}: split {split!r} is empty (no data/{split}-*-of-*.parquet shards)")
    counts = {int(_SHARD.match(f.name)["count"]) for f in files}
    if len(counts) != 1 or len(files) != counts.pop():
        raise DatasetError(f"{data_dir}: split {split!r} is incomplete: found {len(files)} shard(s) "
                           f"({files[0].name} .. {files[-1].name})")
    return files


def _regenerate_hint(data_dir) -> str:
    return (f"rerun generate-dataset with this dataset's grid and --out {data_dir} (e.g. --grid "
            f"{Path(data_dir) / 'dataset_info.json'}): it checks every shard and writes a damaged one again")


def _info_or_empty(data_dir) -> dict:
    """``dataset_info.json`` as it is, or {} where it is missing or not a JSON object (``read_dataset_info`` is what
    reports a bad one; a scan only takes the checksums and the fingerprint from it)."""
    try:
        info = json.loads(Path(data_dir, "dataset_info.json").read_text())
    except (OSError, ValueError):
        return {}
    return info if isinstance(info, dict) else {}


def verify_shards(data_dir, files, info: dict) -> None:
    """Check each of ``files`` against the SHA-256 and size ``info`` (``dataset_info.json``) records for it under
    ``shard_checksums``; a dataset that records none (written before the checksums) is not checked.

    Raises ``DatasetError`` naming the first shard that is not listed, has another size (truncated) or another
    SHA-256 (damaged), and what to do.
    """
    sums = info.get("shard_checksums")
    if not isinstance(sums, dict) or not sums:
        return
    for path in files:
        path = Path(path)
        want = sums.get(path.name)
        if not isinstance(want, dict):
            raise DatasetError(f"{path}: not listed in dataset_info.json's shard_checksums: the generation that wrote "
                               f"it did not finish recording it; {_regenerate_hint(data_dir)}")
        digest, size = sha256_file(path)
        if size != want.get("bytes"):
            raise DatasetError(f"{path}: damaged: {size} bytes, {want.get('bytes')} when it was written (truncated or "
                               f"changed since); {_regenerate_hint(data_dir)}")
        if digest != want.get("sha256"):
            raise DatasetError(f"{path}: damaged: its SHA-256 {digest[:12]}... is not the "
                               f"{str(want.get('sha256'))[:12]}... recorded in dataset_info.json when it was written; "
                               f"{_regenerate_hint(data_dir)}")


def _identity(info: dict) -> dict:
    return {k: info.get(k) for k in ("dataset_id", "grid_sha256", "shard_checksums")}


def _check_same_dataset(data_dir, info: dict) -> None:
    """Under the dataset's lock: the first scan's dataset identity is remembered, a later scan must see the same."""
    lock = held_lock(data_dir)
    if lock is None:
        return
    first = lock.memo.setdefault("dataset_identity", _identity(info))
    now = _identity(info)
    if now != first:
        what = next(k for k in now if now[k] != first[k])
        raise DatasetError(f"{data_dir}: the dataset changed while this run read it (its {what} is not what the first "
                           f"split's scan found: {str(first[what])[:40]!r} -> {str(now[what])[:40]!r}): it was "
                           f"regenerated meanwhile; nothing is kept: train again once it is complete")


def _check_shard_grid(path: Path, pf: pq.ParquetFile, info: dict, data_dir) -> None:
    """A shard's own grid fingerprint (its ``acbb_shard`` summary) must be the folder's (``dataset_info.json``)."""
    want = info.get("grid_sha256")
    meta = pf.schema_arrow.metadata or {}
    raw = meta.get(b"acbb_shard") or meta.get(b"acbb_dataset")
    if not want or raw is None:
        return
    try:
        got = json.loads(raw).get("grid_sha256")
    except (ValueError, AttributeError):
        return
    if got and got != want:
        raise DatasetError(f"{path}: a shard of another dataset (grid fingerprint {got[:12]}..., the folder's is "
                           f"{want[:12]}...): the folder mixes two generations; {_regenerate_hint(data_dir)}")


def _file_identity(path) -> tuple | None:
    """(device, inode, size, modification time) of a file, None where it does not exist."""
    try:
        st = os.stat(path)
    except FileNotFoundError:
        return None
    return st.st_dev, st.st_ino, st.st_size, st.st_mtime_ns


def _check_schema(path: Path, schema: pa.Schema, channels) -> None:
    for name in channels:
        if name not in schema.names:
            raise DatasetError(f"{path.name}: missing signal column {name!r} (has {', '.join(schema.names)})")
        t = schema.field(name).type
        if not (pa.types.is_list(t) or pa.types.is_large_list(t)) or not pa.types.is_floating(t.value_type):
            raise DatasetError(f"{path.name}: column {name!r} must be list<float32>, got {t}")
    for name, ok in SCALAR_COLUMNS.items():
        if name not in schema.names:
            raise DatasetError(f"{path.name}: missing column {name!r} (required: {', '.join(SCALAR_COLUMNS)})")
        if not ok(schema.field(name).type):
            raise DatasetError(f"{path.name}: column {name!r} has type {schema.field(name).type}, "
                               f"expected {ok.__name__.removeprefix('is_')}")


def scan_split(data_dir, split: str | tuple[str, ...], spec: WindowSpec, labels=LABELS) -> SplitSummary:
    """A metadata-only pass over a split (or several, taken as one: their files in turn, e.g. ``("train",
    "validation")``): counts, class balance, defect-size statistics, and every check.

    Raises ``DatasetError`` for a missing or empty split, a damaged shard (``verify_shards``), a shard of another
    grid, a dataset that changed since the run's first scan, a schema mismatch, a fault label outside ``labels``, or
    rows shorter than one window.
    """
    names = (split,) if isinstance(split, str) else tuple(split)
    split = "+".join(names)
    files = [f for name in names for f in split_files(data_dir, name)]
    info = _info_or_empty(data_dir)
    _check_same_dataset(data_dir, info)
    lock = held_lock(data_dir)
    if lock is not None:  # every shard this run read, as it read it: what ShardWindows checks again
        lock.memo.setdefault("files", {}).update({Path(path): _file_identity(path) for path in files})
    verify_shards(data_dir, files, info)
    hint = _regenerate_hint(data_dir)
    n_rows = n_windows = 0
    counts = dict.fromkeys(labels, 0)
    s1 = s2 = n_size = 0.0
    for path in files:
        with reading(path, hint):
            pf = pq.ParquetFile(path)
        _check_schema(path, pf.schema_arrow, spec.channels)
        _check_shard_grid(path, pf, info, data_dir)
        for rg in range(pf.num_row_groups):
            with reading(path, hint):
                t = pf.read_row_group(rg, columns=["fault", "status", "fs_hz", "duration_s", "defect_length_mm",
                                                   "speed_rpm"])
            ok = np.asarray(t.column("status").to_pylist()) == "ok"
            faults = np.asarray(t.column("fault").to_pylist(), dtype=object)[ok]
            unknown = sorted(set(faults) - set(labels))
            if unknown:
                raise DatasetError(f"{path.name}: fault label(s) {unknown} not in the label vocabulary "
                                   f"({', '.join(labels)})")
            fs = t.column("fs_hz").to_numpy()[ok]
            rpm = t.column("speed_rpm").to_numpy()[ok]
            n = np.rint(t.column("duration_s").to_numpy()[ok] * fs).astype(int)
            k = spec.n_windows(n, fs, rpm)
            if np.any(k == 0):
                i = int(np.flatnonzero(k == 0)[0])
                what = (f"window_length = {spec.window_length}; lower window_length" if spec.window_revolutions is None
                        else f"window_revolutions = {spec.window_revolutions:g} ({spec.length_for(fs[i], rpm[i])} "
                             f"samples at {rpm[i]:.6g} rpm and {fs[i]:.6g} Hz); lower window_revolutions or "
                             f"lengthen signal.duration_s")
                raise DatasetError(f"{path.name}: a row of {n[i]} samples is shorter than one window: {what}")
            size = t.column("defect_length_mm").to_numpy()[ok]
            for lab, kk, s in zip(faults, k, size, strict=True):
                counts[lab] += int(kk)
                if lab != "healthy":
                    s1, s2, n_size = s1 + kk * s, s2 + kk * s * s, n_size + kk
            n_rows += int(ok.sum())
            n_windows += int(k.sum())
    if n_windows == 0:
        raise DatasetError(f"{data_dir}: split {split!r} is empty (no rows with status 'ok')")
    mean = s1 / n_size if n_size else 0.0
    std = math.sqrt(max(s2 / n_size - mean * mean, 0.0)) if n_size else 1.0
    return SplitSummary(split, tuple(files), n_rows, n_windows, counts, float(mean), float(std) or 1.0)


def iter_rows(path, rg: int, channels):
    """The ``status == 'ok'`` rows of one row group: ``(signals (C, n) float64, metadata dict)``."""
    cols = [*channels, *META_COLUMNS]
    with reading(path, "the shard is damaged or was replaced while it was read"):
        t = pq.ParquetFile(path).read_row_group(rg, columns=cols)
    meta = {c: t.column(c).to_pylist() for c in META_COLUMNS}
    signals = []  # per channel: (offsets, values) of the list column, without a copy
    for c in channels:
        col = t.column(c).combine_chunks()
        signals.append((col.offsets.to_numpy(), col.values.to_numpy(zero_copy_only=False)))
    for r in range(t.num_rows):
        if meta["status"][r] != "ok":
            continue
        sig = np.stack([v[o[r]:o[r + 1]].astype(np.float64) for o, v in signals])  # (C, n)
        yield sig, {c: meta[c][r] for c in META_COLUMNS}


class ShardWindows(IterableDataset):
    """Windows of a split's shards, streamed row group by row group.

    Yields ``(x, label, size_mm, sample_id)``: ``x`` float32 ``(C, L)``, ``label`` int64 class id, ``size_mm``
    float32 defect length (0 for healthy), ``sample_id`` int64 (to aggregate windows per recording).

    With ``shuffle``, the order of row groups is permuted each epoch and windows pass through a shuffle buffer of
    ``buffer_size`` windows. Randomness comes from ``seed`` and the epoch (``set_epoch``), and augmentation from
    ``(seed, epoch, sample_id)``: never from a worker id. With ``num_workers > 0`` the row groups are dealt out
    to the workers in turn.
    """

    def __init__(self, files, spec: WindowSpec, labels=LABELS, *, shuffle: bool = False, buffer_size: int = 1024,
                 augment: Augment | None = None, seed: int = 0, cache_bytes: int = 0, threads: int = 1):
        super().__init__()
        self.threads = threads  # rows of a row group made at once (threads; in the main process only)
        # Model inputs of a row group are the same every epoch unless augmentation draws anew: with
        # ``cache_bytes`` > 0 they are kept (up to that many bytes) and the envelope spectra are computed once.
        self.cache_bytes = cache_bytes
        self._cache: dict = {}
        self._cached_bytes = 0
        self.files = [Path(f) for f in files]
        # each file as it is now (and, under the dataset's lock, as the run's scans found it): a pass that finds
        # another is an error
        self._identity = {f: _file_identity(f) for f in self.files}
        self._data_dir = self.files[0].parent.parent if self.files else None
        self.spec = spec
        self.label_id = {lab: i for i, lab in enumerate(labels)}
        self.shuffle = shuffle
        self.buffer_size = buffer_size
        self.augment = augment or Augment()
        self.seed = seed
        self.epoch = 0

    def set_epoch(self, epoch: int) -> None:
        self.epoch = epoch

    def _check_unchanged(self) -> None:
        """Every file is the one this dataset was given (``_file_identity``), and so is every shard the run's scans
        read under the dataset's lock (``acbb_sim.dataset.checks.held_lock``), else ``DatasetError``."""
        lock = held_lock(self._data_dir) if self._data_dir is not None else None
        files = {**self._identity, **(lock.memo.get("files", {}) if lock is not None else {})}  # the scans' first
        for f, was in files.items():
            if was is None:
                continue
            now = _file_identity(f)
            if now != was:
                what = "removed" if now is None else "replaced or changed"
                raise DatasetError(f"{f}: {what} while it was being read (the dataset was regenerated or edited during "
                                   f"training); nothing is kept: train again once the dataset is complete")

    def _units(self, rng: np.random.Generator) -> list[tuple[Path, int]]:
        units = []
        for f in self.files:
            with reading(f, "the shard is damaged or was replaced while it was read"):
                units += [(f, rg) for rg in range(pq.ParquetFile(f).num_row_groups)]
        if self.shuffle:
            units = [units[i] for i in rng.permutation(len(units))]
        info = get_worker_info()
        return units if info is None else units[info.id::info.num_workers]

    def _row_windows(self, sig: np.ndarray, meta: dict):
        """One row -> its windows' inputs ``(W, C or 2C, L)`` float32, label id, defect length [mm], sample id.
        Pure in the row (its augmentation draws come from ``(seed, epoch, sample_id)``), so rows may run in threads."""
        spec, aug = self.spec, self.augment
        rng = None
        if aug.per_epoch:
            rng = np.random.default_rng(np.random.SeedSequence(self.seed,
                                                               spawn_key=(self.epoch, int(meta["sample_id"]))))
        shift = int(rng.integers(0, aug.max_shift + 1)) if rng is not None and aug.max_shift else 0
        rpm = meta["speed_rpm"]  # [rev/min]: the speed the windows are cut and order-tracked with
        if aug.speed_error:  # once per row: its own stream (a key of one entry, unlike the epochs' two)
            row_rng = np.random.default_rng(np.random.SeedSequence(self.seed, spawn_key=(int(meta["sample_id"]),)))
            rpm = rpm * (1.0 + aug.speed_error * (2.0 * row_rng.random() - 1.0))
        if aug.slow_am:  # once per row, from the row's speed (not the speed_error one: the machine's own)
            sig = sig * slow_modulation(sig.shape[-1], meta["fs_hz"], meta["speed_rpm"], aug.slow_am,
                                        self.seed, int(meta["sample_id"]))
        if aug.broad_am:  # once per row, at the machine's own speed
            sig = sig * broad_modulation(sig.shape[-1], meta["fs_hz"], meta["speed_rpm"], aug.broad_am,
                                         self.seed, int(meta["sample_id"]), broad_am_orders(aug.broad_am_band, meta))
        if aug.shaft_lines:  # once per row, at the machine's own speed
            sig = sig * shaft_modulation(sig.shape[-1], meta["fs_hz"], meta["speed_rpm"], aug.shaft_lines,
                                         self.seed, int(meta["sample_id"]), row_fault_orders(meta))
        if aug.knocks:  # once per row, at the machine's own speed, relative to the row's level
            sig = sig + knock_signal(sig.shape[-1], meta["fs_hz"], meta["speed_rpm"], aug.knocks, self.seed,
                                     int(meta["sample_id"]), float(np.std(sig)))
        w = spec.cut(sig, meta["fs_hz"], rpm, shift)  # (W, C, n)
        if len(w) == 0:
            w = spec.cut(sig, meta["fs_hz"], rpm)
        if rng is not None:
            sd = w.std(axis=-1, keepdims=True)
            w = w * rng.uniform(1 - aug.gain, 1 + aug.gain, size=(w.shape[0], 1, 1))
            w = w + aug.noise_std * sd * rng.standard_normal(w.shape)
        x = spec.inputs(w, np.full(len(w), meta["fs_hz"]), np.full(len(w), rpm))
        size = meta["defect_length_mm"] if meta["fault"] != "healthy" else 0.0
        return x, self.label_id[meta["fault"]], size, meta["sample_id"]

    def _row_group_windows(self, path: Path, rg: int, pool: ThreadPoolExecutor | None = None):
        """One row group -> tensors of its windows: x (W, C, L), label (W,), size (W,), sample id (W,). With a
        ``pool``, its rows are made in the pool's threads (the FFTs and filters release the GIL), in row order:
        the same tensors bit for bit (``tests/test_data.py``)."""
        rows = iter_rows(path, rg, self.spec.channels)
        made = list(pool.map(lambda r: self._row_windows(*r), rows) if pool is not None
                    else (self._row_windows(*r) for r in rows))
        if not made:
            return None
        x = np.concatenate([m[0] for m in made])  # (W, C or 2C, L): inputs per row, whose window lengths may differ
        k = [len(m[0]) for m in made]
        return (torch.from_numpy(x), torch.tensor(np.repeat([m[1] for m in made], k), dtype=torch.int64),
                torch.tensor(np.repeat([m[2] for m in made], k), dtype=torch.float32),
                torch.tensor(np.repeat([m[3] for m in made], k), dtype=torch.int64))

    def __iter__(self):
        self._check_unchanged()
        rng = np.random.default_rng(np.random.SeedSequence(self.seed, spawn_key=(self.epoch,)))
        threads = self.threads if get_worker_info() is None else 1
        with ThreadPoolExecutor(threads) if threads > 1 else contextlib.nullcontext() as pool:
            yield from self._windows(rng, pool)

    def _windows(self, rng: np.random.Generator, pool: ThreadPoolExecutor | None):
        buffer = []
        for path, rg in self._units(rng):
            arrays = self._cache.get((path, rg))
            if arrays is None:
                arrays = self._row_group_windows(path, rg, pool)
                if arrays is None:
                    continue
                size = sum(a.element_size() * a.nelement() for a in arrays)
                if not self.augment.per_epoch and self._cached_bytes + size <= self.cache_bytes:
                    self._cache[path, rg] = arrays
                    self._cached_bytes += size
            kept = (path, rg) in self._cache  # a cached row group stays alive anyway: its windows may be views of it
            for i in range(len(arrays[0])):
                # clone unless cached: a view would keep the whole row group's tensor alive in the shuffle buffer
                item = tuple(a[i] for a in arrays) if kept else tuple(a[i].clone() for a in arrays)
                if not self.shuffle:
                    yield item
                elif len(buffer) < self.buffer_size:
                    buffer.append(item)
                else:
                    j = int(rng.integers(len(buffer)))
                    yield buffer[j]
                    buffer[j] = item
        self._check_unchanged()  # the pass read the files the scan checked (cached inputs: still the same files)
        if buffer:
            for j in rng.permutation(len(buffer)):
                yield buffer[j]
