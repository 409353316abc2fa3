"""One simulated measurement, end to end: bearing -> quasi-static state -> ring dynamics -> sensor -> row.

The row (a dict) is the Parquet schema shared by ``acbb simulate`` and the dataset generator: signals as
float32 lists with their unit in the name, labels and operating condition, and the characteristic
frequencies of the quasi-static solution that was used.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np

from acbb_sim import __version__
from acbb_sim.physics.bearing import Bearing
from acbb_sim.physics.defects import DefectSpec
from acbb_sim.physics.dynamics import FORCE_TOLERANCE, MODELS, STATUS_NAMES, integrate_batch
from acbb_sim.physics.dynamics_setup import build_setup, key_lock
from acbb_sim.physics.kinematics import kinematic_frequencies
from acbb_sim.physics.quasi_static import quasi_static_result
from acbb_sim.physics.sensor import (
    Mode,
    add_noise,
    noise_floor,
    random_modes,
    resample,
    structural_floor,
    transfer_path,
)

from .options import (
    check_simulation,
    column_options,
    config_fields,
    config_values,
    make_record,
    record_stub,
    row_values,
)

__all__ = ["FAULTS", "CHANNELS", "SimulationConfig", "simulate", "simulate_batch", "ROW_COLUMNS", "config_from_row"]

FAULTS = ("healthy", "outer_race", "inner_race", "ball")
CHANNELS = ("accel_y_m_s2", "accel_x_m_s2")
"""The signal columns: the ring's acceleration along the radial load (y) and across it (x)."""
ROW_COLUMNS = (
    "accel_y_m_s2", "accel_x_m_s2", "fs_hz", "duration_s", "fault", "defect_length_mm", "speed_rpm", "radial_load_n",
    "axial_load_n", "bearing", "model", "seed",
    *(o.column for o in column_options()),  # the per-sample options (acbb_sim.dataset.options.OPTIONS), in table order
    "bpfo_hz", "bpfi_hz", "bsf_hz", "ftf_hz", "shaft_hz", "status", "acbb_sim_version",
)
"""The columns of a row, in order. With the bearing's definition they hold every field of the
:class:`SimulationConfig` the row was simulated from, as it was given (:func:`config_from_row` inverts them)."""

# The simulated sensor averages the ring acceleration over intervals of 1/(k fs) before the anti-aliased
# decimation to fs (dynamics module docstring), with k >= MIN_OVERSAMPLE and the interval <= MAX_RECORD_DT, which
# is also the largest RK4 step: the ring-on-contacts resonance (~5-8 kHz) needs omega dt <~ 0.25.
MIN_OVERSAMPLE = 4
MAX_RECORD_DT = 5e-6  # [s]

STAGES = {"cage_angle": 0, "dynamics": 1, "transfer_path": 2, "shaft_am": 3, "random_am": 4, "line_am": 5,
          "tones": 6, "noise": 7, "floor": 8}
"""The simulator's own random stages: stage ``k`` of a simulation draws from ``SeedSequence(seed, spawn_key=(k,))``
(a signal channel ``c`` of the noise stages from ``spawn_key=(k, c)``), so a stage that is switched on or off never
changes what another draws. ``dynamics``: the slip, the spline peaks (one stream per contact) and the ball-track
gate of ``dynamics.defect_kinematics``, each from its own child of that stage's stream."""


def oversample_factor(fs_hz: float) -> int:
    """Recording-interval factor k for an output rate: 4 at 51.2 kHz, 5 at 48 kHz, 17 at 12 kHz."""
    return max(MIN_OVERSAMPLE, math.ceil(1.0 / (fs_hz * MAX_RECORD_DT) - 1e-9))


