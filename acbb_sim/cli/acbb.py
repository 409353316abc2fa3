"""Command-line interface: ``acbb <subcommand>``.

Every user error (bad flag, bad file, impossible geometry) ends in one line on stderr and a non-zero
exit status, never a traceback; so does an error a library (pyarrow, torch) raises about a file it reads or writes
(a damaged shard or checkpoint): ``acbb: error: FILE: what`` (``acbb_sim.dataset.checks.library_error``). The simulator
and the trainer (NumPy, SciPy, numba, torch) are imported by the commands that use them, not by this module, and
the parser builds the options of the command being run only: ``acbb --version``, ``acbb --help`` and
``acbb grids`` answer at once (``acbb_sim.cli.commands``).
"""

from __future__ import annotations

import argparse
import os
import re
import signal
import sys
import threading

__all__ = ["main"]


class UserError(Exception):
    """An error caused by the user's input; printed as one line."""


class HelpFormatter(argparse.ArgumentDefaultsHelpFormatter):
    """``--help`` with each option's default as ``[default: X]``, except where there is none to show (a required
    option, a flag, an unset value)."""

    def _get_help_string(self, action):
        text = action.help or ""
        d = action.default
        if ("%(default)" in text or "[default" in text or action.required or d is None or d is False
                or d is argparse.SUPPRESS or d == []):
            return text
        return f"{text} [default: %(default)s]"


class _Parser(argparse.ArgumentParser):
    def __init__(self, *args, **kwargs):
        kwargs.setdefault("formatter_class", HelpFormatter)
        super().__init__(*args, **kwargs)

    def error(self, message):  # one line, no usage dump
        raise UserError(message)


def _add_bearing_source(p: argparse.ArgumentParser, required: bool = True) -> None:
    g = p.add_mutually_exclusive_group(required=required)
    g.add_argument("--preset", help="bearing preset name: qin2020 (Qin et al. 2020, Table 1) or skf6205 (CWRU drive "
                                    "end)")
    g.add_argument("--bearing", help="path to a bearing YAML file (docs/grid.md, Bearing files)")


def _bearing_from_args(args):
    from acbb_sim.physics.bearing import load_bearing

    return load_bearing(args.preset if args.preset is not None else args.bearing)


def _nonneg(name):
    from .generate import nonnegative_float

    return nonnegative_float(name)


# acbb bearing ---------------------------------------------------------------------------------

def _warn_operating_point(bearing, radial_load_n: float, axial_load_n: float, speed_rpm: float | None = None,
                          fs_hz: float | None = None, fault: str | None = None,
                          defect_length_mm: float | None = None) -> None:
    """Errors for impossible and warnings for doubtful input (``acbb_sim.dataset.checks``), before the work starts."""
    from acbb_sim.dataset.checks import defect_size_error, defect_size_warning, load_warning, sample_rate_warning, warn
    from acbb_sim.physics.quasi_static import speed_limit_error

    if speed_rpm is not None and speed_limit_error(bearing, speed_rpm):
        raise UserError(speed_limit_error(bearing, speed_rpm))
    if fault is not None and defect_length_mm:
        msg = defect_size_error(bearing, fault, defect_length_mm)
        if msg:
            raise UserError(msg)
    for msg in (defect_size_warning(fault, defect_length_mm) if fault is not None and defect_length_mm else None,
                load_warning(bearing, radial_load_n, axial_load_n),
                sample_rate_warning(bearing, speed_rpm, fs_hz) if fs_hz and speed_rpm else None):
        if msg:
            warn(msg)


def _cmd_bearing(args) -> int:
    bearing = _bearing_from_args(args)
    _warn_operating_point(bearing, args.radial_load_n, args.axial_load_n, args.speed_rpm)
    from .bearing_report import bearing_report, print_bearing_table

    rep = bearing_report(bearing, args.speed_rpm, args.axial_load_n, args.radial_load_n,
                         args.race_control, args.gyro_sign)
    if args.json:
        from acbb_sim.dataset.checks import json_text

        print(json_text(rep))
    else:
        print_bearing_table(rep)
    return 0


def _version() -> str:
    from acbb_sim import __version__

    return f"acbb-sim {__version__}"


