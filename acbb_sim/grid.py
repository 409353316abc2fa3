"""Dataset grid files: YAML -> one frozen, validated :class:`GridConfig`.

A grid describes a whole dataset: the bearing and model, the signal, the cartesian product of operating
conditions and defects, how many samples to draw per condition, what is randomised per sample, how the
conditions are split and how the shards are sized. It is validated once, here; everything downstream
(:mod:`acbb_sim.generate`) receives typed objects.

Every error is a :class:`GridError` whose message starts with the dotted key, says what is allowed and what
was given (``grid.speed_rpm[2]: must be > 0, got -100``). Unknown keys are errors.

Schema (``schema_version: 1``); defaults in brackets::

    schema_version: 1                 # required, must be 1
    dataset_id: quick                 # required, [A-Za-z0-9][A-Za-z0-9_.-]* (at most 64 characters)
    seed: 12345                       # required, integer >= 0: the root of every random stream
    description: "..."                # optional free text for the dataset card [""]
    bearing: qin2020                  # required: preset name, path to a bearing YAML (relative to the
                                      #   grid file), or an inline bearing mapping
    model: high_speed                 # required: high_speed | original | qin2020_as_printed
    signal:                           # required
      fs_hz: 51200                    #   output sample rate [Hz], > 0
      duration_s: 0.1                 #   recorded duration [s], > 0
      channels: [accel_y_m_s2, accel_x_m_s2]   # which signal columns to keep [both]
    grid:                             # required; the cartesian product of these non-empty lists
      speed_rpm: [10000, 20000]       #   > 0
      radial_load_n: [500]            #   >= 0
      axial_load_n: [500]             #   >= 0 (radial and axial not both 0)
      fault: [healthy, outer_race, inner_race, ball]
      defect_length_mm: [0.1, 0.3]    #   > 0; not multiplied for healthy
    samples_per_condition: 8          # required, integer >= 1
    shard_size: 256                   # samples per Parquet shard at most [256]
    realism: standard                 # none | standard: a named signal chain (noise, interference, transfer_path,
                                      #   variation and a recommended training band) scaled to fs, the speeds and
                                      #   line_hz (realism_sections); keys given below override it one by one [none]
    defect:
      width_mm: 0.1                   #   >= 0 [0.1]
      depth_mm: 0.1                   #   >= 0 [0.1]
      excitation: spline              #   spline | rectangular | half_sine | triangular [spline]
      cap: rolling                    #   rolling | full | none [rolling]
      coupling: false                 #   the paper's coupling term [false]
      angle_deg: 90                   #   fixed, or [low, high] uniform per sample [90]
    noise:
      snr_db: null                    #   null (no noise), fixed, or [low, high] uniform per sample [null]
      rms_m_s2: null                  #   absolute noise floor [m/s^2]: null, fixed or [low, high] [null]
      color: white                    #   white | pink [white]
      floor_rel: null                 #   the floor instead as a share of the RMS of a reference fault of the grid
                                      #   at the sample's condition (generate.reference_level_m_s2): null, fixed
                                      #   or [low, high]; exclusive with rms_m_s2 [null]
      structural: null                #   share of the floor's power that is machine background reaching the
                                      #   sensor through the transfer path, fixed or [low, high] in [0, 1];
                                      #   needs rms_m_s2; null: none [null]
    interference:
      shaft_am: 0.0                   #   1x (and up to 0.5x that at 2x) shaft-rate AM depth of the bearing
                                      #   signal, fixed or [low, high], 0..0.6 [0]; with shaft_power 0..1
      shaft_power: null               #   null: that cosine law; a number or [low, high] in (0, 32]: a
                                      #   once-per-revolution raised-cosine pulse of that power [null]
      random_am: null                 #   log-amplitude std of a slow random AM of the bearing signal, fixed or
                                      #   [low, high] in [0, 1.5]; null: none [null]
      random_am_hz: 60                #   its bandwidth [Hz], < fs_hz / 2 [60]
      line_hz: 60                     #   mains frequency [Hz] [60]
      line_am: 0.0                    #   2x (and 4x) mains AM depth of the noise floor, 0..0.6 [0]
      tone_count: null                #   [low, high] AM tones of the floor per sample (other machinery: lines
                                      #   that belong to no fault); null: none [null]
      tone_hz: [5, 600]               #   their frequencies, log-uniform, < fs_hz / 2 [Hz] [5, 600]
      tone_am: [0, 0.2]               #   depth of each; tone_count high x tone_am high <= 0.9 [0, 0.2]
      line_harmonics: null            #   multiples of line_hz that modulate the floor too, e.g. [1, 3, 6]
                                      #   (the motor's electrical lines); null: none [null]
      line_harmonic_am: [0, 0.2]      #   depth of each, drawn independently; with the tones <= 0.9 [0, 0.2]
      shaft_harmonics: null           #   multiples of the sample's shaft rate that modulate the floor (a healthy
                                      #   machine's runout / unbalance lines in every class), e.g. [1, 2, 3, 4] [null]
      shaft_harmonic_am: [0, 0.2]     #   depth of each, drawn independently; with the tones <= 0.9 [0, 0.2]
      clear_orders: 0                 #   floor lines (mains AM, tones) within this many shaft orders of a
                                      #   fault line (1-3 x BPFO, BPFI, 2xBSF at the sample's speed) are left
                                      #   out of that sample, in [0, 1); 0: none are [0]
    transfer_path:
      enabled: false                  #   random structural modes per sample [false]
      n_modes: [1, 3]                 #   inclusive integer range [1, 3]
      frequency_hz: [2000, 15000]     #   log-uniform range [2000, 15000], high < 2 fs_hz
      damping_ratio: [0.02, 0.08]     #   uniform range, 0 < low <= high < 1 [0.02, 0.08]
    variation:
      slip_std: 0.0                   #   relative ball-pass period jitter, fixed or [low, high] [0]
      ball_track_fraction: null       #   ball faults: share of race contacts that meet the defect as the spin
                                      #   axis wanders, fixed or [low, high] in (0, 1]; null: every contact
      ball_track_memory: 2.0          #   correlation of that wander [contacts], fixed or [low, high] [2]
      speed_jitter_rpm: 0.0           #   half-width of a uniform speed offset per sample [0]
    splits:
      fractions: {train: 0.8, validation: 0.1, test: 0.1}   # > 0 each, sum 1
      group_by: [speed_rpm, radial_load_n, axial_load_n, fault, defect_length_mm]
    background:                       # measured healthy recordings every sample is laid on (a hybrid dataset,
                                      #   acbb_sim.background; the profile then adds no noise floor, and
                                      #   signal.channels must name one channel); null: synthetic only [null]
      manifest: real/healthy.csv      #   required: a manifest CSV (acbb_sim.realdata), relative to the grid file;
                                      #   every label healthy; start_s / end_s columns restrict a file in time
      units: g                        #   unit the recordings are stored in: g | m/s2 [m/s2]
      floor_rel: [0.006, 0.25]        #   the segment's RMS as a share of the grid's reference fault's at the
                                      #   sample's condition, like noise.floor_rel (the standard profile's
                                      #   floor): fixed or [low, high], > 0 [0.006, 0.25]
      speed_tolerance: 0.05           #   a sample uses recordings within this relative speed difference [0.05]
      order_resample: true            #   warp each segment to the sample's speed (computed order tracking) [true]
      healthy_bearing: false          #   healthy samples: background plus the simulated healthy bearing [false]
      recordings: null                #   written in the resolved grid of dataset_info.json: the recordings the
                                      #   data was made from; the manifest must list exactly these (by checksum) [null]
    training:                         # recommended `acbb train` keys (TrainConfig's), written to dataset_info.json
                                      #   and applied by `acbb train` under --config / --set [{}]
      envelope_band: [0.15, 0.45]     #   e.g. the demodulation band, in fractions of fs
    solver:
      race_control: outer             #   outer | equal [outer]
      gyro_sign: harris               #   harris | absolute [harris]
      steps_per_transit: 20           #   integer >= 4 [20]
      settle_s: 0.002                 #   >= 0 [0.002]

A range ``[low, high]`` is drawn uniformly per sample from the sample's own stream; a single number is a
fixed value. ``splits.group_by`` names the grid keys that define a group of conditions kept together in one
split (default: all five, i.e. one grid point; ``[speed_rpm]`` keeps every speed in a single split).
"""

