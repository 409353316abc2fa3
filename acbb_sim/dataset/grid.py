"""Dataset grid files: YAML -> one frozen, validated :class:`GridConfig`.

A grid describes a whole dataset: the bearing and model, the signal, the cartesian product of operating
conditions and defects, how many samples to draw per condition, what is randomised per sample, how the
conditions are split and how the shards are sized. It is validated once, here; everything downstream
(:mod:`acbb_sim.dataset.generate`) receives typed objects.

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
      channels: [accel_y_m_s2, accel_x_m_s2]   # signal columns to make and keep [both]; others are not simulated
    grid:                             # required; the cartesian product of these non-empty lists
      speed_rpm: [10000, 20000]       #   > 0
      radial_load_n: [500]            #   >= 0
      axial_load_n: [500]             #   >= 0 (radial and axial not both 0)
      fault: [healthy, outer_race, inner_race, ball]
      defect_length_mm: [0.1, 0.3]    #   > 0; not multiplied for healthy
      healthy_copies: 1               #   healthy conditions per operating point, each with samples_per_condition
                                      #   new samples and, where splits.group_by holds defect_length_mm, a split
                                      #   group of its own, as a fault's lengths are (integer >= 1; the number
                                      #   of defect lengths gives healthy as many samples, draws and operating
                                      #   points per split as each fault class) [1]
    samples_per_condition: 8          # required, integer >= 1
    shard_size: 256                   # samples per Parquet shard at most [256]
    realism: standard                 # none | standard: a named signal chain (noise, interference, transfer_path,
                                      #   variation and a recommended training band) scaled to fs and the speeds:
                                      #   each option's "standard profile" value (realism_sections); keys given
                                      #   below override it one by one [none]
    defect:                           # the defect's options (acbb_sim.dataset.options.OPTIONS)
    noise:                            # the noise's options (acbb_sim.dataset.options.OPTIONS)
    interference:                     # the interference's options (acbb_sim.dataset.options.OPTIONS)
    transfer_path:                    # the transfer path's options (acbb_sim.dataset.options.OPTIONS)
    variation:                        # the variation's options (acbb_sim.dataset.options.OPTIONS)
    splits:
      fractions: {train: 0.8, validation: 0.1, test: 0.1}   # > 0 each, sum 1
      group_by: [speed_rpm, radial_load_n, axial_load_n, fault, defect_length_mm]
    background:                       # measured healthy recordings every sample is laid on (a hybrid dataset,
                                      #   acbb_sim.dataset.background; the profile then adds no noise floor, and
                                      #   signal.channels must name one channel); null: synthetic only [null]
      manifest: real/healthy.csv      #   required: a manifest CSV (acbb_sim.dataset.recordings), relative to the
                                      #   grid file; every label healthy; start_s / end_s columns restrict a file
                                      #   in time; the other keys but recordings: the option table's
      recordings: null                #   written in the resolved grid of dataset_info.json: the recordings the
                                      #   data was made from; the manifest must list exactly these (by checksum) [null]
    training:                         # recommended `acbb train` keys (TrainConfig's), written to dataset_info.json
                                      #   and applied by `acbb train` under --config / --set, which checks them
                                      #   against its key table (docs/cli.md) [{}]
      envelope_band: [0.15, 0.45]     #   e.g. the demodulation band, in fractions of fs
    solver:                           # the solver's options (acbb_sim.dataset.options.OPTIONS)

The keys of ``defect``, ``noise``, ``interference``, ``transfer_path``, ``variation`` and ``solver``, and those
of ``background`` but its manifest and recordings, are the per-sample options, each declared once in
:data:`acbb_sim.dataset.options.OPTIONS` with its unit, default, bounds, how it is drawn, the row column it gives
and its value in the ``standard`` realism profile (docs/grid.md's key table lists them). A range ``[low, high]``
is drawn per sample from the option's own stream; a single number is a fixed value. ``splits.group_by`` names the
grid keys that define a group of conditions kept together in one split (default: all five, i.e. one grid point;
``[speed_rpm]`` keeps every speed in a single split).
"""

from __future__ import annotations

