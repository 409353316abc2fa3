"""Multi-step workflows over the trainer: seed ensembles (``acbb train --seeds N``) and the whole sim-to-real
loop in one command (``acbb sim2real``): grid -> dataset -> trained model(s) -> one benchmark report per real set.

Each step calls the stage's own Python API (``acbb_sim.dataset.generate.generate``, ``training.train.train``,
``training.benchmark.benchmark``), so a ``sim2real`` run is the same as the three commands run by hand:

    DIR/dataset/                 acbb generate --grid G --out DIR/dataset        (resumed if already there)
    DIR/run/                     acbb train --data DIR/dataset --out DIR/run [--seeds N]
    DIR/report-<k>-<name>/       acbb benchmark --model DIR/run --real SPEC_k --out DIR/report-<k>-<name>
    DIR/summary.md, summary.json one row per real set, and the wall seconds of each stage

``sim2real`` holds the dataset's lock from the first stage to the last: exclusive while it generates (also where the
dataset is complete and the generator only checks it), shared from then on, so that a second ``sim2real`` (or a
``generate``) on the same folder is refused at once instead of regenerating the dataset, or replacing the run, under
the first.
"""

from __future__ import annotations

import dataclasses
import json
import re
import sys
import time
from pathlib import Path

from acbb_sim.dataset.checks import folder_lock, open_run_folder, remove_new_folder, write_json
from training.evaluate import ENSEMBLE_FILE, HEALTHY_PRIOR, ensemble_checkpoints
from training.heap import release_memory

__all__ = ["ENSEMBLE_FILE", "ensemble_checkpoints", "member_name", "real_set_name", "sim2real", "train_ensemble",
           "train_run"]



def _plain(obj):
    """JSON-able Python values (tuples -> lists, anything else odd -> str)."""
    return json.loads(json.dumps(obj, default=lambda v: v.item() if hasattr(v, "item") else str(v)))


def _write_text(path: Path, text: str) -> None:
    """Write atomically: a temporary name, then a rename, so a reader never sees half a file."""
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(text)
    tmp.replace(path)


def _stage(text: str) -> None:
    print(f"acbb: == {text}", file=sys.stderr, flush=True)


# -----------------------------------------------------------------------------------------------------------------
# acbb train --seeds N

def member_name(seed: int, view: str, n_views: int) -> str:
    """An ensemble member's folder: ``seed-<s>``, or ``seed-<s>-<view>`` where the run trains several views."""
    return f"seed-{seed}" if n_views == 1 else f"seed-{seed}-{view}"


def train_ensemble(cfg, n_seeds: int, *, overwrite: bool = False) -> dict:
    """Train one model per seed (``cfg.seed``, ``cfg.seed + 1``, ...) and per view (``cfg.views``: the
    ``envelope_whiten`` modes), alike in everything else, into the ensemble folder ``cfg.out``.

    Parameters
    ----------
    cfg : training.train.TrainConfig
        The resolved config; ``cfg.out`` is the ensemble folder, ``cfg.seed`` the first member's seed.
    n_seeds : int
        Number of seeds, >= 1; the ensemble has ``n_seeds * len(cfg.views)`` members.
    overwrite : bool
        Replace the results already in ``cfg.out`` (otherwise they are refused).

    Returns
    -------
    dict
        The content of ``cfg.out/ensemble.json``: ``members`` (per member: ``seed``, ``view``, ``path`` of its
        checkpoint relative to the folder, synthetic ``test_accuracy`` and ``test_macro_f1``), ``seeds``,
        ``views``, ``n_members``, ``test_accuracy_mean`` (over the members), ``test_accuracy`` and
        ``test_macro_f1`` of the ensemble itself (its pooled class probabilities on the synthetic test split)
        and the resolved ``config``. Each member folder (``member_name``) is an ordinary run folder
        (``model.pt``, ``metrics.json``, ``config.yaml``, ...); the ensemble folder has a ``metrics.json`` and a
        ``confusion_matrix.png`` of its own, the pooled model's on the synthetic test split.
    """
    from training.data import read_dataset_info
    from training.train import check_device

    if isinstance(n_seeds, bool) or not isinstance(n_seeds, int) or n_seeds < 1:
        raise ValueError(f"--seeds: must be an integer >= 1, got {n_seeds!r}")
    check_device(cfg)
    read_dataset_info(cfg.data)  # the input first: a bad --data is named before a bad --out
    out = Path(cfg.out)
    if (out / "model.pt").is_file() and not overwrite:  # `acbb benchmark --model RUN` would take that one model
        raise ValueError(f"{out}: holds a single model (model.pt); train the ensemble into another folder or "
                         f"use --overwrite")
    with folder_lock(out, "--out"), folder_lock(cfg.data, "--data", shared=True):
        return _train_ensemble(cfg, n_seeds, out, overwrite)


