"""The ``acbb train`` keys, declared once: one field of :class:`TrainConfig` per key, with its type, default,
bounds or choices, the rules that tie it to other keys, and its help.

Each field is declared as ``name: type = key(default, ..., help="...")``; :func:`key` puts the rest of the
declaration in the field's metadata, and :data:`TRAIN_KEYS` reads it back as one :class:`TrainKey` per field, in
field order. The dataclass is the table: an editor or a type checker sees every field with its type and default,
and nothing else restates them. Everything else is derived from it:

- :func:`resolve` validates a mapping of keys (types, bounds, choices, list -> tuple, the cross-key rules) into a
  frozen ``TrainConfig``; :func:`training.train.load_config` merges the sources and calls it;
- :func:`check_recommended` checks the keys a dataset recommends (its grid's ``training:`` section, stored in
  ``dataset_info.json``) where training reads them; :mod:`acbb_sim.dataset.grid` only checks that the section is a
  mapping;
- :mod:`acbb_sim.cli.train` checks ``--set KEY=VALUE`` with :func:`check_override`, lists the keys in its help and takes
  the choices and defaults of the ``acbb train`` flags (``flag``) from the table;
- :func:`default_yaml` writes ``training/configs/default.yaml`` and :func:`keys_table` the key table of
  docs/cli.md (both by ``scripts/readme_tables.py``; tests check that the shipped files are what the table gives).

Imports neither torch nor the training loop: ``acbb train --help`` and the docs read the table without them.
"""

from __future__ import annotations

import dataclasses
import math
import textwrap
import types
import typing
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import Any

import yaml

from acbb_sim.physics.spectra import DEMODULATION_BAND

from .features import REPRESENTATIONS, WHITEN_MODES

__all__ = ["TrainKey", "TrainConfig", "TRAIN_KEYS", "SELECT_ON", "TRAIN_SPLITS", "DEVICES", "key", "train_key",
           "key_names", "must_text", "check_value", "check_override", "check_recommended", "resolve", "type_text",
           "allowed_text", "default_text", "default_yaml", "keys_table"]

SELECT_ON = {"total": "val_loss", "class": "val_ce"}  # TrainConfig.select_on -> the validate() key it minimises
TRAIN_SPLITS = ("train", "validation")  # what TrainConfig.train_splits may name
DEVICES = ("auto", "cpu", "cuda")

_META = "train_key"  # the field-metadata entry that holds a key's declaration


def key(default: Any = dataclasses.MISSING, *, help: str, factory: Callable[[], Any] | None = None,
        choices: tuple = (), gt: float | None = None, ge: float | None = None, lt: float | None = None,
        le: float | None = None, finite: bool = False, check: Callable[[Any], bool] | None = None,
        must: str = "", normalise: Callable[[Any], Any] | None = None,
        requires: tuple[tuple[Callable[[Any], bool], str], ...] = (), flag: str | None = None,
        required: bool = False) -> Any:
    """Declare one ``TrainConfig`` field: ``name: type = key(default, help=...)`` (see :class:`TrainKey` for the
    arguments; ``factory`` instead of ``default`` for a mutable default)."""
    spec = dict(help=help, choices=tuple(choices), gt=gt, ge=ge, lt=lt, le=le, finite=finite, check=check,
                must=must, normalise=normalise, requires=tuple(requires), flag=flag, required=required)
    if factory is not None:
        return field(default_factory=factory, metadata={_META: spec})
    return field(default=default, metadata={_META: spec})