def build_parser(argv=None) -> argparse.ArgumentParser:
    """``acbb``'s parser. ``argv`` None: every command with its options (the docs, the tests); else the options of
    the command ``argv`` names only, every other command a name and a help line."""
    import importlib.util

    from .commands import COMMANDS

    parser = _Parser(prog="acbb", description="Physics-based synthetic vibration of faulty ball bearings: simulate "
                     "labelled datasets, train a fault classifier on them, score it on real recordings.")
    parser.add_argument("--version", action="version", version=_version())
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser, metavar="COMMAND")
    named = None if argv is None else next((a for a in argv if not a.startswith("-")), "")
    wanted = None if named is None else COMMANDS.get(named, (None, None))[1]
    done = set()
    for name, (text, key) in COMMANDS.items():
        if key in done:
            continue
        if key.startswith("acbb_sim.") and importlib.util.find_spec(key) is None:
            continue  # a package built without that module: its commands are not offered
        if argv is not None and key != wanted:
            sub.add_parser(name, help=text, add_help=False)
            continue
        _registrar(key)(sub)
        done.add(key)
    return parser


def _help(name: str) -> str:
    from .commands import COMMANDS

    return COMMANDS[name][0]


def _registrar(key: str):
    """The function that adds the commands of ``COMMANDS`` registrar ``key`` to ``acbb``'s subparsers."""
    if key.startswith("acbb_sim."):
        import importlib

        return importlib.import_module(key).register
    return {"bearing": _register_bearing, "simulate": _register_simulate, "compare": _register_compare,
            "grids": _register_grids, "plot": _register_plot}[key]


def _register_bearing(sub) -> None:
    p = sub.add_parser("bearing", help=_help("bearing"),
                       description="Print a bearing's Hertz constants, its quasi-static state at one speed and load "
                                   "(ring displacements; per ball contact angles, loads, centrifugal forces, "
                                   "gyroscopic moments) and its characteristic frequencies.")
    _add_bearing_source(p)
    p.add_argument("--speed-rpm", type=_nonneg("--speed-rpm"), default=0.0, help="shaft speed [rpm]")
    p.add_argument("--axial-load-n", type=_nonneg("--axial-load-n"), default=500.0, help="axial load [N]")
    p.add_argument("--radial-load-n", type=_nonneg("--radial-load-n"), default=500.0, help="radial load [N]")
    _add_solver_options(p)
    p.add_argument("--json", action="store_true", help="print one JSON object (units in the keys)")
    p.set_defaults(func=_cmd_bearing)


def _add_solver_options(p: argparse.ArgumentParser) -> None:
    p.add_argument("--race-control", choices=["outer", "equal"], default="outer",
                   help="which raceway controls the ball spin: outer (Jones-Harris) or an equal share")
    p.add_argument("--gyro-sign", choices=["harris", "absolute"], default="harris",
                   help="gyroscopic moment: signed M_g (Harris) or |M_g| (probably the paper's)")


def _register_simulate(sub) -> None:
    from acbb_sim.dataset.simulate import FAULTS
    from acbb_sim.physics.dynamics import MODELS

    from .generate import add_real_dir_argument

    p = sub.add_parser("simulate", help=_help("simulate"),
                       description="Simulate the ring acceleration of one bearing at one operating point, healthy "
                                   "or with one defect, and write it as a one-row Parquet file with the dataset "
                                   "row schema (optionally a PNG of the signal, spectrum and envelope spectrum). "
                                   "With --from-row DATASET:SAMPLE_ID, rebuild one row of a generated dataset from "
                                   "its columns instead, bit for bit.")
    p.add_argument("--from-row", metavar="DATASET:SAMPLE_ID",
                   help="rebuild the row SAMPLE_ID of the dataset folder DATASET (generate-dataset --out) from its "
                        "columns and the dataset's dataset_info.json; every simulation option comes from the row")
    _add_bearing_source(p, required=False)
    p.add_argument("--model", choices=MODELS, default="high_speed",
                   help="dynamic model: high_speed (3-DOF ring on the quasi-static balls), original, or the "
                        "paper's literal equations (qin2020_as_printed)")
    p.add_argument("--speed-rpm", type=_nonneg("--speed-rpm"), help="shaft speed [rpm]")
    p.add_argument("--radial-load-n", type=_nonneg("--radial-load-n"), help="radial load [N]")
    p.add_argument("--axial-load-n", type=_nonneg("--axial-load-n"), help="axial load [N]")
    p.add_argument("--fault", choices=FAULTS, help="fault class")
    p.add_argument("--defect-length-mm", type=_nonneg("--defect-length-mm"), default=0.0,
                   help="defect length along the rolling direction [mm] (0 for healthy)")
    p.add_argument("--duration-s", type=_nonneg("--duration-s"), help="recorded duration [s]")
    p.add_argument("--fs-hz", type=_nonneg("--fs-hz"), help="output sample rate [Hz]")
    _add_option_flags(p)
    p.add_argument("--random-transfer-path", action="store_true",
                   help="pass through 1-3 random structural modes (2-15 kHz, 2-8 %% damping) drawn from --seed "
                        "(= --transfer-path random)")
    p.add_argument("--seed", type=int, default=0,
                   help="simulator seed (a dataset row: --from-row takes its seed and every other value)")
    options = {a.dest: (a.option_strings[0], a.default) for a in p._actions
               if a.option_strings and a.dest not in ("help", "from_row")}
    p.add_argument("--out", required=True, help="output .parquet file")
    p.add_argument("--plot", help="optional PNG: time signal, spectrum, envelope spectrum")
    add_real_dir_argument(p, "a hybrid dataset's background manifest (--from-row)")
    p.set_defaults(func=_cmd_simulate, simulation_options=options)


