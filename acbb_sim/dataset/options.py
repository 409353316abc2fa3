"""The per-sample options, declared once: one :class:`Option` per grid key that reaches a sample's simulation.

Each entry of :data:`OPTIONS` says where the option lives in a grid file (``section.key``), its unit, its default,
its bounds (with the reason for them), how it is given and how it is drawn per sample, the key of its own random
stream, the row column and :class:`~acbb_sim.dataset.simulate.SimulationConfig` field it gives, the ``acbb simulate``
flag of that column, and one line of docs. Everything else is derived from the table:

- :mod:`acbb_sim.dataset.grid` parses and validates these keys with it (bounds, defaults, unknown keys) and writes them
  back (``GridConfig.to_dict``);
- :mod:`acbb_sim.dataset.simulate` validates a :class:`~acbb_sim.dataset.simulate.SimulationConfig` with
  :func:`check_simulation` (once, at the boundary: a config built from flags or from a row), builds the row's option
  columns with :func:`row_values` and reads them back with :func:`config_values`; ``ROW_COLUMNS`` lists them;
- :mod:`acbb_sim.dataset.generate` draws each option from its own stream (:func:`option_rng`), takes the Arrow type of a
  column from :func:`arrow_kind` and its docs from :func:`column_docs`;
- :mod:`acbb_sim.cli` adds one ``acbb simulate`` flag per column (:func:`parse_flag`);
- the grid-key table of docs/grid.md (``scripts/readme_tables.py``) lists the entries.

Random streams: option ``o`` of sample ``i`` draws from
``np.random.default_rng(np.random.SeedSequence(seed, spawn_key=(i, 0, o.stream)))``. The keys are fixed and never
reused, so adding an option (a new key) never changes what any other option draws.

Several grid keys can feed one column: the floor's ``noise.rms_m_s2`` or ``noise.floor_rel``; the tones of
``interference.tone_*``, ``line_harmonic*`` and ``shaft_harmonic*``; the transfer path's ranges. The entry that owns
the column (``column`` set) carries its row and flag attributes; the others name it in their docs. The rules that tie
options together (the tone depth sum, the exclusive floors, Nyquist of a list of multiples) are the explicit
functions at the end of this module and in :mod:`acbb_sim.dataset.grid`.
"""

from __future__ import annotations

import dataclasses
import itertools
import json
import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from acbb_sim.physics.defects import CAP_MODES, EXCITATIONS
from acbb_sim.physics.dynamics import AUTO_STEPS_PER_TRANSIT, CAPPED_STEPS_PER_TRANSIT, DEFAULT_STEPS_PER_TRANSIT
from acbb_sim.physics.quasi_static import GYRO_SIGNS, RACE_CONTROLS
from acbb_sim.physics.sensor import NOISE_COLORS

__all__ = ["Range", "Bounds", "Scaled", "Option", "OPTIONS", "SECTIONS", "REALISM_PROFILES", "option",
           "section_options", "column_options", "profile_values", "record_stub",
           "section_fields", "config_fields", "make_record", "option_rng", "check_simulation", "check_tones",
           "row_values", "config_values", "column_docs",
           "arrow_kind", "parse_flag", "keys_table", "MAX_AM_DEPTH", "MAX_RANDOM_AM", "MAX_SHAFT_POWER",
           "MAX_TRACK_MEMORY", "BACKGROUND_UNITS", "CLEAR_ORDERS", "FLOOR_REL",
           "profile_speed_jitter_rpm"]

MAX_AM_DEPTH = 0.6  # largest shaft_am / line_am under the cosine law: 1 - m - m/2 > 0
MAX_RANDOM_AM = 1.5  # largest random_am (log-amplitude std): exp(+-3 sigma) spans a factor of 8000
MAX_SHAFT_POWER = 32.0  # largest power of the raised-cosine shaft modulation (half-height width ~1/10 revolution)
MAX_TRACK_MEMORY = 1000.0  # largest ball_track_memory [contacts]
BACKGROUND_UNITS = ("m/s2", "g")  # the units a background's recordings may be stored in


@dataclass(frozen=True)
class Range:
    """A per-sample value: fixed (``low == high``) or drawn in ``[low, high]``."""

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
class Bounds:
    """Allowed values of an option: ``gt < x``, ``ge <= x``, ``x < lt``, ``x <= le`` (None: no bound).

    ``below_nyquist``: also ``x < fs_hz / 2``. ``le_unless``: ``(key, le)``, the upper bound where the option ``key``
    of the same section is set (``interference.shaft_am`` may reach 1 under a pulse, 0.6 under the cosine law).
    ``reason`` says why, in the words an error message uses.
    """

    gt: float | None = None
    ge: float | None = None
    lt: float | None = None
    le: float | None = None
    below_nyquist: bool = False
    le_unless: tuple[str, float] | None = None
    reason: str = ""

    def resolve(self, fs_hz: float | None, other_set) -> dict:
        """The bounds as ``_real`` keywords, for a signal rate and ``other_set(key) -> bool``."""
        le = self.le
        if self.le_unless is not None and other_set(self.le_unless[0]):
            le = self.le_unless[1]
        lt = self.lt
        if self.below_nyquist and fs_hz is not None:
            lt = fs_hz / 2 if lt is None else min(lt, fs_hz / 2)
        return {"gt": self.gt, "ge": self.ge, "lt": lt, "le": le}