@dataclass(frozen=True)
class TrainKey:
    """One ``acbb train`` key: a field of :class:`TrainConfig` and what may be given for it.

    Attributes
    ----------
    name : str
        The key (the field's name).
    annotation : str
        The field's type as declared; ``tp`` the type itself. A value is checked against it: ``int``, ``float`` (an
        integer is taken, as a float), ``bool``, ``str``, ``dict``, ``None`` (null), ``tuple[X, ...]`` and
        ``tuple[X, Y]`` (given as a list), and unions of them.
    default : object
        The value when no source gives the key.
    help : str
        What it does, for the docs table, default.yaml and errors.
    choices : tuple of str
        The allowed strings (of the value, or of a list's elements); () : any.
    gt, ge, lt, le : float or None
        Bounds of a number (of the value, or of a list's elements).
    finite : bool
        A number must also be finite.
    check : callable or None
        ``check(value) -> bool`` on the typed value (a tuple where a list was given): what bounds and choices cannot
        say (no repeats, an ascending pair).
    must : str
        What the value must do, as an error message says it (``"be 0 (early stopping) or an epoch >= 1"``); "":
        said from the type, bounds and choices. A key with ``must`` reports every bad value with it.
    normalise : callable or None
        ``normalise(value) -> value`` after the checks (a list of one view -> that view).
    requires : tuple of (callable, str)
        Rules that tie the key to others: ``(rule(cfg) -> bool, message)``, checked on the whole config.
    flag : str or None
        The ``acbb train`` flag that sets the key.
    required : bool
        Set by its flag on every run (``--data``, ``--out``): left out of default.yaml.
    """

    name: str
    annotation: str
    tp: Any
    default: Any
    help: str
    choices: tuple = ()
    gt: float | None = None
    ge: float | None = None
    lt: float | None = None
    le: float | None = None
    finite: bool = False
    check: Callable[[Any], bool] | None = None
    must: str = ""
    normalise: Callable[[Any], Any] | None = None
    requires: tuple = ()
    flag: str | None = None
    required: bool = False


def _one_view(v):
    return v[0] if isinstance(v, tuple) and len(v) == 1 else v


