"""Sim-to-real on every development set, with one recipe: the trainer's defaults on grids that state the machine.

    python scripts/experiments/dev_sets.py [--real-dir ../shared/realdata] [--out out/dev_sets] [--seeds 1]
        [--set KEY=VALUE]

Three workflows (``acbb sim2real``), each generate -> train -> benchmark, synthetic data only:

- ``datasets/cwru.yaml`` (the CWRU drive-end bearing at 1730-1797 rpm, 12 kHz), scored on the CWRU 12 kHz
  drive-end set (all windows and the label-consistent subset of ``../shared/realdata/README.md``), the CWRU 48 kHz
  drive-end set (all windows and its label-consistent subset, ``datasets/real/README.md``) and the CWRU 12 kHz
  fan-end channel;
- ``datasets/mfpt.yaml`` (the MFPT rig's bearing at 1500 rpm, 48 828 Hz), scored on the MFPT inner- and outer-race
  recordings;
- ``datasets/hitsm_mfs.yaml`` (the my_machine template with the HIT-SM rig's defect sizes: a 6205 at 600-1200 rpm,
  51.2 kHz), scored on the HIT-SM MFS recordings, healthy / inner / outer race at every speed.

Prints one row per set (accuracy, macro-F1, mean recall per class, healthy recall, false-alarm rate, envelope
baseline, windows, size) and, over the five development sets (CWRU 12k DE, CWRU 48k, CWRU 12k FE, MFPT, HIT-SM
MFS), the mean accuracy and the mean recall per class, on all windows and on the label-consistent subsets, with
the worst set's false-alarm rate: a realism or training choice is kept only if it raises the mean without raising
any set's false alarms. A dataset already generated in ``OUT`` is reused (the generator resumes), so a second run
with other ``--set`` keys only retrains: ``--tag`` names the run folders so several recipes sit side by side;
``--rescore`` only benchmarks the runs already there. Sets whose recordings are absent are left out with a note.
``--targets SUMMARY.json ...`` trains nothing: it prints the false-alarm issue's targets (``TARGETS``) against
the summaries given (one column each, e.g. one per training seed), each figure marked met or short.
The summary ``OUT/dev_sets[-TAG].json`` keeps the rows of the other workflows from an earlier ``--only`` run of
the same tag and recipe, so ``--only mfpt``, ``--only hitsm`` then ``--only cwru`` print (and store) all five
sets and their means.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]

MANIFESTS = ROOT / "datasets" / "real"  # their paths are relative to the real-data root (--real-dir, passed on)
REAL_DIR = ROOT.parent / "shared" / "realdata"  # the development checkout's real-data root, beside the repository
WORKFLOWS = {  # grid -> the real sets its model is scored on: (name, --real spec)
    "cwru": ("datasets/cwru.yaml", [("CWRU 12k DE", "cwru:{real}/cwru"),
                                    ("CWRU 48k DE", f"manifest:{MANIFESTS / 'cwru48k_manifest.csv'}"),
                                    ("CWRU 12k FE", f"manifest:{MANIFESTS / 'cwru12k_fe_manifest.csv'}")]),
    "mfpt": ("datasets/mfpt.yaml", [("MFPT", f"manifest:{MANIFESTS / 'mfpt_manifest.csv'}")]),
    "hitsm": ("datasets/hitsm_mfs.yaml", [("HIT-SM MFS", f"manifest:{MANIFESTS / 'hitsm_mfs_manifest.csv'}")]),
}
# Which folder of the real-data root each set needs, to skip cleanly.
NEEDS = {"CWRU 12k DE": "cwru/12k_DE", "CWRU 48k DE": "cwru/48k_DE", "CWRU 12k FE": "cwru/12k_DE", "MFPT": "mfpt",
         "HIT-SM MFS": "hitsm_mfs"}
DEV_SETS = ("CWRU 12k DE", "CWRU 48k DE", "CWRU 12k FE", "MFPT", "HIT-SM MFS")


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


def rescore(out: Path, run_name: str, specs: list[str], healthy_prior: float | None, calibrated: bool = True,
            real_dir=None, decision_tag: str = "") -> dict:
    """Benchmark the trained run ``out/run_name`` on ``specs`` again, under the decision prior ``healthy_prior``;
    returns what ``sim2real`` returns (rows, seconds, synthetic test accuracy from its summary); ``real_dir`` is the
    manifests' real-data root. The reports go to the folders ``acbb sim2real`` uses, with ``decision_tag`` appended
    (``-prior-P``, ``-uncalibrated``: a decision other than the default), so that scoring a run under another
    decision never replaces the reports of its default one."""
    from acbb_sim.cli.workflow import _row, real_set_name
    from training.benchmark import benchmark

    tag = "" if run_name == "run" else f"-{run_name}"
    old = json.loads((out / f"summary{tag}.json").read_text())
    t0 = time.perf_counter()
    rows = []
    for k, spec in enumerate(specs, start=1):
        report = out / f"report-{k}-{real_set_name(spec)}{tag}{decision_tag}"
        rows.append(_row(k, spec, report, benchmark(out / run_name, spec, report, overwrite=True,
                                                    healthy_prior=healthy_prior, calibrated=calibrated,
                                                    real_dir=real_dir)))
    sec = time.perf_counter() - t0
    return {"rows": rows, "synthetic_test_accuracy": old["synthetic_test_accuracy"],
            "seconds": {"generate": 0.0, "train": 0.0, "benchmark": sec, "total": sec}}


def development_means(rows: list[dict]) -> list[str]:
    """The lines a choice is judged by: the mean accuracy and the mean recall per class (balanced accuracy) over
    the development sets (``DEV_SETS``), on all windows and with each set's label-consistent subset in its place
    where it has one, and the worst false-alarm rate of the sets with healthy windows. Empty where a set is missing.
    """
    by_set = {r["set"]: r for r in rows}
    if not all(name in by_set for name in DEV_SETS):
        return []
    n = len(DEV_SETS)
    lines = []
    for title, pick in (("all windows", lambda k: by_set[k]),
                        ("label-consistent", lambda k: by_set.get(k + " label-consistent", by_set[k]))):
        chosen = [pick(k) for k in DEV_SETS]
        acc = sum(r["accuracy"] for r in chosen) / n
        rec = [r.get("balanced_accuracy") for r in chosen]
        rec = f"{sum(rec) / n:9.3f}" if all(isinstance(v, float) for v in rec) else f"{'-':>9s}"
        alarms = [r["false_alarm_rate"] for r in chosen if r.get("false_alarm_rate") is not None]
        worst = f"{max(alarms):8.3f}" if alarms else f"{'-':>8s}"
        lines.append(f"{f'mean of the {n} sets, {title}':34s} {acc:9.3f} {'':9s} {rec} {'':8s} {worst} "
                     f"(the false-alarm figure: the worst set's)")
    return lines


# The targets a default model is held to (the false-alarm issue, restated 2026-12-23): (what, set, figure, at
# least (True) or at most (False), bound). A figure is a row key, "tau OR" / "tau IR" (size Kendall tau of a fault
# class) or "mean balanced" (the five sets' mean balanced accuracy, on all windows).
HEALTHY_SETS = ("CWRU 12k DE", "CWRU 48k DE", "CWRU 12k FE", "HIT-SM MFS")
TARGETS = (
    *[("false alarms", name, "false_alarm_rate", False, 0.05) for name in HEALTHY_SETS],
    *[("healthy recall", name, "healthy_recall", True, 0.95) for name in HEALTHY_SETS],
    ("accuracy", "HIT-SM MFS", "accuracy", True, 0.97),
    ("balanced accuracy", "HIT-SM MFS", "balanced_accuracy", True, 0.97),
    ("size tau, outer race", "HIT-SM MFS", "tau OR", True, 0.8),
    ("size tau, inner race", "HIT-SM MFS", "tau IR", True, 0.8),
    ("size MAE [mm]", "HIT-SM MFS", "size_mae_mm", False, 0.3),
    ("accuracy", "CWRU 12k DE label-consistent", "accuracy", True, 0.99),
    ("accuracy", "CWRU 48k DE label-consistent", "accuracy", True, 0.97),
    ("accuracy", "CWRU 12k FE label-consistent", "accuracy", True, 0.95),
    ("accuracy", "MFPT", "accuracy", True, 0.97),
    ("mean balanced accuracy", "the five sets", "mean balanced", True, 0.95),
)
TAU_CLASS = {"tau OR": "outer_race", "tau IR": "inner_race"}


def target_figure(rows: list[dict], name: str, figure: str) -> float | None:
    """One figure of a summary's rows for ``TARGETS``: None where the set or the figure is absent."""
    by_set = {r["set"]: r for r in rows}
    if figure == "mean balanced":
        values = [by_set[k].get("balanced_accuracy") if k in by_set else None for k in DEV_SETS]
        return None if any(v is None for v in values) else sum(values) / len(values)
    row = by_set.get(name)
    if row is None:
        return None
    if figure in TAU_CLASS:
        return (row.get("size_kendall_tau") or {}).get(TAU_CLASS[figure])
    return row.get(figure)