REALISM_PROFILES = ("none", "standard")
"""Names accepted by the grid key ``realism``: ``none`` adds nothing; ``standard`` gives every option its entry's
``standard`` value (:func:`profile_values`, :mod:`acbb_sim.dataset.realism`)."""

CLEAR_ORDERS = 0.25  # shaft orders: a line closer to a fault line is one resolution bin of a 4-turn window away
SHAFT_COMB = tuple(range(1, 17))
"""The standard profile's floor lines at whole shaft orders, 1x-16x (depth 0-0.05 each: the 16 sum to at most 0.8,
so the floor's amplitude ``1 + sum d_k cos(...)`` never dips to 0): a measured healthy machine's envelope is a comb
at whole shaft orders to 15x-16x (unbalance, misalignment, looseness and the coupling modulate its broadband
vibration: Randall, "Vibration-based Condition Monitoring", 2011, sec. 2.2.1 and 5.5; the HIT-SM MFS healthy
records, docs/experiments.md, "The floor's shaft-order comb in every class"), in every class, since a fault sits on
top of a healthy machine."""
FLOOR_REL = Range(0.006, 0.25)  # the standard profile's floor, and a background's level: a share of the reference fault
FLOOR_REFERENCES = ("grid", "sample")
"""What ``noise.floor_rel`` is a share of: the reference fault (``sampling.reference_level_m_s2``) at the geometric
mean of the grid's defect lengths, the same for every sample of a condition (``grid``), or at the sample's own
defect length (``sample``; a healthy sample: the grid's), so that a fault line's height over the floor does not
follow the defect size."""


@dataclass(frozen=True)
class Scaled:
    """A realism-profile value that depends on the machine: ``rule(fs_hz, speeds_rpm)`` gives it in the grid file's
    form, for the output rate [Hz] and the grid's speeds [rpm]; ``doc`` says it in the key table."""

    doc: str
    rule: Callable[[float, tuple[float, ...]], Any]


def profile_speed_jitter_rpm(speeds_rpm) -> float:
    """The ``standard`` profile's ``variation.speed_jitter_rpm`` [rpm] for a grid's speeds [rpm].

    Half the widest gap between neighbouring speeds, so that the samples of all conditions together cover the
    grid's speed range without holes; at least 0.45 % of the slowest speed (a lone speed, or speeds closer than
    that) and at most 10 % of it (a sparse grid keeps its holes). The CWRU speeds, 16-17 rpm apart, give 8.5 rpm;
    the template's 600-1200 rpm in steps of 100, 50 rpm.
    Why: a line of fixed frequency (the mains modulation at 2 x and 4 x ``line_hz``) sits at the order
    ``k line_hz / shaft rate``, so a grid of a few exact speeds shows a model a healthy machine's mains lines at a
    few orders only. On the 51.2 kHz template (600-1200 rpm in steps of 100) with +-2.7 rpm, the healthy test
    condition at 700 rpm, whose 100 Hz line sits at 8.57 orders, seen at no training speed, was right in 8 of its
    90 windows, 74 called ball (docs/experiments.md, "Speed jitter that fills the gaps between grid speeds",
    2026-12-22).
    """
    s = sorted({float(v) for v in speeds_rpm})
    gap = max((b - a for a, b in itertools.pairwise(s)), default=0.0)
    return max(0.0045 * s[0], min(0.5 * gap, 0.1 * s[0]))


def _housing_modes_hz(fs_hz: float, speeds_rpm) -> list[float]:
    """The standard profile's band of structural modes [Hz]: the CWRU housing modes, 1.5-5.5 kHz at 12 kHz."""
    return [0.125 * fs_hz, 0.458 * fs_hz]


def _speed_jitter(fs_hz: float, speeds_rpm) -> float:
    return profile_speed_jitter_rpm(speeds_rpm)


GIVEN = ("number", "integer", "bool", "choice", "range", "pair", "int_range", "multiples")
"""How a grid gives an option: a number; an integer; true/false; one of ``choices``; a number or ``[low, high]``; a
pair ``[low, high]`` only; an integer or an inclusive integer range ``[low, high]``; a list of integers >= 1."""
DRAWS = ("fixed", "uniform", "log_uniform", "integers", "list")
"""How a sample gets it: the same value for every sample; uniform in ``[low, high]``; log-uniform; an integer
uniform over ``low..high``; one element per listed value (each a tone, its depth drawn by its ``_am`` option)."""
COLUMN_KINDS = ("float", "float_or_null", "int", "bool", "str", "tones", "modes")
"""The type of a row column: double; double or null; int64; bool; string; JSON ``[[frequency_hz, depth], ...]``;
the transfer path (``none``, ``random`` or JSON ``[[frequency_hz, damping_ratio, weight], ...]``)."""