@dataclass(frozen=True)
class TrainConfig:
    """The resolved ``acbb train`` config: one field per key, each declared once here (:func:`key`).

    The defaults are the recipe that measured best across the development sets (README, "Results"): the
    log-compressed squared-envelope spectrum on a shaft-order axis, demodulated in [0.15, 0.45] fs, of windows of
    five shaft revolutions, one network on the plain and one on the whitened spectrum, the weights averaged over
    epochs 3..12. Build one with :func:`training.train.load_config` (or :func:`resolve`), which validates it.
    """

    data: str = key("", flag="--data", required=True,
                    help="dataset folder (dataset_info.json + data/*.parquet)")
    out: str = key("", flag="--out", required=True,
                   help="run folder (model.pt, metrics.json, confusion_matrix.png, config.yaml)")
    representation: str = key(
        "envelope_order", choices=REPRESENTATIONS, flag="--input",
        help="model input: envelope_order, the squared envelope spectrum on a shaft-order axis (0 to max_order orders "
             "in n_orders bins), z-scored; raw: the z-scored time window")
    window_revolutions: float | None = key(
        5.0, gt=0,
        help="window length in shaft revolutions, cut from each row's (recording's) own speed: the envelope-order "
             "resolution is then 1 / window_revolutions orders at any speed and fs (5: 0.2 orders, enough to tell "
             "BPFO, 2xBSF and BPFI apart; 2048 samples at the CWRU 1797 rpm / 12 kHz were 5.1 revolutions); null: "
             "window_length samples")
    train_overlap: float = key(
        0.5, ge=0, lt=1,
        help="revolution windows: the share of a training window that the next one overlaps (evaluation windows "
             "never overlap)")
    samples_per_revolution: int = key(
        512, help="raw input with revolution windows: each window resampled to this many samples per shaft turn "
                  "(computed order tracking), so a raw model is speed-invariant too")
    window_length: int = key(2048, help="window length [samples] (WDCNN's input length) when window_revolutions "
                                        "is null")
    train_hop: int = key(1024, help="samples between training windows when window_revolutions is null")
    channels: tuple[str, ...] = key(("accel_y_m_s2",), help="signal columns of the rows, one input channel each")
    max_order: float = key(32.0, help="envelope_order axis: the highest shaft order (32: three harmonics of BPFI, "
                                      "about 10.8 orders, fit)")
    n_orders: int = key(512, help="envelope_order axis: bins from order 0 to max_order")
    envelope_band: tuple[float, float] | str | None = key(
        DEMODULATION_BAND, choices=("kurtogram",), gt=0, lt=0.5,
        check=lambda v: not isinstance(v, tuple) or v[0] < v[1],
        must='be [lo, hi] fractions of fs with 0 < lo < hi < 0.5, null (the whole band) or "kurtogram"',
        help="envelope_order: the demodulation band as fractions of fs, above the shaft and mains lines and below the "
             "anti-alias roll-off (the realism profile's transfer-path modes sit in [0.125, 0.46] fs); null: the "
             "whole band; kurtogram: each window's own band of largest spectral kurtosis (Antoni's fast kurtogram, "
             "acbb_sim.physics.spectra.kurtogram_band)")
    amplitude_input: bool = key(
        False, help="one more input channel per signal channel: log10 of the window's RMS, the absolute level. "
                    "Windows are z-scored one by one otherwise, so a real sensor's unknown gain never reaches the "
                    "model: for sim-to-real keep false")
    envelope_log: bool = key(
        True, help="envelope_order: log1p(SES / median) before the z-score, so lines count against the window's own "
                   "floor (training.features.envelope_order)")
    low_order_floor: float = key(
        0.0, ge=0, lt=8.0,
        help="envelope_order: the shaft orders below it read the spectrum's floor (its median) in every window, in "
             "training and at test time: a measured machine's slow level wander lives there, and no fault line of a "
             "ball bearing (the cage order, 0.35-0.5, is the lowest); 0.4 covers the lowest Fourier bin of a "
             "five-revolution window (0.2 orders) and its interpolation; 0: none")
    envelope_segments: int = key(
        1, ge=1, le=8,
        help="envelope_order: each window's spectrum is the mean of the spectra of this many equal segments of it "
             "(Welch's averaging), in training and at test time: the order resolution is one segment's, the variance "
             "of the floor's bins falls by about this factor; with window_revolutions 10 and 2 segments, the "
             "five-revolution resolution from twice the signal (measured 2026-12-25: five-set mean -0.017, MFPT "
             "-0.046, docs/experiments.md); 1: one spectrum of the whole window")
    envelope_whiten: str | tuple[str, ...] = key(
        ("none", "whitened"), choices=WHITEN_MODES, normalise=_one_view,
        check=lambda v: isinstance(v, str) or 0 < len(v) == len(set(v)),
        must=f"be one of {', '.join(WHITEN_MODES)} or a list of them (one network each, no repeats)",
        help="envelope_order: cepstrum pre-whitening (spectra.prewhiten, Borghesani et al. 2013: every Fourier "
             "coefficient at unit magnitude, so the transfer path's resonances and the discrete lines are gone and "
             "the impulse timing is left): none, whitened, or both stacked as the channels of one network. A list: "
             "one network per entry (a view), trained alike on the same windows, their class probabilities pooled "
             "(normalised geometric mean, training.evaluate.pool_members; acbb train writes an ensemble folder). "
             "The default pair: the plain spectrum reads the fault lines over the machine's own resonances and "
             "lines, the whitened one the impulse timing with the transfer path taken out; on the development sets "
             "each alone is right where the other fails")
    epochs: int = key(
        12, ge=1, flag="--epochs",
        help="training epochs; with weight averaging every epoch runs, and the learning rate decays to 0 over them "
             "(cosine, after warmup_steps)")
    batch_size: int = key(64, ge=1, help="training windows per batch (a train split of fewer windows: one smaller "
                                         "batch)")
    lr: float = key(3e-3, gt=0, finite=True,
                    help="AdamW peak learning rate (per step); normalisation lets a small CNN take a large rate")
    weight_decay: float = key(1e-2, ge=0, finite=True, help="AdamW weight decay")
    warmup_steps: int = key(50, help="linear warm-up steps (at most a quarter of all steps), then cosine decay to 0 "
                                     "over all epochs")
    patience: int = key(6, ge=1, help="early stopping (average_from 0): epochs without a better validation loss "
                                      "before training stops")
    select_on: str = key(
        "total", choices=tuple(SELECT_ON),
        help="the validation loss that picks the epoch kept under early stopping: total (cross-entropy + size MSE) "
             "or class (cross-entropy alone: the size MSE, which a real machine's unknown gain makes the least "
             "transferable part, then no longer chooses the classifier)")
    balance_classes: bool = key(True, help="inverse-frequency class weights: healthy rows, rarer than each fault's, "
                                           "weigh as much as each fault")
    size_loss_weight: float = key(
        1.0, ge=0, finite=True,
        help="weight of the size MSE beside the cross-entropy (the size is standardised, so 1 balances the two)")
    noise_std: float = key(0.0, help="augmentation (training only): white noise, relative to the window's std")
    gain: float = key(0.0, help="augmentation: a gain drawn from U(1 - gain, 1 + gain)")
    max_shift: int = key(0, help="augmentation: a random delay of the window grid [samples]")
    speed_error: float = key(
        0.0, ge=0, lt=0.5,
        help="augmentation: relative error of the speed each training row is cut and order-tracked at, drawn from "
             "U(-e, e) (a tachometer error; measured and not kept)")
    slow_am: float = key(
        0.1, ge=0, le=1.5,
        help="augmentation: bound of the log-amplitude std of a slow random amplitude modulation of each training "
             "row, drawn from U(0, bound) once per row, band-limited to half the shaft rate (a machine's level "
             "wandering with its load and speed, in every class; 0: none). 0.1 since 2026-12-24: fewer false alarms "
             "(docs/experiments.md)")
    broad_am: float = key(
        0.0, ge=0, le=1.5,
        help="augmentation: bound of the log-amplitude std of a broadband random amplitude modulation of each "
             "training row, drawn from U(0, bound) once per row, band-limited to 12 shaft orders "
             "(training.data.broad_modulation): a measured machine's envelope floor slopes down over its first dozen "
             "orders in every class, a simulated one is flat; 0: none (measured 2026-12-25: 0.25 and 0.5 call one "
             "healthy window of 675 faulty over five seeds and none over two, but CWRU ball faults healthy, five-set "
             "mean -0.016 and -0.041: docs/experiments.md)")
    broad_am_band: str = key(
        "measured", choices=("measured", "below_lines"),
        help="broad_am's bandwidth: measured, 12 shaft orders (where the measured healthy floors slope); below_lines, "
             "up to 0.25 orders short of the row's lowest fault line (BPFO, BPFI, 2 x BSF), so it puts no energy at "
             "any class's line (training.data.broad_am_orders)")
    shaft_lines: float = key(
        0.0, ge=0, le=2.0,
        help="augmentation: bound of the log-amplitude std of a shaft-synchronous random amplitude modulation of each "
             "training row, drawn from U(0, bound) once per row: each shaft harmonic 1x..16x present with "
             "probability 1/2 at a random weight and phase, those within 0.25 orders of a fault line left out "
             "(training.data.shaft_modulation). Lines at whole shaft orders in every class, as a real machine's "
             "unbalance, misalignment and looseness put into a healthy one's envelope; 0: none (measured and not kept, "
             "docs/experiments.md)")
    knocks: float = key(
        0.0, ge=0, le=10.0,
        help="augmentation: bound of the mean number per shaft revolution of impacts that belong to no bearing, "
             "added to each training row (every class) at random times, drawn from U(0, bound) once per row: decaying "
             "rings in the demodulation band with peaks of 2-6 times the row's std (training.data.knock_signal); a "
             "measured machine's record is impulsive in every class, a simulated floor is Gaussian; 0: none (2 and 0.5 "
             "measured 2026-12-24: no false alarm on any set, but CWRU ball faults called healthy, five-set mean "
             "-0.04: docs/experiments.md)")
    order_masks: int = key(
        0, ge=0,
        requires=((lambda c: not c.order_masks or c.representation == "envelope_order",
                   "masks shaft-order spans, so it needs representation envelope_order"),),
        help="augmentation of the envelope_order input (training only): spans per window set to the z-scored "
             "spectrum's mean (0), each up to order_mask_width shaft orders wide at a uniform position (frequency "
             "masking, SpecAugment, Park et al. 2019): no single line may carry the decision")
    order_mask_width: float = key(1.0, gt=0, help="the widest order_masks span [shaft orders]")
    label_smoothing: float = key(
        0.0, ge=0, lt=1, finite=True,
        help="cross-entropy against (1 - e) one-hot + e / 4 (label smoothing, Szegedy et al. 2016): no window is "
             "trained to an infinitely sure logit (measured and not kept)")
    mixup: float = key(
        0.0, ge=0, finite=True, must="be the Beta parameter > 0, or 0 (off)",
        help="mixup (Zhang et al. 2018), training only: each batch blended with a shuffled copy of itself, "
             "x = lam x_i + (1 - lam) x_j with lam ~ Beta(mixup, mixup), the loss blended alike; 0: off (measured "
             "and not kept)")
    average_from: int = key(
        3, ge=0, must="be 0 (early stopping) or an epoch >= 1",
        help="k >= 1: train all epochs and keep the average of the weights after epochs k..epochs (the last epoch "
             "alone if epochs < k; stochastic weight averaging, Izmailov et al. 2018), batch-norm statistics "
             "re-estimated on the training windows, the validation split only reporting: one model whose real-data "
             "accuracy no longer swings with the epoch an early stop happens to pick. 0: early stopping, the epoch "
             "of the best validation loss (select_on, patience)")
    val_every: int = key(
        4, ge=1,
        help="with weight averaging, where the validation split only reports: validate after every val_every-th "
             "epoch and after the last one (the other epochs' history and log lines have no validation figures). "
             "A skipped validation takes from torch's random stream what a validation takes, so the weights are "
             "the same whatever val_every; each validation of the CWRU grid costs about a second. Early stopping "
             "(average_from 0) validates every epoch")
    train_splits: tuple[str, ...] = key(
        ("train",), choices=TRAIN_SPLITS, check=lambda v: "train" in v and len(set(v)) == len(v),
        must="list train, and validation at most once besides (never test)",
        requires=((lambda c: "validation" not in c.train_splits or c.average_from,
                   "early stopping (average_from 0) selects the epoch on the validation split, so it cannot be "
                   "trained on; set average_from >= 1 or train_splits [train]"),),
        help="the dataset splits trained on: [train], or with weight averaging (the validation split then only "
             "reports) [train, validation]; early stopping needs the validation split held out, and the test split "
             "is never trained on")
    shuffle_buffer: int = key(4096, help="windows in the shuffle buffer; bounds memory whatever the dataset size")
    cache_mb: int = key(
        1024, help="MiB of model inputs kept in memory between epochs (train and validation splits each), so the "
                   "envelope spectra are computed once; what does not fit is recomputed every epoch (the same values "
                   "either way)")
    num_workers: int = key(0, help="DataLoader worker processes; 0 keeps one process")
    threads: int = key(2, ge=1, help="torch CPU threads (and the baseline's jobs)")
    device: str = key("auto", choices=DEVICES, flag="--device", help="auto: CUDA when present, else the CPU")
    seed: int = key(0, flag="--seed", help="seed of the weights, the window order, the augmentation and the baseline")
    baseline: bool = key(True, help="fit the classical-feature baseline on the same split and report it beside the "
                                    "network")
    model: dict = key(
        factory=dict,
        help="overrides of the architecture, training.model.MODEL_PRESETS[representation] (--set model.FIELD=VALUE "
             "sets one), e.g. {dropout: 0.2}. norm: group (the envelope_order preset: group norm after each "
             "convolution and layer norm in the dense layer, Wu & He 2018, so each window, synthetic or real, is "
             "normalised by itself) or batch (raw: WDCNN's batch norm, whose statistics are the synthetic training "
             "set's; needed by acbb benchmark --adabn)")

    @property
    def views(self) -> tuple[str, ...]:
        """The networks a run trains, one per ``envelope_whiten`` mode (raw windows: one, the mode unused)."""
        modes = (self.envelope_whiten,) if isinstance(self.envelope_whiten, str) else tuple(self.envelope_whiten)
        return modes if self.representation == "envelope_order" else modes[:1]


