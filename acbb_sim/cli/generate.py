"""``acbb generate`` (also the ``generate-dataset`` console script): grid YAML -> dataset folder."""

from __future__ import annotations

import argparse
import math
import time

__all__ = ["register", "add_arguments", "number_type", "positive_int", "positive_float", "nonnegative_float",
           "add_real_dir_argument"]


def number_type(name: str, cast, kind: str, ok, bound: str):
    """An argparse type: ``cast(text)`` (``int`` or ``float``), refused unless ``ok(value)``; the errors name the
    flag ``name``, what it must be (``kind``: "an integer", "a number") and its bound (``bound``: ">= 1")."""

    def conv(text: str):
        try:
            v = cast(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{name} must be {kind}, got {text!r}") from None
        if not ok(v):
            raise argparse.ArgumentTypeError(f"{name} must be {bound}, got {text}")
        return v

    return conv


def positive_int(name: str):
    """An argparse type: an integer >= 1."""
    return number_type(name, int, "an integer", lambda v: v >= 1, ">= 1")


def positive_float(name: str):
    """An argparse type: a finite number > 0."""
    return number_type(name, float, "a number", lambda v: math.isfinite(v) and v > 0, "> 0")


def nonnegative_float(name: str):
    """An argparse type: a finite number >= 0."""
    return number_type(name, float, "a number", lambda v: math.isfinite(v) and v >= 0, ">= 0")


def add_real_dir_argument(p: argparse.ArgumentParser, what: str = "the manifests") -> None:
    """``--real-dir DIR``: the real-data root of the commands that read manifests (``acbb_sim.dataset.recordings``)."""
    p.add_argument("--real-dir", metavar="DIR", default=None,
                   help=f"real-data root: the folder that the recordings of {what} marked '# root: data' (the "
                        f"shipped ones: cwru/..., mfpt/..., hitsm_mfs/...) are relative to (docs/real-data.md) "
                        f"[default: the environment variable ACBB_REAL_DATA]")


DESCRIPTION = (
    "Simulate every sample of a grid YAML file into OUT/data/{split}-NNNNN-of-NNNNN.parquet, with "
    "OUT/dataset_info.json and a dataset card OUT/README.md. Rerunning the same command resumes an interrupted run; "
    "the result does not depend on --n-jobs or --backend. --grid takes a file or the name of a shipped grid "
    "(`acbb grids` lists them), e.g. --grid quick: 1792 samples of 0.1 s at 51.2 kHz in about a minute on two "
    "cores.")


def register(subparsers) -> None:
    """Add the ``generate`` subcommand to ``acbb``'s subparsers."""
    from .commands import COMMANDS

    p = subparsers.add_parser(
        "generate", help=COMMANDS["generate"][0], description=DESCRIPTION)
    add_arguments(p)


def add_arguments(p: argparse.ArgumentParser) -> None:
    """The options of ``acbb generate`` / ``generate-dataset``."""
    p.add_argument("--grid", required=True,
                   help="grid YAML file, or the name of a shipped grid (quick, cwru, ...: `acbb grids`)")
    p.add_argument("--out", required=True, help="dataset folder (created; resumed if it holds this grid)")
    p.add_argument("--n-jobs", type=positive_int("--n-jobs"), default=None,
                   help="local workers (threads or processes; not used with dask) [default: all usable cores]")
    p.add_argument("--shard-size", type=positive_int("--shard-size"), default=None,
                   help="samples per shard at most [default: the grid's shard_size]")
    p.add_argument("--backend", choices=["auto", "threads", "loky", "dask"], default="auto",
                   help="threads: worker threads in one process (the integration runs without the GIL); loky: "
                        "worker processes; auto: threads up to 4 jobs, loky above; dask: the cluster at "
                        "--scheduler (needs the 'dask' extra)")
    p.add_argument("--scheduler", default=None, help="Dask scheduler address, e.g. tcp://10.0.0.5:8786")
    p.add_argument("--overwrite", action="store_true",
                   help="replace the dataset in --out even if it was made from another grid")
    p.add_argument("--dry-run", action="store_true",
                   help="print conditions, samples, shards, estimated disk size and time (from a few of the "
                        "plan's samples simulated here: seconds); write nothing")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    add_real_dir_argument(p, "a hybrid grid's background manifest")
    p.set_defaults(func=_cmd_generate)


def _cmd_generate(args) -> int:
    from acbb_sim.dataset.generate import dry_run, generate
    from acbb_sim.dataset.grid import load_grid
    from acbb_sim.dataset.shipped import resolve_grid

    grid = load_grid(resolve_grid(args.grid), real_dir=args.real_dir).with_shard_size(args.shard_size)
    if args.backend != "dask" and args.scheduler is not None:
        raise ValueError("--scheduler: only used with --backend dask")
    if args.dry_run:
        from acbb_sim.dataset.timing import timed_estimate

        print(dry_run(grid, args.out, n_jobs=args.n_jobs, overwrite=args.overwrite, timer=timed_estimate))
        return 0
    t0 = time.perf_counter()
    info = generate(grid, args.out, n_jobs=args.n_jobs, backend=args.backend, scheduler=args.scheduler,
                    overwrite=args.overwrite, progress=not args.no_progress)
    dt = time.perf_counter() - t0
    p = info["progress"]
    took = f"{dt:.3g}" if dt < 100 else f"{dt:.0f}"  # three significant figures, no 1.03e+03
    print(f"wrote {p['samples_written']} samples ({p['samples_failed']} failed) in {p['shards_total']} shards "
          f"to {args.out} in {took} s")
    return 0
