"""Per-class RMS levels of a generated dataset: can a single RMS threshold tell a class from the rest?

    python scripts/experiments/class_levels.py out/quick [--markdown]

Prints, for the first signal column, the RMS quantiles [m/s^2] of every class (all rows, then per nominal speed)
and, per class, the best balanced accuracy of one RMS threshold against all other rows (0.5: chance; 1: the class
is separable by level alone). ``--markdown`` prints the table of ``docs/grid.md`` ("The quick grid") instead: per
class, its rows, the 5 / 50 / 95 % RMS quantiles per nominal speed and over all, and that balanced accuracy, with the
stamp line (``tests/test_docs.py``) naming the grid fingerprint the dataset was generated under. ``--over-floor``
prints instead, per class, the bearing signal's power over the absolute noise floor [dB] (``over_floor_db``, from
each row's RMS and its ``snr_db``, ``noise_rms_m_s2`` and ``gain_error`` columns) and the share of rows more than
10 dB under it: how many fault rows are labelled a fault while their fault is buried.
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


def over_floor_db(rms, snr_db, floor_rms, gain_error) -> np.ndarray:
    """The bearing signal's power over the absolute floor's, 10 log10(S / F^2) [dB], per row (arrays, shape (R,)).

    A row is recorded as (1 + g) (a + n + f m): the bearing signal a of power S, noise n at ``snr_db`` below it
    (power S 10^(-snr/10)), the floor f of RMS F = ``noise_rms_m_s2`` times the mains and tone modulation m, and the
    gain error g (``acbb_sim.dataset.simulate``). So its power P = (1 + g)^2 (S (1 + 10^(-snr/10)) + F^2 E[m^2]),
    and S = (P / (1 + g)^2 - F^2) / (1 + 10^(-snr/10)), taking E[m^2] = 1: a modulation of depth d adds d^2 / 2 to
    the floor's power (at most 0.18 at the standard profile's mains depth 0.6, so S is read low by at most
    0.18 F^2). Rows without a floor (F = 0) are +inf; an S at or under 0 is clipped to 1e-12 F^2 (-120 dB).
    """
    rms, snr, floor, g = (np.asarray(v, dtype=np.float64) for v in (rms, snr_db, floor_rms, gain_error))
    with np.errstate(divide="ignore", invalid="ignore"):
        s = ((rms / (1.0 + g)) ** 2 - floor**2) / (1.0 + 10.0 ** (-snr / 10.0))
        return np.where(floor > 0, 10.0 * np.log10(np.maximum(s, 1e-12 * floor**2) / floor**2), np.inf)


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
    ap.add_argument("--over-floor", action="store_true",
                    help="the bearing signal's power over the absolute floor per class [dB], and the rows 10 dB under")
    args = ap.parse_args(argv)
    extra = ["snr_db", "noise_rms_m_s2", "gain_error"] if args.over_floor else []
    t = pq.read_table(Path(args.data) / "data", columns=["fault", "nominal_speed_rpm", args.channel, *extra])
    fault = np.array(t["fault"].to_pylist())
    speed = np.array(t["nominal_speed_rpm"].to_pylist())
    rms = np.array([np.std(np.asarray(x, dtype=np.float64)) for x in t[args.channel].to_pylist()])
    faults = [f for f in FAULTS if f in set(fault)]
    if args.over_floor:
        db = over_floor_db(rms, *(np.array(t[c].to_pylist(), dtype=np.float64) for c in extra))
        print(f"bearing signal over the absolute floor [dB] ({args.channel}), quantiles 0.1, 0.25, 0.5, 0.75, 0.9; "
              "share of rows more than 10 dB under the floor")
        for f in faults:
            m = fault == f
            q = np.quantile(db[m], (0.1, 0.25, 0.5, 0.75, 0.9))
            print(f"  {f:11s} {m.sum():5d} " + " ".join(f"{v:7.1f}" for v in q) + f"   {np.mean(db[m] < -10):.2f}")
        return 0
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