from __future__ import annotations

import hashlib
import json
import math
import re
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path

import yaml

from . import DATA_FORMAT_VERSION, __version__
from .bearing import Bearing, BearingError, bearing_from_dict, load_bearing
from .defects import CAP_MODES, EXCITATIONS
from .dynamics import DEFAULT_STEPS_PER_TRANSIT, MODELS
from .quasi_static import GYRO_SIGNS, RACE_CONTROLS
from .sensor import NOISE_COLORS
from .simulate import FAULTS, MAX_TRACK_MEMORY
from .spectra import DEMODULATION_BAND

try:  # the simulator's recording rate is k * fs_hz, k >= 4
    from .simulate import oversample_factor as _oversample_factor
except ImportError:  # pragma: no cover - older simulator: a fixed factor of 4
    def _oversample_factor(fs_hz: float) -> int:
        return 4

__all__ = [
    "SCHEMA_VERSION",
    "CHANNELS",
    "GRID_AXES",
    "GridError",
    "Range",
    "SignalSpec",
    "GridAxes",
    "DefectOptions",
    "NoiseOptions",
    "InterferenceOptions",
    "TransferPathOptions",
    "VariationOptions",
    "BackgroundOptions",
    "SplitOptions",
    "SolverOptions",
    "GridConfig",
    "REALISM_PROFILES",
    "realism_sections",
    "load_grid",
    "grid_from_dict",
]

SCHEMA_VERSION = 1
DATASET_FORMAT = "acbb-sim dataset"
"""The ``format`` of a dataset folder's ``dataset_info.json`` (``acbb_sim.generate.FORMAT``): given as the grid
file, its ``grid`` is the grid."""
CHANNELS = ("accel_y_m_s2", "accel_x_m_s2")
"""Signal columns a grid may keep (``signal.channels``)."""
GRID_AXES = ("speed_rpm", "radial_load_n", "axial_load_n", "fault", "defect_length_mm")
"""Keys of the ``grid`` section, in the order of the cartesian product (first = slowest)."""

DEFAULT_SHARD_SIZE = 256
DEFAULT_SPLITS = (("train", 0.8), ("validation", 0.1), ("test", 0.1))
# The ranges of acbb_sim.sensor.random_modes; with exactly these the simulator draws the modes itself from
# the sample seed, so `acbb simulate --random-transfer-path --seed S` reproduces the sample.
DEFAULT_N_MODES = (1, 3)
DEFAULT_MODE_FREQUENCY_HZ = (2e3, 15e3)
DEFAULT_MODE_DAMPING = (0.02, 0.08)

_ID_RE = re.compile(r"^[A-Za-z0-9][A-Za-z0-9_.-]{0,63}$")
_SPLIT_RE = re.compile(r"^[a-z][a-z0-9_]{0,31}$")


class GridError(ValueError):
    """An invalid grid; the message starts with the dotted key."""


# ----------------------------------------------------------------------------------------------
# Typed configuration


@dataclass(frozen=True)
class Range:
    """A per-sample value: fixed (``low == high``) or uniform in ``[low, high]``."""

    low: float
    high: float

    @property
    def fixed(self) -> bool:
        return self.low == self.high

    def draw(self, u: float) -> float:
        """Map a uniform number ``u`` in [0, 1) into the range (exactly ``low`` when fixed)."""
        return self.low + (self.high - self.low) * u

    def to_plain(self):
        """The YAML form: a number when fixed, else ``[low, high]``."""
        return self.low if self.fixed else [self.low, self.high]


@dataclass(frozen=True)
class SignalSpec:
    """Output signal: sample rate [Hz], duration [s] and the signal columns kept."""

    fs_hz: float
    duration_s: float
    channels: tuple[str, ...] = CHANNELS

    @property
    def n_samples(self) -> int:
        return int(round(self.duration_s * self.fs_hz))

    @property
    def internal_rate_hz(self) -> float:
        """The simulator's recording rate k fs_hz [Hz], where the transfer path is applied."""
        return _oversample_factor(self.fs_hz) * self.fs_hz


@dataclass(frozen=True)
class GridAxes:
    """The lists whose cartesian product gives the conditions (healthy is not multiplied by the lengths)."""

    speed_rpm: tuple[float, ...]
    radial_load_n: tuple[float, ...]
    axial_load_n: tuple[float, ...]
    fault: tuple[str, ...]
    defect_length_mm: tuple[float, ...]


@dataclass(frozen=True)
class DefectOptions:
    width_mm: float = 0.1
    depth_mm: float = 0.1
    excitation: str = "spline"
    cap: str = "rolling"
    coupling: bool = False
    angle_deg: Range = Range(90.0, 90.0)


@dataclass(frozen=True)
class NoiseOptions:
    snr_db: Range | None = None  # None: no noise
    color: str = "white"
    rms_m_s2: Range | None = None  # absolute noise floor; None: none
    structural: Range | None = None  # share of the floor's power through the structural path; None: none
    # the floor as a share of the RMS of the grid's reference fault at the sample's condition
    # (acbb_sim.generate.reference_level_m_s2); exclusive with rms_m_s2; None: none
    floor_rel: Range | None = None


@dataclass(frozen=True)
class InterferenceOptions:
    shaft_am: Range = Range(0.0, 0.0)
    shaft_power: Range | None = None  # None: the 1x + 2x cosine law; else the raised-cosine pulse's power
    random_am: Range | None = None  # None: none; else the log-amplitude std of a slow random AM
    random_am_hz: float = 60.0
    line_hz: float = 60.0
    line_am: Range = Range(0.0, 0.0)
    tone_count: tuple[int, int] | None = None  # None: no tones; else how many AM tones of the floor per sample
    tone_hz: Range = Range(5.0, 600.0)  # their frequencies, log-uniform [Hz]
    tone_am: Range = Range(0.0, 0.2)  # the depth of each
    line_harmonics: tuple[int, ...] = ()  # multiples of line_hz that modulate the floor as tones too
    line_harmonic_am: Range = Range(0.0, 0.2)  # the depth of each, drawn independently
    shaft_harmonics: tuple[int, ...] = ()  # multiples of the sample's shaft rate that modulate the floor as tones
    shaft_harmonic_am: Range = Range(0.0, 0.2)  # the depth of each, drawn independently
    clear_orders: float = 0.0  # floor lines this close to a fault line [shaft orders] are left out; 0: none

    @property
    def enabled(self) -> bool:
        return self.shaft_am.high > 0 or self.line_am.high > 0 or self.random_am is not None


@dataclass(frozen=True)
class TransferPathOptions:
    enabled: bool = False
    n_modes: tuple[int, int] = DEFAULT_N_MODES
    frequency_hz: Range = Range(*DEFAULT_MODE_FREQUENCY_HZ)
    damping_ratio: Range = Range(*DEFAULT_MODE_DAMPING)

    @property
    def simulator_default(self) -> bool:
        """True when the ranges are those of ``sensor.random_modes`` (the simulator then draws the modes)."""
        return (self.n_modes == DEFAULT_N_MODES
                and (self.frequency_hz.low, self.frequency_hz.high) == DEFAULT_MODE_FREQUENCY_HZ
                and (self.damping_ratio.low, self.damping_ratio.high) == DEFAULT_MODE_DAMPING)