@dataclass(frozen=True)
class _Condition:
    """The fields of a :class:`SimulationConfig` that are not per-sample options: bearing, condition, label,
    model, signal and seed; and the validation of the whole config."""

    bearing: Bearing
    speed_rpm: float
    radial_load_n: float
    axial_load_n: float
    fault: str = "healthy"
    defect_length_mm: float = 0.0
    model: str = "high_speed"
    duration_s: float = 0.1
    fs_hz: float = 51200.0
    seed: int = 0
    channels: tuple[str, ...] = CHANNELS  # the signals to make (the others are None in the row)

    def __post_init__(self):
        def bad(name, msg):
            raise ValueError(f"{name}: {msg}")

        for name in ("speed_rpm", "radial_load_n", "axial_load_n", "duration_s", "fs_hz", "defect_length_mm"):
            v = getattr(self, name)
            if not (isinstance(v, int | float) and math.isfinite(v)) or v < 0:
                bad(name, f"must be a finite number >= 0, got {v!r}")
        if self.speed_rpm <= 0:
            bad("speed_rpm", f"must be > 0, got {self.speed_rpm}")
        if self.duration_s <= 0 or self.fs_hz <= 0:
            bad("duration_s" if self.duration_s <= 0 else "fs_hz", "must be > 0")
        if self.radial_load_n == 0 and self.axial_load_n == 0:
            bad("radial_load_n", "at least one of radial_load_n, axial_load_n must be > 0")
        if self.fault not in FAULTS:
            bad("fault", f"must be one of {', '.join(FAULTS)}, got {self.fault!r}")
        if self.model not in MODELS:
            bad("model", f"must be one of {', '.join(MODELS)}, got {self.model!r}")
        if self.fault != "healthy" and self.defect_length_mm <= 0:
            bad("defect_length_mm", f"must be > 0 for fault {self.fault!r}")
        if not self.channels or any(c not in CHANNELS for c in self.channels) \
                or len(set(self.channels)) != len(self.channels):
            bad("channels", f"must be distinct names of {', '.join(CHANNELS)}, got {self.channels!r}")
        object.__setattr__(self, "channels", tuple(self.channels))
        for name, value in check_simulation(self).items():  # the options: by their table entries
            object.__setattr__(self, name, value)

    def defect(self) -> DefectSpec:
        loc = "none" if self.fault == "healthy" else self.fault
        length = 0.0 if self.fault == "healthy" else self.defect_length_mm * 1e-3
        return DefectSpec(loc, length, self.defect_width_mm * 1e-3, self.defect_depth_mm * 1e-3,
                          excitation=self.excitation, angle=math.radians(self.defect_angle_deg), cap=self.cap,
                          coupling=self.coupling)


def record_stubs() -> str:
    """The static declaration of :class:`SimulationConfig`, as the ``TYPE_CHECKING`` block below holds it
    (``tests/test_options.py`` fails when it differs from the table)."""
    return record_stub("SimulationConfig", config_fields(), base="_Condition", extra=("extra: dict = ...",))


if TYPE_CHECKING:  # for editors and type checkers: record_stubs(), kept fresh by a test
    @dataclass(frozen=True)
    class SimulationConfig(_Condition):
        defect_width_mm: float = ...
        defect_depth_mm: float = ...
        excitation: str = ...
        cap: str = ...
        coupling: bool = ...
        defect_angle_deg: float = ...
        snr_db: float | None = ...
        noise_rms_m_s2: float | None = ...
        noise_color: str = ...
        noise_structural: float = ...
        gain_error: float = ...
        shaft_am: float = ...
        shaft_power: float = ...
        random_am: float = ...
        random_am_hz: float = ...
        line_hz: float = ...
        line_am: float = ...
        tones: tuple[tuple[float, float], ...] = ...
        transfer_modes: tuple[Mode, ...] | None = ...
        slip_std: float = ...
        ball_track_fraction: float = ...
        ball_track_memory: float = ...
        race_control: str = ...
        gyro_sign: str = ...
        steps_per_transit: int = ...
        settle_s: float = ...
        extra: dict = ...
else:
    SimulationConfig = make_record(
        "SimulationConfig", __name__,
        """A single simulation, validated. Units are in the names; see ``acbb simulate --help``.

        Fields: those of the condition (``bearing``, ``speed_rpm``, ``radial_load_n``, ``axial_load_n``,
        ``fault``, ``defect_length_mm``, ``model``, ``duration_s``, ``fs_hz``, ``seed``, ``channels``), then one per
        row column of :data:`acbb_sim.dataset.options.OPTIONS` in column order (``defect_width_mm`` ...
        ``settle_s``; default, bounds and docs there), then ``extra`` (labels carried into the row, not compared).""",
        [*config_fields(), ("extra", dict, field(default_factory=dict, compare=False))], bases=(_Condition,))


@functools.lru_cache(maxsize=256)
def _quasi_static_cached(bearing: Bearing, speed_rpm: float, axial_load_n: float, radial_load_n: float,
                         race_control: str, gyro_sign: str):
    return quasi_static_result(bearing, speed_rpm, axial_load_n, radial_load_n, race_control=race_control,
                               gyro_sign=gyro_sign)


def _quasi_static(*key):
    """Quasi-static state, cached per operating point (a dataset simulates many samples of one condition); under
    the key's lock, so that threads needing the same point solve it once."""
    with key_lock(key):
        return _quasi_static_cached(*key)


