"""Per-class RMS levels of a generated dataset: can a single RMS threshold tell a class from the rest?

    python scripts/experiments/class_levels.py out/quick [--markdown]

Prints, for the first signal column, the RMS quantiles [m/s^2] of every class (all rows, then per nominal speed)
and, per class, the best balanced accuracy of one RMS threshold against all other rows (0.5: chance; 1: the class
is separable by level alone). ``--markdown`` prints the table of ``docs/grid.md`` ("The quick grid") instead: per
class, its rows, the 5 / 50 / 95 % RMS quantiles per nominal speed and over all, and that balanced accuracy, with the
stamp line (``tests/test_docs.py``) naming the grid fingerprint the dataset was generated under.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np
import pyarrow.parquet as pq

from acbb_sim.dataset.simulate import FAULTS

QUANTILES = (0.0, 0.05, 0.25, 0.5, 0.75, 0.95, 1.0)


def best_threshold_accuracy(rms: np.ndarray, member: np.ndarray) -> float:
    """The largest balanced accuracy of ``rms > t`` or ``rms < t`` for ``member`` over all thresholds t."""
    best = 0.5
    for t in np.unique(rms):
        above = rms > t
        for pred in (above, ~above):
            best = max(best, 0.5 * (pred[member].mean() + (~pred[~member]).mean()))
    return float(best)


def _q(x: np.ndarray) -> str:
    return " / ".join(f"{v:.3g}" for v in np.quantile(x, (0.05, 0.5, 0.95)))


def markdown_table(data: Path, fault, speed, rms, faults) -> str:
    """The docs table of the dataset in ``data`` and the stamp line of the grid it was generated from."""
    import json

    info = json.loads((data / "dataset_info.json").read_text())
    speeds = sorted(set(speed))
    lines = [f"<!-- from-data: grid=datasets/{info['dataset_id']}.yaml fingerprint={info['grid_sha256'][:12]} -->",
             "| class | rows | " + " | ".join(f"{s:,.0f} rpm".replace(",", " ") for s in speeds)
             + " | all | RMS-threshold balanced accuracy vs rest |",
             "|---" * (len(speeds) + 4) + "|"]
    for f in faults:
        m = fault == f
        lines.append(f"| {f} | {m.sum()} | " + " | ".join(_q(rms[m & (speed == s)]) for s in speeds)
                     + f" | {_q(rms[m])} | {best_threshold_accuracy(rms, m):.3f} |")
    return "\n".join(lines)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("data", help="dataset folder (generate-dataset --out)")
    ap.add_argument("--channel", default="accel_y_m_s2")
    ap.add_argument("--markdown", action="store_true", help="the docs table (5 / 50 / 95 %% quantiles) and its stamp")
    args = ap.parse_args(argv)
    t = pq.read_table(Path(args.data) / "data", columns=["fault", "nominal_speed_rpm", args.channel])
    fault = np.array(t["fault"].to_pylist())
    speed = np.array(t["nominal_speed_rpm"].to_pylist())
    rms = np.array([np.std(np.asarray(x, dtype=np.float64)) for x in t[args.channel].to_pylist()])
    faults = [f for f in FAULTS if f in set(fault)]
    if args.markdown:
        print(markdown_table(Path(args.data), fault, speed, rms, faults))
        return 0
    print(f"RMS of {args.channel} [m/s^2], quantiles {', '.join(f'{q:g}' for q in QUANTILES)}")
    for label, keep in [("all speeds", np.ones(len(rms), bool))] + [
            (f"{s:g} rpm", speed == s) for s in sorted(set(speed))]:
        print(label)
        for f in faults:
            m = keep & (fault == f)
            print(f"  {f:11s} {m.sum():5d} " + " ".join(f"{v:9.3g}" for v in np.quantile(rms[m], QUANTILES)))
    for f in faults:
        print(f"best RMS-threshold balanced accuracy, {f} vs rest: {best_threshold_accuracy(rms, fault == f):.3f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