@dataclass(frozen=True)
class Option:
    """One per-sample option: a grid key and what it gives the simulation.

    Attributes
    ----------
    section, key : str
        Where it lives in a grid file (``section.key``).
    unit : str
        Its unit (``-`` for a ratio).
    default : object
        The grid value when the key is absent (None: off; a :class:`Range` for drawn options).
    given : str
        How the grid gives it (``GIVEN``).
    draw : str
        How a sample gets it (``DRAWS``).
    doc : str
        One line of docs for the grid key.
    bounds : Bounds
    choices : tuple of str
        The allowed values of a ``choice``.
    stream : int or None
        Key of its own random stream in the sample's seed tree (``spawn_key=(sample_id, 0, stream)``); None: not
        drawn. Fixed once given, never reused.
    column : str or None
        The row column it gives (None: it feeds the column named in ``doc`` or none).
    field : str or None
        The :class:`~acbb_sim.dataset.simulate.SimulationConfig` field of the column (None: the column's name).
    column_kind : str
        The column's type (``COLUMN_KINDS``).
    off : object
        The column's value when the grid key is null or absent: the ``SimulationConfig`` default.
    quantity : str
        What the value is, for ``SimulationConfig`` errors (``shaft_am: must be a modulation depth in ...``).
    flag : str or None
        The ``acbb simulate`` flag of the column.
    column_doc : str
        One line of docs for the row column.
    write : str
        When ``GridConfig.to_dict`` writes the key: ``always``, or ``if_set`` (only when not the default, so that a
        grid without it keeps its fingerprint).
    qualifies : str or None
        The key of the same section this one qualifies (``tone_am``: ``tone_count``): the grid needs that key with
        it, and writes this one only where that one is set.
    standard : object
        What the ``standard`` realism profile sets it to (a :class:`Range`, a tuple, a plain value, or a
        :class:`Scaled` rule of the machine); None: the profile leaves it at its default. A grid's own key overrides
        it.
    """

    section: str
    key: str
    unit: str
    default: Any
    given: str
    draw: str
    doc: str
    bounds: Bounds = Bounds()
    choices: tuple[str, ...] = ()
    stream: int | None = None
    column: str | None = None
    field: str | None = None
    column_kind: str = "float"
    off: Any = None
    quantity: str = "a number"
    flag: str | None = None
    column_doc: str = ""
    write: str = "always"
    qualifies: str | None = None
    standard: Any = None

    @property
    def name(self) -> str:
        return f"{self.section}.{self.key}"

    @property
    def attr(self) -> str:
        """The ``SimulationConfig`` field of its column."""
        return self.field or self.column

    def __post_init__(self):
        assert self.given in GIVEN and self.draw in DRAWS and self.column_kind in COLUMN_KINDS, self


_R0 = Range(0.0, 0.0)
_DEPTH = Bounds(ge=0.0, le=MAX_AM_DEPTH, reason="the envelope stays >= 0")

