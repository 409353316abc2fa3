"""How far is a simulated healthy machine from a measured one? Envelope-order lines of healthy windows, side by side.

A model trained on synthetic data calls a real healthy window faulty when that window carries what no synthetic
healthy window did. This script measures, on the windows the trainer cuts (5 shaft turns) and in the envelope-order
spectrum it reads (the squared envelope in 0.15-0.45 fs, Randall & Antoni, MSSP 25 (2011) 485, on a 1/16-order axis
to 32 orders, ``training.features.envelope_order``, not z-scored), for each window:

- ``top_db``: the strongest line between 0.5 and 20 orders over the window's median bin [dB];
- ``n_lines``: bins between 0.5 and 20 orders standing 10 dB or more over that median;
- ``shaft``: the share of the five strongest lines within 0.15 orders of a shaft harmonic (1x-20x);
- ``fault``: the share of them within 0.15 orders of a fault line (1-3 x BPFO, BPFI, 2 x BSF: the lines the
  classes are told apart by; ``acbb_sim.dataset.sampling.fault_line_orders``);
- ``kurtosis``: the time window's kurtosis (3 for Gaussian noise; ``acbb_sim.physics.spectra.kurtosis``);
- ``slope_db``: the floor's slope, the median bin between 0.6 and 12 orders over the median bin between 16 and 32
  orders [dB] (about 0 for a stationary floor; a floor amplitude-modulated by a random process of some shaft orders'
  bandwidth rises below that bandwidth: ``training.data.broad_modulation``).

It prints the 10th / 50th / 90th percentiles of each, for the healthy rows of a generated dataset and for the
healthy recordings of one or more real sets (``--label``: the windows of another class instead); ``--plot FILE.png``
also draws each set's median envelope floor against the order (``floor_profile``). Labels are used only to pick the
windows; nothing is fitted
(the real data stays a test set).

    python scripts/experiments/healthy_gap.py --data out/dev/hitsm/dataset
        --real manifest:datasets/real/hitsm_mfs_manifest.csv

The recordings of a manifest relative to the real-data root (the shipped ones, and a hybrid dataset's background
manifest) are read under ``--real-dir``: by default the repository's ``../shared/realdata`` where it exists, else
``ACBB_REAL_DATA`` (``docs/real-data.md``).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

WINDOW_REVOLUTIONS = 5.0  # the trainer's default window (training/configs/default.yaml)
BAND = (0.15, 0.45)  # the trainer's default demodulation band [x fs]
MAX_ORDER, N_ORDERS = 32.0, 512
STAT_NAMES = ("top_db", "n_lines", "shaft", "fault", "kurtosis", "slope_db")
SLOPE_LOW, SLOPE_HIGH = (0.6, 12.0), (16.0, 32.0)  # slope_db: the two order ranges [-]
# the development checkout's real-data root, beside the repository (a development script: not shipped)
REAL_DIR = Path(__file__).resolve().parents[3] / "shared" / "realdata"


def _ses(windows: np.ndarray, fs_hz: float, speed_rpm: float) -> tuple[np.ndarray, np.ndarray]:
    """The order axis (N_ORDERS,) and the windows' envelope-order spectra (B, N_ORDERS), normalised to unit sum."""
    from training.features import envelope_order, order_axis

    ses = envelope_order(windows, np.full(len(windows), fs_hz), np.full(len(windows), speed_rpm), MAX_ORDER,
                         N_ORDERS, BAND, normalise="unit_sum", min_order=0.0)
    return order_axis(MAX_ORDER, N_ORDERS), ses


def _stats(orders: np.ndarray, ses: np.ndarray, windows: np.ndarray, fault_orders) -> np.ndarray:
    from acbb_sim.physics.spectra import kurtosis

    keep = (orders >= 0.5) & (orders <= 20.0)
    o, s = orders[keep], ses[:, keep]
    med = np.median(s, axis=1, keepdims=True)
    db = 10 * np.log10(np.maximum(s, 1e-30) / np.maximum(med, 1e-30))
    top5 = np.argsort(db, axis=1)[:, -5:]
    near_shaft = np.abs(o - np.round(o)) <= 0.15
    near_fault = np.min(np.abs(o[:, None] - np.asarray(fault_orders)[None, :]), axis=1) <= 0.15
    low = np.median(ses[:, (orders >= SLOPE_LOW[0]) & (orders < SLOPE_LOW[1])], axis=1)
    high = np.median(ses[:, (orders >= SLOPE_HIGH[0]) & (orders < SLOPE_HIGH[1])], axis=1)
    slope = 10 * np.log10(np.maximum(low, 1e-30) / np.maximum(high, 1e-30))
    return np.column_stack([db.max(axis=1), (db >= 10.0).sum(axis=1), near_shaft[top5].mean(axis=1),
                            near_fault[top5].mean(axis=1), kurtosis(windows), slope])