@dataclass(frozen=True)
class VariationOptions:
    slip_std: Range = Range(0.0, 0.0)
    speed_jitter_rpm: float = 0.0
    ball_track_fraction: Range | None = None  # None: a ball defect meets the races at every contact
    ball_track_memory: Range = Range(2.0, 2.0)


@dataclass(frozen=True)
class BackgroundOptions:
    manifest: str  # the absolute path of the manifest the grid named
    recordings: tuple  # of acbb_sim.background.BackgroundRecording, resolved from the manifest
    units: str = "m/s2"
    floor_rel: Range = Range(0.006, 0.25)  # background RMS / reference fault RMS, as noise.floor_rel
    speed_tolerance: float = 0.05
    order_resample: bool = True
    healthy_bearing: bool = False

    @property
    def units_scale(self) -> float:
        """Factor from the recordings' unit to m/s^2."""
        from .recordings import G

        return G if self.units == "g" else 1.0

    def to_dict(self) -> dict:
        return {"manifest": self.manifest, "units": self.units, "floor_rel": self.floor_rel.to_plain(),
                "speed_tolerance": self.speed_tolerance, "order_resample": self.order_resample,
                "healthy_bearing": self.healthy_bearing, "recordings": [r.to_dict() for r in self.recordings]}


@dataclass(frozen=True)
class SplitOptions:
    fractions: tuple[tuple[str, float], ...] = DEFAULT_SPLITS
    group_by: tuple[str, ...] = GRID_AXES

    @property
    def names(self) -> tuple[str, ...]:
        return tuple(name for name, _ in self.fractions)


@dataclass(frozen=True)
class SolverOptions:
    race_control: str = "outer"
    gyro_sign: str = "harris"
    steps_per_transit: int = DEFAULT_STEPS_PER_TRANSIT
    settle_s: float = 0.002


@dataclass(frozen=True)
class GridConfig:
    """A validated dataset grid. Build it with :func:`load_grid` or :func:`grid_from_dict`."""

    schema_version: int
    dataset_id: str
    seed: int
    bearing: Bearing
    bearing_spec: str  # what the grid file said: a preset name, a file name, or "inline"
    model: str
    signal: SignalSpec
    grid: GridAxes
    samples_per_condition: int
    shard_size: int = DEFAULT_SHARD_SIZE
    description: str = ""
    defect: DefectOptions = field(default_factory=DefectOptions)
    noise: NoiseOptions = field(default_factory=NoiseOptions)
    interference: InterferenceOptions = field(default_factory=InterferenceOptions)
    transfer_path: TransferPathOptions = field(default_factory=TransferPathOptions)
    variation: VariationOptions = field(default_factory=VariationOptions)
    splits: SplitOptions = field(default_factory=SplitOptions)
    solver: SolverOptions = field(default_factory=SolverOptions)
    realism: str | None = None  # the realism profile the grid named (its sections are already expanded)
    training: dict = field(default_factory=dict)  # recommended `acbb train` keys, copied to dataset_info.json
    background: BackgroundOptions | None = None  # measured healthy background (hybrid dataset); None: none

    def with_shard_size(self, shard_size: int | None) -> GridConfig:
        """A copy with ``shard_size`` replaced (``None``: unchanged), as ``--shard-size`` does."""
        if shard_size is None:
            return self
        _int(shard_size, "--shard-size", ge=1)
        return replace(self, shard_size=int(shard_size))

    def to_dict(self) -> dict:
        """The resolved grid: every default filled in, the bearing written out in full, a background's manifest by
        its absolute path (JSON-able). A grid file itself: ``grid_from_dict`` (and ``generate-dataset --grid``,
        given it as a file) accepts it as it is and gives a grid of the same :meth:`fingerprint`."""
        tp = self.transfer_path
        return {
            "schema_version": self.schema_version,
            "dataset_id": self.dataset_id,
            "seed": self.seed,
            "description": self.description,
            "bearing": self.bearing.to_dict(),
            "model": self.model,
            "signal": {"fs_hz": self.signal.fs_hz, "duration_s": self.signal.duration_s,
                       "channels": list(self.signal.channels)},
            "grid": {k: list(v) for k, v in asdict(self.grid).items()},
            "samples_per_condition": self.samples_per_condition,
            "shard_size": self.shard_size,
            "defect": {"width_mm": self.defect.width_mm, "depth_mm": self.defect.depth_mm,
                       "excitation": self.defect.excitation, "cap": self.defect.cap,
                       "coupling": self.defect.coupling, "angle_deg": self.defect.angle_deg.to_plain()},
            "noise": {"snr_db": None if self.noise.snr_db is None else self.noise.snr_db.to_plain(),
                      "color": self.noise.color,
                      "rms_m_s2": None if self.noise.rms_m_s2 is None else self.noise.rms_m_s2.to_plain(),
                      # only when set: grids without it keep their fingerprint
                      **({} if self.noise.structural is None
                         else {"structural": self.noise.structural.to_plain()}),
                      **({} if self.noise.floor_rel is None else {"floor_rel": self.noise.floor_rel.to_plain()})},
            "interference": {"shaft_am": self.interference.shaft_am.to_plain(),
                             "shaft_power": None if self.interference.shaft_power is None
                             else self.interference.shaft_power.to_plain(), "line_hz": self.interference.line_hz,
                             "random_am": None if self.interference.random_am is None
                             else self.interference.random_am.to_plain(),
                             "random_am_hz": self.interference.random_am_hz,
                             "line_am": self.interference.line_am.to_plain(),
                             # only when set: grids without tones keep their fingerprint
                             **({} if self.interference.tone_count is None else
                                {"tone_count": list(self.interference.tone_count),
                                 "tone_hz": self.interference.tone_hz.to_plain(),
                                 "tone_am": self.interference.tone_am.to_plain()}),
                             **({} if not self.interference.line_harmonics else
                                {"line_harmonics": list(self.interference.line_harmonics),
                                 "line_harmonic_am": self.interference.line_harmonic_am.to_plain()}),
                             **({} if not self.interference.shaft_harmonics else
                                {"shaft_harmonics": list(self.interference.shaft_harmonics),
                                 "shaft_harmonic_am": self.interference.shaft_harmonic_am.to_plain()}),
                             **({} if not self.interference.clear_orders else
                                {"clear_orders": self.interference.clear_orders})},
            "transfer_path": {"enabled": tp.enabled, "n_modes": list(tp.n_modes),
                              "frequency_hz": [tp.frequency_hz.low, tp.frequency_hz.high],
                              "damping_ratio": [tp.damping_ratio.low, tp.damping_ratio.high]},
            "variation": {"slip_std": self.variation.slip_std.to_plain(),
                          "speed_jitter_rpm": self.variation.speed_jitter_rpm,
                          "ball_track_fraction": None if self.variation.ball_track_fraction is None
                          else self.variation.ball_track_fraction.to_plain(),
                          "ball_track_memory": self.variation.ball_track_memory.to_plain()},
            "splits": {"fractions": dict(self.splits.fractions), "group_by": list(self.splits.group_by)},
            "solver": asdict(self.solver),
            # only when set: grids without them keep their fingerprint
            **({} if self.realism is None else {"realism": self.realism}),
            **({} if not self.training else {"training": dict(self.training)}),
            **({} if self.background is None else {"background": self.background.to_dict()}),
        }

    def fingerprint(self) -> str:
        """SHA-256 of the resolved grid, the package version and the data format version
        (``acbb_sim.DATA_FORMAT_VERSION``): equal fingerprints give identical data.

        Background recordings count by checksum, channel and time range, not by where their files lie."""
        d = self.to_dict()
        if "background" in d:
            d["background"] = dict(d["background"], manifest=None,
                                   recordings=[{k: v for k, v in r.items() if k != "path"}
                                               for r in d["background"]["recordings"]])
        text = json.dumps({"grid": d, "acbb_sim_version": __version__, "format_version": DATA_FORMAT_VERSION},
                          sort_keys=True)
        return hashlib.sha256(text.encode()).hexdigest()


