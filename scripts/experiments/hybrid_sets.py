"""Hybrid against synthetic-only on CWRU: the same recipe and seed, with and without measured healthy background.

    python scripts/experiments/hybrid_sets.py [--real-dir ../shared/realdata] [--out out/hybrid_sets] [--seeds 1]
        [--set KEY=VALUE] [--tag T] [--only synthetic|hybrid_de|hybrid_fe]

Three workflows (``acbb sim2real``), each generate -> train (the trainer's defaults) -> benchmark:

- ``synthetic``: ``datasets/cwru.yaml`` (synthetic only), scored on both held-out sets below;
- ``hybrid_de``: ``datasets/cwru_hybrid.yaml`` (the same grid laid on the first half of the healthy CWRU file's
  drive-end channel), scored on the drive-end held-out set;
- ``hybrid_fe``: ``datasets/cwru_fe_hybrid.yaml`` (the first half of its fan-end channel), scored on the fan-end
  held-out set.

The held-out sets (``datasets/real/cwru12k_{de,fe}_heldout_manifest.csv``) are the 36 fault recordings and the
second half (2.541 s to the end) of ``normal/normal_0_97.mat``: the hybrid protocol (docs/hybrid.md), in which
the first half is background and only the second half is scored. Prints accuracy, macro-F1, the label-consistent
subset and the envelope baseline per set and workflow, the healthy windows scored, and the time of each stage.
A dataset already in ``OUT`` is reused (the generator resumes).
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
MANIFESTS = ROOT / "datasets" / "real"  # their paths are relative to the real-data root (--real-dir, passed on)
REAL_DIR = ROOT.parent / "shared" / "realdata"  # the development checkout's real-data root, beside the repository
DE = ("CWRU 12k DE held-out", f"manifest:{MANIFESTS / 'cwru12k_de_heldout_manifest.csv'}")
FE = ("CWRU 12k FE held-out", f"manifest:{MANIFESTS / 'cwru12k_fe_heldout_manifest.csv'}")
WORKFLOWS = {  # name -> (grid, the sets its model is scored on)
    "synthetic": ("datasets/cwru.yaml", [DE, FE]),
    "hybrid_de": ("datasets/cwru_hybrid.yaml", [DE]),
    "hybrid_fe": ("datasets/cwru_fe_hybrid.yaml", [FE]),
}


def _healthy_windows(report: str) -> int:
    m = json.loads((Path(report) / "metrics.json").read_text())
    return sum(r["n_windows"] for r in m["per_recording"] if r["label"] == "healthy")


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--real-dir", default=str(REAL_DIR),
                   help="the real-data root, with cwru/ (default ../shared/realdata beside the repository); passed to "
                        "the grids' background manifests and the held-out manifests")
    p.add_argument("--out", default=str(ROOT / "out" / "hybrid_sets"), help="work folder (datasets are reused)")
    p.add_argument("--seeds", type=int, default=1, help="models per workflow (> 1: a seed ensemble) [1]")
    p.add_argument("--set", action="append", default=[], metavar="KEY=VALUE", help="training override")
    p.add_argument("--tag", default="", help="suffix of the run folders")
    p.add_argument("--only", choices=sorted(WORKFLOWS), action="append", help="run these workflows only")
    p.add_argument("--n-jobs", type=int, default=None, help="generator workers [all cores]")
    args = p.parse_args(argv)
    if not (Path(args.real_dir) / "cwru" / "12k_DE").is_dir():
        print(f"note: {Path(args.real_dir) / 'cwru' / '12k_DE'} not found: nothing to score", file=sys.stderr)
        return 0

    from acbb_sim.cli.train import key_value
    from acbb_sim.cli.workflow import sim2real

    overrides = dict(key_value(s) for s in args.set)
    results, seconds = {}, {}
    for name, (grid, sets) in WORKFLOWS.items():
        if args.only and name not in args.only:
            continue
        t0 = time.perf_counter()
        s = sim2real(ROOT / grid, [spec for _, spec in sets], Path(args.out) / name, n_seeds=args.seeds,
                     overrides=overrides, n_jobs=args.n_jobs, run_name="run" + (f"-{args.tag}" if args.tag else ""),
                     real_dir=args.real_dir)
        seconds[name] = {**s["seconds"], "wall": time.perf_counter() - t0,
                         "synthetic_test_accuracy": s["synthetic_test_accuracy"]}
        for (label, _), r in zip(sets, s["rows"], strict=True):
            results[(name, label)] = r | {"healthy_windows": _healthy_windows(r["report"])}

    def fmt(v):
        return f"{v:.3f}" if isinstance(v, float) else "-"

    print(f"\nrecipe: trainer defaults{' + ' + ', '.join(args.set) if args.set else ''}; "
          f"{'one run' if args.seeds == 1 else f'ensemble of {args.seeds} seeds'} per workflow (a run: one network "
          f"per envelope_whiten view)")
    print(f"{'set':22s} {'workflow':10s} {'accuracy':>9s} {'macro-F1':>9s} {'consistent':>10s} {'env.base':>9s} "
          f"{'windows':>8s} {'healthy':>8s}  recall healthy / OR / IR / ball")
    for (name, label), r in sorted(results.items(), key=lambda kv: (kv[0][1], kv[0][0])):
        recall = " / ".join(f"{v:.2f}" for v in r["per_class_recall"].values())
        print(f"{label:22s} {name:10s} {fmt(r['accuracy']):>9s} {fmt(r['macro_f1']):>9s} "
              f"{fmt(r['label_consistent_accuracy']):>10s} {fmt(r['baseline_envelope_accuracy']):>9s} "
              f"{r['n_windows']:>8d} {r['healthy_windows']:>8d}  {recall}")
    for name, sec in seconds.items():
        print(f"{name}: generate {sec['generate']:.0f} s, train {sec['train']:.0f} s, "
              f"benchmark {sec['benchmark']:.0f} s, total {sec['total'] / 60:.1f} min; "
              f"synthetic test split {sec['synthetic_test_accuracy']:.3f}")
    out = Path(args.out) / f"hybrid_sets{'-' + args.tag if args.tag else ''}.json"
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps({"set": args.set, "seeds": args.seeds, "seconds": seconds,
                               "rows": [{"workflow": n, "set": lab, **r} for (n, lab), r in results.items()]},
                              indent=2))
    print(f"wrote {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