def _add_option_flags(p: argparse.ArgumentParser) -> None:
    """One flag per option column of the row (``acbb_sim.dataset.options.OPTIONS``): its type, default and help from the
    table; the values are checked where every SimulationConfig is (``options.check_simulation``)."""
    from acbb_sim.dataset.options import column_options, parse_flag

    for opt in column_options():
        unit = f" [{opt.unit}]" if opt.unit and opt.unit != "-" else " [-]" if opt.unit == "-" else ""
        text = opt.column_doc if unit.strip() in opt.column_doc else f"{opt.column_doc}{unit}"
        if opt.column_kind == "tones":  # the column holds JSON, the flag F:D pairs (options.parse_flag)
            text = f"{text.partition(': ')[2]}, as FREQUENCY_HZ:DEPTH pairs separated by commas, e.g. 45:0.1,120:0.05"
        elif opt.column_kind == "float_or_null":  # a null in the column is the flag left out
            text = re.sub(r"\(null: ([^)]*)\)", r"[default: \1]", text)
        text = text.replace("%", "%%")
        if opt.column_kind == "bool":
            p.add_argument(opt.flag, dest=opt.attr, action="store_true", help=f"{text} (off by default)")
        elif opt.column_kind == "str":
            p.add_argument(opt.flag, dest=opt.attr, choices=opt.choices, default=opt.off, help=text)
        else:
            def conv(t, opt=opt):
                try:
                    return parse_flag(opt, t)
                except ValueError as exc:
                    raise argparse.ArgumentTypeError(str(exc)) from None

            shown = " [default: none]" if opt.column_kind in ("tones", "modes") else ""
            metavar = "F:D,..." if opt.column_kind == "tones" else "none|random|JSON" \
                if opt.column_kind == "modes" else None
            p.add_argument(opt.flag, dest=opt.attr, type=conv, default=opt.off, metavar=metavar, help=text + shown)


_SIMULATE_REQUIRED = ("--speed-rpm", "--radial-load-n", "--axial-load-n", "--fault", "--duration-s", "--fs-hz")
"""Options ``acbb simulate`` needs unless ``--from-row`` gives them all."""


def _cmd_simulate(args) -> int:
    import os
    from pathlib import Path

    import numpy as np

    from acbb_sim.dataset.checks import check_output_file
    from acbb_sim.dataset.shards import write_rows

    if args.from_row is not None:
        given = [flag for dest, (flag, default) in args.simulation_options.items() if getattr(args, dest) != default]
        if given:
            raise UserError(f"--from-row: every simulation option comes from the row; drop {', '.join(given)}")
    else:
        missing = [flag for flag in _SIMULATE_REQUIRED if getattr(args, flag[2:].replace("-", "_")) is None]
        if args.preset is None and args.bearing is None:
            missing.insert(0, "--preset or --bearing")
        if missing:
            raise UserError(f"the following arguments are required: {', '.join(missing)} (or --from-row "
                            f"DATASET:SAMPLE_ID)")
    if not args.out.endswith(".parquet"):
        raise UserError(f"--out: must end in .parquet, got {args.out!r}")
    check_output_file(args.out, "--out")
    if args.plot:
        check_output_file(args.plot, "--plot")
        if Path(args.plot).resolve() == Path(args.out).resolve():
            raise UserError("--plot: must differ from --out")
    if args.from_row is not None:
        row, metadata, note = _rebuild_from_row(args.from_row, args.real_dir)
    else:
        row, metadata, note = _simulate_from_flags(args), {"command": "acbb simulate"}, ""
    if row["status"] != "ok":
        raise UserError(f"simulation failed ({row['status']}); nothing written")
    channel = next(c for c in ("accel_y_m_s2", "accel_x_m_s2") if row.get(c) is not None)
    # Both outputs, or neither: the figure goes to a temporary name first, then the row, then both renames.
    plot_tmp = None
    try:
        if args.plot:
            from .plotting import plot_signal

            p = Path(args.plot)
            plot_tmp = p.with_name(f".{p.stem}.tmp-{os.getpid()}{p.suffix}")  # keeps the suffix: the format
            plot_signal(row, plot_tmp, channel=channel)
        write_rows(args.out, [row], metadata)
        if plot_tmp is not None:
            os.replace(plot_tmp, args.plot)
    except BaseException:
        if plot_tmp is not None:
            plot_tmp.unlink(missing_ok=True)
        raise
    a = np.asarray(row[channel], dtype=float)
    print(f"wrote {args.out}: {len(a)} samples at {row['fs_hz']:.3g} Hz, {channel[6]} rms {a.std():.3g} m/s^2, "
          f"BPFO {row['bpfo_hz']:.4g} Hz, BPFI {row['bpfi_hz']:.4g} Hz, 2xBSF {2 * row['bsf_hz']:.4g} Hz{note}")
    if args.plot:
        print(f"wrote {args.plot}")
    return 0