# ----------------------------------------------------------------------------------------------
# Validation helpers: each takes the value and its dotted key, returns the typed value or raises.


def _fail(key: str, message: str):
    raise GridError(f"{key}: {message}")


def _join(parent: str, child: str) -> str:
    return f"{parent}.{child}" if parent else child


def _describe(v) -> str:
    if isinstance(v, str):
        hint = ""
        try:
            float(v)
            hint = " (YAML read it as text; write e.g. 10000 or 1.0e4, with a decimal point before the 'e')"
        except ValueError:
            pass
        return f"{v!r} (a string){hint}"
    if v is None:
        return "null"
    if isinstance(v, bool):
        return f"{str(v).lower()} (a boolean)"
    if isinstance(v, dict):
        return "a mapping"
    if isinstance(v, list):
        return "a list"
    return repr(v)


def _mapping(v, key: str) -> dict:
    if not isinstance(v, dict):
        _fail(key or "grid file", f"must be a mapping of keys to values, got {_describe(v)}")
    return v


def _check_keys(d: dict, key: str, required: tuple[str, ...], optional: tuple[str, ...]) -> None:
    allowed = (*required, *optional)
    for k in d:
        if not isinstance(k, str):
            _fail(_join(key, str(k)), "keys must be strings")
        if k not in allowed:
            close = [a for a in allowed if a.replace("_", "") == k.replace("_", "").replace("-", "")]
            extra = f" (did you mean {close[0]!r}?)" if close else ""
            _fail(_join(key, k), f"unknown key{extra}; allowed keys{' of ' + key if key else ''}: "
                                 f"{', '.join(allowed)}")
    for k in required:
        if k not in d:
            _fail(_join(key, k), "required key is missing")


def _real(v, key: str, *, gt: float | None = None, ge: float | None = None, lt: float | None = None,
          le: float | None = None) -> float:
    if isinstance(v, bool) or not isinstance(v, int | float):
        _fail(key, f"must be a number, got {_describe(v)}")
    if not math.isfinite(v):
        _fail(key, f"must be a finite number, got {v}")
    if gt is not None and not v > gt:
        _fail(key, f"must be > {gt:g}, got {v:g}")
    if ge is not None and not v >= ge:
        _fail(key, f"must be >= {ge:g}, got {v:g}")
    if lt is not None and not v < lt:
        _fail(key, f"must be < {lt:g}, got {v:g}")
    if le is not None and not v <= le:
        _fail(key, f"must be <= {le:g}, got {v:g}")
    return float(v)


def _int(v, key: str, *, ge: int | None = None) -> int:
    if isinstance(v, bool) or not isinstance(v, int):
        if isinstance(v, float) and v.is_integer():
            _fail(key, f"must be an integer, got {v!r} (write it without a decimal point)")
        _fail(key, f"must be an integer, got {_describe(v)}")
    if ge is not None and v < ge:
        _fail(key, f"must be >= {ge}, got {v}")
    return int(v)


def _bool(v, key: str) -> bool:
    if not isinstance(v, bool):
        _fail(key, f"must be true or false, got {_describe(v)}")
    return v


def _choice(v, key: str, choices) -> str:
    if not isinstance(v, str) or v not in choices:
        _fail(key, f"must be one of {', '.join(choices)}, got {_describe(v)}")
    return v


def _list(v, key: str, item, *, unique: bool = True) -> tuple:
    if not isinstance(v, list):
        _fail(key, f"must be a non-empty list, got {_describe(v)}")
    if not v:
        _fail(key, "must be a non-empty list, got []")
    out = tuple(item(x, f"{key}[{i}]") for i, x in enumerate(v))
    if unique:
        seen = {}
        for i, x in enumerate(out):
            if x in seen:
                _fail(f"{key}[{i}]", f"duplicate of {key}[{seen[x]}] ({v[i]!r}); each value may appear once")
            seen[x] = i
    return out


def _range(v, key: str, *, gt: float | None = None, ge: float | None = None, lt: float | None = None,
           le: float | None = None) -> Range:
    """A fixed number or a ``[low, high]`` pair with ``low <= high``."""
    if isinstance(v, list):
        if len(v) != 2:
            _fail(key, f"must be a number or a pair [low, high], got a list of {len(v)}")
        lo = _real(v[0], f"{key}[0]", gt=gt, ge=ge, lt=lt, le=le)
        hi = _real(v[1], f"{key}[1]", gt=gt, ge=ge, lt=lt, le=le)
        if lo > hi:
            _fail(key, f"must satisfy low <= high, got [{lo:g}, {hi:g}]")
        return Range(lo, hi)
    if isinstance(v, bool) or not isinstance(v, int | float):
        _fail(key, f"must be a number or a pair [low, high], got {_describe(v)}")
    x = _real(v, key, gt=gt, ge=ge, lt=lt, le=le)
    return Range(x, x)


def _pair(v, key: str, **bounds) -> Range:
    if not isinstance(v, list):
        _fail(key, f"must be a pair [low, high], got {_describe(v)}")
    return _range(v, key, **bounds)


# ----------------------------------------------------------------------------------------------
# Sections


def _signal(d, key="signal") -> SignalSpec:
    d = _mapping(d, key)
    _check_keys(d, key, ("fs_hz", "duration_s"), ("channels",))
    fs = _real(d["fs_hz"], f"{key}.fs_hz", gt=0)
    dur = _real(d["duration_s"], f"{key}.duration_s", gt=0)
    if round(fs * dur) < 16:
        _fail(key, f"duration_s * fs_hz must give at least 16 samples, got {fs * dur:g}")
    channels = CHANNELS
    if "channels" in d:
        channels = _list(d["channels"], f"{key}.channels", lambda x, k: _choice(x, k, CHANNELS))
    return SignalSpec(fs, dur, channels)


def _axes(d, key="grid") -> GridAxes:
    d = _mapping(d, key)
    _check_keys(d, key, GRID_AXES, ())
    speed = _list(d["speed_rpm"], f"{key}.speed_rpm", lambda x, k: _real(x, k, gt=0))
    radial = _list(d["radial_load_n"], f"{key}.radial_load_n", lambda x, k: _real(x, k, ge=0))
    axial = _list(d["axial_load_n"], f"{key}.axial_load_n", lambda x, k: _real(x, k, ge=0))
    fault = _list(d["fault"], f"{key}.fault", lambda x, k: _choice(x, k, FAULTS))
    lengths = _list(d["defect_length_mm"], f"{key}.defect_length_mm", lambda x, k: _real(x, k, gt=0))
    if 0.0 in radial and 0.0 in axial:
        _fail(f"{key}.radial_load_n", "0 is combined with axial_load_n 0 in the cartesian product; "
                                      "at least one load of every condition must be > 0")
    return GridAxes(speed, radial, axial, fault, lengths)


def _defect(d, key="defect") -> DefectOptions:
    d = _mapping(d, key)
    _check_keys(d, key, (), ("width_mm", "depth_mm", "excitation", "cap", "coupling", "angle_deg"))
    base = DefectOptions()
    return DefectOptions(
        width_mm=_real(d["width_mm"], f"{key}.width_mm", ge=0) if "width_mm" in d else base.width_mm,
        depth_mm=_real(d["depth_mm"], f"{key}.depth_mm", ge=0) if "depth_mm" in d else base.depth_mm,
        excitation=_choice(d["excitation"], f"{key}.excitation", EXCITATIONS) if "excitation" in d
        else base.excitation,
        cap=_choice(d["cap"], f"{key}.cap", CAP_MODES) if "cap" in d else base.cap,
        coupling=_bool(d["coupling"], f"{key}.coupling") if "coupling" in d else base.coupling,
        angle_deg=_range(d["angle_deg"], f"{key}.angle_deg") if "angle_deg" in d else base.angle_deg,
    )