def _stage_rng(cfg: SimulationConfig, stage: str, *sub: int) -> np.random.Generator:
    """The random stream of one of the simulator's stages (``STAGES``)."""
    return np.random.default_rng(np.random.SeedSequence(cfg.seed, spawn_key=(STAGES[stage], *sub)))


def _prepare(cfg: SimulationConfig):
    result = _quasi_static(cfg.bearing, float(cfg.speed_rpm), float(cfg.axial_load_n), float(cfg.radial_load_n),
                           cfg.race_control, cfg.gyro_sign)
    qs = result.unwrap()  # a status other than converged: QuasiStaticError with its message (``acbb``: one line)
    dt_rec = 1.0 / (oversample_factor(cfg.fs_hz) * cfg.fs_hz)
    settle = math.ceil(cfg.settle_s * cfg.fs_hz) / cfg.fs_hz  # whole output periods: t = 0 on a sample
    cage_angle0 = float(_stage_rng(cfg, "cage_angle").uniform(0, 2 * math.pi))
    setup = build_setup(cfg.bearing, qs, cfg.defect(), model=cfg.model, duration=cfg.duration_s, dt_coarse=dt_rec,
                        settle_time=settle, steps_per_transit=cfg.steps_per_transit, slip_std=cfg.slip_std,
                        cage_angle0=cage_angle0, rng=_stage_rng(cfg, "dynamics"),
                        ball_track_fraction=cfg.ball_track_fraction, ball_track_memory=cfg.ball_track_memory,
                        step_rule="long", force_tolerance=FORCE_TOLERANCE)
    return qs, setup


def _finish(cfg: SimulationConfig, qs, traj) -> dict:
    fs_int = traj.fs
    n_out = int(round(cfg.duration_s * cfg.fs_hz))
    modes = cfg.transfer_modes if cfg.transfer_modes is not None else random_modes(_stage_rng(cfg, "transfer_path"))
    signals = {}
    if traj.status == 0:
        # (c, n): the channels asked for (y is state 1, x state 0); the path and the resampling filter all rows at
        # once, row by row, so a channel's signal does not depend on which others are made
        made = [c for c in CHANNELS if c in cfg.channels]
        # (c, n) C-ordered, as the fancy-indexed accel[:, cols].T was: the filters' sums follow the strides
        both = np.stack([traj.acceleration(1 if c == "accel_y_m_s2" else 0) for c in made])
        both = both - both.mean(axis=1, keepdims=True)  # an accelerometer does not see the static mean
        if modes:
            both = transfer_path(both, fs_int, modes)
        both = resample(both, fs_int, cfg.fs_hz)[:, :n_out]
        t = np.arange(both.shape[1]) / cfg.fs_hz
        if cfg.shaft_am and cfg.shaft_power > 0:
            both = both * _pulse_modulation(t, cfg.speed_rpm / 60.0, cfg.shaft_am, cfg.shaft_power,
                                            _stage_rng(cfg, "shaft_am"))
        elif cfg.shaft_am:
            both = both * _modulation(t, cfg.speed_rpm / 60.0, cfg.shaft_am, _stage_rng(cfg, "shaft_am"))
        if cfg.random_am:
            both = both * _random_modulation(len(t), cfg.fs_hz, cfg.random_am_hz, cfg.random_am,
                                             _stage_rng(cfg, "random_am"))
        line = _modulation(t, 2.0 * cfg.line_hz, cfg.line_am, _stage_rng(cfg, "line_am")) if cfg.line_am else None
        if cfg.tones:
            tones = _tone_modulation(t, cfg.tones, _stage_rng(cfg, "tones"))
            line = tones if line is None else line * tones
        for a, name in zip(both, made, strict=True):
            c = CHANNELS.index(name)  # the channel's own noise streams, whichever others are made
            a = add_noise(a, cfg.snr_db, _stage_rng(cfg, "noise", c), cfg.noise_color)
            if cfg.noise_rms_m_s2:
                # An absolute floor: unlike an SNR it keeps amplitude information, so a healthy bearing's tiny
                # vibration drowns in it while a fault's impacts stand out (reference §5 item 5).
                rng = _stage_rng(cfg, "floor", c)
                if cfg.noise_structural:
                    floor = structural_floor(len(a), cfg.noise_rms_m_s2, cfg.noise_structural, modes, cfg.fs_hz,
                                             rng, cfg.noise_color)
                else:
                    floor = noise_floor(len(a), cfg.noise_rms_m_s2, rng, cfg.noise_color)
                a = a + (floor if line is None else floor * line)
            # The sensor's sensitivity error scales everything it records (ISO 16063-21: calibration of the
            # accelerometer's sensitivity); exact for 0.
            signals[name] = (a * (1.0 + cfg.gain_error)).astype(np.float32)
    if cfg.model == "original":
        freqs = kinematic_frequencies(cfg.bearing, cfg.speed_rpm)
    else:
        freqs = qs.frequencies_hz
    return {
        "accel_y_m_s2": signals.get("accel_y_m_s2"),
        "accel_x_m_s2": signals.get("accel_x_m_s2"),
        "fs_hz": float(cfg.fs_hz),
        "duration_s": float(cfg.duration_s),
        "fault": cfg.fault,
        "defect_length_mm": float(cfg.defect_length_mm if cfg.fault != "healthy" else 0.0),
        "speed_rpm": float(cfg.speed_rpm),
        "radial_load_n": float(cfg.radial_load_n),
        "axial_load_n": float(cfg.axial_load_n),
        "bearing": cfg.bearing.name,
        "model": cfg.model,
        "seed": int(cfg.seed),
        # As given, also where they have no effect (no floor, not a ball fault): the row determines the simulation.
        **row_values(cfg),
        "bpfo_hz": float(freqs["bpfo"]),
        "bpfi_hz": float(freqs["bpfi"]),
        "bsf_hz": float(freqs["bsf"]),
        "ftf_hz": float(freqs["ftf"]),
        "shaft_hz": float(freqs["shaft"]),
        "status": STATUS_NAMES[traj.status],
        "acbb_sim_version": __version__,
    }