def _rebuild_from_row(spec: str, real_dir=None) -> tuple[dict, dict, str]:
    """``--from-row DATASET:SAMPLE_ID``: the row simulated again (``generate.rebuild_row``), the file's metadata and
    what to say about it; warns if the signal differs from the stored one."""
    import numpy as np

    from acbb_sim.dataset.checks import warn
    from acbb_sim.dataset.rebuild import rebuild_row

    dataset, sep, ident = spec.rpartition(":")
    try:
        sample_id = int(ident)
    except ValueError:
        sample_id = None
    if not sep or not dataset or sample_id is None:
        raise UserError(f"--from-row: must be DATASET:SAMPLE_ID (a dataset folder and a row's sample_id), got "
                        f"{spec!r}")
    row, stored = rebuild_row(dataset, sample_id, real_dir=real_dir)
    kept = [c for c in ("accel_y_m_s2", "accel_x_m_s2") if stored.get(c) is not None]
    same = row.get("status") == "ok" and all(
        np.array_equal(np.asarray(row[c], np.float32), np.asarray(stored[c], np.float32)) for c in kept)
    if row.get("status") == "ok" and not same:
        warn(f"--from-row: the rebuilt signal of sample {sample_id} differs from the stored row (stored by acbb-sim "
             f"{stored.get('acbb_sim_version')}, rebuilt by {row.get('acbb_sim_version')})")
    note = f"; sample {sample_id} of {dataset}, identical to the stored row" if same else ""
    return row, {"command": "acbb simulate --from-row", "from_row": spec}, note


def _simulate_from_flags(args) -> dict:
    """The row of the configuration the flags describe."""
    from acbb_sim.dataset.checks import check_memory, simulation_bytes
    from acbb_sim.dataset.options import column_options
    from acbb_sim.dataset.simulate import SimulationConfig, simulate

    if args.random_transfer_path and args.transfer_modes != ():
        raise UserError("--random-transfer-path: give it or --transfer-path, not both")
    values = {o.attr: getattr(args, o.attr) for o in column_options()}
    if args.random_transfer_path:
        values["transfer_modes"] = None
    cfg = SimulationConfig(
        bearing=_bearing_from_args(args), speed_rpm=args.speed_rpm, radial_load_n=args.radial_load_n,
        axial_load_n=args.axial_load_n, fault=args.fault, defect_length_mm=args.defect_length_mm, model=args.model,
        duration_s=args.duration_s, fs_hz=args.fs_hz, seed=args.seed, **values)
    _warn_operating_point(cfg.bearing, cfg.radial_load_n, cfg.axial_load_n, cfg.speed_rpm, cfg.fs_hz, cfg.fault,
                          cfg.defect_length_mm)
    check_memory(simulation_bytes(cfg.duration_s, cfg.fs_hz), f"--duration-s {cfg.duration_s:g} at --fs-hz "
                 f"{cfg.fs_hz:g}", "shorten --duration-s (or simulate several shorter signals)")
    return simulate(cfg)