def _noise(d, key="noise") -> NoiseOptions:
    d = _mapping(d, key)
    _check_keys(d, key, (), ("snr_db", "color", "rms_m_s2", "floor_rel", "structural"))
    snr = d.get("snr_db")
    rms_ = d.get("rms_m_s2")
    rel = d.get("floor_rel")
    structural = d.get("structural")
    if rms_ is not None and rel is not None:
        _fail(f"{key}.floor_rel", f"give the floor either absolutely ({key}.rms_m_s2) or relative to the reference "
                                  f"fault ({key}.floor_rel), not both")
    if structural is not None and rms_ is None and rel is None:
        _fail(f"{key}.structural", f"needs {key}.rms_m_s2 or {key}.floor_rel (it shares out the floor's power)")
    return NoiseOptions(
        floor_rel=None if rel is None else _range(rel, f"{key}.floor_rel", ge=0.0),
        structural=None if structural is None else _range(structural, f"{key}.structural", ge=0.0, le=1.0),
        snr_db=None if snr is None else _range(snr, f"{key}.snr_db"),
        rms_m_s2=None if rms_ is None else _range(rms_, f"{key}.rms_m_s2", ge=0.0),
        color=_choice(d["color"], f"{key}.color", NOISE_COLORS) if "color" in d else "white",
    )


def _interference(d, signal: SignalSpec, key="interference") -> InterferenceOptions:
    from .simulate import MAX_AM_DEPTH, MAX_RANDOM_AM, MAX_SHAFT_POWER, MAX_TONES_AM

    d = _mapping(d, key)
    _check_keys(d, key, (), ("shaft_am", "shaft_power", "random_am", "random_am_hz", "line_hz", "line_am",
                             "tone_count", "tone_hz", "tone_am", "line_harmonics", "line_harmonic_am",
                             "shaft_harmonics", "shaft_harmonic_am", "clear_orders"))
    base = InterferenceOptions()
    power = _range(d["shaft_power"], f"{key}.shaft_power", gt=0.0, le=MAX_SHAFT_POWER) \
        if d.get("shaft_power") is not None else None
    line_hz = _real(d["line_hz"], f"{key}.line_hz", gt=0.0) if "line_hz" in d else base.line_hz
    harmonics = _multiples(d, key, "line_harmonics", "line_hz")
    if harmonics and max(harmonics) * line_hz >= signal.fs_hz / 2:
        _fail(f"{key}.line_harmonics", f"{max(harmonics)} x line_hz = {max(harmonics) * line_hz:g} Hz must be "
                                       f"< fs_hz / 2")
    shaft_harmonics = _multiples(d, key, "shaft_harmonics", "the shaft rate")  # Nyquist: grid_from_dict (speeds)
    out = InterferenceOptions(
        shaft_harmonics=shaft_harmonics,
        shaft_harmonic_am=_range(d["shaft_harmonic_am"], f"{key}.shaft_harmonic_am", ge=0.0)
        if "shaft_harmonic_am" in d else base.shaft_harmonic_am,
        shaft_am=_range(d["shaft_am"], f"{key}.shaft_am", ge=0.0, le=MAX_AM_DEPTH if power is None else 1.0)
        if "shaft_am" in d else base.shaft_am,
        shaft_power=power,
        random_am=_range(d["random_am"], f"{key}.random_am", ge=0.0, le=MAX_RANDOM_AM)
        if d.get("random_am") is not None else None,
        random_am_hz=_real(d["random_am_hz"], f"{key}.random_am_hz", gt=0.0, lt=signal.fs_hz / 2)
        if "random_am_hz" in d else base.random_am_hz,
        line_hz=line_hz,
        line_am=_range(d["line_am"], f"{key}.line_am", ge=0.0, le=MAX_AM_DEPTH) if "line_am" in d else base.line_am,
        tone_count=_int_pair(d["tone_count"], f"{key}.tone_count") if d.get("tone_count") is not None else None,
        tone_hz=_range(d["tone_hz"], f"{key}.tone_hz", gt=0.0, lt=signal.fs_hz / 2) if "tone_hz" in d
        else base.tone_hz,
        tone_am=_range(d["tone_am"], f"{key}.tone_am", ge=0.0) if "tone_am" in d else base.tone_am,
        line_harmonics=harmonics,
        line_harmonic_am=_range(d["line_harmonic_am"], f"{key}.line_harmonic_am", ge=0.0)
        if "line_harmonic_am" in d else base.line_harmonic_am,
        clear_orders=_real(d["clear_orders"], f"{key}.clear_orders", ge=0.0, lt=1.0) if "clear_orders" in d
        else base.clear_orders,
    )
    worst = (0 if out.tone_count is None else out.tone_count[1] * out.tone_am.high) \
        + len(harmonics) * out.line_harmonic_am.high + len(shaft_harmonics) * out.shaft_harmonic_am.high
    if worst > MAX_TONES_AM:
        _fail(f"{key}.tone_am" if not harmonics else f"{key}.line_harmonic_am",
              f"the tone depths (tone_count high x tone_am high + line harmonics x line_harmonic_am high + shaft "
              f"harmonics x shaft_harmonic_am high = "
              f"{worst:g}) may sum past {MAX_TONES_AM:g} (the floor's envelope must stay > 0); lower them")
    if any(k in d for k in ("tone_hz", "tone_am")) and out.tone_count is None:
        _fail(f"{key}.tone_count", "required with tone_hz / tone_am (how many tones per sample)")
    return out


def _multiples(d: dict, key: str, name: str, of: str) -> tuple[int, ...]:
    """``key.name``: a non-empty list of integers >= 1 (multiples of ``of``), or () when absent; its depth range
    ``<name minus s>_am`` alone is an error."""
    am = name.removesuffix("s") + "_am"
    if d.get(name) is None:
        if am in d:
            _fail(f"{key}.{name}", f"required with {am} (which multiples of {of})")
        return ()
    v = d[name]
    if not isinstance(v, list) or not v:
        _fail(f"{key}.{name}", f"must be a non-empty list of integers >= 1, got {_describe(v)}")
    return tuple(_int(h, f"{key}.{name}[{i}]", ge=1) for i, h in enumerate(v))


def _int_pair(v, key: str) -> tuple[int, int]:
    """An inclusive integer range ``[low, high]``, ``0 <= low <= high`` (a single integer n: ``[n, n]``)."""
    if isinstance(v, int) and not isinstance(v, bool):
        v = [v, v]
    if not isinstance(v, list) or len(v) != 2:
        _fail(key, f"must be a pair of integers [low, high], got {_describe(v)}")
    lo, hi = _int(v[0], f"{key}[0]", ge=0), _int(v[1], f"{key}[1]", ge=0)
    if lo > hi:
        _fail(key, f"must satisfy low <= high, got [{lo}, {hi}]")
    return lo, hi


