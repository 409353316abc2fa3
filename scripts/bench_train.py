"""Seconds per epoch and peak memory of ``acbb train`` on two CPU cores, for 20 000 training windows.

The windows are cut from synthetic rows (white noise with a periodic impulse train, schema-complete, written as
Parquet shards to a temporary folder), so the figure covers the whole pipeline: streaming row groups, windowing,
z-scoring, the representation, and the CNN's forward and backward passes. Each representation trains in a fresh
process, so its peak RSS is its own.

    python scripts/bench_train.py [--windows 20000] [--epochs 1] [--threads 2] [--input raw envelope_order]
"""

from __future__ import annotations

import argparse
import json
import multiprocessing as mp
import resource
import shutil
import tempfile
import time
from pathlib import Path

import numpy as np
import pyarrow.parquet as pq

N_SAMPLES = 16384  # per row: 15 training windows of 2048 at the default 50 % overlap
FS_HZ = 51200.0


def _rows(n_rows: int, split: str, start: int, rng: np.random.Generator) -> list[dict]:
    from acbb_sim.dataset.simulate import FAULTS

    t = np.arange(N_SAMPLES) / FS_HZ
    rows = []
    for i in range(n_rows):
        fault = FAULTS[i % 4]
        x = rng.standard_normal(N_SAMPLES)
        if fault != "healthy":
            x += 3.0 * (np.sin(2 * np.pi * (1000 + 300 * (i % 4)) * t) > 0.999)
        rows.append({"accel_y_m_s2": x.astype(np.float32), "accel_x_m_s2": np.zeros(1, np.float32), "fs_hz": FS_HZ,
                     "duration_s": N_SAMPLES / FS_HZ, "fault": fault,
                     "defect_length_mm": 0.0 if fault == "healthy" else 0.1 + 0.05 * (i % 9),
                     "speed_rpm": 10000.0 + 5000 * (i % 5), "radial_load_n": 500.0, "axial_load_n": 500.0,
                     "bearing": "qin2020", "model": "high_speed", "seed": start + i, "bpfo_hz": 1363.5,
                     "bpfi_hz": 1803.0, "bsf_hz": 560.0, "ftf_hz": 71.8, "shaft_hz": 166.7, "status": "ok",
                     "sample_id": start + i, "condition_id": i, "split": split})
    return rows


def write_dataset(folder: Path, n_windows: int, hop: int = 1024, window: int = 2048) -> None:
    from acbb_sim.dataset.shards import rows_to_table

    per_row = 1 + (N_SAMPLES - window) // hop
    n_train = -(-n_windows // per_row)
    rng = np.random.default_rng(0)
    (folder / "data").mkdir(parents=True)
    counts, start = {}, 0
    for split, n in (("train", n_train), ("validation", 64), ("test", 64)):
        for k in range(0, n, 256):  # 256 rows per shard, 64 per row group
            rows = _rows(min(256, n - k), split, start, rng)
            start += len(rows)
            shards = -(-n // 256)
            pq.write_table(rows_to_table(rows), folder / "data" / f"{split}-{k // 256:05d}-of-{shards:05d}.parquet",
                           row_group_size=64)
        counts[split] = n
    (folder / "dataset_info.json").write_text(json.dumps({
        "dataset_id": "bench-synthetic", "format_version": 1,
        "splits": {s: {"samples_written": n} for s, n in counts.items()}}))


def _run(data: str, out: str, representation: str, epochs: int, threads: int, queue) -> None:
    import torch

    from training.train import load_config, train

    torch.set_num_threads(threads)
    cfg = load_config(None, {"data": data, "out": out, "representation": representation, "epochs": epochs,
                             "threads": threads, "baseline": False, "patience": epochs})
    m = train(cfg)
    queue.put({"representation": representation, "n_train_windows": m["n_train_windows"],
               "seconds_per_epoch": [h["seconds"] for h in m["history"]],
               "peak_rss_mib": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024})


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--windows", type=int, default=20000)
    ap.add_argument("--epochs", type=int, default=1)
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--input", nargs="+", default=["raw", "envelope_order"], choices=["raw", "envelope_order"])
    args = ap.parse_args()
    tmp = Path(tempfile.mkdtemp(prefix="bench_train-"))
    try:
        t0 = time.time()
        write_dataset(tmp / "ds", args.windows)
        size_mib = sum(f.stat().st_size for f in (tmp / "ds" / "data").iterdir()) / 2**20
        print(f"wrote {args.windows} training windows ({size_mib:.0f} MiB of Parquet) in {time.time() - t0:.1f} s")
        ctx = mp.get_context("spawn")
        for rep in args.input:
            q = ctx.Queue()
            p = ctx.Process(target=_run, args=(str(tmp / "ds"), str(tmp / f"run-{rep}"), rep, args.epochs,
                                               args.threads, q))
            p.start()
            r = q.get()
            p.join()
            secs = ", ".join(f"{s:.1f}" for s in r["seconds_per_epoch"])
            print(f"{rep:>15}: {r['n_train_windows']} windows, {secs} s/epoch on {args.threads} threads "
                  f"({r['n_train_windows'] / np.mean(r['seconds_per_epoch']):.0f} windows/s), "
                  f"peak RSS {r['peak_rss_mib']:.0f} MiB")
    finally:
        shutil.rmtree(tmp, ignore_errors=True)


if __name__ == "__main__":
    main()