def _train_ensemble(cfg, n_seeds: int, out: Path, overwrite: bool) -> dict:
    from training.data import read_dataset_info
    from training.evaluate import ensemble_report, plot_confusion, plot_reliability
    from training.train import train

    views = cfg.views
    n = n_seeds * len(views)
    created = open_run_folder(out, "--out", overwrite)
    members, test_predictions, same_seed_baseline = [], [], {}
    try:
        for seed in range(cfg.seed, cfg.seed + n_seeds):
            for view in views:
                name = member_name(seed, view, len(views))
                print(f"acbb: ensemble member {len(members) + 1}/{n}: seed {seed}"
                      + (f", envelope_whiten {view}" if len(views) > 1 else "") + f" -> {out / name}", file=sys.stderr)
                got = {}  # the member's test predictions, pooled below without computing its inputs again
                m = train(dataclasses.replace(cfg, seed=seed, envelope_whiten=view, out=str(out / name)),
                          overwrite=overwrite, baseline_metrics=same_seed_baseline.get(seed), predictions=got)
                same_seed_baseline.setdefault(seed, m)  # the baseline reads raw windows: one fit per seed
                test_predictions.append(got["test"])
                release_memory()  # the member's cached inputs, before the next member caches its own
                members.append({"seed": seed, "view": view, "path": f"{name}/model.pt",
                                "test_accuracy": m["test_accuracy"], "test_macro_f1": m["test_macro_f1"]})
        # the model the user gets is the pooled ensemble: its own metrics.json and confusion matrix, beside the
        # members' (the same keys as a single model's, on the synthetic test split)
        pooled = ensemble_report([out / m["path"] for m in members], cfg.data, predictions=test_predictions)
        joint = {"test_accuracy": pooled["test_accuracy"], "test_macro_f1": pooled["test_macro_f1"]}
        write_json(out / "metrics.json", {"dataset_id": read_dataset_info(cfg.data)["dataset_id"], "n_members": n,
                                          "members": [m["path"] for m in members], **pooled}, indent=2)
        plot_confusion(pooled["confusion_matrix"], pooled["labels"], out / "confusion_matrix.png",
                       f"ensemble of {n} on {read_dataset_info(cfg.data)['dataset_id']} (test)\n"
                       f"acc {pooled['test_accuracy']:.3f}")
        plot_reliability(pooled["test_reliability"], out / "reliability.png",
                         f"ensemble of {n}, synthetic test split: ECE {pooled['test_ece']:.3f}")
    except BaseException:
        remove_new_folder(out, created)
        raise
    info = {
        "n_members": n,
        "seeds": list(range(cfg.seed, cfg.seed + n_seeds)),
        "views": list(views),
        "members": members,
        "test_accuracy_mean": sum(m["test_accuracy"] for m in members) / n,
        **joint,
        "config": _plain(dataclasses.asdict(cfg)),
    }
    write_json(out / ENSEMBLE_FILE, info, indent=2)
    return info


def train_run(cfg, n_seeds: int | None = None, *, overwrite: bool = False) -> dict:
    """What ``acbb train`` trains: one model (``cfg.out/model.pt``) where the config names one view and no
    ``n_seeds`` is given; otherwise an ensemble folder (``train_ensemble``, ``n_seeds`` or 1 seed per view).

    Returns ``{"n_members", "test_accuracy", "test_macro_f1", "members", "ensemble"}``: the synthetic test
    accuracy of the run as ``acbb benchmark`` uses it (the ensemble's pooled probabilities), and the ensemble
    info (None for one model).
    """
    from training.train import train

    if n_seeds is None and len(cfg.views) == 1:
        m = train(cfg, overwrite=overwrite)
        return {"n_members": 1, "test_accuracy": m["test_accuracy"], "test_macro_f1": m["test_macro_f1"],
                "members": [{"seed": cfg.seed, "view": cfg.views[0], "path": "model.pt",
                             "test_accuracy": m["test_accuracy"]}], "ensemble": None}
    ens = train_ensemble(cfg, 1 if n_seeds is None else n_seeds, overwrite=overwrite)
    return {"n_members": ens["n_members"], "test_accuracy": ens["test_accuracy"],
            "test_macro_f1": ens["test_macro_f1"], "members": ens["members"], "ensemble": ens}