def _transfer_path(d, signal: SignalSpec, key="transfer_path") -> TransferPathOptions:
    d = _mapping(d, key)
    _check_keys(d, key, (), ("enabled", "n_modes", "frequency_hz", "damping_ratio"))
    base = TransferPathOptions()
    n_modes = _int_pair(d["n_modes"], f"{key}.n_modes") if "n_modes" in d else base.n_modes
    freq = _pair(d["frequency_hz"], f"{key}.frequency_hz", gt=0) if "frequency_hz" in d else base.frequency_hz
    nyquist = signal.internal_rate_hz / 2  # the path is applied at the simulator's internal rate
    if freq.high >= nyquist:
        _fail(f"{key}.frequency_hz", f"high must be < {nyquist:g} Hz (Nyquist of the simulator's internal rate "
                                     f"for signal.fs_hz {signal.fs_hz:g}), got {freq.high:g}")
    damp = base.damping_ratio
    if "damping_ratio" in d:
        damp = _pair(d["damping_ratio"], f"{key}.damping_ratio", gt=0, lt=1)
    enabled = _bool(d["enabled"], f"{key}.enabled") if "enabled" in d else base.enabled
    return TransferPathOptions(enabled, n_modes, freq, damp)


def _variation(d, min_speed: float, key="variation") -> VariationOptions:
    d = _mapping(d, key)
    _check_keys(d, key, (), ("slip_std", "speed_jitter_rpm", "ball_track_fraction", "ball_track_memory"))
    slip = _range(d["slip_std"], f"{key}.slip_std", ge=0, lt=0.5) if "slip_std" in d else Range(0.0, 0.0)
    jitter = 0.0
    if "speed_jitter_rpm" in d:
        jitter = _real(d["speed_jitter_rpm"], f"{key}.speed_jitter_rpm", ge=0)
        if jitter >= min_speed:
            _fail(f"{key}.speed_jitter_rpm", f"must be < the smallest grid.speed_rpm ({min_speed:g}), got {jitter:g}")
    track = _range(d["ball_track_fraction"], f"{key}.ball_track_fraction", gt=0, le=1) \
        if d.get("ball_track_fraction") is not None else None
    memory = _range(d["ball_track_memory"], f"{key}.ball_track_memory", gt=0, le=MAX_TRACK_MEMORY) \
        if "ball_track_memory" in d else VariationOptions.ball_track_memory
    return VariationOptions(slip, jitter, track, memory)


def _splits(d, key="splits") -> SplitOptions:
    d = _mapping(d, key)
    _check_keys(d, key, (), ("fractions", "group_by"))
    fractions = DEFAULT_SPLITS
    if "fractions" in d:
        fk = f"{key}.fractions"
        f = _mapping(d["fractions"], fk)
        if not f:
            _fail(fk, "must name at least one split, got {}")
        items = []
        for name, value in f.items():
            if not isinstance(name, str) or not _SPLIT_RE.match(name):
                _fail(f"{fk}.{name}", "split names must match [a-z][a-z0-9_]* (e.g. train, validation, test)")
            items.append((name, _real(value, f"{fk}.{name}", gt=0, ge=None)))
        total = sum(v for _, v in items)
        if abs(total - 1.0) > 1e-6:
            _fail(fk, f"must sum to 1, got {total:g}")
        fractions = tuple(items)
    group_by = GRID_AXES
    if "group_by" in d:
        group_by = _list(d["group_by"], f"{key}.group_by", lambda x, k: _choice(x, k, GRID_AXES))
        group_by = tuple(a for a in GRID_AXES if a in group_by)  # canonical order
    return SplitOptions(fractions, group_by)


def _solver(d, key="solver") -> SolverOptions:
    d = _mapping(d, key)
    _check_keys(d, key, (), ("race_control", "gyro_sign", "steps_per_transit", "settle_s"))
    base = SolverOptions()
    return SolverOptions(
        race_control=_choice(d["race_control"], f"{key}.race_control", RACE_CONTROLS) if "race_control" in d
        else base.race_control,
        gyro_sign=_choice(d["gyro_sign"], f"{key}.gyro_sign", GYRO_SIGNS) if "gyro_sign" in d else base.gyro_sign,
        steps_per_transit=_int(d["steps_per_transit"], f"{key}.steps_per_transit", ge=4) if "steps_per_transit" in d
        else base.steps_per_transit,
        settle_s=_real(d["settle_s"], f"{key}.settle_s", ge=0) if "settle_s" in d else base.settle_s,
    )


def _bearing(v, base_dir: Path | None, key="bearing") -> tuple[Bearing, str]:
    try:
        if isinstance(v, dict):
            return bearing_from_dict(v, where=key), "inline"
        if not isinstance(v, str) or not v:
            _fail(key, f"must be a preset name, a path to a bearing YAML file or a mapping, got {_describe(v)}")
        path = Path(v)
        if base_dir is not None and not path.is_absolute() and (base_dir / path).exists():
            return load_bearing(base_dir / path), v
        return load_bearing(v), v
    except BearingError as exc:
        msg = str(exc)
        raise GridError(msg if msg.startswith((f"{key}.", f"{key}:")) else f"{key}: {msg}") from None


_TOP_REQUIRED = ("schema_version", "dataset_id", "seed", "bearing", "model", "signal", "grid",
                 "samples_per_condition")
_TOP_OPTIONAL = ("description", "shard_size", "realism", "defect", "noise", "interference", "transfer_path",
                 "variation", "splits", "solver", "training", "background")

REALISM_PROFILES = ("none", "standard")
"""Names accepted by the grid key ``realism`` (:func:`realism_sections`)."""
REALISM_SECTIONS = ("noise", "interference", "transfer_path", "variation", "training")


CLEAR_ORDERS = 0.25  # shaft orders: a line closer to a fault line is one resolution bin of a 4-turn window away


def realism_sections(name: str, fs_hz: float, speeds_rpm, line_hz: float = 60.0) -> dict:
    """The grid sections a realism profile stands for, scaled to the machine.

    ``standard`` is the signal chain measured on the CWRU rig (README, "Results"), written relative to the
    machine so that one profile is right at 600 rpm / 51.2 kHz and at 1797 rpm / 12 kHz:

    - noise: 0-20 dB SNR and a white floor of 0.006-0.25 times the RMS of the grid's reference fault at each
      condition (``noise.floor_rel``; the CWRU grid's 0.5-20 m/s^2 against its 75-88 m/s^2 reference), so the
      floor buries the weaker faults as far at any speed and rate; it is what a healthy bearing's record is;
    - interference: a once-per-revolution raised-cosine shaft modulation (depth 0-1, power 0.5-8) of the bearing
      signal and a 2x / 4x ``line_hz`` modulation (depth 0-0.6) of the floor, left out of a sample where either
      line falls within ``CLEAR_ORDERS`` shaft orders of a fault line (``interference.clear_orders``: a healthy
      floor with a line at BPFI is an inner-race record to any envelope reading, so it would teach a model to
      call inner-race faults healthy; the MFPT rig's BPFI, 4.76 orders of 25 Hz, is 119 Hz);
    - transfer path: 1-3 damped modes at 0.125-0.458 fs (the CWRU housing modes, 1.5-5.5 kHz at 12 kHz);
    - variation: ball-pass jitter 0-2 %, a speed offset of +-0.45 % of the slowest speed, ball faults that strike
      at 20-100 % of their contacts in runs of 0.5-4 contacts;
    - training: the demodulation band [0.15, 0.45] fs, inside the path's modes.

    ``none`` adds nothing. Keys the grid gives itself override the profile's, key by key.

    Parameters
    ----------
    name : one of ``REALISM_PROFILES``
    fs_hz : float
        Output sample rate [Hz].
    speeds_rpm : sequence of float
        The grid's speeds [rev/min].
    line_hz : float
        Mains frequency [Hz].

    Returns
    -------
    dict
        Section name -> mapping of grid keys (``REALISM_SECTIONS``), in the grid file's form.
    """
    if name not in REALISM_PROFILES:
        _fail("realism", f"must be one of {', '.join(REALISM_PROFILES)}, got {_describe(name)}")
    if name == "none":
        return {}
    return {
        "noise": {"snr_db": [0.0, 20.0], "floor_rel": [0.006, 0.25], "color": "white"},
        "interference": {"shaft_am": [0.0, 1.0], "shaft_power": [0.5, 8.0], "line_hz": line_hz,
                         "line_am": [0.0, 0.6], "clear_orders": CLEAR_ORDERS},
        "transfer_path": {"enabled": True, "n_modes": [1, 3], "frequency_hz": [0.125 * fs_hz, 0.458 * fs_hz]},
        "variation": {"slip_std": [0.0, 0.02], "speed_jitter_rpm": 0.0045 * min(speeds_rpm),
                      "ball_track_fraction": [0.2, 1.0], "ball_track_memory": [0.5, 4.0]},
        "training": {"envelope_band": list(DEMODULATION_BAND)},
    }