def _keys() -> tuple[TrainKey, ...]:
    hints = typing.get_type_hints(TrainConfig)
    out = []
    for f in dataclasses.fields(TrainConfig):
        default = f.default if f.default_factory is dataclasses.MISSING else f.default_factory()
        out.append(TrainKey(name=f.name, annotation=str(f.type), tp=hints[f.name], default=default,
                            **f.metadata[_META]))
    return tuple(out)


TRAIN_KEYS: tuple[TrainKey, ...] = _keys()
"""Every ``acbb train`` key, in ``TrainConfig`` field order."""
_BY_NAME = {k.name: k for k in TRAIN_KEYS}


def train_key(name: str) -> TrainKey:
    """The declaration of key ``name``."""
    return _BY_NAME[name]


def key_names() -> list[str]:
    return [k.name for k in TRAIN_KEYS]


# ----------------------------------------------------------------------------------------------
# Types, bounds and choices as text


def _alternatives(tp) -> tuple:
    return typing.get_args(tp) if isinstance(tp, types.UnionType) or typing.get_origin(tp) is typing.Union \
        else (tp,)


def type_text(tp) -> str:
    """A type as a YAML user reads it: ``float``, ``list of str``, ``[float, float] or str or null``, ``mapping``."""
    if isinstance(tp, TrainKey):
        tp = tp.tp
    alts = _alternatives(tp)
    if len(alts) > 1:
        return " or ".join(type_text(a) for a in alts)
    if tp is type(None):
        return "null"
    if tp is dict:
        return "mapping"
    if typing.get_origin(tp) is tuple:
        args = typing.get_args(tp)
        if len(args) == 2 and args[1] is Ellipsis:
            return f"list of {type_text(args[0])}"
        return "[" + ", ".join(type_text(a) for a in args) + "]"
    return tp.__name__