OPTIONS: tuple[Option, ...] = (
    # --- defect -------------------------------------------------------------------------------------------------
    Option("defect", "width_mm", "mm", 0.1, "number", "fixed", "defect width", Bounds(ge=0.0),
           column="defect_width_mm", off=0.1, quantity="a width", flag="--defect-width-mm",
           column_doc="defect width [mm]"),
    Option("defect", "depth_mm", "mm", 0.1, "number", "fixed", "defect depth", Bounds(ge=0.0),
           column="defect_depth_mm", off=0.1, quantity="a depth", flag="--defect-depth-mm",
           column_doc="defect depth [mm]"),
    Option("defect", "excitation", "", "spline", "choice", "fixed", "defect depth profile", choices=EXCITATIONS,
           column="excitation", column_kind="str", off="spline", flag="--excitation",
           column_doc="defect depth profile"),
    Option("defect", "cap", "", "rolling", "choice", "fixed", "rigid-ball geometric cap of the defect drop (none: "
           "the paper)", choices=CAP_MODES, column="cap", column_kind="str", off="rolling", flag="--cap",
           column_doc="rigid-ball geometric cap of the defect drop: rolling | full | none"),
    Option("defect", "coupling", "", False, "bool", "fixed", "the paper's coupling term", column="coupling",
           column_kind="bool", off=False, flag="--coupling", column_doc="the paper's coupling term (true) or not"),
    Option("defect", "angle_deg", "deg", Range(90.0, 90.0), "range", "uniform",
           "outer-race defect centre (90: the load direction) or initial angle on the ball, fixed or [low, high]",
           stream=1, column="defect_angle_deg", off=90.0, quantity="a finite angle", flag="--defect-angle-deg",
           column_doc="defect angle [deg]"),
    # --- noise --------------------------------------------------------------------------------------------------
    Option("noise", "snr_db", "dB", None, "range", "uniform", "noise at this signal-to-noise ratio, fixed or "
           "[low, high]; null: no SNR noise",
           Bounds(ge=-40.0, le=140.0, reason="below -40 dB the signal is 1 % of the noise's amplitude, above 140 dB "
                  "float32 rounding is the noise"), stream=2, column="snr_db", column_kind="float_or_null",
           quantity="a finite ratio", flag="--snr-db",
           column_doc="realised signal-to-noise ratio [dB] (null: no noise)", standard=Range(0.0, 20.0)),
    Option("noise", "rms_m_s2", "m/s^2", None, "range", "uniform", "absolute noise floor added after the SNR noise, "
           "fixed or [low, high]; null: none", Bounds(ge=0.0), stream=3, column="noise_rms_m_s2",
           column_kind="float_or_null", quantity="a level", flag="--noise-rms",
           column_doc="absolute noise floor added after the SNR noise [m/s^2] (null: none)"),
    Option("noise", "color", "", "white", "choice", "fixed", "spectrum of the SNR noise and of the floor",
           choices=NOISE_COLORS, column="noise_color", column_kind="str", off="white", flag="--noise-color",
           column_doc="spectrum of the SNR noise and of the floor: white | pink", standard="white"),
    Option("noise", "floor_rel", "-", None, "range", "uniform", "the floor (noise_rms_m_s2) instead as a share of the "
           "RMS of a reference fault of the grid at the sample's condition (generate.reference_level_m_s2), fixed or "
           "[low, high]; exclusive with rms_m_s2; null: none", Bounds(ge=0.0), stream=4, write="if_set",
           standard=FLOOR_REL),
    Option("noise", "floor_reference", "", "grid", "choice", "fixed", "what noise.floor_rel (and a background's "
           "level) is a share of: grid, the reference fault at the geometric mean of the grid's defect lengths, alike "
           "for every sample of a condition; sample, the reference fault at the sample's own defect length (healthy: "
           "the grid's), so that a fault line's height over the floor does not follow the defect size",
           choices=FLOOR_REFERENCES, write="if_set"),
    Option("noise", "structural", "-", None, "range", "uniform", "share of the floor's power that is machine "
           "background reaching the sensor through the transfer path, fixed or [low, high]; needs a floor; null: "
           "none", Bounds(ge=0.0, le=1.0), stream=5,
           column="noise_structural", off=0.0, quantity="a share of the floor's power", flag="--noise-structural",
           column_doc="share of the floor's power that is background through the structural path [-] (0: none; "
                      "no effect without a floor)", write="if_set"),
    Option("noise", "gain_error", "-", _R0, "range", "uniform", "relative error of the sensor's sensitivity: the "
           "recorded signal is (1 + gain_error) times the acceleration, fixed or [low, high] (a calibrated "
           "accelerometer's sensitivity is known to a few per cent, ISO 16063-21)",
           Bounds(gt=-0.5, lt=0.5, reason="the gain stays within a factor 2 of 1"), stream=22,
           column="gain_error", off=0.0, quantity="a relative gain error", flag="--gain-error",
           column_doc="relative sensor gain error: the signals are (1 + gain_error) x the acceleration [-] (0: none)",
           write="if_set"),
    # --- interference -------------------------------------------------------------------------------------------
    Option("interference", "shaft_am", "-", _R0, "range", "uniform", "1x (and up to 0.5x that at 2x) shaft-rate AM "
           "depth of the bearing signal, fixed or [low, high]; up to 1 with shaft_power",
           Bounds(ge=0.0, le=MAX_AM_DEPTH, le_unless=("shaft_power", 1.0), reason="the envelope stays >= 0"),
           stream=6, column="shaft_am", off=0.0, quantity="a modulation depth", flag="--shaft-am",
           column_doc="depth of the 1x shaft-rate amplitude modulation of the bearing signal [-] (0: none)",
           standard=Range(0.0, 1.0)),
    Option("interference", "shaft_power", "-", None, "range", "uniform", "null: that cosine law; fixed or [low, "
           "high]: a once-per-revolution raised-cosine pulse of that power",
           Bounds(gt=0.0, le=MAX_SHAFT_POWER, reason="0: the cosine law"), stream=7, column="shaft_power", off=0.0,
           flag="--shaft-power", column_doc="power of the raised-cosine once-per-revolution pulse of the shaft AM "
                                            "[-] (0: the cosine law)", standard=Range(0.5, 8.0)),
    Option("interference", "random_am", "-", None, "range", "uniform", "log-amplitude std of a slow random AM of the "
           "bearing signal, fixed or [low, high]; null: none", Bounds(ge=0.0, le=MAX_RANDOM_AM), stream=8,
           column="random_am", off=0.0, quantity="a log-amplitude std", flag="--random-am",
           column_doc="log-amplitude std of the slow random AM of the bearing signal [-] (0: none)"),
    Option("interference", "random_am_hz", "Hz", 60.0, "number", "fixed", "bandwidth of that random AM",
           Bounds(gt=0.0, below_nyquist=True), column="random_am_hz", off=60.0, quantity="a bandwidth",
           flag="--random-am-hz", column_doc="bandwidth of that random AM [Hz]"),
    Option("interference", "line_hz", "Hz", 60.0, "number", "fixed", "mains frequency", Bounds(gt=0.0),
           column="line_hz", off=60.0, quantity="a frequency", flag="--line-hz",
           column_doc="mains frequency [Hz]: the floor's AM is at 2x and 4x it"),
    Option("interference", "line_am", "-", _R0, "range", "uniform", "2x (and 4x) mains AM depth of the noise floor, "
           "fixed or [low, high]", _DEPTH, stream=9, column="line_am", off=0.0, quantity="a modulation depth",
           flag="--line-am", column_doc="depth of the 2x mains amplitude modulation of the noise floor [-] (0: none, "
                                        "or left out by interference.clear_orders)", standard=Range(0.0, 0.6)),
    Option("interference", "tone_count", "", None, "int_range", "integers", "[low, high] AM tones of the floor "
           "(the tones column) per sample (other machinery: lines that belong to no fault); null: none",
           Bounds(ge=0), stream=10, column="tones", column_kind="tones", off=(), flag="--tones",
           column_doc="JSON [[frequency_hz, depth], ...]: amplitude-modulation tones of the noise floor (other "
                      "machinery; they modulate nothing without a floor; those on a fault line left out by "
                      "interference.clear_orders)", write="if_set"),
    Option("interference", "tone_hz", "Hz", Range(5.0, 600.0), "range", "log_uniform", "their frequencies",
           Bounds(gt=0.0, below_nyquist=True), stream=11, qualifies="tone_count"),
    Option("interference", "tone_am", "-", Range(0.0, 0.2), "range", "uniform", "depth of each",
           Bounds(ge=0.0), stream=12, qualifies="tone_count"),
    Option("interference", "line_harmonics", "", (), "multiples", "list", "multiples of line_hz that modulate the "
           "floor as tones too, e.g. [1, 3, 6] (the motor's electrical lines); null: none", write="if_set"),
    Option("interference", "line_harmonic_am", "-", Range(0.0, 0.2), "range", "uniform", "depth of each, drawn "
           "independently", Bounds(ge=0.0), stream=13, qualifies="line_harmonics"),
    Option("interference", "shaft_harmonics", "", (), "multiples", "list", "multiples of the sample's shaft rate that "
           "modulate the floor as tones (a healthy machine's runout / unbalance lines in every class), e.g. [1, 2, 3, "
           "4]; null: none", write="if_set", standard=SHAFT_COMB),
    Option("interference", "shaft_harmonic_am", "-", Range(0.0, 0.2), "range", "uniform", "depth of each, drawn "
           "independently", Bounds(ge=0.0), stream=14, qualifies="shaft_harmonics",
           standard=Range(0.0, 0.05)),
    Option("interference", "clear_orders", "shaft orders", 0.0, "number", "fixed", "floor lines (mains AM, tones) "
           "within this many shaft orders of a fault line (1-3 x BPFO, BPFI, 2xBSF at the sample's speed) are left "
           "out of that sample; 0: none are", Bounds(ge=0.0, lt=1.0), write="if_set", standard=CLEAR_ORDERS),
    # --- transfer path ------------------------------------------------------------------------------------------
    Option("transfer_path", "enabled", "", False, "bool", "fixed", "random structural modes per sample (the "
           "transfer_path column), drawn by sensor.random_modes from the ranges below, all from this option's "
           "stream", stream=15, column="transfer_path", field="transfer_modes", column_kind="modes", off=(),
           flag="--transfer-path", column_doc="none | random (sensor.random_modes defaults, drawn from the seed) | "
                                              "JSON [[frequency_hz, damping_ratio, weight], ...]", standard=True),
    Option("transfer_path", "n_modes", "", (1, 3), "int_range", "integers", "inclusive integer range of the mode "
           "count", Bounds(ge=0), standard=(1, 3)),
    Option("transfer_path", "frequency_hz", "Hz", Range(2e3, 15e3), "pair", "log_uniform", "range of the modes' "
           "frequencies; high < the Nyquist rate of the simulator's internal rate", Bounds(gt=0.0),
           standard=Scaled("[0.125, 0.458] x fs_hz", _housing_modes_hz)),
    Option("transfer_path", "damping_ratio", "-", Range(0.02, 0.08), "pair", "uniform", "range of their damping "
           "ratios", Bounds(gt=0.0, lt=1.0)),
    # --- variation ----------------------------------------------------------------------------------------------
    Option("variation", "slip_std", "-", _R0, "range", "uniform", "relative ball-pass period jitter, fixed or [low, "
           "high]", Bounds(ge=0.0, lt=0.5), stream=18, column="slip_std", off=0.0, quantity="a relative std",
           flag="--slip-std", column_doc="relative std of the ball-pass period [-]", standard=Range(0.0, 0.02)),
    Option("variation", "speed_jitter_rpm", "rpm", 0.0, "number", "uniform", "half-width of a uniform offset of the "
           "speed_rpm column per sample, < the slowest grid speed", Bounds(ge=0.0), stream=19,
           standard=Scaled("half the widest gap between grid speeds (profile_speed_jitter_rpm)", _speed_jitter)),
    Option("variation", "defect_length_fill", "-", 0.0, "number", "uniform", "faults: each sample's defect length "
           "drawn log-uniformly over this share of the way from its grid length to the geometric midpoints with the "
           "neighbouring grid lengths (none beyond the smallest and the largest; defect_length_span), the "
           "defect_length_mm column holding the drawn length; 0: every sample at its grid length",
           Bounds(ge=0.0, le=1.0), stream=23, write="if_set"),
    Option("variation", "ball_track_fraction", "-", None, "range", "uniform", "ball faults: share of race contacts "
           "that meet the defect as the spin axis wanders, fixed or [low, high]; null: every contact",
           Bounds(gt=0.0, le=1.0), stream=20, column="ball_track_fraction", off=1.0, quantity="a share of contacts",
           flag="--ball-track-fraction", column_doc="ball fault: share of race contacts that meet the defect "
                                                    "(spin-axis wander) [-] (1: all; drawn for every sample, used by "
                                                    "ball faults only)", standard=Range(0.2, 1.0)),
    Option("variation", "ball_track_memory", "contacts", Range(2.0, 2.0), "range", "uniform", "correlation of that "
           "wander, fixed or [low, high]", Bounds(gt=0.0, le=MAX_TRACK_MEMORY), stream=21,
           column="ball_track_memory", off=2.0, quantity="a number of contacts", flag="--ball-track-memory",
           column_doc="correlation length of that wander [contacts]", standard=Range(0.5, 4.0)),
    # --- solver -------------------------------------------------------------------------------------------------
    Option("solver", "race_control", "", "outer", "choice", "fixed", "quasi-static solver: raceway that controls the "
           "ball spin (outer: Jones-Harris, or an equal share)", choices=RACE_CONTROLS, column="race_control",
           column_kind="str", off="outer", flag="--race-control",
           column_doc="quasi-static solver: raceway that controls the ball spin, outer | equal"),
    Option("solver", "gyro_sign", "", "harris", "choice", "fixed", "quasi-static solver: gyroscopic moment, signed "
           "(harris) or absolute (probably the paper's)", choices=GYRO_SIGNS, column="gyro_sign", column_kind="str",
           off="harris", flag="--gyro-sign",
           column_doc="quasi-static solver: gyroscopic moment, harris (signed) | absolute"),
    Option("solver", "steps_per_transit", "", AUTO_STEPS_PER_TRANSIT, "integer", "fixed", "integrator steps per "
           f"defect transit (absent or 0: by the cap, {CAPPED_STEPS_PER_TRANSIT} with one, "
           f"{DEFAULT_STEPS_PER_TRANSIT} for cap none)", Bounds(ge=4, reason="0: by the defect's cap"),
           column="steps_per_transit", column_kind="int",
           off=AUTO_STEPS_PER_TRANSIT, quantity="a number of steps", flag="--steps-per-transit",
           column_doc="integrator steps per defect transit (the step refinement inside a defect window); 0: by the "
                      f"defect's cap, {CAPPED_STEPS_PER_TRANSIT} with one, {DEFAULT_STEPS_PER_TRANSIT} for cap none"),
    Option("solver", "settle_s", "s", 0.002, "number", "fixed", "simulated time discarded before the recording "
           "starts", Bounds(ge=0.0), column="settle_s", off=0.002, quantity="a duration",
           flag="--settle-s", column_doc="simulated time discarded before the recording starts [s]"),
    # --- background (a hybrid dataset, acbb_sim.dataset.background; its manifest and recordings: the grid's) ------
    Option("background", "units", "", "m/s2", "choice", "fixed", "unit the recordings are stored in",
           choices=BACKGROUND_UNITS),
    Option("background", "floor_rel", "-", FLOOR_REL, "range", "uniform", "the segment's RMS as a share of the grid's "
           "reference fault's at the sample's condition, like noise.floor_rel (the standard profile's floor), fixed "
           "or [low, high]; drawn from the sample's background stream (background.draw)",
           Bounds(gt=0.0, le=1000.0)),
    Option("background", "speed_tolerance", "-", 0.05, "number", "fixed", "a sample uses recordings within this "
           "relative speed difference", Bounds(ge=0.0, lt=0.5)),
    Option("background", "order_resample", "", True, "bool", "fixed", "warp each segment to the sample's speed "
           "(computed order tracking)"),
    Option("background", "healthy_bearing", "", False, "bool", "fixed", "healthy samples: background plus the "
           "simulated healthy bearing"),
)
"""Every per-sample option, grouped by grid section in the order of the grid file and of the row's columns."""