def _expand_realism(d: dict) -> dict:
    """The grid mapping with its ``realism`` profile's sections merged under the keys the grid gives itself."""
    name = d.get("realism")
    if name is None:
        return d
    signal, axes = _mapping(d.get("signal"), "signal"), _mapping(d.get("grid"), "grid")
    fs = _real(signal.get("fs_hz"), "signal.fs_hz", gt=0)
    speeds = _list(axes.get("speed_rpm"), "grid.speed_rpm", lambda x, k: _real(x, k, gt=0))
    line_hz = (d.get("interference") or {}).get("line_hz", 60.0)
    profile = realism_sections(name, fs, speeds, _real(line_hz, "interference.line_hz", gt=0))
    own_noise = _mapping(d.get("noise") or {}, "noise")
    if "noise" in profile and "rms_m_s2" in own_noise:  # an absolute floor of the grid's own replaces the relative
        profile["noise"].pop("floor_rel")
    if d.get("background") is not None:  # a measured background is the floor: the profile adds no noise
        profile.pop("noise", None)
    out = dict(d)
    for section, keys in profile.items():
        out[section] = {**keys, **_mapping(d.get(section) or {}, section)}
    return out


BACKGROUND_UNITS = ("m/s2", "g")


def _background(d, base_dir: Path | None, cfg: GridConfig, key="background") -> BackgroundOptions:
    """The ``background`` section: its manifest read and checked against the grid (labels, speeds, lengths)."""
    from .background import BackgroundRecording, span_s
    from .recordings import RealDataError, load_manifest

    d = _mapping(d, key)
    _check_keys(d, key, ("manifest",), ("units", "floor_rel", "speed_tolerance", "order_resample",
                                        "healthy_bearing", "recordings"))
    manifest = d["manifest"]
    if not isinstance(manifest, str) or not manifest:
        _fail(f"{key}.manifest", f"must be the path of a manifest CSV, got {_describe(manifest)}")
    path = Path(manifest) if base_dir is None or Path(manifest).is_absolute() else Path(base_dir) / manifest
    units = _choice(d.get("units", "m/s2"), f"{key}.units", BACKGROUND_UNITS)
    floor_rel = _range(d.get("floor_rel", [0.006, 0.25]), f"{key}.floor_rel", gt=0.0, le=1000.0)
    tol = _real(d.get("speed_tolerance", 0.05), f"{key}.speed_tolerance", ge=0.0, lt=0.5)
    order = _bool(d.get("order_resample", True), f"{key}.order_resample")
    healthy_bearing = _bool(d.get("healthy_bearing", False), f"{key}.healthy_bearing")
    if len(cfg.signal.channels) != 1:
        _fail("signal.channels", f"a background is one measured sensor: name one channel (e.g. [accel_y_m_s2]), "
                                 f"got {list(cfg.signal.channels)}")
    try:
        recs = load_manifest(path)
    except RealDataError as exc:
        _fail(f"{key}.manifest", str(exc))
    out = []
    for r in recs:
        where = f"{path.name} line {r.meta['line']}"
        if r.label != "healthy":
            _fail(f"{key}.manifest", f"{where}: label must be healthy (a background is "
                                     f"the machine without a fault), got {r.label!r}")
        out.append(BackgroundRecording(
            name=f"{r.name}:{r.meta['signal_key']}" if r.meta.get("signal_key") else r.name,
            path=str(Path(r.meta["path"]).resolve()), signal_key=r.meta.get("signal_key"), fs_hz=r.fs_hz,
            speed_rpm=r.speed_rpm, start_s=r.meta["start_s"], end_s=r.meta["end_s"], sha256=r.meta["sha256"]))
        if r.fs_hz < cfg.signal.fs_hz * (1 - 1e-9):
            _fail(f"{key}.manifest", f"{where}: sampled at {r.fs_hz:g} Hz, below signal.fs_hz "
                                     f"{cfg.signal.fs_hz:g} Hz: it holds nothing of the upper band")
    names = [r.name for r in out]
    if len(set(names)) != len(names):
        _fail(f"{key}.manifest", f"{path.name}: a file and channel listed twice ({names})")
    if d.get("recordings") is not None:  # a resolved grid (dataset_info.json): the recordings its data was made from
        _check_recordings(d["recordings"], out, path, f"{key}.recordings")
    jitter = cfg.variation.speed_jitter_rpm
    for speed in cfg.grid.speed_rpm:
        for s in {speed - jitter, speed + jitter}:
            near = [r for r in out if abs(r.speed_rpm - s) <= tol * s]
            if not near:
                _fail(f"{key}.speed_tolerance", f"no background recording within {tol:.3g} of {s:.5g} rpm (grid "
                                                f"speed {speed:g} rpm, jitter included); recordings at "
                                                f"{sorted({r.speed_rpm for r in out})} rpm")
            for r in near:
                need = span_s(cfg.signal.duration_s, cfg.signal.fs_hz, s / r.speed_rpm if order else 1.0)
                if r.end_s - r.start_s < need:
                    _fail(f"{key}.manifest", f"{r.name}: {r.end_s - r.start_s:.4g} s in its time range, a "
                                             f"{cfg.signal.duration_s:g} s sample at {s:.5g} rpm needs {need:.4g} s")
    return BackgroundOptions(manifest=str(path.resolve()), recordings=tuple(out), units=units, floor_rel=floor_rel,
                             speed_tolerance=tol, order_resample=order, healthy_bearing=healthy_bearing)


def _check_recordings(given, found: list, manifest: Path, key: str) -> None:
    """A resolved grid's ``background.recordings`` must be those its manifest lists now (by name, checksum, rate,
    speed and time range; not by where the files lie)."""
    def ident(r: dict) -> tuple:
        return tuple(r.get(k) for k in ("name", "signal_key", "fs_hz", "speed_rpm", "start_s", "end_s", "sha256"))

    if not isinstance(given, list) or not all(isinstance(r, dict) for r in given):
        _fail(key, f"must be a list of recordings (as dataset_info.json writes them), got {_describe(given)}")
    now = [r.to_dict() for r in found]
    for i, (a, b) in enumerate(zip(given, now, strict=False)):
        if ident(a) != ident(b):
            _fail(f"{key}[{i}]", f"{a.get('name')!r} (SHA-256 {str(a.get('sha256'))[:12]}...) is not what "
                                 f"{manifest.name} lists now ({b['name']!r}, SHA-256 {b['sha256'][:12]}...): the "
                                 f"recordings changed since the grid was resolved")
    if len(given) != len(now):
        _fail(key, f"lists {len(given)} recordings, {manifest.name} lists {len(now)} now: the manifest changed since "
                   f"the grid was resolved")


def _training(d, key="training") -> dict:
    """Recommended `acbb train` keys: a mapping of names to plain values (the trainer validates them)."""
    d = _mapping(d, key)
    for k, v in d.items():
        if not isinstance(k, str) or not re.match(r"^[a-z][a-z0-9_.]*$", k):
            _fail(_join(key, str(k)), "keys must be acbb train config names (e.g. envelope_band)")
        if isinstance(v, dict):
            _fail(_join(key, k), f"must be a plain value or a list, got {_describe(v)}")
    return dict(d)