def mean_balanced_ceiling(rows: list[dict]) -> float | None:
    """The highest five-set mean balanced accuracy the labels allow: each set's balanced accuracy of a model right
    on every label-consistent window and on none of the windows whose recordings' spectra contradict their labels
    (``balanced_ceiling`` of the benchmark's subset scores), 1 for a set without such recordings. None where a set
    is missing or a summary predates the figure."""
    by_set = {r["set"]: r for r in rows}
    if not all(k in by_set for k in DEV_SETS):
        return None
    subsets = [by_set[k].get("label_consistent") for k in DEV_SETS]  # None: no recording outside the subset
    values = [1.0 if lc is None else lc.get("balanced_ceiling") for lc in subsets]
    return None if any(v is None for v in values) else sum(values) / len(values)


def _alarm_count(rows: list[dict], name: str, figure: str) -> str:
    """Beside a false-alarm figure: the windows it counts and its exact 95 % interval (windows taken as independent;
    ``training.evaluate.binomial_interval``), which show how far one window moves it; empty for other figures and
    for summaries written before the benchmark gave them."""
    row = {r["set"]: r for r in rows}.get(name) or {}
    k, n, iv = row.get("n_false_alarms"), row.get("n_healthy_windows"), row.get("false_alarm_interval")
    if figure != "false_alarm_rate" or None in (k, n, iv):
        return ""
    return f" ({k} of {n}; 95 % {iv[0]:.3f}-{iv[1]:.3f})"