def config_from_row(row: dict, bearing: Bearing) -> SimulationConfig:
    """The :class:`SimulationConfig` a row was simulated from: the inverse of the row's columns.

    Parameters
    ----------
    row : dict
        A row of ``acbb simulate`` or of a dataset shard (its ``ROW_COLUMNS``; other columns are ignored).
    bearing : Bearing
        The bearing named by the row's ``bearing`` column (a row holds its name only; a dataset's
        ``dataset_info.json`` holds its definition).

    Returns
    -------
    SimulationConfig
        Equal to the configuration that gave the row: simulating it gives the row's signals bit for bit.

    Raises
    ------
    ValueError
        If the row lacks a column (a row of an older data format) or names another bearing.
    """
    missing = [c for c in ROW_COLUMNS if c not in row and not c.startswith("accel_")]
    if missing:
        raise ValueError(f"the row has no column {', '.join(missing)}: written by an older data format, it cannot "
                         f"be rebuilt from its columns")
    if row["bearing"] != bearing.name:
        raise ValueError(f"the row is of bearing {row['bearing']!r}, not {bearing.name!r}")
    return SimulationConfig(
        bearing=bearing, speed_rpm=row["speed_rpm"], radial_load_n=row["radial_load_n"],
        axial_load_n=row["axial_load_n"], fault=row["fault"], defect_length_mm=row["defect_length_mm"],
        model=row["model"], duration_s=row["duration_s"], fs_hz=row["fs_hz"], seed=int(row["seed"]),
        channels=tuple(c for c in CHANNELS if row.get(c) is not None) or CHANNELS, **config_values(row))


def _modulation(t: np.ndarray, f0: float, depth: float, rng: np.random.Generator) -> np.ndarray:
    """Amplitude-modulation envelope ``1 + m1 cos(2 pi f0 t + p1) + m2 cos(4 pi f0 t + p2)``, shape (n,).

    m1 = ``depth``, m2 = ``depth`` u / 2 with u ~ U(0, 1), phases uniform (4 draws from ``rng``). Used for the
    load modulation of the bearing signal by shaft unbalance and misalignment (f0 = shaft rate, 1x and 2x) and for
    the modulation of the background by the motor's electromagnetic forces (f0 = 2 x mains), which put lines at
    these frequencies into every envelope spectrum whatever the fault (reference §5 item 5; Randall & Antoni,
    MSSP 25 (2011) 485, Sec. 2). Positive for depth <= 2/3 (``MAX_AM_DEPTH``).
    """
    u = rng.random(4)
    m2 = depth * u[0] / 2
    return (1.0 + depth * np.cos(2 * np.pi * f0 * t + 2 * np.pi * u[1])
            + m2 * np.cos(4 * np.pi * f0 * t + 2 * np.pi * u[2]))


