"""Which shaft orders make a trained model call a real recording's windows what it calls them: occlusion of the
order axis, and the level of the lowest orders beside the synthetic classes'.

    python scripts/experiments/occlusion.py --model RUN --real SPEC [--label healthy] [--cls ball] [--called]
        [--data DATASET] [--real-dir DIR]

For every recording of ``--real`` with label ``--label`` (default healthy), the windows are scored as ``acbb
benchmark`` scores them (each member's calibrated logits, pooled, under the benchmark's healthy prior), and then
again with one span of the order axis (``WIDTH_ORDERS`` wide, in steps of half that) replaced in every member's
input by that window's median (its floor): the spans whose removal lowers the median probability of ``--cls``
(default ball) the most are the ones the call rests on (Zeiler & Fergus, "Visualizing and understanding
convolutional networks", ECCV 2014, occlusion sensitivity); with ``--called``, over only the windows called
``--cls`` (a healthy recording's false alarms), each named with its probability. Beside it, the low-order level of
the input of the first member: the mean of the bins below ``LOW_ORDERS`` (the DC bin left out) minus the median
above ``FLOOR_FROM_ORDERS`` orders, in the input's own units (log envelope spectrum), per recording; with
``--data``, the same per class over the synthetic test split of the dataset the model was trained on (its 10th /
50th / 90th percentiles).

Prints one block per recording and, with ``--data``, one line per class. Inference only: nothing is trained or
written.
"""

from __future__ import annotations

import argparse
import glob
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[2]
WIDTH_ORDERS = 0.5  # width of an occluded span [shaft orders]
LOW_ORDERS = 0.5  # the low-order band [shaft orders]
FLOOR_FROM_ORDERS = 1.0  # the floor is the median above this [shaft orders]
TOP = 6  # spans printed per recording


def _probabilities(models, temps, xs, labels, prior) -> np.ndarray:
    """The benchmark's decision probabilities of windows ``xs`` (one input array (B, C, L) per member)."""
    import torch

    from training.evaluate import HEALTHY_PRIOR, pool_members, shift_prior

    with torch.no_grad():
        logits = [m(torch.from_numpy(x))[0].numpy() / t for m, x, t in zip(models, xs, temps, strict=True)]
    return shift_prior(pool_members(logits), labels, HEALTHY_PRIOR, prior)


def low_order_level(x: np.ndarray, orders: np.ndarray) -> np.ndarray:
    """Per window of one member's input ``x`` (B, C, L) on the order axis ``orders`` (L,): the mean of channel 0
    below ``LOW_ORDERS`` (bin 0 left out) minus its median above ``FLOOR_FROM_ORDERS``; shape (B,)."""
    v = x[:, 0]
    low = (orders > 0) & (orders < LOW_ORDERS)
    return v[:, low].mean(axis=1) - np.median(v[:, orders >= FLOOR_FROM_ORDERS], axis=1)


def occlusion(models, temps, xs, labels, prior, orders, cls: int) -> list[tuple[float, float, float]]:
    """``(drop of the median probability of class cls, first order, last order)`` per occluded span, largest
    drop first."""
    p0 = _probabilities(models, temps, xs, labels, prior)[:, cls]
    step = orders[1] - orders[0]
    width = max(1, int(round(WIDTH_ORDERS / step)))
    out = []
    for s in range(0, len(orders) - width + 1, max(1, width // 2)):
        occluded = []
        for x in xs:
            x = x.copy()
            x[..., s:s + width] = np.median(x, axis=-1, keepdims=True)
            occluded.append(x)
        p = _probabilities(models, temps, occluded, labels, prior)[:, cls]
        out.append((float(np.median(p0 - p)), float(orders[s]), float(orders[s + width - 1] + step)))
    return sorted(out, reverse=True)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--model", required=True, help="a run folder or checkpoint (acbb benchmark --model)")
    ap.add_argument("--real", required=True, help="real recordings, as acbb benchmark --real")
    ap.add_argument("--label", default="healthy", help="the recordings' label to look at [healthy]")
    ap.add_argument("--cls", default="ball", help="the class whose probability is followed [ball]")
    ap.add_argument("--called", action="store_true",
                    help="occlude only the windows called --cls (e.g. a healthy recording's false alarms)")
    ap.add_argument("--data", help="the synthetic dataset the model was trained on: its test split's low-order "
                                   "level per class beside the recordings'")
    ap.add_argument("--real-dir", help="the real-data root of a '# root: data' manifest (or ACBB_REAL_DATA)")
    args = ap.parse_args(argv)

    import torch

    from acbb_sim.dataset.recordings import Recording, parse_real_spec
    from training.benchmark import _inputs, _load_members
    from training.evaluate import training_prior

    torch.set_num_threads(1)
    models, ckpt, members = _load_members(args.model)
    labels = list(ckpt["labels"])
    if args.cls not in labels:
        ap.error(f"--cls: must be one of {', '.join(labels)}, got {args.cls!r}")
    cls = labels.index(args.cls)
    prior = training_prior(ckpt, labels)
    temps = [float(c.get("temperature") or 1.0) for c in members]
    cfg = members[0]["config"]
    orders = np.arange(cfg["n_orders"]) * cfg["max_order"] / cfg["n_orders"]  # the input's order axis
    recs = [r for r in parse_real_spec(args.real, fs_hz=ckpt.get("train_fs_hz"), real_dir=args.real_dir)
            if r.label == args.label]
    if not recs:
        ap.error(f"--real: no recording labelled {args.label!r}")
    for rec in recs:
        xs, _ = _inputs(rec, members)
        p = _probabilities(models, temps, xs, labels, prior)
        sel = np.flatnonzero(p.argmax(1) == cls)  # the windows called cls
        print(f"{rec.name}: {len(p)} windows, {len(sel)} called {args.cls}, median p({args.cls}) "
              f"{np.median(p[:, cls]):.2f}; low-order level {np.median(low_order_level(xs[0], orders)):+.2f}")
        if args.called:
            if not len(sel):
                continue
            print(f"  windows called {args.cls}: " + ", ".join(f"{i} (p {p[i, cls]:.2f})" for i in sel))
            xs = [x[sel] for x in xs]
        spans = occlusion(models, temps, xs, labels, prior, orders, cls)[:TOP]
        print("  spans whose occlusion lowers it most: "
              + ", ".join(f"{a:.1f}-{b:.1f} orders {d:+.2f}" for d, a, b in spans))
    if args.data:
        import pyarrow.parquet as pq

        by_class: dict[str, list] = {}
        bearing = recs[0].bearing
        for f in sorted(glob.glob(str(Path(args.data) / "data" / "test-*.parquet"))):
            t = pq.read_table(f, columns=[*cfg["channels"][:1], "fault", "fs_hz", "speed_rpm", "status"])
            for r in t.to_pylist():
                if r["status"] != "ok":
                    continue
                sig = np.asarray(r[cfg["channels"][0]], float)
                row = Recording("synthetic", r["fault"], float(r["fs_hz"]), float(r["speed_rpm"]), bearing, sig)
                x, _ = _inputs(row, members[:1])
                by_class.setdefault(r["fault"], []).extend(low_order_level(x[0], orders))
        for fault in labels:
            v = by_class.get(fault)
            if v:
                q = np.percentile(v, [10, 50, 90])
                print(f"synthetic {fault}: low-order level {q[0]:+.2f} / {q[1]:+.2f} / {q[2]:+.2f} "
                      f"(10th / 50th / 90th percentile, {len(v)} windows)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
