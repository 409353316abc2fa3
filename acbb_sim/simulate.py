"""One simulated measurement, end to end: bearing -> quasi-static state -> ring dynamics -> sensor -> row.

The row (a dict) is the Parquet schema shared by ``acbb simulate`` and the dataset generator: signals as
float32 lists with their unit in the name, labels and operating condition, and the characteristic
frequencies of the quasi-static solution that was used.
"""

from __future__ import annotations

import functools
import json
import math
from dataclasses import dataclass, field

import numpy as np

from . import __version__
from .bearing import Bearing
from .defects import CAP_MODES, EXCITATIONS, DefectSpec
from .dynamics import (
    DEFAULT_STEPS_PER_TRANSIT,
    FORCE_TOLERANCE,
    MODELS,
    STATUS_NAMES,
    build_setup,
    integrate_batch,
    key_lock,
)
from .kinematics import kinematic_frequencies
from .quasi_static import quasi_static_result
from .sensor import Mode, add_noise, noise_floor, random_modes, resample, structural_floor, transfer_path

__all__ = ["FAULTS", "SimulationConfig", "simulate", "simulate_batch", "ROW_COLUMNS", "config_from_row"]

FAULTS = ("healthy", "outer_race", "inner_race", "ball")
ROW_COLUMNS = (
    "accel_y_m_s2", "accel_x_m_s2", "fs_hz", "duration_s", "fault", "defect_length_mm", "defect_width_mm",
    "defect_depth_mm", "excitation", "cap", "coupling", "speed_rpm", "radial_load_n", "axial_load_n", "bearing",
    "model", "seed", "snr_db", "noise_color", "noise_rms_m_s2", "noise_structural", "shaft_am", "shaft_power",
    "random_am", "random_am_hz", "line_hz", "line_am", "tones", "slip_std", "ball_track_fraction",
    "ball_track_memory", "defect_angle_deg", "transfer_path", "race_control", "gyro_sign", "steps_per_transit",
    "settle_s", "bpfo_hz", "bpfi_hz", "bsf_hz", "ftf_hz", "shaft_hz", "status", "acbb_sim_version",
)
"""The columns of a row, in order. With the bearing's definition they hold every field of the
:class:`SimulationConfig` the row was simulated from, as it was given (:func:`config_from_row` inverts them)."""

# The simulated sensor averages the ring acceleration over intervals of 1/(k fs) before the anti-aliased
# decimation to fs (dynamics module docstring), with k >= MIN_OVERSAMPLE and the interval <= MAX_RECORD_DT, which
# is also the largest RK4 step: the ring-on-contacts resonance (~5-8 kHz) needs omega dt <~ 0.25.
MIN_OVERSAMPLE = 4
MAX_AM_DEPTH = 0.6  # largest shaft_am / line_am under the cosine law: 1 - m - m/2 > 0
MAX_RANDOM_AM = 1.5  # largest random_am (log-amplitude std): exp(+-3 sigma) spans a factor of 8000
MAX_SHAFT_POWER = 32.0  # largest power of the raised-cosine shaft modulation (half-height width ~1/10 revolution)
MAX_RECORD_DT = 5e-6  # [s]
MAX_TRACK_MEMORY = 1000.0  # largest ball_track_memory [contacts]
MAX_TONES_AM = 0.9  # largest sum of the tone depths: 1 - sum > 0


def oversample_factor(fs_hz: float) -> int:
    """Recording-interval factor k for an output rate: 4 at 51.2 kHz, 5 at 48 kHz, 17 at 12 kHz."""
    return max(MIN_OVERSAMPLE, math.ceil(1.0 / (fs_hz * MAX_RECORD_DT) - 1e-9))


