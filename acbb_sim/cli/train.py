"""``acbb train``, ``acbb evaluate``, ``acbb benchmark`` and ``acbb sim2real`` (registered by ``acbb_sim.cli``).

``train-diagnosis`` is ``acbb train``.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import yaml

from training.keys import TRAIN_KEYS, check_override, key_names, train_key

from .generate import add_real_dir_argument, positive_int

__all__ = ["register", "add_train_arguments", "key_value", "config_keys"]

TRAIN_DESCRIPTION = (
    "Train the 1D-CNN fault classifier and defect-size regressor on a dataset folder's train split (the weights "
    f"averaged over epochs {train_key('average_from').default}.., the validation split only reporting) and report its "
    "test split: accuracy, macro-F1, per-class recall, confusion matrix, size MAE, next to a classical-feature "
    "baseline. Config: the defaults (training/configs/default.yaml) <- the dataset's recommended keys <- --config <- "
    "the flags here <- --set. Needs the 'train' extra.")


def config_keys() -> list[str]:
    """The ``acbb train`` keys (``training.keys.TRAIN_KEYS``: the ``TrainConfig`` fields), in table order."""
    return key_names()


def key_value(text: str) -> tuple[str, object]:
    """``--set KEY=VALUE`` -> ``(KEY, VALUE parsed as YAML)``, checked against the key table
    (``training.keys.check_override``: a known key, a value of its type within its bounds or choices;
    ``model.<field>`` is checked with the architecture); a bad form, bad YAML or a bad key or value is a
    ValueError."""
    key, sep, value = text.partition("=")
    if not sep or not key:
        raise ValueError(f"--set: expected KEY=VALUE, got {text!r}")
    try:
        parsed = yaml.safe_load(value)
    except yaml.YAMLError as exc:
        problem = getattr(exc, "problem", None) or type(exc).__name__
        raise ValueError(f"--set {text}: the value is not valid YAML ({problem}); quote strings, e.g. "
                         f"--set 'key=\"a: b\"'") from None
    key = key.strip()
    check_override(key, parsed)
    return key, parsed


def healthy_prior(text: str) -> float | None:
    """``--healthy-prior``: a probability strictly between 0 and 1, or ``none`` (the training prior)."""
    if text.strip().lower() == "none":
        return None
    try:
        value = float(text)
    except ValueError:
        value = None
    if value is None or not 0.0 < value < 1.0:
        raise argparse.ArgumentTypeError(f"must be a probability strictly between 0 and 1, or none, got {text!r}")
    return value


HEALTHY_PRIOR_DEFAULT = 0.5  # training.evaluate.HEALTHY_PRIOR, without importing torch for --help (a test ties them)
_PRIOR_HELP = ("the prior probability of a healthy bearing each window is called under (Bayes' rule on the "
               "network's class-balanced probabilities; the faults share the rest); none: the training prior "
               "[default: 0.5, as likely healthy as faulty]")


def register(subparsers) -> None:
    """Add the ``train``, ``evaluate``, ``benchmark`` and ``sim2real`` subcommands to an ``argparse`` subparsers
    object."""
    from .commands import COMMANDS

    p = subparsers.add_parser("train", help=COMMANDS["train"][0],
                              description=TRAIN_DESCRIPTION)
    add_train_arguments(p)

    p = subparsers.add_parser("evaluate", help=COMMANDS["evaluate"][0],
                              description="Score a trained checkpoint on one split of a dataset folder (the "
                                          "checkpoint's windows and normalisation), with the classical-feature "
                                          "baseline refitted beside it. Needs the 'train' extra.")
    p.add_argument("--model", required=True,
                   help="checkpoint (RUN/model.pt) or run folder (RUN: its model.pt, or its ensemble's members, "
                        "scored by their pooled class probabilities)")
    p.add_argument("--data", required=True, help="dataset folder")
    p.add_argument("--out", help="folder for metrics.json and confusion_matrix.png [default: RUN/evaluate]")
    p.add_argument("--split", choices=["train", "validation", "test"], default="test", help="split to score")
    p.add_argument("--no-baseline", action="store_true", help="skip refitting the classical baseline")
    p.add_argument("--overwrite", action="store_true", help="replace the results already in --out")
    p.set_defaults(func=_cmd_evaluate)

    p = subparsers.add_parser("benchmark", help=COMMANDS["benchmark"][0],
                              description="Score a model trained on simulation on real recordings (CWRU .mat "
                                          "files, or a manifest CSV of recordings with their fs [Hz] and speed "
                                          "[rpm]), each resampled to the model's training rate and cut into "
                                          "windows of its shaft revolutions; writes metrics.json, summary.md and "
                                          "PNGs, with the training-free envelope baseline beside the model. Needs "
                                          "the 'train' extra.")
    p.add_argument("--model", required=True, nargs="+",
                   help="checkpoint (RUN/model.pt) or run folder (RUN: its model.pt, or the members of an "
                        "ensemble folder); several trained alike (seeds, views) are pooled as an ensemble")
    p.add_argument("--real", required=True,
                   help="cwru:DIR (the CWRU .mat files) or manifest:FILE.csv (path,label,fs_hz,speed_rpm,bearing"
                        "[,...]; `acbb grids` lists the shipped ones)")
    p.add_argument("--out", required=True, help="report folder (metrics.json, PNGs, summary.md)")
    p.add_argument("--adabn", action="store_true",
                   help="re-estimate batch-norm statistics on the unlabelled real windows (AdaBN; models trained "
                        "with --set 'model={norm: batch}' only)")
    p.add_argument("--healthy-prior", type=healthy_prior, default=HEALTHY_PRIOR_DEFAULT, metavar="P",
                   help=_PRIOR_HELP)
    p.add_argument("--overwrite", action="store_true", help="replace the results already in --out")
    add_real_dir_argument(p, "a --real manifest")
    p.set_defaults(func=_cmd_benchmark)

    p = subparsers.add_parser(
        "sim2real", help=COMMANDS["sim2real"][0],
        description="OUT/dataset (acbb generate, resumed if already there), OUT/run (acbb train with the "
                    "trainer's defaults and --set overrides; an ensemble with --seeds N > 1), one "
                    "OUT/report-<k>-<name> per --real (acbb benchmark), and OUT/summary.md, OUT/summary.json, "
                    "with the wall time of each stage [s]. Needs the 'train' extra.")
    p.add_argument("--grid", required=True, help="grid YAML file, or the name of a shipped grid (`acbb grids`)")
    p.add_argument("--real", required=True, action="append", metavar="SPEC",
                   help="cwru:DIR or manifest:FILE.csv; repeat for several real sets")
    p.add_argument("--out", required=True, help="workflow folder")
    p.add_argument("--seeds", type=positive_int("--seeds"), default=1, metavar="N",
                   help="seeds SEED, SEED+1, ... (one network per seed and envelope_whiten view)")
    p.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                   help="override a training config key, e.g. --set epochs=10 --set representation=envelope_order")
    p.add_argument("--n-jobs", type=positive_int("--n-jobs"), default=None, metavar="J",
                   help="generator workers [default: all usable cores]")
    p.add_argument("--healthy-prior", type=healthy_prior, default=HEALTHY_PRIOR_DEFAULT, metavar="P",
                   help=_PRIOR_HELP)
    add_real_dir_argument(p, "the --real manifests and a hybrid grid's background manifest")
    p.set_defaults(func=_cmd_sim2real)


def add_train_arguments(p) -> None:
    """The options of ``acbb train`` / ``train-diagnosis``."""
    rep, epochs, average_from = train_key("representation"), train_key("epochs"), train_key("average_from")
    p.add_argument(train_key("data").flag, required=True, help="dataset folder (dataset_info.json + data/*.parquet)")
    p.add_argument(train_key("out").flag, required=True,
                   help="run folder for model.pt, metrics.json, confusion_matrix.png")
    p.add_argument(rep.flag, choices=list(rep.choices),
                   help="input representation: the z-scored time window, or its squared envelope spectrum on a "
                        f"shaft-order axis [default: {rep.default}]")
    p.add_argument(epochs.flag, type=int,
                   help=f"epochs; the kept weights average epochs {average_from.default}.. of them (average_from; 0: "
                        f"early stopping on the validation split) [default: {epochs.default}]")
    p.add_argument("--config", help="YAML file of TrainConfig keys (see training/configs/default.yaml, or the path "
                                    "`acbb grids` prints)")
    p.add_argument(train_key("seed").flag, type=int, help=f"training seed [default: {train_key('seed').default}]")
    device = train_key("device")
    p.add_argument(device.flag, choices=list(device.choices),
                   help=f"auto: CUDA when present [default: {device.default}]")
    p.add_argument("--seeds", type=positive_int("--seeds"), metavar="N",
                   help="train seeds SEED, SEED+1, ... (one network per seed and envelope_whiten view) into "
                        "OUT/seed-<s>[-<view>]/ with OUT/ensemble.json [default: one seed; with the default pair of "
                        "views that is an ensemble folder too, with one view OUT/model.pt]")
    p.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                   help="override any config key, e.g. --set window_revolutions=5 --set model.dropout=0.2 (window "
                        "lengths in shaft revolutions or samples, envelope_band in fractions of fs, lr per step; "
                        "docs/cli.md lists each key's type, default and allowed values); keys: "
                        + ", ".join(config_keys()))
    p.add_argument("--overwrite", action="store_true", help="replace the results already in --out")
    p.set_defaults(func=_cmd_train)


def _summary(m: dict) -> str:
    base = m.get("baseline_test_accuracy")
    return (f"test accuracy {m['test_accuracy']:.3f}, macro-F1 {m['test_macro_f1']:.3f}, size MAE "
            f"{m['test_size_mae_mm'] if m['test_size_mae_mm'] is None else format(m['test_size_mae_mm'], '.3g')} mm"
            + ("" if base is None else f"; baseline accuracy {base:.3f}"))


def _cmd_train(args) -> int:
    from training.train import load_config, train

    overrides = {}
    for k in TRAIN_KEYS:  # the flags of the keys that have one (--data, --out, --input, --epochs, ...)
        if k.flag is not None and getattr(args, k.flag.removeprefix("--")) is not None:
            overrides[k.name] = getattr(args, k.flag.removeprefix("--"))
    overrides |= dict(key_value(s) for s in args.set)  # --set last: it wins over a flag of the same key (the help)
    cfg = load_config(args.config, overrides)
    if args.seeds is not None or len(cfg.views) > 1:
        from .workflow import train_ensemble

        ens = train_ensemble(cfg, args.seeds or 1, overwrite=args.overwrite)
        print(f"wrote {args.out}/ensemble.json and {ens['n_members']} members "
              + ", ".join(f"{Path(m['path']).parent} (test accuracy {m['test_accuracy']:.3f})" for m in ens["members"])
              + f"; the ensemble's test accuracy {ens['test_accuracy']:.3f}, macro-F1 {ens['test_macro_f1']:.3f}")
        return 0
    metrics = train(cfg, overwrite=args.overwrite)
    print(f"wrote {args.out}/model.pt, metrics.json, confusion_matrix.png: {_summary(metrics)}")
    return 0


def _cmd_evaluate(args) -> int:
    from training.evaluate import evaluate_checkpoint

    m = evaluate_checkpoint(args.model, args.data, args.out, args.split, with_baseline=not args.no_baseline,
                            overwrite=args.overwrite)
    print(f"{args.split} split of {m['dataset_id']}: {_summary(m)}")
    return 0


def _cmd_benchmark(args) -> int:
    from training.benchmark import benchmark

    model = args.model[0] if len(args.model) == 1 else args.model
    m = benchmark(model, args.real, args.out, adabn=args.adabn, overwrite=args.overwrite,
                  healthy_prior=args.healthy_prior, real_dir=args.real_dir)
    print(f"wrote {args.out}/metrics.json, summary.md, PNGs: accuracy {m['accuracy']:.3f}, macro-F1 "
          f"{m['macro_f1']:.3f}; envelope baseline accuracy {m['baseline_envelope_accuracy']:.3f}; "
          f"per-class recall " + ", ".join(f"{k} {v:.3f}" for k, v in m["per_class_recall"].items()))
    return 0


def _cmd_sim2real(args) -> int:
    from acbb_sim.dataset.shipped import resolve_grid

    from .workflow import sim2real

    s = sim2real(str(resolve_grid(args.grid)), args.real, args.out, n_seeds=args.seeds,
                 overrides=dict(key_value(t) for t in args.set), n_jobs=args.n_jobs,
                 healthy_prior=args.healthy_prior, real_dir=args.real_dir)
    for r in s["rows"]:
        lc = r["label_consistent_accuracy"]
        print(f"{r['real']}: accuracy {r['accuracy']:.3f}, macro-F1 {r['macro_f1']:.3f}, envelope baseline "
              f"{r['baseline_envelope_accuracy']:.3f}" + ("" if lc is None else f", label-consistent {lc:.3f}")
              + f" ({r['n_windows']} windows, {r['n_recordings']} recordings)")
    sec = s["seconds"]
    print(f"wrote {args.out}/summary.md, summary.json: generate {sec['generate']:.3g} s, train {sec['train']:.3g} s, "
          f"benchmark {sec['benchmark']:.3g} s, total {sec['total']:.3g} s")
    return 0