def window_stats(windows: np.ndarray, fs_hz: float, speed_rpm: float, fault_orders: np.ndarray) -> np.ndarray:
    """The statistics of ``STAT_NAMES`` per window.

    Parameters
    ----------
    windows : (B, n) float [any unit]
    fs_hz : float [Hz];  speed_rpm : float [rev/min]
    fault_orders : (k,) float, the fault lines' orders [-]

    Returns
    -------
    (B, 6) float64
    """
    orders, ses = _ses(windows, fs_hz, speed_rpm)
    return _stats(orders, ses, windows, fault_orders)


PROFILE_EDGES = np.arange(0.5, MAX_ORDER + 0.5, 1.0)  # floor_profile: bands of one order, 0.5-1.5, ..., 30.5-31.5


def _profile(orders: np.ndarray, ses: np.ndarray) -> np.ndarray:
    high = np.median(ses[:, (orders >= SLOPE_HIGH[0]) & (orders < SLOPE_HIGH[1])], axis=1)
    bands = [np.median(ses[:, (orders >= a) & (orders < b)], axis=1) for a, b in zip(PROFILE_EDGES[:-1],
                                                                                  PROFILE_EDGES[1:], strict=True)]
    return 10 * np.log10(np.maximum(np.stack(bands, axis=1), 1e-30) / np.maximum(high, 1e-30)[:, None])


def floor_profile(windows: np.ndarray, fs_hz: float, speed_rpm: float, fault_orders=None) -> np.ndarray:
    """The envelope floor's shape per window: the median bin of each one-order band (``PROFILE_EDGES``) of the
    envelope-order spectrum over the median bin between ``SLOPE_HIGH`` orders, in dB, shape (B, len(PROFILE_EDGES) -
    1). A band's median stands for its floor, not its lines (a five-turn window has 5 bins an order, a line 1-2 of
    them); ``fault_orders`` is not used (the signature of ``window_stats``)."""
    return _profile(*_ses(windows, fs_hz, speed_rpm))


def stats_and_profile(windows: np.ndarray, fs_hz: float, speed_rpm: float, fault_orders) -> np.ndarray:
    """``window_stats`` and ``floor_profile`` side by side, (B, 6 + bands), from one spectrum per window."""
    orders, ses = _ses(windows, fs_hz, speed_rpm)
    return np.hstack([_stats(orders, ses, windows, fault_orders), _profile(orders, ses)])


def plot_profiles(profiles: dict, path, label: str) -> None:
    """The median ``floor_profile`` of each named set (``profiles``: name -> (N, bands)) against the shaft order, a
    synthetic set dashed, a real one solid; written to ``path`` (PNG)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    centres = 0.5 * (PROFILE_EDGES[:-1] + PROFILE_EDGES[1:])
    fig, ax = plt.subplots(figsize=(8, 4.2))
    for name, prof in profiles.items():
        ax.plot(centres, np.median(prof, axis=0), "--" if name.startswith("synthetic") else "-",
                label=f"{name} ({len(prof)} windows)")
    ax.axhline(0.0, color="0.6", lw=0.8)
    ax.axvspan(*SLOPE_HIGH, color="0.92", zorder=0)
    ax.set_xlabel("shaft order")
    ax.set_ylabel(f"floor over its {SLOPE_HIGH[0]:g}-{SLOPE_HIGH[1]:g}-order median [dB]")
    ax.set_title(f"envelope floor of {label} windows: median of each one-order band")
    ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def _cut(signal: np.ndarray, fs_hz: float, speed_rpm: float) -> np.ndarray:
    """The trainer's non-overlapping windows of ``WINDOW_REVOLUTIONS`` shaft turns, (k, n) (``cut_windows``)."""
    from training.windows import cut_windows

    return cut_windows(signal, int(round(WINDOW_REVOLUTIONS * fs_hz * 60.0 / speed_rpm)))