@dataclass(frozen=True)
class SimulationConfig:
    """A single simulation, validated. Units are in the names; see ``acbb simulate --help``."""

    bearing: Bearing
    speed_rpm: float
    radial_load_n: float
    axial_load_n: float
    fault: str = "healthy"
    defect_length_mm: float = 0.0
    defect_width_mm: float = 0.1
    defect_depth_mm: float = 0.1
    excitation: str = "spline"
    cap: str = "rolling"
    defect_angle_deg: float = 90.0  # 90 deg = +y, the direction of the radial load: centre of the load zone
    model: str = "high_speed"
    duration_s: float = 0.1
    fs_hz: float = 51200.0
    snr_db: float | None = None
    noise_color: str = "white"
    noise_rms_m_s2: float | None = None  # absolute noise floor (sensor + background), added after the SNR noise
    noise_structural: float = 0.0  # share of the floor's power that is background through the structural path
    shaft_am: float = 0.0  # depth of the 1x shaft-rate amplitude modulation of the bearing signal (2x: up to half)
    shaft_power: float = 0.0  # > 0: shaft AM as a raised-cosine pulse of this power (depth up to 1); 0: 1x + 2x cosine
    random_am: float = 0.0  # std of the log of a slow random amplitude modulation of the bearing signal [-]
    random_am_hz: float = 60.0  # its bandwidth [Hz]
    line_hz: float = 60.0  # mains frequency [Hz]
    line_am: float = 0.0  # depth of the 2x mains amplitude modulation of the noise floor (4x: up to half)
    tones: tuple[tuple[float, float], ...] = ()  # (frequency_hz, depth) AM tones of the floor: other machinery
    slip_std: float = 0.0
    ball_track_fraction: float = 1.0  # ball fault: share of race contacts that meet the defect (spin-axis wander)
    ball_track_memory: float = 2.0  # its correlation length [contacts]
    transfer_modes: tuple[Mode, ...] | None = ()  # () none; None: random modes drawn from the seed
    seed: int = 0
    race_control: str = "outer"
    gyro_sign: str = "harris"
    coupling: bool = False
    steps_per_transit: int = DEFAULT_STEPS_PER_TRANSIT
    settle_s: float = 0.002
    extra: dict = field(default_factory=dict, compare=False)

    def __post_init__(self):
        def bad(name, msg):
            raise ValueError(f"{name}: {msg}")

        for name in ("speed_rpm", "radial_load_n", "axial_load_n", "duration_s", "fs_hz"):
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
        if self.excitation not in EXCITATIONS:
            bad("excitation", f"must be one of {', '.join(EXCITATIONS)}, got {self.excitation!r}")
        if self.cap not in CAP_MODES:
            bad("cap", f"must be one of {', '.join(CAP_MODES)}, got {self.cap!r}")
        for name in ("defect_length_mm", "defect_width_mm", "defect_depth_mm", "slip_std"):
            v = getattr(self, name)
            if not (isinstance(v, int | float) and math.isfinite(v)) or v < 0:
                bad(name, f"must be a finite number >= 0, got {v!r}")
        if self.fault != "healthy" and self.defect_length_mm <= 0:
            bad("defect_length_mm", f"must be > 0 for fault {self.fault!r}")
        if self.snr_db is not None and not math.isfinite(self.snr_db):
            bad("snr_db", f"must be a finite number, got {self.snr_db!r}")
        if self.noise_rms_m_s2 is not None and not (math.isfinite(self.noise_rms_m_s2) and self.noise_rms_m_s2 >= 0):
            bad("noise_rms_m_s2", f"must be a finite number >= 0, got {self.noise_rms_m_s2!r}")
        if not (isinstance(self.noise_structural, int | float) and 0 <= self.noise_structural <= 1):
            bad("noise_structural", f"must be a share of the floor's power in [0, 1], got {self.noise_structural!r}")
        if not (isinstance(self.shaft_power, int | float) and 0 <= self.shaft_power <= MAX_SHAFT_POWER):
            bad("shaft_power", f"must be a number in [0, {MAX_SHAFT_POWER}] (0: the cosine law), "
                               f"got {self.shaft_power!r}")
        for name in ("shaft_am", "line_am"):
            v = getattr(self, name)
            top = 1.0 if name == "shaft_am" and self.shaft_power > 0 else MAX_AM_DEPTH
            if not (isinstance(v, int | float) and 0 <= v <= top):
                bad(name, f"must be a modulation depth in [0, {top:g}] (the envelope stays >= 0), got {v!r}")
        if not (isinstance(self.random_am, int | float) and 0 <= self.random_am <= MAX_RANDOM_AM):
            bad("random_am", f"must be a log-amplitude std in [0, {MAX_RANDOM_AM}], got {self.random_am!r}")
        if not (isinstance(self.random_am_hz, int | float) and 0 < self.random_am_hz < self.fs_hz / 2):
            bad("random_am_hz", f"must be a bandwidth in (0, fs_hz / 2) [Hz], got {self.random_am_hz!r}")
        if not (isinstance(self.ball_track_fraction, int | float) and 0 < self.ball_track_fraction <= 1):
            bad("ball_track_fraction", f"must be a share of contacts in (0, 1], got {self.ball_track_fraction!r}")
        if not (isinstance(self.ball_track_memory, int | float) and 0 < self.ball_track_memory <= MAX_TRACK_MEMORY):
            bad("ball_track_memory", f"must be a number of contacts in (0, {MAX_TRACK_MEMORY:g}], "
                                     f"got {self.ball_track_memory!r}")
        try:
            tones = tuple((float(f), float(d)) for f, d in self.tones)
        except (TypeError, ValueError):
            bad("tones", f"must be (frequency_hz, depth) pairs, got {self.tones!r}")
        if any(not (0 < f < self.fs_hz / 2) or not (d >= 0) for f, d in tones) \
                or sum(d for _, d in tones) > MAX_TONES_AM:
            bad("tones", f"need frequencies in (0, fs_hz / 2) and depths >= 0 summing to <= {MAX_TONES_AM:g} "
                         f"(the envelope stays > 0), got {self.tones!r}")
        object.__setattr__(self, "tones", tones)
        if not (isinstance(self.line_hz, int | float) and math.isfinite(self.line_hz) and self.line_hz > 0):
            bad("line_hz", f"must be a frequency > 0 [Hz], got {self.line_hz!r}")

    def defect(self) -> DefectSpec:
        loc = "none" if self.fault == "healthy" else self.fault
        length = 0.0 if self.fault == "healthy" else self.defect_length_mm * 1e-3
        return DefectSpec(loc, length, self.defect_width_mm * 1e-3, self.defect_depth_mm * 1e-3,
                          excitation=self.excitation, angle=math.radians(self.defect_angle_deg), cap=self.cap,
                          coupling=self.coupling)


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