def _register_compare(sub) -> None:
    p = sub.add_parser("compare", help=_help("compare"),
                       description="Compare a measured recording with one simulated row: the paper's Table 6-7 "
                                   "metrics (RMSE, MAE, SD of the error), the distance between envelope-order "
                                   "spectra, the fault-line error, kurtosis and crest factor; one JSON object.")
    p.add_argument("--real", required=True, help="measured signal: a CWRU .mat file, or .mat/.npy/.csv with --fs-hz")
    p.add_argument("--sim", required=True, help="Parquet file written by acbb simulate / generate")
    p.add_argument("--row", type=int, default=0, help="row of the Parquet file")
    p.add_argument("--fs-hz", type=_nonneg("--fs-hz"), help="sample rate of a non-CWRU real file [Hz]")
    p.add_argument("--speed-rpm", type=_nonneg("--speed-rpm"), help="shaft speed of a non-CWRU real file [rpm]")
    p.add_argument("--signal-key", help="variable (dotted for structs) in a non-CWRU .mat, column of a .csv")
    p.add_argument("--bearing", default="skf6205", help="bearing of a non-CWRU real file (preset or YAML)")
    p.set_defaults(func=_cmd_compare)


def _cmd_compare(args) -> int:
    from pathlib import Path

    import numpy as np
    import pyarrow.parquet as pq

    from acbb_sim.dataset.recordings import _CWRU_NAME, _cwru_file, read_signal
    from acbb_sim.physics.bearing import load_bearing
    from acbb_sim.physics.kinematics import kinematic_frequencies
    from training.compare import compare_signals

    real_path = Path(args.real)
    if not real_path.is_file():
        raise UserError(f"--real: file not found: {real_path}")
    if real_path.suffix == ".mat" and (_CWRU_NAME.match(real_path.stem) or real_path.stem.startswith("normal")):
        rec = _cwru_file(real_path, load_bearing("skf6205"))
        x, fs, rpm, bearing = rec.signal, rec.fs_hz, rec.speed_rpm, rec.bearing
    else:
        if args.fs_hz is None or args.speed_rpm is None:
            raise UserError("--fs-hz and --speed-rpm are required for a non-CWRU real file")
        x = read_signal(real_path, args.signal_key, str(real_path))
        fs, rpm, bearing = args.fs_hz, args.speed_rpm, load_bearing(args.bearing)
    try:
        table = pq.read_table(args.sim)
    except (OSError, ValueError) as exc:
        raise UserError(f"--sim: cannot read {args.sim} as Parquet ({exc})") from None
    if not 0 <= args.row < table.num_rows:
        raise UserError(f"--row: {args.row} out of range (the file has {table.num_rows} rows)")
    missing = [c for c in ("fault", "accel_y_m_s2", "fs_hz") if c not in table.column_names]
    if missing:
        raise UserError(f"--sim: {args.sim} is not a simulation written by acbb simulate / generate (no column "
                        f"{', '.join(map(repr, missing))})")
    row = table.slice(args.row, 1).to_pylist()[0]
    if row["accel_y_m_s2"] is None:
        raise UserError(f"--sim: row {args.row} of {args.sim} holds no signal (status {row.get('status')!r})")
    _warn_mismatch(row, real_path, bearing, rpm)
    kin = kinematic_frequencies(bearing, rpm)
    fault_hz = {"outer_race": kin["bpfo"], "inner_race": kin["bpfi"], "ball": kin["two_bsf"]}.get(row["fault"])
    res = compare_signals(x, fs, np.asarray(row["accel_y_m_s2"], float), row["fs_hz"], kin["shaft"], fault_hz)
    res.update({"real": str(real_path), "sim": str(args.sim), "sim_row": args.row, "sim_fault": row["fault"]})
    from acbb_sim.dataset.checks import json_text

    print(json_text(res))
    return 0


def _warn_mismatch(row: dict, real_path, bearing, rpm: float) -> None:
    """``acbb compare``: warn when the two signals are of different faults, bearings or speeds."""
    from acbb_sim.dataset.checks import warn
    from acbb_sim.dataset.recordings import _CWRU_FAULT, _CWRU_NAME

    if row.get("bearing") is not None and row["bearing"] != bearing.name:
        warn(f"--sim row is of bearing {row['bearing']!r}, the real recording of {bearing.name!r}: the fault lines "
             f"differ")
    srpm = row.get("speed_rpm")
    if srpm and rpm and abs(srpm - rpm) > 0.02 * rpm:
        warn(f"--sim row is at {srpm:g} rpm, the real recording at {rpm:g} rpm: the fault lines are compared at the "
             f"real speed")
    m = _CWRU_NAME.match(real_path.stem)
    real_fault = ("healthy" if real_path.stem.startswith("normal") else
                  _CWRU_FAULT.get(m.group("fault")) if m else None)
    if real_fault is not None and row["fault"] != real_fault:
        warn(f"--sim row is a {row['fault']} signal, the real recording {real_path.name} is {real_fault}: the "
             f"fault-line error compares lines of different faults")


