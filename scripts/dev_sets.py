"""Sim-to-real on every development set, with one recipe: the trainer's defaults on grids that state the machine.

    python scripts/dev_sets.py [--real-dir ../shared/realdata] [--out out/dev_sets] [--seeds 1] [--set KEY=VALUE]

Two workflows (``acbb sim2real``), each generate -> train -> benchmark, synthetic data only:

- ``datasets/cwru.yaml`` (the CWRU drive-end bearing at 1730-1797 rpm, 12 kHz), scored on the CWRU 12 kHz
  drive-end set (all windows and the label-consistent subset of ``../shared/realdata/README.md``), the CWRU 48 kHz
  drive-end set and the CWRU 12 kHz fan-end channel;
- ``datasets/mfpt.yaml`` (the MFPT rig's bearing at 1500 rpm, 48 828 Hz), scored on the MFPT inner- and outer-race
  recordings.

Prints one row per set (accuracy, macro-F1, envelope baseline, windows) and the mean accuracy over the four
development sets (CWRU 12k DE all windows, CWRU 48k, CWRU 12k FE, MFPT): the number a realism or training choice
must raise to be kept. A dataset already generated in ``OUT`` is reused (the generator resumes), so a second run
with other ``--set`` keys only retrains: ``--tag`` names the run folders so several recipes sit side by side.
Sets whose recordings are absent are left out with a note. The summary ``OUT/dev_sets[-TAG].json`` keeps the
rows of the other workflow from an earlier ``--only`` run of the same tag and recipe, so ``--only mfpt`` then
``--only cwru`` print (and store) all four sets and their mean.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

MANIFESTS = ROOT / "datasets" / "real"  # their paths point into ../shared/realdata beside the repository
WORKFLOWS = {  # grid -> the real sets its model is scored on: (name, --real spec)
    "cwru": ("datasets/cwru.yaml", [("CWRU 12k DE", "cwru:{real}/cwru"),
                                    ("CWRU 48k DE", f"manifest:{MANIFESTS / 'cwru48k_manifest.csv'}"),
                                    ("CWRU 12k FE", f"manifest:{MANIFESTS / 'cwru12k_fe_manifest.csv'}")]),
    "mfpt": ("datasets/mfpt.yaml", [("MFPT", f"manifest:{MANIFESTS / 'mfpt_manifest.csv'}")]),
}
# The manifests point into ../shared/realdata beside the repository; which folder each needs, to skip cleanly.
NEEDS = {"CWRU 12k DE": "cwru/12k_DE", "CWRU 48k DE": "cwru/48k_DE", "CWRU 12k FE": "cwru/12k_DE", "MFPT": "mfpt"}
DEV_SETS = ("CWRU 12k DE", "CWRU 48k DE", "CWRU 12k FE", "MFPT")


def merge_record(old: dict, new: dict) -> dict:
    """The summary of this run (``new``) with the rows of the workflows it did not run taken from an earlier run of
    the same tag (``old``), when both used the same recipe (``--set`` keys and seeds); otherwise ``new`` alone, with
    a note. So ``--only mfpt`` then ``--only cwru`` leave one file holding all four development sets."""
    if (old.get("set"), old.get("seeds")) != (new["set"], new["seeds"]):
        print(f"note: the earlier summary of this tag used another recipe ({old.get('set')}, seeds "
              f"{old.get('seeds')}); it is replaced", file=sys.stderr)
        return new
    ran = set(new["seconds"])
    kept = [r for r in old.get("rows", []) if r.get("workflow") is not None and r["workflow"] not in ran]
    seconds = {k: v for k, v in old.get("seconds", {}).items() if k not in ran} | new["seconds"]
    return {**new, "rows": kept + new["rows"], "seconds": seconds}


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--real-dir", default=str(ROOT.parent / "shared" / "realdata"),
                   help="folder with cwru/ and mfpt/ (default ../shared/realdata)")
    p.add_argument("--out", default=str(ROOT / "out" / "dev_sets"), help="work folder (datasets are reused)")
    p.add_argument("--seeds", type=int, default=1, help="models per workflow (> 1: a seed ensemble) [1]")
    p.add_argument("--set", action="append", default=[], metavar="KEY=VALUE", help="training override")
    p.add_argument("--tag", default="", help="suffix of the run folders (to keep several recipes side by side)")
    p.add_argument("--only", choices=sorted(WORKFLOWS), help="run one workflow only")
    p.add_argument("--n-jobs", type=int, default=None, help="generator workers [all cores]")
    args = p.parse_args(argv)

    from training.cli import key_value
    from training.workflow import sim2real

    real = Path(args.real_dir)
    overrides = dict(key_value(s) for s in args.set)
    rows, seconds = [], {}
    for name, (grid, sets) in WORKFLOWS.items():
        if args.only and name != args.only:
            continue
        present = [(label, spec.format(real=real)) for label, spec in sets if (real / NEEDS[label]).is_dir()]
        for label, _ in sets:
            if not (real / NEEDS[label]).is_dir():
                print(f"note: {label}: {real / NEEDS[label]} not found; left out", file=sys.stderr)
        if not present:
            continue
        out = Path(args.out) / name
        t0 = time.perf_counter()
        s = sim2real(ROOT / grid, [spec for _, spec in present], out, n_seeds=args.seeds, overrides=overrides,
                     n_jobs=args.n_jobs, run_name="run" + (f"-{args.tag}" if args.tag else ""))
        seconds[name] = {**s["seconds"], "wall": time.perf_counter() - t0}
        for (label, _), r in zip(present, s["rows"], strict=True):
            rows.append({"set": label, "workflow": name, **r, "synthetic_test_accuracy": s["synthetic_test_accuracy"]})
            if r.get("label_consistent_accuracy") is not None:
                rows.append({"set": label + " label-consistent", "workflow": name,
                             "accuracy": r["label_consistent_accuracy"], "macro_f1": None,
                             "baseline_envelope_accuracy": None, "n_windows": None})
    out = Path(args.out) / f"dev_sets{'-' + args.tag if args.tag else ''}.json"
    record = {"set": args.set, "seeds": args.seeds, "rows": rows, "seconds": seconds}
    if out.is_file():  # a run of the other workflow (--only) with the same tag and recipe: its rows are kept
        record = merge_record(json.loads(out.read_text()), record)
    rows = sorted(record["rows"], key=lambda r: list(WORKFLOWS).index(r["workflow"]))  # stable: sets in order

    print(f"\nrecipe: trainer defaults{' + ' + ', '.join(args.set) if args.set else ''}; "
          f"{'one run' if args.seeds == 1 else f'ensemble of {args.seeds} seeds'} per workflow (a run: one network "
          f"per envelope_whiten view)")
    print(f"{'set':34s} {'accuracy':>9s} {'macro-F1':>9s} {'mean rec.':>9s} {'env.base':>9s} {'windows':>8s} "
          f"{'size MAE':>9s} {'constant':>9s}  recall healthy / OR / IR / ball")

    def fmt(v):
        return f"{v:9.3f}" if isinstance(v, float) else f"{'-':>9s}"

    for r in rows:
        recall = " / ".join(f"{v:.2f}" for v in r["per_class_recall"].values()) if r.get("per_class_recall") else ""
        print(f"{r['set']:34s} {fmt(r['accuracy'])} {fmt(r['macro_f1'])} {fmt(r.get('balanced_accuracy'))} "
              f"{fmt(r['baseline_envelope_accuracy'])} "
              f"{r['n_windows'] if r['n_windows'] is not None else '-':>8} {fmt(r.get('size_mae_mm'))} "
              f"{fmt(r.get('size_mae_mm_constant'))}  {recall}")
    dev = [r["accuracy"] for r in rows if r["set"] in DEV_SETS]
    if len(dev) == len(DEV_SETS):
        print(f"{'mean over the four development sets':34s} {sum(dev) / len(dev):9.3f}")
        # the prior-free check beside it: a choice that gains accuracy only by calling the sets' rare healthy
        # windows faulty loses here (docs/experiments.md, session 19: unweighted classes)
        rec = [r.get("balanced_accuracy") for r in rows if r["set"] in DEV_SETS]
        if all(isinstance(v, float) for v in rec):
            print(f"{'  the same, mean recall per class':34s} {'':9s} {'':9s} {sum(rec) / len(rec):9.3f}")
    for name, sec in seconds.items():
        print(f"{name} workflow: generate {sec['generate']:.0f} s, train {sec['train']:.0f} s, benchmark "
              f"{sec['benchmark']:.0f} s, total {sec['total'] / 60:.1f} min")
    for name in seconds:
        syn = next((r["synthetic_test_accuracy"] for r in rows
                    if r["set"].startswith("CWRU" if name == "cwru" else "MFPT")), None)
        print(f"{name} synthetic test split: accuracy {syn:.3f}")
    out.write_text(json.dumps(record, indent=2))
    print(f"wrote {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