SECTIONS = tuple(dict.fromkeys(o.section for o in OPTIONS))
"""The grid sections the table covers. Their keys are exactly the table's, but for ``background``'s ``manifest`` and
``recordings`` (what it is laid from, not how a sample is drawn: :mod:`acbb_sim.dataset.grid`)."""

_BY_NAME = {o.name: o for o in OPTIONS}


def option(name: str) -> Option:
    """The entry of ``section.key``."""
    return _BY_NAME[name]


def section_options(section: str) -> tuple[Option, ...]:
    """The entries of one grid section, in table order."""
    return tuple(o for o in OPTIONS if o.section == section)


def column_options() -> tuple[Option, ...]:
    """The entries that own a row column, in table (= column) order."""
    return tuple(o for o in OPTIONS if o.column is not None)


_GRID_TYPES = {"number": "float", "integer": "int", "bool": "bool", "choice": "str", "range": "Range", "pair": "Range",
               "int_range": "tuple[int, int]", "multiples": "tuple[int, ...]"}
_CONFIG_TYPES = {"float": "float", "float_or_null": "float | None", "int": "int", "bool": "bool", "str": "str",
                 "tones": "tuple[tuple[float, float], ...]", "modes": "tuple[Mode, ...] | None"}


def section_fields(section: str) -> list[tuple[str, str, dataclasses.Field]]:
    """The fields of a grid section's dataclass (:mod:`acbb_sim.dataset.grid`), for ``dataclasses.make_dataclass``: one
    per entry of the section, in table order, typed by how the grid gives it, defaulting to the entry's ``default``."""
    return [(o.key, _GRID_TYPES[o.given] + (" | None" if o.default is None else ""),
             dataclasses.field(default=o.default)) for o in section_options(section)]