def _prepare(cfg: SimulationConfig):
    rng = np.random.default_rng(np.random.SeedSequence(cfg.seed))
    result = _quasi_static(cfg.bearing, float(cfg.speed_rpm), float(cfg.axial_load_n), float(cfg.radial_load_n),
                           cfg.race_control, cfg.gyro_sign)
    qs = result.unwrap()  # a status other than converged: QuasiStaticError with its message (``acbb``: one line)
    dt_rec = 1.0 / (oversample_factor(cfg.fs_hz) * cfg.fs_hz)
    settle = math.ceil(cfg.settle_s * cfg.fs_hz) / cfg.fs_hz  # whole output periods: t = 0 on a sample
    setup = build_setup(cfg.bearing, qs, cfg.defect(), model=cfg.model, duration=cfg.duration_s, dt_coarse=dt_rec,
                        settle_time=settle, steps_per_transit=cfg.steps_per_transit, slip_std=cfg.slip_std,
                        cage_angle0=float(rng.uniform(0, 2 * math.pi)), rng=rng,
                        ball_track_fraction=cfg.ball_track_fraction, ball_track_memory=cfg.ball_track_memory,
                        step_rule="long", force_tolerance=FORCE_TOLERANCE)
    return qs, setup, rng


def _finish(cfg: SimulationConfig, qs, traj, rng) -> dict:
    fs_int = traj.fs
    n_out = int(round(cfg.duration_s * cfg.fs_hz))
    modes = cfg.transfer_modes if cfg.transfer_modes is not None else random_modes(rng)
    signals = {}
    if traj.status == 0:
        both = traj.accel[:, [1, 0]].T  # (2, n): y, x; the path and the resampling filter both rows at once
        both = both - both.mean(axis=1, keepdims=True)  # an accelerometer does not see the static mean
        if modes:
            both = transfer_path(both, fs_int, modes)
        both = resample(both, fs_int, cfg.fs_hz)[:, :n_out]
        t = np.arange(both.shape[1]) / cfg.fs_hz
        if cfg.shaft_am and cfg.shaft_power > 0:
            both = both * _pulse_modulation(t, cfg.speed_rpm / 60.0, cfg.shaft_am, cfg.shaft_power, rng)
        elif cfg.shaft_am:
            both = both * _modulation(t, cfg.speed_rpm / 60.0, cfg.shaft_am, rng)
        if cfg.random_am:
            both = both * _random_modulation(len(t), cfg.fs_hz, cfg.random_am_hz, cfg.random_am, rng)
        line = _modulation(t, 2.0 * cfg.line_hz, cfg.line_am, rng) if cfg.line_am else None
        if cfg.tones:
            tones = _tone_modulation(t, cfg.tones, rng)
            line = tones if line is None else line * tones
        for a, name in zip(both, ("accel_y_m_s2", "accel_x_m_s2"), strict=True):
            a = add_noise(a, cfg.snr_db, rng, cfg.noise_color)
            if cfg.noise_rms_m_s2:
                # An absolute floor: unlike an SNR it keeps amplitude information, so a healthy bearing's tiny
                # vibration drowns in it while a fault's impacts stand out (reference §5 item 5).
                if cfg.noise_structural:
                    floor = structural_floor(len(a), cfg.noise_rms_m_s2, cfg.noise_structural, modes, cfg.fs_hz,
                                             rng, cfg.noise_color)
                else:
                    floor = noise_floor(len(a), cfg.noise_rms_m_s2, rng, cfg.noise_color)
                a = a + (floor if line is None else floor * line)
            signals[name] = a.astype(np.float32)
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
        "defect_width_mm": float(cfg.defect_width_mm),
        "defect_depth_mm": float(cfg.defect_depth_mm),
        "excitation": cfg.excitation,
        "cap": cfg.cap,
        "coupling": bool(cfg.coupling),
        "speed_rpm": float(cfg.speed_rpm),
        "radial_load_n": float(cfg.radial_load_n),
        "axial_load_n": float(cfg.axial_load_n),
        "bearing": cfg.bearing.name,
        "model": cfg.model,
        "seed": int(cfg.seed),
        "snr_db": None if cfg.snr_db is None else float(cfg.snr_db),
        "noise_color": cfg.noise_color,
        "noise_rms_m_s2": None if cfg.noise_rms_m_s2 is None else float(cfg.noise_rms_m_s2),
        # As given, also where they have no effect (no floor, not a ball fault): the row determines the simulation.
        "noise_structural": float(cfg.noise_structural),
        "shaft_am": float(cfg.shaft_am),
        "shaft_power": float(cfg.shaft_power),
        "random_am": float(cfg.random_am),
        "random_am_hz": float(cfg.random_am_hz),
        "line_hz": float(cfg.line_hz),
        "line_am": float(cfg.line_am),
        "tones": json.dumps([[f, d] for f, d in cfg.tones]),  # repr of each float: read back exactly
        "slip_std": float(cfg.slip_std),
        "ball_track_fraction": float(cfg.ball_track_fraction),
        "ball_track_memory": float(cfg.ball_track_memory),
        "defect_angle_deg": float(cfg.defect_angle_deg),
        "transfer_path": _transfer_path_label(cfg.transfer_modes),
        "race_control": cfg.race_control,
        "gyro_sign": cfg.gyro_sign,
        "steps_per_transit": int(cfg.steps_per_transit),
        "settle_s": float(cfg.settle_s),
        "bpfo_hz": float(freqs["bpfo"]),
        "bpfi_hz": float(freqs["bpfi"]),
        "bsf_hz": float(freqs["bsf"]),
        "ftf_hz": float(freqs["ftf"]),
        "shaft_hz": float(freqs["shaft"]),
        "status": STATUS_NAMES[traj.status],
        "acbb_sim_version": __version__,
    }