def _interval(k: TrainKey) -> str:
    """The bounds of ``k`` as text: ``> 0``, ``>= 1``, ``in [0, 0.5)``; "" without bounds."""
    lo = (k.gt, "(", ">") if k.gt is not None else (k.ge, "[", ">=") if k.ge is not None else None
    hi = (k.lt, ")", "<") if k.lt is not None else (k.le, "]", "<=") if k.le is not None else None
    if lo and hi:
        return f"in {lo[1]}{lo[0]:g}, {hi[0]:g}{hi[1]}"
    if lo or hi:
        value, _, op = lo or hi
        return f"{op} {value:g}"
    return ""


def _leaf_types(tp) -> set:
    out = set()
    for a in _alternatives(tp):
        if typing.get_origin(a) is tuple:
            out |= {t for arg in typing.get_args(a) if arg is not Ellipsis for t in _leaf_types(arg)}
        else:
            out.add(a)
    return out


def _generated_must(k: TrainKey) -> str:
    """What a value of ``k`` must be, from its type, bounds and choices (``be a finite number > 0``)."""
    leaves = _leaf_types(k.tp)
    parts = []
    if k.choices:
        parts.append(f"one of {', '.join(k.choices)}")
    interval = _interval(k)
    if interval:
        if interval.startswith("in "):
            parts.append(interval)
        else:
            kind = "an integer" if int in leaves and float not in leaves else \
                "a finite number" if k.finite else "a number"
            parts.append(f"{kind} {interval}")
    if not parts:
        parts.append(type_text(k.tp))
    if type(None) in leaves:
        parts.append("null")
    return "be " + " or ".join(parts)