def target_table(records: dict[str, dict]) -> list[str]:
    """Markdown lines: one row per target, one column per summary (``{column title: dev_sets summary}``), each
    figure with "met" or "short"; the last rows count the targets met per column and give the ceiling the labels
    set on the five-set mean balanced accuracy (``mean_balanced_ceiling``)."""
    titles = list(records)
    lines = [f"| target | {' | '.join(titles)} |", "|---|" + "---|" * len(titles)]
    met = dict.fromkeys(titles, 0)
    for what, name, figure, at_least, bound in TARGETS:
        cells = []
        for title in titles:
            v = target_figure(records[title]["rows"], name, figure)
            if v is None:
                cells.append("-")
                continue
            ok = v >= bound if at_least else v <= bound
            met[title] += ok
            cells.append(f"{v:.3f} {'met' if ok else 'short'}{_alarm_count(records[title]['rows'], name, figure)}")
        lines.append(f"| {name}: {what} {'>=' if at_least else '<='} {bound:g} | {' | '.join(cells)} |")
    lines.append(f"| targets met (of {len(TARGETS)}) | {' | '.join(str(met[t]) for t in titles)} |")
    ceilings = [mean_balanced_ceiling(records[t]["rows"]) for t in titles]
    lines.append("| the five sets: mean balanced accuracy's ceiling (labels their spectra contradict all missed) | "
                 + " | ".join("-" if c is None else f"{c:.3f}" for c in ceilings) + " |")
    return lines