def _register_grids(sub) -> None:
    p = sub.add_parser("grids", help=_help("grids"),
                       description="List the shipped grid files (generate-dataset --grid NAME uses one by name, "
                                   "e.g. --grid quick), the real-data manifests and the training config; with "
                                   "--copy NAME DEST, copy a grid (and the bearing file and background manifest "
                                   "it names, with the manifest's bearing files) to edit it; the copied manifest "
                                   "still reads its recordings under --real-dir / ACBB_REAL_DATA.")
    p.add_argument("--copy", nargs=2, metavar=("NAME", "DEST"),
                   help="copy the shipped grid NAME to the file DEST, or into the folder DEST as NAME.yaml (an "
                        "existing folder, or a new one when DEST ends in /)")
    p.set_defaults(func=_cmd_grids)


def _cmd_grids(args) -> int:
    import textwrap

    from acbb_sim.dataset.shipped import copy_grid, datasets_dir, grid_names, grid_summary, training_config_path

    if args.copy:
        try:
            written = copy_grid(*args.copy)
        except (FileExistsError, FileNotFoundError) as exc:
            raise UserError(f"--copy: {exc}") from None
        print("wrote " + ", ".join(map(str, written)))
        return 0
    print(f"shipped grids in {datasets_dir()} (generate-dataset --grid NAME, or acbb grids --copy NAME DEST):")
    for name in grid_names():
        print(textwrap.fill(grid_summary(name), 116, initial_indent=f"  {name:20s} ", subsequent_indent=" " * 23,
                            break_on_hyphens=False))  # 0.1-0.5 mm stays on one line
    real = sorted(p.name for p in (datasets_dir() / "real").glob("*_manifest.csv"))
    print(f"real-data manifests in {datasets_dir() / 'real'} (acbb benchmark --real manifest:FILE, their recordings "
          f"under --real-dir DIR or ACBB_REAL_DATA): " + ", ".join(real))
    print(f"training config with every default: {training_config_path()} (acbb train --config FILE)")
    return 0


def _register_plot(sub) -> None:
    p = sub.add_parser("plot", help=_help("plot"),
                       description="Draw one sample of a dataset folder (generate-dataset --out DIR) as a PNG: the "
                                   "time signal, its amplitude spectrum and its squared envelope spectrum with the "
                                   "row's own fault lines (BPFO, BPFI, 2xBSF, shaft) and their harmonics marked.")
    p.add_argument("--data", required=True, help="dataset folder (dataset_info.json + data/*.parquet)")
    p.add_argument("--sample-id", type=int, required=True, help="the row's sample_id column")
    p.add_argument("--out", help="PNG file to write [default: sample-<ID>.png in the current folder]")
    p.add_argument("--channel", choices=["accel_y_m_s2", "accel_x_m_s2"], default="accel_y_m_s2",
                   help="signal column [m/s^2]")
    p.set_defaults(func=_cmd_plot)


def _cmd_plot(args) -> int:
    from pathlib import Path

    import pyarrow.parquet as pq

    from acbb_sim.dataset.checks import check_output_file

    from .plotting import plot_signal

    files = sorted((Path(args.data) / "data").glob("*.parquet"))
    if not files:
        raise UserError(f"--data: {args.data} holds no data/*.parquet; give a folder written by generate-dataset")
    out = args.out or f"sample-{args.sample_id}.png"
    if not out.endswith(".png"):
        raise UserError(f"--out: must end in .png, got {out!r}")
    check_output_file(out, "--out")
    row = None
    for f in files:
        t = pq.read_table(f, filters=[("sample_id", "==", args.sample_id)])
        if t.num_rows:
            row = t.slice(0, 1).to_pylist()[0]
            break
    if row is None:
        raise UserError(f"--sample-id: no row with sample_id {args.sample_id} in {args.data} (failed samples are "
                        f"listed in dataset_info.json)")
    if row.get(args.channel) is None:
        raise UserError(f"--channel: {args.data} does not keep {args.channel}")
    plot_signal(row, out, channel=args.channel)
    print(f"wrote {out}: sample {args.sample_id}, {row['fault']} {row['defect_length_mm']:.3g} mm at "
          f"{row['speed_rpm']:.0f} rpm ({row['split']} split)")
    return 0


def _one_line(text: str) -> str:
    return " ".join(str(text).split())


EXTRAS = {"torch": "train", "sklearn": "train", "matplotlib": "plot", "distributed": "dask", "dask": "dask"}
"""Modules of the optional extras (pyproject.toml), by top-level name -> extra."""