# -----------------------------------------------------------------------------------------------------------------
# acbb sim2real

def real_set_name(spec: str) -> str:
    """A short, file-name-safe name of a ``--real`` spec: ``cwru:DIR`` -> ``cwru``, ``manifest:F.csv`` -> ``F``."""
    kind, _, target = spec.partition(":")
    name = Path(target).stem if kind == "manifest" else kind
    return re.sub(r"[^A-Za-z0-9_.-]+", "_", name) or "real"


def _check_real_spec(spec: str, background: list[dict] = (), real_dir=None) -> None:
    """Fail before the long stages run: the spec's form, that its folder / manifest exists, that every
    recording it names loads (a bad manifest row is reported now, not after generation and training), and that
    none overlaps the grid's measured ``background`` recordings (``benchmark.check_disjoint``)."""
    from acbb_sim.dataset.recordings import parse_real_spec
    from training.benchmark import check_disjoint

    kind, _, target = spec.partition(":")
    if kind not in ("cwru", "manifest") or not target:
        raise ValueError(f"--real: expected cwru:DIR or manifest:FILE.csv, got {spec!r}")
    if kind == "cwru" and not Path(target).is_dir():
        raise FileNotFoundError(f"--real {spec}: no such folder {target}")
    if kind == "manifest" and not Path(target).is_file():
        raise FileNotFoundError(f"--real {spec}: no such file {target}")
    # errors name file, row and column
    check_disjoint(parse_real_spec(spec, fs_hz=None, real_dir=real_dir), list(background))


def _row(k: int, spec: str, report: Path, m: dict) -> dict:
    lc = m.get("label_consistent")
    return {
        "k": k, "real": spec, "name": real_set_name(spec), "report": str(report),
        "accuracy": m["accuracy"], "macro_f1": m["macro_f1"], "balanced_accuracy": m.get("balanced_accuracy"),
        "baseline_envelope_accuracy": m["baseline_envelope_accuracy"],
        "healthy_recall": m.get("healthy_recall"), "false_alarm_rate": m.get("false_alarm_rate"),
        "n_healthy_windows": m.get("n_healthy_windows"), "n_false_alarms": m.get("n_false_alarms"),
        "false_alarm_interval": m.get("false_alarm_interval"),  # exact 95 %, windows taken as independent
        "label_consistent_accuracy": lc.get("accuracy") if isinstance(lc, dict) else None,
        "label_consistent": lc if isinstance(lc, dict) else None,  # the subset's figures (benchmark metrics)
        # the all-window accuracy of a model right on every label-consistent window and on none of the others
        "all_windows_ceiling": lc.get("all_windows_ceiling") if isinstance(lc, dict) else None,
        "balanced_ceiling": lc.get("balanced_ceiling") if isinstance(lc, dict) else None,  # its balanced accuracy
        "n_windows": m["n_windows"], "n_recordings": m["n_recordings"],
        "per_class_recall": m["per_class_recall"], "size_mae_mm": m.get("size_mae_mm"),
        "size_mae_mm_constant": m.get("size_mae_mm_constant"), "size_kendall_tau": m.get("size_kendall_tau"),
    }


def _cell(x) -> str:
    return "-" if x is None else f"{x:.3f}"