import hashlib
import json
import re
from dataclasses import dataclass, field, replace
from pathlib import Path

import yaml

from acbb_sim import DATA_FORMAT_VERSION, __version__
from acbb_sim.physics.bearing import Bearing, BearingError, bearing_from_dict, load_bearing
from acbb_sim.physics.dynamics import MODELS

from .options import Option, Range, section_options
from .realism import _expand_realism
from .sections import (
    BackgroundOptions,
    DefectOptions,
    InterferenceOptions,
    NoiseOptions,
    SolverOptions,
    TransferPathOptions,
    VariationOptions,
    _section_dict,
)
from .simulate import CHANNELS, FAULTS
from .validate import (
    GridError,
    _bool,
    _check_keys,
    _choice,
    _describe,
    _fail,
    _int,
    _join,
    _list,
    _mapping,
    _pair,
    _range,
    _real,
)

__all__ = [
    "SCHEMA_VERSION",
    "CHANNELS",
    "GRID_AXES",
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
    "load_grid",
    "grid_from_dict",
]

try:  # the simulator's recording rate is k * fs_hz, k >= 4
    from .simulate import oversample_factor as _oversample_factor
except ImportError:  # pragma: no cover - older simulator: a fixed factor of 4
    def _oversample_factor(fs_hz: float) -> int:
        return 4

SCHEMA_VERSION = 1
DATASET_FORMAT = "acbb-sim dataset"
"""The ``format`` of a dataset folder's ``dataset_info.json`` (``acbb_sim.dataset.folder.FORMAT``): given as the grid
file, its ``grid`` is the grid."""
# CHANNELS (acbb_sim.dataset.simulate): the signal columns a grid may keep and make (``signal.channels``).
GRID_AXES = ("speed_rpm", "radial_load_n", "axial_load_n", "fault", "defect_length_mm")
"""Keys of the ``grid`` section, in the order of the cartesian product (first = slowest)."""

DEFAULT_SHARD_SIZE = 256
DEFAULT_SPLITS = (("train", 0.8), ("validation", 0.1), ("test", 0.1))

_ID_RE = re.compile(r"^[A-Za-z0-9][A-Za-z0-9_.-]{0,63}$")
_SPLIT_RE = re.compile(r"^[a-z][a-z0-9_]{0,31}$")


# ----------------------------------------------------------------------------------------------
# Typed configuration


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
    """The lists whose cartesian product gives the conditions (healthy is not multiplied by the lengths; it is
    repeated ``healthy_copies`` times instead)."""

    speed_rpm: tuple[float, ...]
    radial_load_n: tuple[float, ...]
    axial_load_n: tuple[float, ...]
    fault: tuple[str, ...]
    defect_length_mm: tuple[float, ...]
    healthy_copies: int = 1


