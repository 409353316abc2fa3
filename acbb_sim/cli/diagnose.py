"""``acbb diagnose``: call an unlabelled recording with a trained model (registered by ``acbb_sim.cli``)."""

from __future__ import annotations

from pathlib import Path

from .generate import add_real_dir_argument, positive_float
from .train import _PRIOR_HELP, HEALTHY_PRIOR_DEFAULT, healthy_prior

__all__ = ["register"]

UNITS = ("m/s2", "g")  # the units a signal may be stored in (--units)


def unit_factor(units: str) -> float:
    """The factor from ``units`` to m/s^2: 1, or standard gravity (``acbb_sim.dataset.recordings.G``)."""
    from acbb_sim.dataset.recordings import G

    return G if units == "g" else 1.0


def register(subparsers) -> None:
    """Add the ``diagnose`` subcommand to an ``argparse`` subparsers object."""
    from .commands import COMMANDS

    p = subparsers.add_parser(
        "diagnose", help=COMMANDS["diagnose"][0],
        description="Call each window of one or more measured recordings with a trained model, exactly as acbb "
                    "benchmark calls it (resampled to the model's rate, windows of its shaft revolutions, the "
                    "members' calibrated probabilities pooled, a prior of healthy), and decide each recording by "
                    "its windows' majority: the class, the share of windows behind it, the unsure windows, the "
                    "defect size, and the training-free envelope baseline's call beside it. No label is needed or "
                    "read. Needs the 'train' extra.")
    p.add_argument("--model", required=True, nargs="+",
                   help="checkpoint (RUN/model.pt) or run folder (acbb train's pair, an ensemble); several trained "
                        "alike are pooled")
    which = p.add_mutually_exclusive_group(required=True)
    which.add_argument("--recording", nargs="+", metavar="FILE",
                       help="signal files (.mat with --signal-key where it holds several variables, .npy, or .csv "
                            "with --signal-key as the column number), all at --fs-hz and --speed-rpm; a CWRU file "
                            "by its Bearing Data Center name needs no other flag")
    which.add_argument("--manifest", metavar="FILE.csv",
                       help="a manifest of recordings, each with its own fs_hz, speed_rpm and bearing (the benchmark's "
                            "columns, docs/real-data.md; the label column may be left out or empty)")
    p.add_argument("--fs-hz", type=positive_float("--fs-hz"), help="sample rate of the recordings [Hz]")
    p.add_argument("--speed-rpm", type=positive_float("--speed-rpm"), help="shaft speed during the recordings [rpm]")
    p.add_argument("--bearing", default="skf6205", help="the bearing: a preset name or a bearing YAML")
    p.add_argument("--signal-key", help="variable (dotted for structs) in a .mat, column of a .csv")
    p.add_argument("--units", choices=list(UNITS), default="m/s2",
                   help="the unit the signal is stored in; the windows are normalised, so the unit moves "
                        "only the check against an accelerometer's range")
    p.add_argument("--healthy-prior", type=healthy_prior, default=HEALTHY_PRIOR_DEFAULT, metavar="P",
                   help=_PRIOR_HELP)
    p.add_argument("--out", help="folder for diagnosis.json (every recording's decision and shares), windows.csv "
                                 "(every window's probabilities) and diagnosis_<recording>.png (its envelope spectrum "
                                 "with the fault lines, its windows' probabilities); without it, only the printed "
                                 "report")
    p.add_argument("--overwrite", action="store_true", help="replace an earlier diagnosis (or results) in --out")
    add_real_dir_argument(p, "a --manifest")
    p.set_defaults(func=_cmd_diagnose)


def load_recordings(paths, fs_hz, speed_rpm, bearing_spec, signal_key, units) -> list:
    """The recordings ``acbb diagnose`` reads: a CWRU file by its name, any other with ``fs_hz`` and ``speed_rpm``;
    an unusable file or a missing flag is a ``ValueError`` naming it (``acbb``: one line, exit status 2)."""
    from acbb_sim.dataset.recordings import _CWRU_NAME, Recording, _cwru_file, check_level, file_sha256, read_signal
    from acbb_sim.physics.bearing import load_bearing

    try:
        bearing = load_bearing(bearing_spec)
    except ValueError as exc:
        raise ValueError(f"--bearing: {exc}") from None
    recs = []
    for text in paths:
        path = Path(text)
        if not path.is_file():
            raise ValueError(f"--recording: file not found: {path}")
        if path.suffix == ".mat" and (_CWRU_NAME.match(path.stem) or path.stem.startswith("normal")):
            recs.append(_cwru_file(path, load_bearing("skf6205")))
            continue
        if fs_hz is None or speed_rpm is None:
            raise ValueError(f"--recording {path.name}: --fs-hz and --speed-rpm are required for a file that is "
                             f"not a CWRU Bearing Data Center file")
        x = read_signal(path, signal_key, str(path)) * unit_factor(units)
        check_level(x, str(path))
        recs.append(Recording(path.stem, None, float(fs_hz), float(speed_rpm), bearing, x, None,
                              {"path": str(path), "sha256": file_sha256(path)}))
    return recs


def _cmd_diagnose(args) -> int:
    from training.diagnose import DIAGNOSIS_FILE, WINDOWS_FILE, diagnose, print_diagnosis

    if args.manifest is not None:
        from acbb_sim.dataset.recordings import load_manifest

        recs = load_manifest(args.manifest, unit_factor(args.units), real_dir=args.real_dir, labelled=False)
    else:
        recs = load_recordings(args.recording, args.fs_hz, args.speed_rpm, args.bearing, args.signal_key, args.units)
    model = args.model[0] if len(args.model) == 1 else args.model
    results = diagnose(model, recs, args.out, healthy_prior=args.healthy_prior, overwrite=args.overwrite)
    print_diagnosis(results)
    if args.out:
        out = Path(args.out)
        print(f"wrote {out / DIAGNOSIS_FILE}, {out / WINDOWS_FILE} and a diagnosis_<recording>.png each")
    return 0