def must_text(k: TrainKey) -> str:
    """What an error message says a value of ``k`` must do."""
    return k.must or _generated_must(k)


def allowed_text(k: TrainKey) -> str:
    """The allowed values of ``k`` for the docs (bounds, choices or the key's own rule); "" where the type says all."""
    if not (k.must or k.choices or _interval(k)):
        return ""
    return must_text(k).removeprefix("be ")


def _plain(v):
    if isinstance(v, tuple):
        return [_plain(x) for x in v]
    return v


def default_text(k: TrainKey) -> str:
    """The default as YAML writes it in flow style (``[0.15, 0.45]``, ``true``, ``null``, ``{}``)."""
    text = yaml.safe_dump(_plain(k.default), default_flow_style=True, width=10**6).strip()
    return text.removesuffix("\n...").removesuffix("...").strip()


# ----------------------------------------------------------------------------------------------
# Validation


class _Mismatch(Exception):
    """A value not of the key's type."""


def _typed(v, tp):
    """``v`` as type ``tp`` (a list as a tuple, an integer as a float), or raise :class:`_Mismatch`."""
    alts = _alternatives(tp)
    if len(alts) > 1:
        for a in alts:
            try:
                return _typed(v, a)
            except _Mismatch:
                pass
        raise _Mismatch
    if tp is type(None):
        if v is None:
            return None
    elif typing.get_origin(tp) is tuple:
        args = typing.get_args(tp)
        if isinstance(v, list | tuple):
            if len(args) == 2 and args[1] is Ellipsis:
                return tuple(_typed(x, args[0]) for x in v)
            if len(v) == len(args):
                return tuple(_typed(x, a) for x, a in zip(v, args, strict=True))
    elif tp is bool:
        if isinstance(v, bool):
            return v
    elif tp is int:
        if isinstance(v, int) and not isinstance(v, bool):
            return v
    elif tp is float:
        if isinstance(v, int | float) and not isinstance(v, bool):
            return float(v)
    elif tp is str or tp is dict:
        if isinstance(v, tp):
            return v
    else:  # pragma: no cover - a type the table does not use
        raise TypeError(f"training.keys: no check for the type {tp!r}")
    raise _Mismatch


