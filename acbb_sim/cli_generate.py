"""``acbb generate`` (also the ``generate-dataset`` console script): grid YAML -> dataset folder."""

from __future__ import annotations

import argparse
import time

__all__ = ["register", "positive_int"]


def positive_int(name: str):
    """An argparse type: an integer >= 1, with errors naming the flag ``name``."""

    def conv(text: str) -> int:
        try:
            v = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{name} must be an integer, got {text!r}") from None
        if v < 1:
            raise argparse.ArgumentTypeError(f"{name} must be >= 1, got {v}")
        return v

    return conv


def register(subparsers) -> None:
    """Add the ``generate`` subcommand to ``acbb``'s subparsers."""
    p = subparsers.add_parser(
        "generate", help="simulate a dataset grid into labelled Parquet shards (resumable)",
        description="Simulate every sample of a grid YAML file into OUT/data/{split}-NNNNN-of-NNNNN.parquet, "
                    "with OUT/dataset_info.json and a dataset card OUT/README.md. Rerunning the same command "
                    "resumes an interrupted run; the result does not depend on --n-jobs or --backend.")
    p.add_argument("--grid", required=True, help="grid YAML file (see datasets/quick.yaml)")
    p.add_argument("--out", required=True, help="dataset folder (created; resumed if it holds this grid)")
    p.add_argument("--n-jobs", type=positive_int("--n-jobs"), default=None,
                   help="local workers (threads or processes; default: all usable cores; not used with dask)")
    p.add_argument("--shard-size", type=positive_int("--shard-size"), default=None,
                   help="samples per shard at most (overrides the grid's shard_size)")
    p.add_argument("--backend", choices=["auto", "threads", "loky", "dask"], default="auto",
                   help="threads: worker threads in one process (the integration runs without the GIL); loky: "
                        "worker processes; auto (default): threads up to 4 jobs, loky above; dask: the cluster at "
                        "--scheduler")
    p.add_argument("--scheduler", default=None, help="Dask scheduler address, e.g. tcp://10.0.0.5:8786")
    p.add_argument("--overwrite", action="store_true",
                   help="replace the dataset in --out even if it was made from another grid")
    p.add_argument("--dry-run", action="store_true",
                   help="print conditions, samples, shards, estimated disk size and time; write nothing")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.set_defaults(func=_cmd_generate)


def _cmd_generate(args) -> int:
    from .generate import dry_run, generate
    from .grid import load_grid

    grid = load_grid(args.grid).with_shard_size(args.shard_size)
    if args.backend != "dask" and args.scheduler is not None:
        raise ValueError("--scheduler: only used with --backend dask")
    if args.dry_run:
        print(dry_run(grid, args.out, n_jobs=args.n_jobs, overwrite=args.overwrite))
        return 0
    t0 = time.perf_counter()
    info = generate(grid, args.out, n_jobs=args.n_jobs, backend=args.backend, scheduler=args.scheduler,
                    overwrite=args.overwrite, progress=not args.no_progress)
    dt = time.perf_counter() - t0
    p = info["progress"]
    print(f"wrote {p['samples_written']} samples ({p['samples_failed']} failed) in {p['shards_total']} shards "
          f"to {args.out} in {dt:.1f} s")
    return 0