def config_fields() -> list[tuple[str, str, dataclasses.Field]]:
    """The option fields of :class:`~acbb_sim.dataset.simulate.SimulationConfig`, for ``dataclasses.make_dataclass``:
    one per column-owning entry, in column order, typed by its column kind, defaulting to its ``off`` value."""
    return [(o.attr, _CONFIG_TYPES[o.column_kind], dataclasses.field(default=o.off)) for o in column_options()]


def profile_values(name: str, fs_hz: float, speeds_rpm) -> dict:
    """The grid sections a realism profile sets: section -> {key: value in the grid file's form}, every entry with a
    ``standard`` value, in table order, its :class:`Scaled` rules evaluated for the output rate [Hz] and the grid's
    speeds [rpm]. ``none``: nothing."""
    if name not in REALISM_PROFILES:
        raise ValueError(f"must be one of {', '.join(REALISM_PROFILES)}, got {name!r}")
    out: dict[str, dict] = {}
    if name == "none":
        return out
    for o in OPTIONS:
        if o.standard is not None:
            v = o.standard.rule(fs_hz, speeds_rpm) if isinstance(o.standard, Scaled) else _plain(o.standard)
            out.setdefault(o.section, {})[o.key] = v
    return out


def record_stub(name: str, fields: list, base: str | None = None, extra: tuple[str, ...] = ()) -> str:
    """The static declaration of a table-made record, for editors and type checkers: the class statement of
    ``name`` with one annotated line per field (``fields`` in ``make_dataclass`` form; ``extra``: lines of
    fields written by hand, after them), as the ``if TYPE_CHECKING:`` blocks of :mod:`acbb_sim.dataset.grid` and
    :mod:`acbb_sim.dataset.simulate` hold it (``tests/test_options.py`` keeps them fresh)."""
    lines = ["    @dataclass(frozen=True)", f"    class {name}{f'({base})' if base else ''}:"]
    lines += [f"        {f}: {t} = ..." if len(rest) else f"        {f}: {t}" for f, t, *rest in fields]
    lines += [f"        {line}" for line in extra]
    return "\n".join(lines)