def _leaves_ok(k: TrainKey, v) -> bool:
    if isinstance(v, tuple):
        return all(_leaves_ok(k, x) for x in v)
    if isinstance(v, str):
        return not k.choices or v in k.choices
    if isinstance(v, int | float) and not isinstance(v, bool):
        return ((not k.finite or math.isfinite(v))
                and (k.gt is None or v > k.gt) and (k.ge is None or v >= k.ge)
                and (k.lt is None or v < k.lt) and (k.le is None or v <= k.le))
    return True


def _unknown(name: str, where: str) -> ValueError:
    return ValueError(f"{where}{name}: unknown key (valid: {', '.join(key_names())})")


def check_value(name: str, value, where: str = "config."):
    """The value of key ``name`` typed (lists as tuples, integers as floats where a float is declared) and checked
    against its declaration; a ValueError naming ``{where}{name}`` and the value otherwise."""
    k = _BY_NAME.get(name)
    if k is None:
        raise _unknown(name, where)
    try:
        typed = _typed(value, k.tp)
    except _Mismatch:
        if k.must:
            raise ValueError(f"{where}{name}: must {k.must}, got {value!r}") from None
        allowed = allowed_text(k)
        raise ValueError(f"{where}{name}: expected {type_text(k.tp)}{f' ({allowed})' if allowed else ''}, "
                         f"got {value!r}") from None
    if not _leaves_ok(k, typed) or (k.check is not None and not k.check(typed)):
        raise ValueError(f"{where}{name}: must {must_text(k)}, got {value!r}")
    return typed if k.normalise is None else k.normalise(typed)