def _summary_md(s: dict) -> str:
    rows = s["rows"]
    labels = list(rows[0]["per_class_recall"]) if rows else []
    with_lc = any(r["label_consistent_accuracy"] is not None for r in rows)
    head = (["real set", "accuracy", "macro-F1", "balanced accuracy", "healthy recall", "false alarms",
             "envelope baseline"]
            + (["label-consistent", "all-window ceiling", "balanced ceiling"] if with_lc else [])
            + ["windows", "recordings"] + [f"recall {lab}" for lab in labels])
    lines = [f"# Sim-to-real: {s['grid']}", "",
             f"Dataset `{s['dataset_id']}` ({s['dataset']}), model {s['run']} "
             f"({'ensemble of ' + str(s['n_members']) if s['n_members'] > 1 else 'one model'}, synthetic test "
             f"accuracy {s['synthetic_test_accuracy']:.3f}), trained on synthetic data only.", "",
             "| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for r in rows:
        lc = r["label_consistent_accuracy"]
        cells = ([f"[{r['name']}]({Path(r['report']).name}/summary.md)", f"{r['accuracy']:.3f}",
                  f"{r['macro_f1']:.3f}", _cell(r.get("balanced_accuracy")), _cell(r.get("healthy_recall")),
                  _cell(r.get("false_alarm_rate")), f"{r['baseline_envelope_accuracy']:.3f}"]
                 + ([_cell(lc), _cell(r.get("all_windows_ceiling")), _cell(r.get("balanced_ceiling"))]
                    if with_lc else [])
                 + [str(r["n_windows"]), str(r["n_recordings"])]
                 + [f"{r['per_class_recall'][lab]:.3f}" for lab in labels])
        lines.append("| " + " | ".join(cells) + " |")
    lines += ["", "False alarms: the share of a set's healthy windows called faulty (-: the set has none)."]
    prior = s.get("healthy_prior")
    lines += ["", "Each window called by the network's own (training) prior." if prior is None else
              f"Each window called under a prior of {prior:.2f} for healthy (`acbb benchmark --healthy-prior`)."]
    sec = s["seconds"]
    lines += ["", "| stage | wall seconds |", "|---|---|"]
    lines += [f"| {k} | {sec[k]:.1f} |" for k in ("generate", "train", "benchmark", "total")]
    lines += ["", "Real sets: " + ", ".join(f"`{r['real']}`" for r in rows) + ".", ""]
    return "\n".join(lines)


def sim2real(grid_path, real_specs: list[str], out, *, n_seeds: int = 1, overrides: dict | None = None,
             n_jobs: int | None = None, progress: bool = True, run_name: str = "run",
             healthy_prior: float | None = HEALTHY_PRIOR, real_dir=None) -> dict:
    """Generate, train and benchmark in one go; writes ``out/summary.json`` and ``out/summary.md``.

    Parameters
    ----------
    grid_path : str or Path
        Grid YAML file; the dataset goes to ``out/dataset`` (resumed when it is complete or partial).
    real_specs : list of str
        ``cwru:DIR`` or ``manifest:FILE.csv`` each; report ``k`` (from 1) goes to ``out/report-<k>-<name>``.
    out : str or Path
        Workflow folder.
    n_seeds : int
        Seeds; with one view and 1: one model in ``out/run``; otherwise an ensemble (``train_ensemble``: one network
        per seed and view) in ``out/run``.
    overrides : dict, optional
        ``TrainConfig`` keys over the trainer's defaults (``data`` and ``out`` are set here).
    n_jobs : int, optional
        Generator workers (default: all usable cores).
    progress : bool
        The generator's progress bar.
    run_name : str
        The run folder ``out/<run_name>``; another name than ``run`` tags the reports and summaries too
        (``report-<k>-<name>-<run_name>``, ``summary-<run_name>.json``), so several recipes share one dataset.
    healthy_prior : float or None
        The benchmarks' prior of a healthy bearing (``training.benchmark.benchmark``; None: the training prior).
    real_dir : str or Path, optional
        The real-data root (``--real-dir``) of the manifests relative to it, the grid's background manifest and the
        ``--real`` ones (``acbb_sim.dataset.recordings``); None: the environment variable ``ACBB_REAL_DATA``.

    Returns
    -------
    dict
        The content of ``summary.json``: ``rows`` (one per real set: accuracy, macro-F1, envelope-baseline
        accuracy, label-consistent accuracy or None, windows, recordings, per-class recall, report folder) and
        ``seconds`` (generate, train, benchmark, total).
    """
    from acbb_sim.dataset.generate import generate
    from acbb_sim.dataset.grid import load_grid
    from training.benchmark import benchmark
    from training.keys import check_recommended
    from training.train import load_config

    t_start = time.perf_counter()
    out = Path(out)
    overrides = dict(overrides or {})
    # Everything that can be checked is checked before the long stages start.
    if not real_specs:
        raise ValueError("--real: at least one real set is needed")
    grid = load_grid(grid_path, real_dir=real_dir)
    check_recommended(grid.training, f"{grid_path}: training.")  # the keys the dataset will recommend
    background = [] if grid.background is None else [r.to_dict() for r in grid.background.recordings]
    for spec in real_specs:
        _check_real_spec(spec, background, real_dir)
    for key in ("data", "out"):
        if key in overrides:
            raise ValueError(f"--set {key}: sim2real sets it (the dataset is OUT/dataset, the run OUT/run)")
    if isinstance(n_seeds, bool) or not isinstance(n_seeds, int) or n_seeds < 1:
        raise ValueError(f"--seeds: must be an integer >= 1, got {n_seeds!r}")
    if not re.fullmatch(r"[A-Za-z0-9][A-Za-z0-9_.-]*", run_name):
        raise ValueError(f"run_name: must be a plain folder name, got {run_name!r}")
    tag = "" if run_name == "run" else f"-{run_name}"
    cfg = load_config(None, overrides | {"data": str(out / "dataset"), "out": str(out / run_name)})
    seconds = {}

    # The dataset's writer lock from the first stage to the last: exclusive while it is generated (also when it is
    # complete already and the generator only checks it), then shared (FolderLock.share) while it is trained on and
    # its model benchmarked, so that another sim2real (or generate) on this folder is refused at once instead of
    # regenerating the dataset, or replacing the run, under this one.
    with folder_lock(out / "dataset", "--out") as dataset_lock:
        _stage(f"sim2real 1/3: generate {grid_path} -> {out / 'dataset'}")
        t0 = time.perf_counter()
        info = generate(grid, out / "dataset", n_jobs=n_jobs, progress=progress, lock=False)  # under dataset_lock
        dataset_lock.share()  # the training may read it now; still no other writer
        seconds["generate"] = time.perf_counter() - t0
        release_memory()  # the generator's heap, before the training fills its own
        # again, now that the dataset exists: it may recommend training keys (its grid's `training:`), as for
        # acbb train
        cfg = load_config(None, overrides | {"data": str(out / "dataset"), "out": str(out / run_name)})

        n_members = n_seeds * len(cfg.views)
        _stage(f"sim2real 2/3: train {'an ensemble of ' + str(n_members) if n_members > 1 else 'one model'} "
               f"-> {cfg.out}")
        t0 = time.perf_counter()
        # OUT/run belongs to this workflow: a rerun replaces it (also with another --seeds: nothing of the previous
        # run, which `benchmark --model OUT/run` could pick, stays).
        run = train_run(cfg, n_seeds if n_seeds > 1 else None, overwrite=True)
        synthetic_accuracy = run["test_accuracy"]
        seconds["train"] = time.perf_counter() - t0

        rows = []
        t0 = time.perf_counter()
        for k, spec in enumerate(real_specs, start=1):
            report = out / f"report-{k}-{real_set_name(spec)}{tag}"
            _stage(f"sim2real 3/3: benchmark {k}/{len(real_specs)}: {spec} -> {report}")
            rows.append(_row(k, spec, report, benchmark(out / run_name, spec, report, overwrite=True,
                                                        healthy_prior=healthy_prior, real_dir=real_dir)))
        seconds["benchmark"] = time.perf_counter() - t0
        seconds["total"] = time.perf_counter() - t_start

        summary = {
            "grid": str(grid_path), "dataset": str(out / "dataset"), "dataset_id": info["dataset_id"],
            "run": str(out / run_name), "n_members": n_members, "synthetic_test_accuracy": synthetic_accuracy,
            "config": _plain(dataclasses.asdict(cfg)), "healthy_prior": healthy_prior, "rows": rows,
            "seconds": seconds,
        }
        write_json(out / f"summary{tag}.json", _plain(summary), indent=2)
        _write_text(out / f"summary{tag}.md", _summary_md(summary))
        return summary
