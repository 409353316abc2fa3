"""How well the input's lowest orders tell a synthetic ball fault from a healthy bearing, per ``slow_am`` bound.

No fault line of a ball bearing lies below the cage order, so what the model input holds there (the slow wander of a
machine's level) is a cue a network should not learn a class from. This script measures that cue in a generated
dataset's rows as training would see them: each row (up to ``--rows`` per class of ``--split``, drawn at random) is
multiplied by the ``slow_am`` modulation of the trainer (``training.data.slow_modulation``, the row's own stream) at
each bound asked for, cut into the trainer's default windows and turned into its default input (the plain
envelope-order spectrum of ``training/configs/default.yaml``); the cue is ``occlusion.low_order_level`` (the input's
mean below half an order over its floor). Printed per bound: each class's median cue and the area under the ROC curve
of the cue for ball against healthy (0.5: the cue tells them apart no better than chance; above: more low-order energy
means ball; below: it means healthy).

    python scripts/experiments/low_order_cue.py --data out/devsh/cwru/dataset --slow-am 0 0.1 0.2
"""

from __future__ import annotations

import argparse
import glob
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
sys.path.insert(0, str(Path(__file__).resolve().parents[2]))

from occlusion import low_order_level  # noqa: E402

COLUMNS = ["accel_y_m_s2", "fault", "fs_hz", "speed_rpm", "sample_id"]


def cue_by_class(rows, spec, bound: float, seed: int) -> dict[str, np.ndarray]:
    """The low-order cue of every window of ``rows`` (a DataFrame of ``COLUMNS``) under ``slow_am`` ``bound``, per
    class: class -> (windows,)."""
    from training.data import LABELS, slow_modulation
    from training.features import order_axis

    orders = order_axis(spec.max_order, spec.n_orders)
    out = {}
    for fault in LABELS:
        levels = []
        for r in rows[rows.fault == fault].itertuples():
            sig = np.asarray(r.accel_y_m_s2, dtype=np.float64)
            if bound > 0:
                sig = sig * slow_modulation(len(sig), r.fs_hz, r.speed_rpm, bound, seed, int(r.sample_id))
            w = spec.cut(sig[None], r.fs_hz, r.speed_rpm)
            if len(w):
                levels.append(low_order_level(spec.inputs(w, np.full(len(w), r.fs_hz), np.full(len(w), r.speed_rpm)),
                                              orders))
        out[fault] = np.concatenate(levels) if levels else np.zeros(0)
    return out


def main(argv=None) -> int:
    import pandas as pd
    from sklearn.metrics import roc_auc_score

    from training.data import WindowSpec
    from training.train import load_config, window_options

    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--data", required=True, help="a generated dataset folder")
    p.add_argument("--slow-am", type=float, nargs="+", default=[0.0, 0.1, 0.2], help="bounds to try [0 0.1 0.2]")
    p.add_argument("--rows", type=int, default=80, help="rows per class, drawn at random [80]")
    p.add_argument("--split", default="train", help="the split whose rows are read [train]")
    p.add_argument("--seed", type=int, default=0, help="the training seed (the modulation's stream) [0]")
    args = p.parse_args(argv)
    files = sorted(glob.glob(str(Path(args.data) / "data" / f"{args.split}-*.parquet")))
    if not files:
        p.error(f"--data: no {args.split} shards under {args.data}/data")
    rows = pd.concat([pd.read_parquet(f, columns=COLUMNS) for f in files], ignore_index=True)
    rng = np.random.default_rng(0)
    keep = [np.sort(rng.permutation(np.flatnonzero(rows.fault.to_numpy() == f))[:args.rows])
            for f in sorted(set(rows.fault))]
    rows = rows.iloc[np.concatenate(keep)]
    spec = WindowSpec(**window_options(load_config(None, {"data": args.data, "out": "unused"})))
    for bound in args.slow_am:
        cue = cue_by_class(rows, spec, bound, args.seed)
        h, b = cue["healthy"], cue["ball"]
        auc = (roc_auc_score(np.r_[np.zeros(len(h)), np.ones(len(b))], np.r_[h, b]) if len(h) and len(b)
               else float("nan"))
        medians = ", ".join(f"{c} {np.median(v):+.2f}" if len(v) else f"{c} -" for c, v in cue.items())
        print(f"slow_am {bound:g}: median low-order level {medians}; ball against healthy AUC {auc:.3f} "
              f"({len(h)} and {len(b)} windows)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