class Terminated(KeyboardInterrupt):
    """SIGTERM or SIGHUP (a scheduler, ``timeout``, a container stop, a closed terminal): raised in the main thread so
    that it takes Ctrl-C's path, every clean-up included (a new folder removed, a dataset left resumable)."""

    def __init__(self, signum: int):
        super().__init__(signum)
        self.signum = signum


_IMPORT_FRAMES = ("<frozen importlib._bootstrap>", "<frozen importlib._bootstrap_external>")


def _in_import(frame) -> bool:
    """Whether the main thread's ``frame`` is inside an import (the import machinery is on its stack)."""
    while frame is not None:
        if frame.f_code.co_filename in _IMPORT_FRAMES:
            return True
        frame = frame.f_back
    return False


class _Deferred:
    """A signal that arrived inside an import, sent again every ``RETRY_S`` until it lands outside one.

    Why: an exception raised while a compiled extension initialises becomes that import's ``ImportError``
    (``initialization failed``), which libraries probing an optional module catch: a Ctrl-C in a command's first
    second was lost (the run went on to the end) or ended in an ImportError traceback (``scripts/soak.py`` found
    both)."""

    RETRY_S = 0.05

    def __init__(self):
        self.timer: threading.Timer | None = None

    def again(self, signum: int) -> None:
        if self.timer is None:  # one pending at a time; the timer clears itself before it sends
            self.timer = threading.Timer(self.RETRY_S, self._send, (signum,))
            self.timer.daemon = True
            self.timer.start()

    def _send(self, signum: int) -> None:
        self.timer = None
        os.kill(os.getpid(), signum)

    def cancel(self) -> int | None:
        """Stop the retries; returns the signal still held back, if one is."""
        timer, self.timer = self.timer, None
        if timer is None:
            return None
        timer.cancel()
        return timer.args[0]


_DEFERRED = _Deferred()


def _interrupt(signum, frame):
    """Ctrl-C: ``KeyboardInterrupt``, as Python's own handler, but never inside an import (:class:`_Deferred`)."""
    if _in_import(frame):
        _DEFERRED.again(signum)
        return
    raise KeyboardInterrupt


def _terminate(signum, frame):
    if _in_import(frame):
        _DEFERRED.again(signum)
        return
    for sig in TERMINATING:  # one clean-up: a second signal while it runs is ignored (SIGKILL still ends it)
        signal.signal(sig, signal.SIG_IGN)
    raise Terminated(signum)


TERMINATING = (signal.SIGTERM, signal.SIGHUP)


def _swallowed(unraisable) -> None:
    """``sys.unraisablehook`` while acbb's handlers are in place: an interrupt raised while a finaliser ran (a
    ``__del__`` or a weakref callback, which the garbage collector calls anywhere) is one that Python only prints
    ("Exception ignored in ...") and drops, so the run would go on to its end (shown by a busy ``__del__`` and a timed
    SIGINT; one of two ways ``scripts/soak.py`` can see a Ctrl-C lost, the other a soak started with Ctrl-C ignored).
    It is sent again (:class:`_Deferred`) to land outside the finaliser; anything else goes to the hook that was there
    before."""
    exc = unraisable.exc_value
    if not isinstance(exc, KeyboardInterrupt):
        _PREVIOUS_UNRAISABLEHOOK(unraisable)
        return
    signum = exc.signum if isinstance(exc, Terminated) else signal.SIGINT
    if isinstance(exc, Terminated) and threading.current_thread() is threading.main_thread():
        for sig in TERMINATING:  # _terminate ignored further ones for its clean-up, which never ran
            signal.signal(sig, _terminate)
    _DEFERRED.again(signum)


_PREVIOUS_UNRAISABLEHOOK = sys.unraisablehook


def _handle_termination() -> dict:
    """Route SIGTERM and SIGHUP to ``Terminated`` and SIGINT to ``KeyboardInterrupt``, each held back while an import
    runs and sent again when a finaliser swallowed it (main thread only); returns the handlers to restore (the
    unraisable hook under the key ``"unraisablehook"``)."""
    global _PREVIOUS_UNRAISABLEHOOK
    if threading.current_thread() is not threading.main_thread():
        return {}
    previous = {sig: signal.signal(sig, _terminate) for sig in TERMINATING}
    if signal.getsignal(signal.SIGINT) is signal.default_int_handler:  # not where the caller set its own
        previous[signal.SIGINT] = signal.signal(signal.SIGINT, _interrupt)
    if sys.unraisablehook is not _swallowed:
        previous["unraisablehook"], _PREVIOUS_UNRAISABLEHOOK = sys.unraisablehook, sys.unraisablehook
        sys.unraisablehook = _swallowed
    return previous