def make_record(name: str, module: str, doc: str, fields: list, bases: tuple = ()) -> type:
    """A frozen dataclass named ``name`` with ``fields`` (``make_dataclass`` form) whose home is ``module`` (so that it
    pickles, for the process pool) and whose docstring is ``doc``."""
    cls = dataclasses.make_dataclass(name, fields, bases=bases, frozen=True)
    cls.__module__, cls.__qualname__, cls.__doc__ = module, name, doc
    return cls


def option_rng(seed: int, sample_id: int, opt: Option) -> np.random.Generator:
    """The random stream of one option of one sample: ``SeedSequence(seed, spawn_key=(sample_id, 0, stream))``."""
    return np.random.default_rng(np.random.SeedSequence(seed, spawn_key=(sample_id, 0, opt.stream)))


# ----------------------------------------------------------------------------------------------
# SimulationConfig: validation, row columns and back


def _interval(lo, lo_open, hi, hi_open) -> str:
    hi = hi if isinstance(hi, str) or hi is None else f"{hi:g}"
    if lo is None and hi is None:
        return ""
    if hi is None:
        return f" {'>' if lo_open else '>='} {lo:g}"
    if lo is None:
        return f" {'<' if hi_open else '<='} {hi}"
    return f" in {'(' if lo_open else '['}{lo:g}, {hi}{')' if hi_open else ']'}"


def _check_scalar(opt: Option, v, fs_hz: float, other_set) -> None:
    """One scalar column of a ``SimulationConfig`` against the entry's choices or bounds (its ``off`` value, the
    grid's null, is allowed too)."""
    name = opt.attr

    def bad(msg):
        raise ValueError(f"{name}: {msg}")

    if opt.column_kind == "str":
        if v not in opt.choices:
            bad(f"must be one of {', '.join(opt.choices)}, got {v!r}")
        return
    if opt.column_kind == "bool":
        if not isinstance(v, bool | np.bool_):
            bad(f"must be True or False, got {v!r}")
        return
    if v is None and opt.column_kind == "float_or_null":
        return
    if opt.column_kind == "int":
        ok = isinstance(v, int | np.integer) and not isinstance(v, bool)
    else:
        ok = isinstance(v, int | float | np.floating | np.integer) and not isinstance(v, bool) and math.isfinite(v)
    b = opt.bounds.resolve(fs_hz, other_set)
    if ok and v == opt.off:
        return
    lo, lo_open = (b["gt"], True) if b["gt"] is not None else (b["ge"], False)
    hi, hi_open = (b["lt"], True) if b["lt"] is not None else (b["le"], False)
    if opt.off is not None and lo is not None and lo_open and opt.off == lo:
        lo_open = False  # the off value closes the interval: shaft_power in [0, 32], 0 the cosine law
    if opt.bounds.below_nyquist and hi is not None and hi == fs_hz / 2:
        hi = "fs_hz / 2"
    ok = ok and (lo is None or (v > lo if lo_open else v >= lo))
    ok = ok and (hi is None or (v < b["lt"] if hi_open else v <= b["le"]))
    if not ok:
        unit = f" [{opt.unit}]" if opt.unit and opt.unit != "-" else ""
        why = f" ({opt.bounds.reason})" if opt.bounds.reason else ""
        kind = "an integer" if opt.column_kind == "int" else opt.quantity
        bad(f"must be {kind}{_interval(lo, lo_open, hi, hi_open)}{unit}{why}, got {v!r}")


def check_tones(tones, fs_hz: float) -> tuple[tuple[float, float], ...]:
    """The ``tones`` of a ``SimulationConfig`` as float pairs: frequencies in (0, fs_hz / 2), depths >= 0 (the floor's
    amplitude is ``|1 + sum d_k cos(...)|``, ``simulate._tone_modulation``, so the depths may sum past 1)."""
    try:
        out = tuple((float(f), float(d)) for f, d in tones)
    except (TypeError, ValueError):
        raise ValueError(f"tones: must be (frequency_hz, depth) pairs, got {tones!r}") from None
    if any(not (0 < f < fs_hz / 2) or not (d >= 0) for f, d in out):
        raise ValueError(f"tones: need frequencies in (0, fs_hz / 2) and depths >= 0, got {tones!r}")
    return out


def check_simulation(cfg) -> dict:
    """Validate the option fields of a :class:`~acbb_sim.dataset.simulate.SimulationConfig` against the table.

    Returns the fields to normalise (``tones`` as float pairs). Raises ``ValueError`` naming the field:
    ``shaft_am: must be a modulation depth in [0, 0.6] (the envelope stays >= 0), got 0.7``.
    """
    def other_set(key: str) -> bool:  # the le_unless key of the same section: set means not its off value
        o = next(o for o in column_options() if o.key == key)
        return getattr(cfg, o.attr) != o.off

    fixes = {}
    for opt in column_options():
        v = getattr(cfg, opt.attr)
        if opt.column_kind == "tones":
            fixes[opt.attr] = check_tones(v, cfg.fs_hz)
        elif opt.column_kind == "modes":
            if v is not None and not (isinstance(v, tuple) and all(hasattr(m, "frequency_hz") for m in v)):
                raise ValueError(f"{opt.attr}: must be a tuple of sensor.Mode, () (none) or None (random), got {v!r}")
        else:
            _check_scalar(opt, v, cfg.fs_hz, other_set)
    return fixes


