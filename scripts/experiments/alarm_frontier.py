"""What each false alarm removed costs: recipes' five-set mean balanced accuracy against their false alarms.

A choice is kept when it raises the mean balanced accuracy over the five development sets without raising any set's
false-alarm rate (docs/experiments.md, "How the results are measured"). This script reads the summaries that
``scripts/experiments/dev_sets.py`` writes (``OUT/dev_sets-TAG.json``), grouped by recipe, and for each summary takes:

- ``mean``: the five sets' mean balanced accuracy on all windows (``dev_sets.target_figure``, "mean balanced");
- ``alarms``: the healthy windows called faulty, summed over the sets that hold healthy windows
  (``dev_sets.HEALTHY_SETS``: 30 + 30 + 30 + 45 windows), and per set;
- ``ball``: the mean ball recall of the three CWRU sets (the class every lever that removes a false alarm has paid
  with so far).

Each recipe is compared seed by seed with the reference recipe (the first ``--recipe``; a summary's seed is its
``seed=S`` entry, 0 where it has none): the mean's change over the seeds both ran, and whether any set's false
alarms rise on any of those seeds, which together give the rule's verdict. ``--plot FILE.png`` draws every summary as
a point (summed false alarms, mean) and each recipe's mean over its seeds as a larger one, with the reference's lines:
a recipe the rule keeps lies above its horizontal line and at or left of its vertical one.

    python scripts/experiments/alarm_frontier.py --recipe "the defaults" out/devsh/dev_sets-sh.json
        out/devsh/dev_sets-shs1.json --recipe "healthy prior 0.6" out/devsh/dev_sets-sh-prior-0.6.json
        out/devsh/dev_sets-shs1-prior-0.6.json --plot frontier.png

Nothing is trained or scored here: the figures are those the summaries hold.
"""

from __future__ import annotations

import argparse
import functools
import json
import sys
from pathlib import Path

CWRU_SETS = ("CWRU 12k DE", "CWRU 48k DE", "CWRU 12k FE")


@functools.cache
def _dev_sets():
    """The figures' definitions, from the script beside this one (so the two cannot drift)."""
    import importlib.util

    spec = importlib.util.spec_from_file_location("dev_sets", Path(__file__).with_name("dev_sets.py"))
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def summary_seed(summary: dict) -> int:
    """A summary's training seed: its recipe's ``seed=S`` entry, 0 (the trainer's default) where it has none."""
    for item in summary.get("set", []):
        key, _, value = item.partition("=")
        if key.strip() == "seed":
            return int(value)
    return 0


def alarm_counts(summary: dict, healthy_windows: dict[str, int]) -> dict[str, int]:
    """The healthy windows called faulty in each set of ``HEALTHY_SETS``: a row's ``n_false_alarms``, or for a
    summary written before the benchmark counted them, its rate times the set's healthy windows
    (``healthy_windows``: set -> count, from any summary that has them)."""
    by_set = {r["set"]: r for r in summary["rows"]}
    out = {}
    for name in _dev_sets().HEALTHY_SETS:
        row = by_set.get(name)
        if row is None:
            raise ValueError(f"the summary has no row for {name}")
        if row.get("n_false_alarms") is not None:
            out[name] = int(row["n_false_alarms"])
        elif name in healthy_windows and row.get("false_alarm_rate") is not None:
            out[name] = round(row["false_alarm_rate"] * healthy_windows[name])
        else:
            raise ValueError(f"{name}: neither a false-alarm count nor a rate and window count to make one")
    return out


def summary_point(summary: dict, healthy_windows: dict[str, int]) -> dict:
    """One summary's figures: ``seed``, ``mean`` (five-set mean balanced accuracy), ``alarms`` (per set),
    ``alarms_total`` and ``ball`` (mean CWRU ball recall; None where a set lacks it)."""
    mean = _dev_sets().target_figure(summary["rows"], "the five sets", "mean balanced")
    if mean is None:
        raise ValueError("the summary lacks one of the five development sets")
    counts = alarm_counts(summary, healthy_windows)
    by_set = {r["set"]: r for r in summary["rows"]}
    balls = [(by_set.get(k, {}).get("per_class_recall") or {}).get("ball") for k in CWRU_SETS]
    return {"seed": summary_seed(summary), "mean": mean, "alarms": counts, "alarms_total": sum(counts.values()),
            "ball": None if None in balls else sum(balls) / len(balls)}


def verdict(points: list[dict], reference: list[dict]) -> dict:
    """The rule, seed by seed against the reference: ``seeds`` compared, ``mean_change`` (the mean over those seeds
    of the five-set mean's change), ``raised`` (the sets whose false alarms rise on some seed, with the seed) and
    ``kept`` (the mean rises and no set's false alarms do). None figures where no seed is shared."""
    ref = {p["seed"]: p for p in reference}
    shared = [p for p in points if p["seed"] in ref]
    if not shared:
        return {"seeds": [], "mean_change": None, "raised": [], "kept": None}
    change = sum(p["mean"] - ref[p["seed"]]["mean"] for p in shared) / len(shared)
    raised = [f"{name} (seed {p['seed']}: {ref[p['seed']]['alarms'][name]} -> {k})" for p in shared
              for name, k in p["alarms"].items() if k > ref[p["seed"]]["alarms"][name]]
    return {"seeds": [p["seed"] for p in shared], "mean_change": change, "raised": raised,
            "kept": change > 0 and not raised}