def _tone_modulation(t: np.ndarray, tones, rng: np.random.Generator) -> np.ndarray:
    """Amplitude of the background under other machinery, ``|1 + sum_k d_k cos(2 pi f_k t + p_k)|``, shape (n,).

    ``tones`` are (f_k [Hz], d_k) pairs, phases uniform (one draw per tone from ``rng``). A test rig's other rotating
    parts (motor fan and rotor bars, coupling, dynamometer, encoder) and the mains put discrete lines into every
    envelope spectrum that belong to no bearing fault (Randall & Antoni, MSSP 25 (2011) 485, Sec. 2; the healthy
    CWRU record has lines at 45, 60, 75, 120, 240 and 360 Hz). The absolute value is the floor's amplitude where the
    sum dips below -1 (a Gaussian floor times m(t) has the law of the floor times |m(t)|); where sum d_k < 1 the sum
    never does, and the factor is ``1 + sum`` itself, bit for bit.
    """
    phases = 2 * np.pi * rng.random(len(tones))
    out = np.ones_like(t)
    for (f, d), p in zip(tones, phases, strict=True):
        out += d * np.cos(2 * np.pi * f * t + p)
    return np.abs(out, out=out)


def _pulse_modulation(t: np.ndarray, f0: float, depth: float, power: float, rng: np.random.Generator) -> np.ndarray:
    """Once-per-revolution load modulation ``1 - d + d c ((1 + cos(2 pi f0 t + p)) / 2)^q``, shape (n,), mean 1.

    d = ``depth`` in [0, 1], q = ``power`` > 0, phase p uniform (one draw from ``rng``); c = 1 / mean of the pulse
    over a period, ``sqrt(pi) Gamma(q + 1) / Gamma(q + 1/2)`` (the Wallis integral). A rotating load (unbalance,
    misalignment) that is comparable to the static load swings the contact load on a stationary outer-race
    defect, or on a ball in the load zone, through a once-per-revolution cycle; the impacts grow and fade with it
    (Randall & Antoni, MSSP 25 (2011) 485, Sec. 2.1). With d near 1 and q large they exist over part of each
    revolution only, which puts 1x sidebands beside every fault line and 1x harmonics in the envelope spectrum,
    as the CWRU OR021@6 records show. q = 1 and d = 1 give the cosine law of depth 1; q -> 0 no modulation.
    """
    phase = 2 * np.pi * rng.random()
    c = math.exp(0.5 * math.log(math.pi) + math.lgamma(power + 1.0) - math.lgamma(power + 0.5))
    pulse = (0.5 * (1.0 + np.cos(2 * np.pi * f0 * t + phase))) ** power
    return 1.0 - depth + depth * c * pulse


def _random_modulation(n: int, fs_hz: float, band_hz: float, sigma: float, rng: np.random.Generator) -> np.ndarray:
    """Slow random amplitude modulation ``exp(sigma g - sigma^2 / 2)``, shape (n,), mean 1 in expectation.

    g is Gaussian noise band-limited to ``band_hz`` (an ideal low-pass in the frequency domain) and scaled to unit
    variance; log-normal, so the envelope stays positive at any ``sigma``. A load, speed or lubrication state that
    wanders from one revolution to the next makes the impacts of a real defect swell and fade irregularly
    (Antoni & Randall, "Differential diagnosis of gear and bearing faults", J. Vib. Acoust. 124 (2002) 165: the
    bearing signal is cyclostationary, not periodic); in the envelope spectrum this is a hump at low frequency
    in every fault class, not the ball fault's cage line only.
    """
    spec = np.fft.rfft(rng.standard_normal(n))
    spec[np.fft.rfftfreq(n, 1.0 / fs_hz) > band_hz] = 0.0
    spec[0] = 0.0
    g = np.fft.irfft(spec, n)
    sd = g.std()
    g = g / sd if sd > 0 else g
    return np.exp(sigma * g - 0.5 * sigma**2)


def simulate_batch(configs: list[SimulationConfig], parallel: bool = True) -> list[dict]:
    """Simulate several configurations; the integrations run in parallel over numba threads (``parallel``) or in
    the calling thread without the GIL (for callers that are parallel themselves)."""
    prepared = [_prepare(c) for c in configs]
    trajs = integrate_batch([p[1] for p in prepared], parallel=parallel)
    return [_finish(c, p[0], t) for c, p, t in zip(configs, prepared, trajs, strict=True)]


def simulate(config: SimulationConfig) -> dict:
    """Simulate one configuration and return its row (see ``ROW_COLUMNS``), in the calling thread: numba's parallel
    kernel has nothing to share out over one simulation, and the same compiled ``_integrate_one`` gives the same
    bits either way. So generation (whose reference levels come through here) and ``acbb simulate`` never compile
    or load the parallel kernel (about 10 s less of a first run's compile, 2026-12-24)."""
    return simulate_batch([config], parallel=False)[0]