@dataclass(frozen=True)
class SplitOptions:
    fractions: tuple[tuple[str, float], ...] = DEFAULT_SPLITS
    group_by: tuple[str, ...] = GRID_AXES

    @property
    def names(self) -> tuple[str, ...]:
        return tuple(name for name, _ in self.fractions)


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
        return {
            "schema_version": self.schema_version,
            "dataset_id": self.dataset_id,
            "seed": self.seed,
            "description": self.description,
            "bearing": self.bearing.to_dict(),
            "model": self.model,
            "signal": {"fs_hz": self.signal.fs_hz, "duration_s": self.signal.duration_s,
                       "channels": list(self.signal.channels)},
            "grid": {**{k: list(getattr(self.grid, k)) for k in GRID_AXES},
                     # only when set: grids without it keep their fingerprint
                     **({} if self.grid.healthy_copies == 1 else {"healthy_copies": self.grid.healthy_copies})},
            "samples_per_condition": self.samples_per_condition,
            "shard_size": self.shard_size,
            **{section: _section_dict(getattr(self, section), section) for section in OPTION_SECTIONS},
            "splits": {"fractions": dict(self.splits.fractions), "group_by": list(self.splits.group_by)},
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
    _check_keys(d, key, GRID_AXES, ("healthy_copies",))
    speed = _list(d["speed_rpm"], f"{key}.speed_rpm", lambda x, k: _real(x, k, gt=0))
    radial = _list(d["radial_load_n"], f"{key}.radial_load_n", lambda x, k: _real(x, k, ge=0))
    axial = _list(d["axial_load_n"], f"{key}.axial_load_n", lambda x, k: _real(x, k, ge=0))
    fault = _list(d["fault"], f"{key}.fault", lambda x, k: _choice(x, k, FAULTS))
    lengths = _list(d["defect_length_mm"], f"{key}.defect_length_mm", lambda x, k: _real(x, k, gt=0))
    if 0.0 in radial and 0.0 in axial:
        _fail(f"{key}.radial_load_n", "0 is combined with axial_load_n 0 in the cartesian product; "
                                      "at least one load of every condition must be > 0")
    copies = _int(d.get("healthy_copies", 1), f"{key}.healthy_copies", ge=1)
    return GridAxes(speed, radial, axial, fault, lengths, copies)


OPTION_SECTIONS = ("defect", "noise", "interference", "transfer_path", "variation", "solver")
"""The sections whose keys are all per-sample options (``acbb_sim.dataset.options.OPTIONS``)."""


def _option_value(opt: Option, v, key: str, fs_hz: float, other_set):
    """One option's grid value, parsed as its entry says (``Option.given``) within its bounds."""
    bounds = opt.bounds.resolve(fs_hz, other_set)
    if opt.given == "number":
        return _real(v, key, **bounds)
    if opt.given == "integer":
        if opt.off is not None and isinstance(v, int) and not isinstance(v, bool) and v == opt.off:
            return v  # the option's own "not set" value, which a written-back grid carries (steps_per_transit 0)
        return _int(v, key, ge=None if bounds["ge"] is None else int(bounds["ge"]))
    if opt.given == "bool":
        return _bool(v, key)
    if opt.given == "choice":
        return _choice(v, key, opt.choices)
    if opt.given == "range":
        return _range(v, key, **bounds)
    if opt.given == "pair":
        return _pair(v, key, **bounds)
    if opt.given == "int_range":
        return _int_pair(v, key)
    if opt.given == "multiples":
        if not isinstance(v, list) or not v:
            _fail(key, f"must be a non-empty list of integers >= 1, got {_describe(v)}")
        return tuple(_int(h, f"{key}[{i}]", ge=1) for i, h in enumerate(v))
    raise AssertionError(opt.given)


def _options(d, section: str, signal: SignalSpec) -> dict:
    """The keys of an option section, validated by their table entries (absent or null: the entry's default)."""
    d = _mapping(d, section)
    _check_keys(d, section, (), tuple(o.key for o in section_options(section)))
    return _option_values(d, section, signal)


def _option_values(d: dict, section: str, signal: SignalSpec) -> dict:
    """The values of a section's table entries in the mapping ``d`` (its keys checked by the caller)."""
    entries = section_options(section)
    for o in entries:  # a key that qualifies another (tone_am: tone_count) needs it
        if o.qualifies is not None and o.key in d and d.get(o.qualifies) is None:
            given = [q.key for q in entries if q.qualifies == o.qualifies and q.key in d]
            _fail(f"{section}.{o.qualifies}", f"required with {' / '.join(given)}")
    out = {}
    for o in entries:
        v = d.get(o.key)
        nullable = o.default is None or o.given == "multiples"
        if o.key not in d or (v is None and nullable):
            out[o.key] = o.default
        else:
            out[o.key] = _option_value(o, v, f"{section}.{o.key}", signal.fs_hz, lambda k: d.get(k) is not None)
    return out


def _defect(d, signal: SignalSpec) -> DefectOptions:
    return DefectOptions(**_options(d, "defect", signal))


def _noise(d, signal: SignalSpec, key="noise") -> NoiseOptions:
    out = NoiseOptions(**_options(d, key, signal))
    if out.rms_m_s2 is not None and out.floor_rel is not None:
        _fail(f"{key}.floor_rel", f"give the floor either absolutely ({key}.rms_m_s2) or relative to the reference "
                                  f"fault ({key}.floor_rel), not both")
    if out.structural is not None and out.rms_m_s2 is None and out.floor_rel is None:
        _fail(f"{key}.structural", f"needs {key}.rms_m_s2 or {key}.floor_rel (it shares out the floor's power)")
    return out


def _interference(d, signal: SignalSpec, key="interference") -> InterferenceOptions:
    out = InterferenceOptions(**_options(d, key, signal))
    harmonics = out.line_harmonics
    if harmonics and max(harmonics) * out.line_hz >= signal.fs_hz / 2:
        _fail(f"{key}.line_harmonics", f"{max(harmonics)} x line_hz = {max(harmonics) * out.line_hz:g} Hz must be "
                                       f"< fs_hz / 2")
    # shaft_harmonics against Nyquist: grid_from_dict (it needs the speeds)
    return out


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
    out = TransferPathOptions(**_options(d, key, signal))
    nyquist = signal.internal_rate_hz / 2  # the path is applied at the simulator's internal rate
    if out.frequency_hz.high >= nyquist:
        _fail(f"{key}.frequency_hz", f"high must be < {nyquist:g} Hz (Nyquist of the simulator's internal rate "
                                     f"for signal.fs_hz {signal.fs_hz:g}), got {out.frequency_hz.high:g}")
    return out


def _variation(d, signal: SignalSpec, min_speed: float, key="variation") -> VariationOptions:
    out = VariationOptions(**_options(d, key, signal))
    if out.speed_jitter_rpm >= min_speed:
        _fail(f"{key}.speed_jitter_rpm", f"must be < the smallest grid.speed_rpm ({min_speed:g}), got "
                                         f"{out.speed_jitter_rpm:g}")
    return out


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


def _solver(d, signal: SignalSpec) -> SolverOptions:
    return SolverOptions(**_options(d, "solver", signal))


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
        if msg.startswith("bearing file not found") and base_dir is not None and not Path(v).is_absolute():
            msg += f" (looked for beside the grid file, in {base_dir.resolve()}, and in the working folder)"
        raise GridError(msg if msg.startswith((f"{key}.", f"{key}:")) else f"{key}: {msg}") from None


_TOP_REQUIRED = ("schema_version", "dataset_id", "seed", "bearing", "model", "signal", "grid",
                 "samples_per_condition")
_TOP_OPTIONAL = ("description", "shard_size", "realism", "defect", "noise", "interference", "transfer_path",
                 "variation", "splits", "solver", "training", "background")



def _background(d, base_dir: Path | None, cfg: GridConfig, key="background", real_dir=None) -> BackgroundOptions:
    """The ``background`` section: its manifest read (``real_dir``: the real-data root of a ``# root: data``
    manifest) and checked against the grid (labels, speeds, lengths)."""
    from .background import BackgroundRecording, span_s
    from .recordings import RealDataError, load_manifest

    d = _mapping(d, key)
    _check_keys(d, key, ("manifest",), (*(o.key for o in section_options(key)), "recordings"))
    manifest = d["manifest"]
    if not isinstance(manifest, str) or not manifest:
        _fail(f"{key}.manifest", f"must be the path of a manifest CSV, got {_describe(manifest)}")
    path = Path(manifest) if base_dir is None or Path(manifest).is_absolute() else Path(base_dir) / manifest
    opts = _option_values({k: v for k, v in d.items() if k not in ("manifest", "recordings")}, key, cfg.signal)
    tol, order = opts["speed_tolerance"], opts["order_resample"]
    if len(cfg.signal.channels) != 1:
        _fail("signal.channels", f"a background is one measured sensor: name one channel (e.g. [accel_y_m_s2]), "
                                 f"got {list(cfg.signal.channels)}")
    try:
        recs = load_manifest(path, real_dir=real_dir)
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
    return BackgroundOptions(manifest=str(path.resolve()), recordings=tuple(out), **opts)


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
    """Recommended `acbb train` keys: a mapping of key names to values, copied to dataset_info.json as given. The
    names and values are `acbb train`'s to check, against its key table (``training.keys.check_recommended``, where
    training reads them: ``acbb train``, and ``acbb sim2real`` before it generates); the dataset layer knows no
    training keys."""
    d = _mapping(d, key)
    for k in d:
        if not isinstance(k, str):
            _fail(_join(key, str(k)), "keys must be acbb train config names (e.g. envelope_band)")
    return dict(d)


def grid_from_dict(d, *, base_dir: str | Path | None = None, real_dir: str | Path | None = None) -> GridConfig:
    """Validate a parsed grid mapping into a :class:`GridConfig`.

    Parameters
    ----------
    d : dict
        The grid, as read from YAML (see the module docstring for the schema).
    base_dir : str or Path, optional
        Directory that a relative bearing path is resolved against (the grid file's folder).
    real_dir : str or Path, optional
        The real-data root (``--real-dir``) of a ``background`` manifest whose recordings are relative to it
        (``# root: data``, :mod:`acbb_sim.dataset.recordings`); None: the environment variable ``ACBB_REAL_DATA``.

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
        defect=_defect(d.get("defect", {}), signal),
        noise=_noise(d.get("noise", {}), signal),
        interference=_interference(d.get("interference", {}), signal),
        transfer_path=_transfer_path(d.get("transfer_path", {}), signal),
        variation=_variation(d.get("variation", {}), signal, min(axes.speed_rpm)),
        splits=_splits(d["splits"]) if "splits" in d else SplitOptions(),
        solver=_solver(d.get("solver", {}), signal),
        realism=realism,
        training=_training(d["training"]) if "training" in d else {},
    )
    top = max(cfg.interference.shaft_harmonics, default=0) * (max(axes.speed_rpm) + cfg.variation.speed_jitter_rpm) / 60
    if top >= signal.fs_hz / 2:
        _fail("interference.shaft_harmonics", f"{max(cfg.interference.shaft_harmonics)} x the fastest shaft rate = "
                                              f"{top:g} Hz must be < fs_hz / 2")
    if d.get("background") is not None:
        cfg = replace(cfg, background=_background(d["background"], None if base_dir is None else Path(base_dir),
                                                  cfg, real_dir=real_dir))
    if cfg.noise.floor_reference != "grid" and cfg.noise.floor_rel is None and cfg.background is None:
        _fail("noise.floor_reference", f"{cfg.noise.floor_reference} scales a floor given relative to the reference "
                                       "fault: it needs noise.floor_rel or a background (without one it changes "
                                       "nothing)")
    return cfg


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


MAX_YAML_ALIASES = 16
"""A grid file may reuse a value by a YAML alias (``*name``) this many times at most: a few aliases nested in each
other expand to billions of values ("billion laughs"), which validation and the dataset's description would then
walk; no grid needs more."""


def count_yaml_aliases(text: str) -> int:
    """The alias tokens (``*name``) of a YAML text, counted by the scanner without building anything."""
    return sum(isinstance(t, yaml.AliasToken) for t in yaml.scan(text, Loader=yaml.SafeLoader))


def load_grid(path: str | Path, real_dir: str | Path | None = None) -> GridConfig:
    """Read and validate a grid YAML file (see the module docstring for the schema).

    Parameters
    ----------
    path : str or Path
        The grid file (YAML, or JSON by its ``.json`` suffix). A relative ``bearing`` path inside it is resolved
        against the file's folder first. A dataset folder's ``dataset_info.json`` stands for the grid it holds
        (its ``grid``), so ``generate-dataset --grid OUT/dataset_info.json`` rebuilds that dataset.
    real_dir : str or Path, optional
        The real-data root (``--real-dir``) for a ``background`` manifest relative to it (``grid_from_dict``).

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
            text = path.read_text()
            if count_yaml_aliases(text) > MAX_YAML_ALIASES:
                raise GridError(f"more than {MAX_YAML_ALIASES} YAML aliases (*name): a grid needs none, and nested "
                                f"ones can expand beyond any memory; write the values out")
            data = yaml.load(text, Loader=_UniqueKeyLoader)  # a SafeLoader subclass: safe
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
    return grid_from_dict(data, base_dir=path.parent, real_dir=real_dir)