def check_override(name: str, value, where: str = "config."):
    """``--set name=value``: a table key checked as :func:`check_value` does; ``model.<field>`` passes (the model's
    fields are checked against the architecture's, :func:`training.train.load_config`)."""
    if name.startswith("model.") and len(name) > len("model."):
        return value
    return check_value(name, value, where)


def check_recommended(values, where: str) -> dict:
    """The keys a dataset or grid recommends (``training:``): a mapping of table keys, each value valid on its own
    (the rules between keys are checked on the merged config). Errors start with ``where`` (e.g.
    ``"DIR/dataset_info.json: training."``); returns the mapping as given."""
    if not isinstance(values, Mapping):
        raise ValueError(f"{where.rstrip('.')}: must be a mapping of acbb train keys, got {values!r}")
    for name, v in values.items():
        check_value(str(name), v, where)
    return dict(values)


def resolve(values: Mapping, where: str = "config.") -> TrainConfig:
    """A validated ``TrainConfig`` from a flat mapping of keys (missing keys: their defaults); the rules between
    keys (``requires``) are checked on the result. Errors are ValueErrors naming ``{where}{key}`` and the value."""
    for name in values:
        if name not in _BY_NAME:
            raise _unknown(name, where)
    cfg = TrainConfig(**{name: check_value(name, v, where) for name, v in values.items()})
    for k in TRAIN_KEYS:
        for rule, message in k.requires:
            if not rule(cfg):
                raise ValueError(f"{where}{k.name}: {message}")
    return cfg


# ----------------------------------------------------------------------------------------------
# Generated files: training/configs/default.yaml and the key table of docs/cli.md

_YAML_HEAD = """\
# The `acbb train` keys with their defaults, the recipe measured best across the development sets (README,
# "Results"). Generated from the key table (training/keys.py) by `python scripts/readme_tables.py`; do not edit
# (tests/test_keys.py checks that it is what the table gives). Use it as `acbb train --config FILE`; any key may
# be overridden with `--set KEY=VALUE`. A key given here wins over the one a dataset recommends; `data` and `out`
# are set by --data and --out.
"""


def default_yaml() -> str:
    """The text of ``training/configs/default.yaml``: every key but ``data`` and ``out`` with its default, its help
    and allowed values as the comment above it."""
    parts = [_YAML_HEAD]
    for k in TRAIN_KEYS:
        if k.required:
            continue
        allowed = allowed_text(k)
        text = f"{k.name} ({type_text(k)}{'; ' + allowed if allowed else ''}): {k.help}"
        parts.append("\n" + textwrap.fill(text, width=118, initial_indent="# ", subsequent_indent="#   ",
                                          break_on_hyphens=False) + f"\n{k.name}: {default_text(k)}\n")
    return "".join(parts)


def _cell(text: str) -> str:
    return " ".join(str(text).split()).replace("|", "\\|")


def keys_table() -> str:
    """The Markdown table of every key: name, type, default, allowed values, meaning (and the flag that sets it)."""
    lines = ["| key | type | default | allowed | meaning |", "|---|---|---|---|---|"]
    for k in TRAIN_KEYS:
        default = f"required (`{k.flag}`)" if k.required else f"`{default_text(k)}`"
        flag = f" (`acbb train {k.flag}`)" if k.flag and not k.required else ""
        lines.append(f"| `{k.name}` | {_cell(type_text(k))} | {_cell(default)} | {_cell(allowed_text(k))} | "
                     f"{_cell(k.help + flag)} |")
    return "\n".join(lines)
