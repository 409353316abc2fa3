"""``acbb train``, ``acbb evaluate`` and ``acbb benchmark`` (registered by ``acbb_sim.cli``).

``train-diagnosis`` is ``acbb train``.
"""

from __future__ import annotations

import yaml

__all__ = ["register"]


def _key_value(text: str) -> tuple[str, object]:
    key, sep, value = text.partition("=")
    if not sep or not key:
        raise ValueError(f"--set: expected KEY=VALUE, got {text!r}")
    return key.strip(), yaml.safe_load(value)


def register(subparsers) -> None:
    """Add the ``train``, ``evaluate`` and ``benchmark`` subcommands to an ``argparse`` subparsers object."""
    p = subparsers.add_parser("train", help="train the 1D-CNN fault classifier / defect-size regressor")
    p.add_argument("--data", required=True, help="dataset folder (dataset_info.json + data/*.parquet)")
    p.add_argument("--out", required=True, help="run folder for model.pt, metrics.json, confusion_matrix.png")
    p.add_argument("--input", choices=["raw", "envelope_order"], help="input representation (default raw)")
    p.add_argument("--epochs", type=int, help="maximum epochs (default 30; early stopping on validation)")
    p.add_argument("--config", help="YAML file of TrainConfig keys (training/configs/default.yaml)")
    p.add_argument("--seed", type=int)
    p.add_argument("--device", choices=["auto", "cpu", "cuda"])
    p.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                   help="override any config key, e.g. --set window_length=1024 --set model.dropout=0.2")
    p.set_defaults(func=_cmd_train)

    p = subparsers.add_parser("evaluate", help="re-evaluate a trained checkpoint on a dataset's test split")
    p.add_argument("--model", required=True, help="checkpoint, e.g. RUN/model.pt")
    p.add_argument("--data", required=True, help="dataset folder")
    p.add_argument("--out", help="folder for metrics.json and confusion_matrix.png (default RUN/evaluate)")
    p.add_argument("--split", choices=["train", "validation", "test"], default="test")
    p.add_argument("--no-baseline", action="store_true", help="skip refitting the classical baseline")
    p.set_defaults(func=_cmd_evaluate)

    p = subparsers.add_parser("benchmark", help="evaluate a synthetic-trained model on real recordings")
    p.add_argument("--model", required=True, nargs="+",
                   help="checkpoint, e.g. RUN/model.pt; several trained alike (seeds) are averaged as an ensemble")
    p.add_argument("--real", required=True, help="cwru:DIR or manifest:FILE.csv")
    p.add_argument("--out", required=True, help="report folder (metrics.json, PNGs, summary.md)")
    p.add_argument("--adabn", action="store_true",
                   help="re-estimate batch-norm statistics on the unlabelled real windows (AdaBN)")
    p.set_defaults(func=_cmd_benchmark)


def _summary(m: dict) -> str:
    base = m.get("baseline_test_accuracy")
    return (f"test accuracy {m['test_accuracy']:.4f}, macro-F1 {m['test_macro_f1']:.4f}, size MAE "
            f"{m['test_size_mae_mm'] if m['test_size_mae_mm'] is None else format(m['test_size_mae_mm'], '.4f')} mm"
            + ("" if base is None else f"; baseline accuracy {base:.4f}"))


def _cmd_train(args) -> int:
    from .train import load_config, train

    overrides = dict(_key_value(s) for s in args.set)
    overrides |= {"data": args.data, "out": args.out}
    for flag, key in (("input", "representation"), ("epochs", "epochs"), ("seed", "seed"), ("device", "device")):
        if getattr(args, flag) is not None:
            overrides[key] = getattr(args, flag)
    metrics = train(load_config(args.config, overrides))
    print(f"wrote {args.out}/model.pt, metrics.json, confusion_matrix.png: {_summary(metrics)}")
    return 0


def _cmd_evaluate(args) -> int:
    from .evaluate import evaluate_checkpoint

    m = evaluate_checkpoint(args.model, args.data, args.out, args.split, with_baseline=not args.no_baseline)
    print(f"{args.split} split of {m['dataset_id']}: {_summary(m)}")
    return 0


def _cmd_benchmark(args) -> int:
    from .benchmark import benchmark

    model = args.model[0] if len(args.model) == 1 else args.model
    m = benchmark(model, args.real, args.out, adabn=args.adabn)
    print(f"wrote {args.out}/metrics.json, summary.md, PNGs: accuracy {m['accuracy']:.4f}, macro-F1 "
          f"{m['macro_f1']:.4f}; envelope baseline accuracy {m['baseline_envelope_accuracy']:.4f}; "
          f"per-class recall " + ", ".join(f"{k} {v:.3f}" for k, v in m["per_class_recall"].items()))
    return 0