def frontier_table(recipes: dict[str, list[dict]]) -> list[str]:
    """Markdown lines, one row per recipe: its seeds, the five-set mean (mean and range over its seeds), the false
    alarms summed over the sets with healthy windows (per seed), HIT-SM MFS's, the CWRU ball recall, and the rule's
    verdict against the first recipe."""
    names = list(recipes)
    ref = recipes[names[0]]
    n_healthy = len(_dev_sets().HEALTHY_SETS)
    lines = [f"| recipe | seeds | five-set mean balanced accuracy | false alarms, {n_healthy} sets summed (per seed) "
             f"| HIT-SM MFS false alarms | CWRU ball recall | against {names[0]}: mean change, false alarms raised "
             f"| kept by the rule |", "|---|---|---|---|---|---|---|---|"]
    for name in names:
        pts = sorted(recipes[name], key=lambda p: p["seed"])
        means = [p["mean"] for p in pts]
        spread = f"{sum(means) / len(means):.3f}" + (f" ({min(means):.3f}-{max(means):.3f})" if len(pts) > 1 else "")
        balls = [p["ball"] for p in pts if p["ball"] is not None]
        ball = f"{sum(balls) / len(balls):.2f}" if balls else "-"
        if name == names[0]:
            against, kept = "(the reference)", "-"
        else:
            v = verdict(pts, ref)
            if v["mean_change"] is None:
                against, kept = "no seed in common", "-"
            else:
                against = f"{v['mean_change']:+.3f} over seeds {', '.join(map(str, v['seeds']))}; " + (
                    "; ".join(v["raised"]) if v["raised"] else "none raised")
                kept = "yes" if v["kept"] else "no"
        lines.append(f"| {name} | {', '.join(str(p['seed']) for p in pts)} | {spread} | "
                     f"{', '.join(str(p['alarms_total']) for p in pts)} | "
                     f"{', '.join(str(p['alarms']['HIT-SM MFS']) for p in pts)} | {ball} | {against} | {kept} |")
    return lines


def frontier_figure(recipes: dict[str, list[dict]], path, total_windows: int) -> None:
    """Every summary as a small point (false alarms summed over the sets with healthy windows, five-set mean),
    each recipe's mean over its seeds as a large one, labelled; the reference's (first recipe's) mean as dashed
    lines."""
    import matplotlib
    from matplotlib.figure import Figure  # not pyplot: the caller's backend stays as it is

    fig = Figure(figsize=(9, 6.2))
    ax = fig.subplots()
    names = list(recipes)
    colours = [c for i, c in enumerate(matplotlib.colormaps["tab20"].colors) if i not in (14, 15)]  # no greys
    for k, name in enumerate(names):
        pts = recipes[name]
        x = [p["alarms_total"] for p in pts]
        y = [p["mean"] for p in pts]
        col = "k" if k == 0 else colours[(k - 1) % len(colours)]
        ax.scatter(x, y, s=14, color=col, alpha=0.5)
        mx, my = sum(x) / len(x), sum(y) / len(y)
        ax.scatter([mx], [my], s=70, color=col, marker="D" if k == 0 else "o", edgecolor="k", lw=0.6,
                   label=f"{name} ({len(pts)} seed{'s' if len(pts) > 1 else ''})", zorder=3)
        if k == 0:
            ax.axhline(my, color="k", ls="--", lw=0.7)
            ax.axvline(mx, color="k", ls="--", lw=0.7)
    ax.set_xlabel(f"healthy windows called faulty, summed over the sets with healthy windows (of {total_windows})")
    ax.set_ylabel("mean balanced accuracy over the five development sets")
    ax.xaxis.get_major_locator().set_params(integer=True)
    ax.set_xlim(left=-0.5)
    ax.legend(loc="lower right", fontsize=8, frameon=False)
    ax.set_title(f"Each recipe's five-set mean against its false alarms (dashed: {names[0]}, over its seeds)",
                 fontsize=10)
    fig.tight_layout()
    path = Path(path)
    tmp = path.with_name(f".{path.name}.tmp")
    fig.savefig(tmp, dpi=110, format="png")
    tmp.replace(path)


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--recipe", nargs="+", action="append", required=True, metavar=("NAME", "SUMMARY"),
                   help="a recipe's name, then its dev_sets summaries (one per seed); the first recipe is the "
                        "reference")
    p.add_argument("--plot", metavar="FILE.png", help="also draw the recipes' points")
    args = p.parse_args(argv)
    loaded = {}
    for name, *paths in args.recipe:
        if not paths:
            p.error(f"--recipe {name}: no summary given")
        if name in loaded:
            p.error(f"--recipe {name}: given twice")
        loaded[name] = []
        for path in paths:
            try:
                loaded[name].append(json.loads(Path(path).read_text()))
            except (OSError, ValueError) as e:
                p.error(f"--recipe {name}: {path}: not a dev_sets summary ({type(e).__name__})")
    healthy_windows = {}
    for summaries in loaded.values():
        for s in summaries:
            for r in s["rows"]:
                if r.get("n_healthy_windows"):
                    healthy_windows.setdefault(r["set"], int(r["n_healthy_windows"]))
    recipes = {}
    for name, summaries in loaded.items():
        try:
            recipes[name] = [summary_point(s, healthy_windows) for s in summaries]
        except (KeyError, ValueError) as e:
            p.error(f"--recipe {name}: {e}")
        seeds = [pt["seed"] for pt in recipes[name]]
        if len(set(seeds)) < len(seeds):
            p.error(f"--recipe {name}: two summaries of one seed ({sorted(seeds)})")
    print("\n".join(frontier_table(recipes)))
    if args.plot:
        total = sum(healthy_windows.get(k, 0) for k in _dev_sets().HEALTHY_SETS)
        frontier_figure(recipes, args.plot, total)
        print(f"wrote {args.plot}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