def _transfer_path_label(modes: tuple[Mode, ...] | None) -> str:
    """The row's ``transfer_path``: ``none`` (no path), ``random`` (modes drawn from the seed by
    ``sensor.random_modes`` with its defaults) or the modes as JSON ``[[frequency_hz, damping_ratio, weight], ...]``."""
    if modes is None:
        return "random"
    if not modes:
        return "none"
    return json.dumps([[m.frequency_hz, m.damping_ratio, m.weight] for m in modes])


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
    path = row["transfer_path"]
    modes = None if path == "random" else () if path == "none" else tuple(Mode(*m) for m in json.loads(path))
    return SimulationConfig(
        bearing=bearing, speed_rpm=row["speed_rpm"], radial_load_n=row["radial_load_n"],
        axial_load_n=row["axial_load_n"], fault=row["fault"], defect_length_mm=row["defect_length_mm"],
        defect_width_mm=row["defect_width_mm"], defect_depth_mm=row["defect_depth_mm"], excitation=row["excitation"],
        cap=row["cap"], coupling=bool(row["coupling"]), defect_angle_deg=row["defect_angle_deg"], model=row["model"],
        duration_s=row["duration_s"], fs_hz=row["fs_hz"], snr_db=row["snr_db"], noise_color=row["noise_color"],
        noise_rms_m_s2=row["noise_rms_m_s2"], noise_structural=row["noise_structural"], shaft_am=row["shaft_am"],
        shaft_power=row["shaft_power"], random_am=row["random_am"], random_am_hz=row["random_am_hz"],
        line_hz=row["line_hz"], line_am=row["line_am"], tones=tuple(tuple(t) for t in json.loads(row["tones"])),
        slip_std=row["slip_std"], ball_track_fraction=row["ball_track_fraction"],
        ball_track_memory=row["ball_track_memory"], transfer_modes=modes, seed=int(row["seed"]),
        race_control=row["race_control"], gyro_sign=row["gyro_sign"],
        steps_per_transit=int(row["steps_per_transit"]), settle_s=row["settle_s"])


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
    """Amplitude modulation of the background by other machinery, ``1 + sum_k d_k cos(2 pi f_k t + p_k)``, (n,).

    ``tones`` are (f_k [Hz], d_k) pairs, phases uniform (one draw per tone from ``rng``). A test rig's other rotating
    parts (motor fan and rotor bars, coupling, dynamometer, encoder) and the mains put discrete lines into every
    envelope spectrum that belong to no bearing fault (Randall & Antoni, MSSP 25 (2011) 485, Sec. 2; the healthy
    CWRU record has lines at 45, 60, 75, 120, 240 and 360 Hz). Positive while sum d_k < 1 (``MAX_TONES_AM``).
    """
    phases = 2 * np.pi * rng.random(len(tones))
    out = np.ones_like(t)
    for (f, d), p in zip(tones, phases, strict=True):
        out += d * np.cos(2 * np.pi * f * t + p)
    return out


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
    return [_finish(c, p[0], t, p[2]) for c, p, t in zip(configs, prepared, trajs, strict=True)]


def simulate(config: SimulationConfig) -> dict:
    """Simulate one configuration and return its row (see ``ROW_COLUMNS``)."""
    return simulate_batch([config])[0]