def synthetic_healthy(data_dir, split: str = "test", max_rows: int = 400, real_dir=None,
                      label: str = "healthy", measure=None) -> np.ndarray:
    """Statistics of the healthy (``label``) rows of one split of a generated dataset, (N, 6) (``real_dir``: the
    real-data root of a hybrid dataset's background manifest; ``measure``: another per-window function of
    ``window_stats``'s signature, e.g. ``floor_profile``)."""
    import pyarrow.parquet as pq

    from acbb_sim.dataset.grid import grid_from_dict
    from acbb_sim.dataset.sampling import fault_line_orders
    from training.data import read_dataset_info, split_files

    # the grid as the dataset recorded it
    bearing = grid_from_dict(read_dataset_info(data_dir)["grid"], real_dir=real_dir).bearing
    out = []
    for path in split_files(data_dir, split):
        t = pq.read_table(path, columns=["fault", "fs_hz", "speed_rpm", "accel_y_m_s2"]).to_pylist()
        for row in t:
            if row["fault"] != label:
                continue
            fs, rpm = row["fs_hz"], row["speed_rpm"]
            out.append((measure or window_stats)(_cut(np.asarray(row["accel_y_m_s2"], float), fs, rpm), fs, rpm,
                                                 fault_line_orders(bearing, rpm)))
            if len(out) >= max_rows:
                return np.concatenate(out)
    if not out:
        raise ValueError(f"{data_dir}: no {label} row in the {split} split")
    return np.concatenate(out)


def real_healthy(spec: str, real_dir=None, label: str = "healthy", measure=None) -> np.ndarray:
    """Statistics of the windows of the healthy (``label``) recordings of a ``--real`` spec, (N, 6) (``measure``: as
    for ``synthetic_healthy``)."""
    from acbb_sim.dataset.recordings import parse_real_spec
    from acbb_sim.dataset.sampling import fault_line_orders

    out = [(measure or window_stats)(_cut(r.signal, r.fs_hz, r.speed_rpm), r.fs_hz, r.speed_rpm,
                                     fault_line_orders(r.bearing, r.speed_rpm))
           for r in parse_real_spec(spec, fs_hz=None, real_dir=real_dir) if r.label == label]
    if not out:
        raise ValueError(f"{spec}: no {label} recording")
    return np.concatenate(out)


def summary_line(name: str, stats: np.ndarray) -> str:
    q = np.percentile(stats, [10, 50, 90], axis=0)
    cells = [f"{q[0, k]:6.2f} {q[1, k]:6.2f} {q[2, k]:6.2f}" for k in range(len(STAT_NAMES))]
    return f"{name:44s} {len(stats):6d}  " + "  ".join(cells)


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--data", action="append", default=[], help="a generated dataset folder (its healthy test rows)")
    p.add_argument("--real", action="append", default=[], help="cwru:DIR or manifest:FILE.csv (its healthy recordings)")
    p.add_argument("--split", default="test", help="the dataset split read [test]")
    p.add_argument("--label", default="healthy", choices=("healthy", "outer_race", "inner_race", "ball"),
                   help="the class whose windows are measured [healthy]")
    p.add_argument("--plot", metavar="FILE.png", help="also draw each set's median envelope floor against the order "
                                                      "(floor_profile)")
    p.add_argument("--real-dir", default=str(REAL_DIR) if REAL_DIR.is_dir() else None,
                   help="real-data root of the manifests relative to it [default: ../shared/realdata beside the "
                        "repository where it exists, else ACBB_REAL_DATA]")
    args = p.parse_args(argv)
    if not args.data and not args.real:
        p.error("give at least one --data or --real")
    print(f"{args.label + ' windows of':44s} {'n':>6s}  " + "  ".join(f"{s + ' p10/50/90':>20s}" for s in STAT_NAMES))
    measure = stats_and_profile if args.plot else window_stats  # one read and one spectrum per window either way
    k = len(STAT_NAMES)
    found = {f"synthetic {d}": synthetic_healthy(d, args.split, real_dir=args.real_dir, label=args.label,
                                                 measure=measure) for d in args.data}
    found |= {f"real {spec.split('/')[-1]}": real_healthy(spec, real_dir=args.real_dir, label=args.label,
                                                          measure=measure) for spec in args.real}
    for name, values in found.items():
        print(summary_line(name, values[:, :k]))
    if args.plot:
        plot_profiles({name: values[:, k:] for name, values in found.items()}, args.plot, args.label)
        print(f"wrote {args.plot}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