def _modes_label(modes) -> str:
    if modes is None:
        return "random"
    if not modes:
        return "none"
    return json.dumps([[m.frequency_hz, m.damping_ratio, m.weight] for m in modes])


def _modes_from_label(text: str):
    from acbb_sim.physics.sensor import Mode

    if text == "random":
        return None
    if text == "none":
        return ()
    try:
        return tuple(Mode(*m) for m in json.loads(text))
    except (TypeError, ValueError):
        raise ValueError(f"transfer_path: must be none, random or JSON [[frequency_hz, damping_ratio, weight], ...], "
                         f"got {text!r}") from None


def _to_column(opt: Option, v):
    if opt.column_kind == "tones":
        return json.dumps([[f, d] for f, d in v])  # repr of each float: read back exactly
    if opt.column_kind == "modes":
        return _modes_label(v)
    if opt.column_kind == "float_or_null":
        return None if v is None else float(v)
    return {"float": float, "int": int, "bool": bool, "str": str}[opt.column_kind](v)


def _from_column(opt: Option, v):
    if opt.column_kind == "tones":
        return tuple(tuple(t) for t in json.loads(v))
    if opt.column_kind == "modes":
        return _modes_from_label(v)
    if opt.column_kind == "int":
        return int(v)
    if opt.column_kind == "bool":
        return bool(v)
    return v


def row_values(cfg) -> dict:
    """The option columns of a row: every column the table owns, as given (also where it has no effect)."""
    return {o.column: _to_column(o, getattr(cfg, o.attr)) for o in column_options()}


def config_values(row: dict) -> dict:
    """The ``SimulationConfig`` fields of a row's option columns (the inverse of :func:`row_values`)."""
    return {o.attr: _from_column(o, row[o.column]) for o in column_options()}


def column_docs() -> dict[str, str]:
    """Row column -> its line of docs, for the option columns."""
    return {o.column: o.column_doc for o in column_options()}


def arrow_kind(column: str) -> str | None:
    """``string``, ``int64``, ``bool``, ``float64`` for an option column; None for another column."""
    o = next((o for o in column_options() if o.column == column), None)
    if o is None:
        return None
    return {"str": "string", "tones": "string", "modes": "string", "int": "int64", "bool": "bool"}.get(
        o.column_kind, "float64")


def parse_flag(opt: Option, text: str):
    """The ``SimulationConfig`` value of an ``acbb simulate`` flag's text (the row column's form: a number, a choice,
    ``F:D,F:D`` tones or a transfer path label); range checks are :func:`check_simulation`'s."""
    if opt.column_kind == "tones":
        try:
            return tuple(tuple(float(x) for x in t.split(":")) for t in text.split(",") if t.strip())
        except ValueError:
            raise ValueError(f"{opt.flag}: must be FREQUENCY_HZ:DEPTH pairs separated by commas, e.g. 45:0.1,"
                             f"120:0.05, got {text!r}") from None
    if opt.column_kind == "modes":
        return _modes_from_label(text)
    if opt.column_kind == "str":
        return text
    try:
        return int(text) if opt.column_kind == "int" else float(text)
    except ValueError:
        raise ValueError(f"{opt.flag}: must be {'an integer' if opt.column_kind == 'int' else 'a number'}, "
                         f"got {text!r}") from None


# ----------------------------------------------------------------------------------------------
# Docs


def _plain(v):
    if isinstance(v, Range):
        return v.to_plain()
    if isinstance(v, tuple):
        return list(v) or None
    return v


def keys_table() -> list[tuple[str, str, str, str]]:
    """``(dotted key, default, draw, meaning)`` per entry, for the grid-key table of docs/grid.md."""
    out = []
    for o in OPTIONS:
        d = _plain(o.default)
        default = "null" if d is None else json.dumps(d) if isinstance(d, list | bool) else f"{d:g}" \
            if isinstance(d, float) else str(d)
        b = o.bounds
        bounds = [f"> {b.gt:g}" if b.gt is not None else "", f">= {b.ge:g}" if b.ge is not None else "",
                  f"< {b.lt:g}" if b.lt is not None else "", f"<= {b.le:g}" if b.le is not None else "",
                  "< fs_hz / 2" if b.below_nyquist else ""]
        bounds = ", ".join(x for x in bounds if x)
        parts = [o.doc + (": " + " | ".join(o.choices) if o.choices else "")]
        if o.unit:
            parts.append(f"[{o.unit}]")
        if bounds:
            parts.append(bounds + (f" ({b.reason})" if b.reason else ""))
        if o.column:
            parts.append(f"column `{o.column}`" + (f", `acbb simulate {o.flag}`" if o.flag else ""))
        if o.standard is not None:
            v = o.standard.doc if isinstance(o.standard, Scaled) else json.dumps(_plain(o.standard))
            parts.append(f"standard profile: {v}")
        stream = f", stream {o.stream}" if o.stream is not None else ""
        out.append((o.name, default, f"{o.draw}{stream}", "; ".join(parts)))
    return out