def grid_from_dict(d, *, base_dir: str | Path | None = None) -> GridConfig:
    """Validate a parsed grid mapping into a :class:`GridConfig`.

    Parameters
    ----------
    d : dict
        The grid, as read from YAML (see the module docstring for the schema).
    base_dir : str or Path, optional
        Directory that a relative bearing path is resolved against (the grid file's folder).

    Returns
    -------
    GridConfig

    Raises
    ------
    GridError
        On the first invalid or unknown key; the message starts with the dotted key.
    """
    d = _mapping(d, "")
    if not d:
        _fail("grid file", "is empty")
    _check_keys(d, "", _TOP_REQUIRED, _TOP_OPTIONAL)
    realism = d.get("realism")
    d = _expand_realism(d)
    version = _int(d["schema_version"], "schema_version")
    if version != SCHEMA_VERSION:
        _fail("schema_version", f"must be {SCHEMA_VERSION}, got {version}")
    dataset_id = d["dataset_id"]
    if not isinstance(dataset_id, str) or not _ID_RE.match(dataset_id):
        _fail("dataset_id", f"must be 1-64 characters from A-Z a-z 0-9 _ . - (starting with a letter or digit), "
                            f"got {_describe(dataset_id)}")
    seed = _int(d["seed"], "seed", ge=0)
    description = d.get("description", "")
    if not isinstance(description, str):
        _fail("description", f"must be a string, got {_describe(description)}")
    bearing, bearing_spec = _bearing(d["bearing"], None if base_dir is None else Path(base_dir))
    model = _choice(d["model"], "model", MODELS)
    signal = _signal(d["signal"])
    axes = _axes(d["grid"])
    spc = _int(d["samples_per_condition"], "samples_per_condition", ge=1)
    shard_size = _int(d["shard_size"], "shard_size", ge=1) if "shard_size" in d else DEFAULT_SHARD_SIZE
    cfg = GridConfig(
        schema_version=version, dataset_id=dataset_id, seed=seed, bearing=bearing, bearing_spec=bearing_spec,
        model=model, signal=signal, grid=axes, samples_per_condition=spc, shard_size=shard_size,
        description=description,
        defect=_defect(d["defect"]) if "defect" in d else DefectOptions(),
        noise=_noise(d["noise"]) if "noise" in d else NoiseOptions(),
        interference=_interference(d["interference"], signal) if "interference" in d else InterferenceOptions(),
        transfer_path=_transfer_path(d["transfer_path"], signal) if "transfer_path" in d
        else _transfer_path({}, signal),
        variation=_variation(d["variation"], min(axes.speed_rpm)) if "variation" in d else VariationOptions(),
        splits=_splits(d["splits"]) if "splits" in d else SplitOptions(),
        solver=_solver(d["solver"]) if "solver" in d else SolverOptions(),
        realism=realism,
        training=_training(d["training"]) if "training" in d else {},
    )
    top = max(cfg.interference.shaft_harmonics, default=0) * (max(axes.speed_rpm) + cfg.variation.speed_jitter_rpm) / 60
    if top >= signal.fs_hz / 2:
        _fail("interference.shaft_harmonics", f"{max(cfg.interference.shaft_harmonics)} x the fastest shaft rate = "
                                              f"{top:g} Hz must be < fs_hz / 2")
    if d.get("background") is not None:
        cfg = replace(cfg, background=_background(d["background"], None if base_dir is None else Path(base_dir),
                                                  cfg))
    _check_with_simulator(cfg)
    return cfg


def _check_with_simulator(cfg: GridConfig) -> None:
    """Backstop: let the simulator's own validation see one configuration of every grid value."""
    from .simulate import SimulationConfig

    g = cfg.grid
    for fault in g.fault:
        for length in (g.defect_length_mm if fault != "healthy" else (0.0,)):
            try:
                sc = SimulationConfig(
                    bearing=cfg.bearing, speed_rpm=g.speed_rpm[0], radial_load_n=max(g.radial_load_n),
                    axial_load_n=max(g.axial_load_n), fault=fault, defect_length_mm=length,
                    defect_width_mm=cfg.defect.width_mm, defect_depth_mm=cfg.defect.depth_mm,
                    excitation=cfg.defect.excitation, cap=cfg.defect.cap, coupling=cfg.defect.coupling,
                    defect_angle_deg=cfg.defect.angle_deg.low, model=cfg.model, duration_s=cfg.signal.duration_s,
                    fs_hz=cfg.signal.fs_hz, noise_color=cfg.noise.color, race_control=cfg.solver.race_control,
                    gyro_sign=cfg.solver.gyro_sign, steps_per_transit=cfg.solver.steps_per_transit,
                    settle_s=cfg.solver.settle_s)
                sc.defect()
            except ValueError as exc:
                _fail("grid", f"the simulator rejects fault {fault!r} with defect_length_mm {length:g}: {exc}")


# ----------------------------------------------------------------------------------------------
# Files


class _UniqueKeyLoader(yaml.SafeLoader):
    """SafeLoader that rejects a key given twice in one mapping (PyYAML keeps the last one silently)."""


def _construct_mapping(loader, node, deep=False):
    seen = set()
    for key_node, _ in node.value:
        k = loader.construct_object(key_node, deep=deep)
        if k in seen:
            raise GridError(f"{k}: key given twice (line {key_node.start_mark.line + 1})")
        seen.add(k)
    return yaml.SafeLoader.construct_mapping(loader, node, deep=deep)


_UniqueKeyLoader.add_constructor(yaml.resolver.BaseResolver.DEFAULT_MAPPING_TAG, _construct_mapping)


def load_grid(path: str | Path) -> GridConfig:
    """Read and validate a grid YAML file (see the module docstring for the schema).

    Parameters
    ----------
    path : str or Path
        The grid file (YAML, or JSON by its ``.json`` suffix). A relative ``bearing`` path inside it is resolved
        against the file's folder first. A dataset folder's ``dataset_info.json`` stands for the grid it holds
        (its ``grid``), so ``generate-dataset --grid OUT/dataset_info.json`` rebuilds that dataset.

    Returns
    -------
    GridConfig

    Raises
    ------
    GridError
        If the file is missing, is not valid YAML, or any key is invalid or unknown.
    """
    path = Path(path)
    if not path.is_file():
        raise GridError(f"--grid: grid file not found: {path}")
    try:
        if path.suffix.lower() == ".json":  # JSON is not quite YAML 1.1 (1e-05 would be read as text)
            data = json.loads(path.read_text())
        else:
            data = yaml.load(path.read_text(), Loader=_UniqueKeyLoader)  # a SafeLoader subclass: safe
    except GridError as exc:
        raise GridError(f"{path.name}: {exc}") from None
    except json.JSONDecodeError as exc:
        raise GridError(f"{path.name}: not valid JSON at line {exc.lineno}, column {exc.colno}: {exc.msg}") from None
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f" at line {mark.line + 1}, column {mark.column + 1}" if mark is not None else ""
        problem = getattr(exc, "problem", None) or str(exc).splitlines()[0]
        raise GridError(f"{path.name}: not valid YAML{where}: {problem}") from None
    except UnicodeDecodeError:
        raise GridError(f"{path.name}: not a text file") from None
    if data is None:
        raise GridError(f"{path.name}: the grid file is empty")
    if isinstance(data, dict) and data.get("format") == DATASET_FORMAT and isinstance(data.get("grid"), dict):
        data = data["grid"]  # a dataset folder's dataset_info.json: the grid it was made from
    return grid_from_dict(data, base_dir=path.parent)