def _restore_handlers(previous: dict) -> None:
    """Put back what ``_handle_termination`` replaced."""
    for sig, handler in previous.items():
        if sig == "unraisablehook":
            sys.unraisablehook = handler
        else:
            signal.signal(sig, handler)


def main(argv=None, parser: argparse.ArgumentParser | None = None) -> int:
    """Run one subcommand (of ``parser``, default ``acbb``'s). Every expected failure is one line
    ``acbb: error: ...`` on stderr and exit status 2; Ctrl-C exits 130, SIGTERM 143 and SIGHUP 129 (128 + the
    signal), each after the same clean-up."""
    argv = sys.argv[1:] if argv is None else argv
    if parser is None and list(argv[:1]) == ["--version"]:  # before the subcommands import the simulator
        print(_version())
        return 0
    previous = _handle_termination()
    try:
        return _run(argv, parser)
    finally:
        pending = _DEFERRED.cancel()
        _restore_handlers(previous)
        if pending is not None:  # it came in an import at the very end: delivered now, to the restored handler
            signal.raise_signal(pending)


def _run(argv, parser) -> int:
    try:
        args = (parser or build_parser(argv)).parse_args(argv)
        return args.func(args)
    except ModuleNotFoundError as exc:
        top = (exc.name or "").partition(".")[0]
        if top not in EXTRAS:
            raise
        extra = EXTRAS[top]
        msg = (f"this command needs {top}, which is not installed: it comes with the {extra!r} extra, "
               f"pip install 'acbb-sim[{extra}]'" + (" (or first pip install torch==2.13.0 for the CPU wheel)"
                                                    if top == "torch" else ""))
    except BrokenPipeError:  # the reader went away (acbb ... | head): no traceback, no error line (Python docs, signal)
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 141  # 128 + SIGPIPE, as a shell reports a command stopped by it
    except (UserError, ValueError) as exc:  # acbb_sim.physics.bearing.BearingError included
        from acbb_sim.dataset.checks import library_error

        msg = library_error(exc) or str(exc)  # pyarrow's ArrowInvalid about a file: the file named
    except OSError as exc:  # unreadable or unwritable paths, a full disk
        from acbb_sim.dataset.checks import library_error, os_error_message

        msg = (library_error(exc) if exc.filename is None else None) or os_error_message(exc)
    except RuntimeError as exc:
        from acbb_sim.dataset.checks import library_error
        from acbb_sim.physics.quasi_static import QuasiStaticError  # here, not above: it imports the solver

        if isinstance(exc, QuasiStaticError):
            msg = (f"the quasi-static solver found no equilibrium: {exc}; the loads or the speed are beyond what it "
                   f"represents (a load under ~1 N, or far beyond the static load rating): change them")
        else:  # torch's errors on a damaged or unwritable file (a truncated checkpoint, a full disk): FILE: what
            msg = library_error(exc)
            if msg is None:
                raise
    except MemoryError as exc:
        msg = f"out of memory{': ' + str(exc) if str(exc) else ''}"
    except Terminated as exc:
        print(f"acbb: terminated ({signal.Signals(exc.signum).name})", file=sys.stderr)
        return 128 + exc.signum
    except KeyboardInterrupt:
        print("acbb: interrupted", file=sys.stderr)
        return 130
    except Exception as exc:  # other library errors about a file (an unpickler's, pyarrow's type errors): FILE: what
        from acbb_sim.dataset.checks import library_error

        msg = library_error(exc)
        if msg is None:
            raise
    print(f"acbb: error: {_one_line(msg)}", file=sys.stderr)
    return 2


def generate_main(argv=None) -> int:
    """``generate-dataset``: ``acbb generate`` under its own name."""
    from . import generate as cli_generate

    p = _Parser(prog="generate-dataset", description=cli_generate.DESCRIPTION)
    cli_generate.add_arguments(p)
    return main(sys.argv[1:] if argv is None else argv, parser=p)


def train_main(argv=None) -> int:
    """``train-diagnosis``: ``acbb train`` under its own name."""
    try:
        from . import train as training_cli
    except ModuleNotFoundError as exc:  # a wheel without the training package
        raise SystemExit(f"train-diagnosis: {exc}") from None
    p = _Parser(prog="train-diagnosis", description=training_cli.TRAIN_DESCRIPTION)
    training_cli.add_train_arguments(p)
    return main(sys.argv[1:] if argv is None else argv, parser=p)


if __name__ == "__main__":
    sys.exit(main())