def main(argv=None) -> int:
    from acbb_sim.cli.train import HEALTHY_PRIOR_DEFAULT, healthy_prior, key_value

    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--real-dir", default=str(REAL_DIR) if REAL_DIR.is_dir() else os.environ.get("ACBB_REAL_DATA",
                                                                                                   str(REAL_DIR)),
                   help="the real-data root, with cwru/, mfpt/ and hitsm_mfs/ (default ../shared/realdata beside "
                        "the repository where it exists, else ACBB_REAL_DATA, as the acbb commands read it); passed "
                        "to every manifest")
    p.add_argument("--out", default=str(ROOT / "out" / "dev_sets"), help="work folder (datasets are reused)")
    p.add_argument("--seeds", type=int, default=1, help="models per workflow (> 1: a seed ensemble) [1]")
    p.add_argument("--set", action="append", default=[], metavar="KEY=VALUE", help="training override")
    p.add_argument("--tag", default="", help="suffix of the run folders (to keep several recipes side by side)")
    p.add_argument("--only", choices=sorted(WORKFLOWS), help="run one workflow only")
    p.add_argument("--n-jobs", type=int, default=None, help="generator workers [all cores]")
    p.add_argument("--grid-dir", default=None,
                   help="take each workflow's grid from this folder (same file names) instead of datasets/: a "
                        "realism choice tried before it becomes the profile's")
    p.add_argument("--rescore", action="store_true",
                   help="benchmark the runs already in OUT again (the current scoring), without training; under "
                        "another decision (--healthy-prior, --uncalibrated) into report folders named by it")
    p.add_argument("--healthy-prior", type=healthy_prior, default=HEALTHY_PRIOR_DEFAULT, metavar="P",
                   help="the benchmarks' prior of a healthy bearing, or none (the training prior) [the default of "
                        "acbb benchmark]; another than the default is part of the recipe's name")
    p.add_argument("--uncalibrated", action="store_true",
                   help="with --rescore: score without the members' calibration temperatures")
    p.add_argument("--targets", nargs="+", metavar="SUMMARY", default=None,
                   help="train nothing: print the targets (TARGETS) against these summaries (OUT/dev_sets-TAG.json "
                        "files, one column each)")
    args = p.parse_args(argv)
    if args.targets:
        records = {}
        for path in args.targets:
            try:
                records[Path(path).stem.removeprefix("dev_sets-")] = json.loads(Path(path).read_text())
            except (OSError, ValueError) as e:
                p.error(f"--targets: {path}: not a dev_sets summary ({type(e).__name__})")
        print("\n".join(target_table(records)))
        return 0
    if args.uncalibrated and not args.rescore:
        p.error("--uncalibrated: only with --rescore (training always calibrates)")

    from acbb_sim.cli.workflow import sim2real

    prior = args.healthy_prior
    recipe = args.set + ([f"grid-dir={args.grid_dir}"] if args.grid_dir else []) \
        + ([f"healthy-prior={prior}"] if prior != HEALTHY_PRIOR_DEFAULT else []) \
        + (["uncalibrated"] if args.uncalibrated else [])
    # a decision other than the default names the summary and the rescored reports (never the default's)
    prior_tag = ("" if prior == HEALTHY_PRIOR_DEFAULT else f"-prior-{prior}") + ("-uncalibrated" if args.uncalibrated
                                                                                  else "")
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
        run_name = "run" + (f"-{args.tag}" if args.tag else "")
        if args.rescore:
            s = rescore(out, run_name, [spec for _, spec in present], prior, not args.uncalibrated, real_dir=real,
                        decision_tag=prior_tag)
        else:
            grid_path = Path(args.grid_dir) / Path(grid).name if args.grid_dir else ROOT / grid
            s = sim2real(grid_path, [spec for _, spec in present], out, n_seeds=args.seeds, overrides=overrides,
                         n_jobs=args.n_jobs, run_name=run_name, healthy_prior=prior, real_dir=real)
        seconds[name] = {**s["seconds"], "wall": time.perf_counter() - t0}
        for (label, _), r in zip(present, s["rows"], strict=True):
            rows.append({"set": label, "workflow": name, **r, "synthetic_test_accuracy": s["synthetic_test_accuracy"]})
            if r.get("label_consistent_accuracy") is not None:
                lc = r["label_consistent"]
                rows.append({"set": label + " label-consistent", "workflow": name,
                             "accuracy": r["label_consistent_accuracy"], "macro_f1": lc.get("macro_f1"),
                             "balanced_accuracy": lc.get("balanced_accuracy"),
                             "healthy_recall": lc.get("healthy_recall"), "false_alarm_rate": lc.get("false_alarm_rate"),
                             "per_class_recall": lc.get("per_class_recall"),
                             "baseline_envelope_accuracy": lc.get("baseline_envelope_accuracy"),
                             "n_windows": lc.get("n_windows")})
    out = Path(args.out) / f"dev_sets{'-' + args.tag if args.tag else ''}{prior_tag}.json"
    record = {"set": recipe, "seeds": args.seeds, "rows": rows, "seconds": seconds}
    if out.is_file():  # a run of the other workflow (--only) with the same tag and recipe: its rows are kept
        record = merge_record(json.loads(out.read_text()), record)
    rows = sorted(record["rows"], key=lambda r: list(WORKFLOWS).index(r["workflow"]))  # stable: sets in order

    print(f"\nrecipe: trainer defaults{' + ' + ', '.join(recipe) if recipe else ''}; "
          f"{'one run' if args.seeds == 1 else f'ensemble of {args.seeds} seeds'} per workflow (a run: one network "
          f"per envelope_whiten view)")
    print(f"{'set':34s} {'accuracy':>9s} {'macro-F1':>9s} {'mean rec.':>9s} {'healthy':>8s} {'f.alarm':>8s} "
          f"{'env.base':>9s} {'windows':>8s} {'size MAE':>9s} {'constant':>9s}  recall healthy / OR / IR / ball; "
          f"size tau OR / IR / ball")

    def fmt(v, w=9):
        return f"{v:{w}.3f}" if isinstance(v, float) else f"{'-':>{w}s}"

    for r in rows:
        recall = " / ".join("-" if v is None else f"{v:.2f}" for v in r["per_class_recall"].values()) \
            if r.get("per_class_recall") else ""
        tau = r.get("size_kendall_tau") or {}
        tau = "; tau " + " / ".join("-" if v is None else f"{v:.2f}" for v in tau.values()) \
            if any(v is not None for v in tau.values()) else ""
        print(f"{r['set']:34s} {fmt(r['accuracy'])} {fmt(r['macro_f1'])} {fmt(r.get('balanced_accuracy'))} "
              f"{fmt(r.get('healthy_recall'), 8)} {fmt(r.get('false_alarm_rate'), 8)} "
              f"{fmt(r['baseline_envelope_accuracy'])} "
              f"{r['n_windows'] if r['n_windows'] is not None else '-':>8} {fmt(r.get('size_mae_mm'))} "
              f"{fmt(r.get('size_mae_mm_constant'))}  {recall}{tau}")
    for line in development_means(rows):
        print(line)
    for name, sec in seconds.items():
        print(f"{name} workflow: generate {sec['generate']:.0f} s, train {sec['train']:.0f} s, benchmark "
              f"{sec['benchmark']:.0f} s, total {sec['total'] / 60:.1f} min")
    for name in WORKFLOWS:
        syn = next((r.get("synthetic_test_accuracy") for r in rows if r["workflow"] == name), None)
        if syn is not None:
            print(f"{name} synthetic test split: accuracy {syn:.3f}")
    out.write_text(json.dumps(record, indent=2))
    print(f"wrote {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
