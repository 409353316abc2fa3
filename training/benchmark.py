"""Benchmark a model trained on synthetic data against real recordings (``acbb benchmark``).

The real recordings are a test set only: the model's weights are never trained on them, nothing is selected on
them. The one optional exception, switched off by default, is AdaBN (Li et al., "Revisiting batch normalization
for practical domain adaptation", ICLR-W 2017 / Pattern Recognition 80 (2018) 109): batch-norm statistics are
re-estimated on the *unlabelled* real windows, a label-free, transductive adaptation.

Report: per-recording and overall accuracy, macro-F1, per-class recall, confusion matrix, size MAE where sizes are
known; beside it the training-free envelope baseline (``training.baseline.envelope_diagnosis``) and chance levels;
PNGs (confusion matrix; for one recording per class, simulated vs measured squared envelope spectrum with fault
lines) and a Markdown summary. Where some recordings are marked ``label_consistent`` false (their own spectra
contradict their label; shared realdata/README.md, scoring rule), the same scores on the label-consistent subset
are reported beside those on all windows.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import torch

from acbb_sim.dataset.checks import folder_lock, open_run_folder, remove_new_folder, write_json
from acbb_sim.dataset.recordings import LABELS, Recording, parse_real_spec

from .baseline import envelope_diagnosis
from .domain import recording_warnings
from .evaluate import (
    HEALTHY_PRIOR,
    VIEW_FIELDS,
    alarm_scores,
    calibration_error,
    ensemble_checkpoints,
    load_checkpoint,
    plot_confusion,
    plot_reliability,
    pool_members,
    report,
    shift_prior,
    size_rank_scores,
    training_prior,
    window_cut,
    window_spec,
)
from .model import reestimate_batchnorm

__all__ = ["benchmark", "window_calls", "recording_decision", "mark_fault_lines", "adapt_batchnorm", "check_disjoint",
           "BackgroundOverlapError"]


def _inputs(rec: Recording, ckpts: list[dict]) -> tuple[list[np.ndarray], np.ndarray]:
    """Windows of one recording -> (each member's model input (B, C, L), raw windows (B, n)).

    Members that read the same view share one input array."""
    specs = [window_spec(c) for c in ckpts]
    w = specs[0].cut(rec.signal[None, :], rec.fs_hz, rec.speed_rpm)[:, 0]  # (B, n): samples, or revolutions
    x = np.repeat(w[:, None, :], len(specs[0].channels), axis=1)  # a single measured channel feeds every channel
    b = len(w)
    done = {}
    for spec in specs:
        if spec not in done:
            done[spec] = spec.inputs(x, np.full(b, rec.fs_hz), np.full(b, rec.speed_rpm))
    return [done[spec] for spec in specs], w


@torch.no_grad()
def window_calls(models, inputs: list[np.ndarray], temps: list[float], labels: list[str],
                 healthy_prior: float | None, train_prior: np.ndarray, norm: dict,
                 batch_size: int = 256) -> tuple[np.ndarray, np.ndarray]:
    """The members' pooled, calibrated class probabilities of one recording's windows under the decision prior, and
    their mean size: what ``acbb benchmark`` and ``acbb diagnose`` call each window by.

    Parameters
    ----------
    models : list of torch.nn.Module, one per member;  inputs : list of (B, C, L) float32, each member's input
    temps : list of float, each member's calibration temperature (its logits are divided by it)
    labels : the classes;  healthy_prior : the decision's prior of healthy (None: the training prior)
    train_prior : (n_classes,) the training prior;  norm : the checkpoint's ``normalisation`` (size scale [mm])

    Returns
    -------
    prob : (B, n_classes) float, the pooled probabilities (``pool_members``) after ``shift_prior``
    size : (B,) float, the members' mean predicted defect size [mm]
    """
    logits, size = [], 0.0
    for model, x_m, temp in zip(models, inputs, temps, strict=True):
        l_m, s_m = [], []
        for i in range(0, len(x_m), batch_size):
            lg, sz = model(torch.from_numpy(x_m[i:i + batch_size]))
            l_m.append(lg.numpy())
            s_m.append(sz.numpy() * norm["size_std_mm"] + norm["size_mean_mm"])
        logits.append(np.concatenate(l_m) / temp)  # (B, n_classes), calibrated
        size = size + np.concatenate(s_m) / len(models)  # (B,) [mm]
    return shift_prior(pool_members(logits), labels, healthy_prior, train_prior), size


def recording_decision(prob: np.ndarray, labels: list[str]) -> tuple[str, float]:
    """A recording's call from its windows' probabilities (``acbb benchmark``'s ``majority_vote``, ``acbb
    diagnose``'s decision): the class most windows are called (argmax per window),
    a tie broken by the higher mean probability; and the share of windows called it.

    Parameters
    ----------
    prob : (B, n_classes) float, each window's probabilities (rows sum to 1), B >= 1
    labels : list of str, the classes in ``prob``'s column order

    Returns
    -------
    (label, share) : the decided class and the share of the B windows called it, in (0, 1]
    """
    prob = np.asarray(prob, dtype=float)
    if prob.ndim != 2 or len(prob) == 0 or prob.shape[1] != len(labels):
        raise ValueError(f"recording_decision: need (B >= 1, {len(labels)}) probabilities, got shape {prob.shape}")
    votes = np.bincount(prob.argmax(-1), minlength=len(labels))
    tied = np.flatnonzero(votes == votes.max())
    best = int(tied[np.argmax(prob.mean(0)[tied])])
    return labels[best], float(votes[best] / len(prob))


def adapt_batchnorm(model, inputs: list[np.ndarray], batch_size: int = 256) -> None:
    """AdaBN: replace every BatchNorm's running mean/var by the statistics of the given (unlabelled) inputs."""
    x = np.concatenate(inputs)
    reestimate_batchnorm(model, (torch.from_numpy(x[i:i + batch_size]) for i in range(0, len(x), batch_size)))


def _load_members(model_path) -> tuple[list, dict, list[dict]]:
    """One checkpoint, or several trained alike (an ensemble): their models, the first one's checkpoint, and all.

    Each path is a checkpoint file or a run folder: a folder with ``model.pt`` is that model, a folder with
    ``ensemble.json`` (``acbb train``'s pair, ``--seeds N``) is all of its members
    (``training.evaluate.ensemble_checkpoints``; members without it are refused). Members must agree on everything
    that shapes an input or an output (labels, representation, window, size normalisation); only the weights may
    differ (e.g. training seeds).
    """
    given = [model_path] if isinstance(model_path, str | Path) else list(model_path)
    paths = [q for p in given for q in (ensemble_checkpoints(p) if Path(p).is_dir() else [p])]
    if not paths:
        raise ValueError("model: at least one checkpoint is needed")
    loaded = [load_checkpoint(p) for p in paths]
    ckpt = loaded[0][1]
    for p, (_, other) in zip(paths[1:], loaded[1:], strict=True):
        for key in ("labels", "representation", "window", "normalisation", "train_fs_hz"):
            # windows as specs: a checkpoint written before a WindowSpec field existed holds that field's default
            # ... and members may read other views of the same windows (VIEW_FIELDS: whitening, band, log)
            same = (window_cut(window_spec(other)) == window_cut(window_spec(ckpt)) if key == "window"
                    else other.get(key) == ckpt.get(key))
            if not same:
                raise ValueError(f"model: {p} differs from {paths[0]} in {key!r}: an ensemble's members must be "
                                 f"trained alike (only the seed and the input view may differ: "
                                 f"{', '.join(VIEW_FIELDS)})")
    return [m for m, _ in loaded], ckpt, [c for _, c in loaded]


class BackgroundOverlapError(ValueError):
    """A scored recording overlaps the measured background a model was trained on."""


def check_disjoint(recs: list[Recording], background: list[dict]) -> None:
    """Refuse to score a recording whose time range overlaps a training background recording's.

    Recordings are the same file when their SHA-256 agree (any channel: two channels of one file are one event);
    ranges are the manifest's ``start_s`` / ``end_s`` in the file's time [s].

    Raises
    ------
    BackgroundOverlapError
        Naming the recording, its range, and the background range it overlaps.
    """
    from acbb_sim.dataset.background import overlaps

    for rec in recs:
        sha = rec.meta.get("sha256")
        mine = (rec.meta.get("start_s", 0.0), rec.meta.get("end_s", float("inf")))
        for b in background:
            if sha is not None and sha == b["sha256"] and overlaps(mine, (b["start_s"], b["end_s"])):
                raise BackgroundOverlapError(
                    f"--real: {rec.name} ({rec.meta.get('path', '?')}, {mine[0]:.4g}-{mine[1]:.4g} s) overlaps the "
                    f"measured background {b['name']} ({b['start_s']:.4g}-{b['end_s']:.4g} s) of the model's "
                    f"training data: a recording the model has seen cannot be a test. Score only the rest of that "
                    f"file (a manifest with start_s / end_s, e.g. datasets/real/cwru12k_de_heldout_manifest.csv)")


@torch.no_grad()
def benchmark(model_path, real_spec: str, out_dir, *, adabn: bool = False, batch_size: int = 256,
              fs_hz: float | None = None, overwrite: bool = False,
              healthy_prior: float | None = HEALTHY_PRIOR, calibrated: bool = True, real_dir=None) -> dict:
    """Evaluate a checkpoint on real recordings; writes ``metrics.json``, PNGs and ``summary.md`` to ``out_dir``.

    ``model_path`` may be a list of checkpoints trained alike (different seeds or input views): the ensemble's
    class probabilities are its members' pooled by ``pool_members`` (the normalised geometric mean of their
    probabilities, each member's logits divided by its calibration temperature) and its size
    the mean of theirs (deep ensembles: Lakshminarayanan et al., NeurIPS 2017). Each window is then called by its
    probabilities under the prior of a monitored machine, ``healthy_prior`` for healthy (``shift_prior``; None: the
    training prior, the network's own argmax). ``calibrated`` False leaves out the members' temperatures (to measure
    what calibration changes). A report already in ``out_dir`` is only replaced with ``overwrite``. ``real_dir`` is
    the real-data root of a manifest whose recordings are relative to it (``--real-dir``; None: ``ACBB_REAL_DATA``).
    """
    if healthy_prior is not None and not (isinstance(healthy_prior, int | float) and 0.0 < healthy_prior < 1.0):
        raise ValueError(f"--healthy-prior: must be a probability strictly between 0 and 1 (or none: the training "
                         f"prior), got {healthy_prior!r}")
    sources = list(model_path) if isinstance(model_path, list | tuple) else [model_path]
    open_run_folder(out_dir, "--out", overwrite, check_only=True, inputs=sources)  # a bad --out fails at once
    with folder_lock(out_dir, "--out"):  # one writer per report folder
        return _benchmark(model_path, real_spec, out_dir, sources, adabn=adabn, batch_size=batch_size, fs_hz=fs_hz,
                          overwrite=overwrite, healthy_prior=healthy_prior, calibrated=calibrated,
                          real_dir=real_dir)


def _benchmark(model_path, real_spec, out_dir, sources, *, adabn, batch_size, fs_hz, overwrite, healthy_prior,
               calibrated, real_dir=None) -> dict:
    models, ckpt, members_ckpts = _load_members(model_path)
    if adabn and not any(isinstance(m, torch.nn.modules.batchnorm._BatchNorm) for mod in models for m in mod.modules()):
        raise ValueError("--adabn: the model has no batch norm to adapt (model.norm: group normalises each window by "
                         "itself); train with --set 'model={norm: batch}' to use AdaBN")
    labels = list(ckpt["labels"])
    train_prior = training_prior(ckpt, labels)
    # each member's temperature (training.evaluate.fit_temperature; 1: a checkpoint from before calibration)
    temps = [float(c.get("temperature") or 1.0) if calibrated else 1.0 for c in members_ckpts]
    # Every recording is resampled to the training rate (checkpoints before train_fs_hz: 12 kHz): a window is a
    # fixed number of samples and the envelope band a fraction of fs, so another rate would be another input.
    fs_hz = fs_hz or ckpt.get("train_fs_hz") or 12000.0
    recs = parse_real_spec(real_spec, fs_hz=fs_hz, real_dir=real_dir)
    check_disjoint(recs, [r for m in members_ckpts for r in m.get("background", [])])
    prepared = [(_inputs(r, members_ckpts), r) for r in recs]
    dropped = []
    for (_, raw), r in prepared:
        if not len(raw):  # never silently: a recording too short for one window is named and listed
            print(f"acbb: warning: {r.name}: {len(r.signal)} samples, shorter than one window "
                  f"({raw.shape[-1]} samples); left out", file=sys.stderr)
            dropped.append({"recording": r.name, "n_samples": len(r.signal)})
    prepared = [(p, r) for p, r in prepared if len(p[1])]  # p: (inputs per member, raw windows)
    if not prepared:
        raise ValueError("no recording is long enough for one window")
    if adabn:
        for k, model in enumerate(models):
            adapt_batchnorm(model, [p[0][k] for p, _ in prepared], batch_size)
    norm = ckpt["normalisation"]
    y_true, y_pred, s_true, s_pred, y_base, per_rec, consistent = [], [], [], [], [], [], []
    windows = []  # per window: recording, index, pooled class probabilities, size (windows.csv)
    unsure = []  # per window: no class holds UNSURE_BELOW of the pooled probability
    for (x, raw), rec in prepared:
        outside = recording_warnings(rec.bearing, rec.speed_rpm, ckpt.get("train_machine"))
        for w in outside:  # never silently: a recording outside the trained machine is named
            print(f"acbb: warning: {rec.name}: {w}", file=sys.stderr)
        prob, size = window_calls(models, x, temps, labels, healthy_prior, train_prior, norm, batch_size)
        pred = prob.argmax(-1)
        unsure_rec = prob.max(-1) < UNSURE_BELOW
        unsure += list(unsure_rec)
        truth = labels.index(rec.label)
        windows += [(rec.name, rec.label, i, labels[pred[i]], *prob[i], size[i]) for i in range(len(pred))]
        base = [labels.index(envelope_diagnosis(w, rec.fs_hz, rec.frequencies_hz)[0]) for w in raw]
        y_true += [truth] * len(pred)
        y_pred += list(pred)
        y_base += base
        consistent += [bool(rec.meta.get("label_consistent", True))] * len(pred)
        s_true += [rec.defect_size_mm if rec.defect_size_mm is not None else np.nan] * len(pred)
        s_pred += list(size)
        per_rec.append({"recording": rec.name, "label": rec.label, "n_windows": len(pred),
                        "accuracy": float(np.mean(pred == truth)),
                        "predicted": {lab: int(np.sum(pred == k)) for k, lab in enumerate(labels)},
                        # a window the pooled model gives no class at least half of its probability
                        "unsure_share": float(np.mean(unsure_rec)),
                        "majority_vote": recording_decision(prob, labels)[0],
                        "baseline_accuracy": float(np.mean(np.array(base) == truth)),
                        "label_consistent": bool(rec.meta.get("label_consistent", True)),
                        "size_true_mm": rec.defect_size_mm,
                        "size_pred_mm_median": float(np.median(size)) if rec.label != "healthy" else None,
                        # outside the bearing or the speeds the model was trained on (training.domain)
                        "warnings": outside})
    y_true, y_pred, y_base = np.array(y_true), np.array(y_pred), np.array(y_base)
    s_true, s_pred = np.array(s_true, float), np.array(s_pred, float)
    known = np.isfinite(s_true) | (y_true == labels.index("healthy"))
    m = report(y_true, y_pred, None, None, labels, prefix="real")
    if np.any(known & (y_true != 0)):
        mk = report(y_true[known], y_pred[known], s_true[known], s_pred[known], labels, prefix="sized")
        m["size_mae_mm"] = mk["sized_size_mae_mm"]
        # The yardstick of a size model: one constant, the training windows' mean size, for every faulty window
        # (on CWRU's three equally represented sizes about 0.12 mm); a size head is informative only below it.
        faulty = known & (y_true != labels.index("healthy"))
        m["size_mae_mm_constant"] = float(np.mean(np.abs(s_true[faulty] - norm["size_mean_mm"])))
    b = report(y_true, y_base, None, None, labels, prefix="baseline")
    alarms, alarms_base = alarm_scores(y_true, y_pred, labels), alarm_scores(y_true, y_base, labels)
    counts = np.bincount(y_true, minlength=len(labels))
    consistent = np.array(consistent, bool)
    subset = None if consistent.all() else _subset_scores(y_true, y_pred, y_base, consistent, labels, per_rec)
    metrics = {
        "model": str(model_path) if isinstance(model_path, str | Path) else [str(p) for p in model_path],
        "n_members": len(models), "real": real_spec, "adabn": adabn, "representation": ckpt["representation"],
        "dataset_id": ckpt.get("dataset_id"),
        # the decision's prior of healthy (None: the training prior's), and the training prior it replaced
        "healthy_prior": healthy_prior, "class_prior_train": dict(zip(labels, train_prior.tolist(), strict=True)),
        "temperatures": temps,
        "n_recordings": len(prepared), "n_windows": int(len(y_true)),
        "accuracy": m["real_accuracy"], "macro_f1": m["real_macro_f1"],
        "per_class_recall": {k: v["recall"] for k, v in m["real_per_class"].items()},
        # the mean recall over the classes the set holds (balanced accuracy): unlike accuracy, a shift of the
        # model's class prior towards the set's make-up (CWRU: 30 healthy windows of 2162) does not raise it
        "balanced_accuracy": float(np.mean([v["recall"] for v in m["real_per_class"].values() if v["support"]])),
        # healthy is a class like the others: the share of healthy windows called faulty beside every accuracy
        **alarms,
        "baseline_envelope_false_alarm_rate": alarms_base["false_alarm_rate"],
        "unsure_share": float(np.mean(unsure)),
        # do the probabilities the windows are called by mean what they say on these windows (ECE, its bins)
        **{f"real_{k}": v for k, v in calibration_error(np.array([w[4:4 + len(labels)] for w in windows]),
                                                       y_true).items()},
        "per_class": m["real_per_class"], "confusion_matrix": m["confusion_matrix"], "labels": labels,
        "size_mae_mm": m.get("size_mae_mm"),
        "size_mae_mm_constant": m.get("size_mae_mm_constant"), "size_mean_mm_train": norm["size_mean_mm"],
        "size_kendall_tau": size_rank_scores(y_true, s_true, s_pred, labels),
        "recording_majority_accuracy": float(np.mean([r["majority_vote"] == r["label"] for r in per_rec])),
        # the decision a user acts on, per machine: healthy recordings whose majority vote is a fault
        "n_healthy_recordings": sum(r["label"] == "healthy" for r in per_rec),
        "recording_false_alarms": sum(r["label"] == "healthy" and r["majority_vote"] != "healthy" for r in per_rec),
        "baseline_envelope_accuracy": b["baseline_accuracy"], "baseline_envelope_macro_f1": b["baseline_macro_f1"],
        "baseline_envelope_per_class_recall": {k: v["recall"] for k, v in b["baseline_per_class"].items()},
        "baseline_envelope_confusion_matrix": b["confusion_matrix"],
        "chance_uniform_accuracy": 1.0 / len(labels),
        "chance_majority_accuracy": float(counts.max() / counts.sum()),
        **({"label_consistent": subset} if subset is not None else {}),
        "dropped_recordings": dropped,
        "per_recording": per_rec,
    }
    out = Path(out_dir)
    created = open_run_folder(out, "--out", overwrite, inputs=sources)
    try:
        write_json(out / "metrics.json", metrics, indent=2)
        _write_windows(out / "windows.csv", windows, labels)
        plot_confusion(np.array(metrics["confusion_matrix"]), labels, out / "confusion_matrix.png",
                       title=f"real data, {ckpt['representation']}{' + AdaBN' if adabn else ''}"
                             f"{f', ensemble of {len(models)}' if len(models) > 1 else ''}: "
                             f"accuracy {metrics['accuracy']:.3f}")
        plot_reliability(metrics["real_bins"], out / "reliability.png",
                         f"real windows, the decision's probabilities: ECE {metrics['real_ece']:.3f}")
        _envelope_figures([r for _, r in prepared], out)
        (out / "summary.md").write_text(_summary(metrics))
    except BaseException:
        remove_new_folder(out, created)
        raise
    return metrics


UNSURE_BELOW = 0.5  # a window whose pooled top-class probability is below this is reported as unsure


def _write_windows(path: Path, windows: list[tuple], labels: list[str]) -> None:
    """One row per scored window: recording, label, window index, predicted class, the pooled probability of
    each class, predicted size [mm] (a user's own decision rule or threshold starts from these)."""
    import csv

    with path.open("w", newline="") as f:
        w = csv.writer(f, lineterminator="\n")
        w.writerow(["recording", "label", "window", "predicted", *[f"p_{lab}" for lab in labels], "size_pred_mm"])
        for r in windows:
            w.writerow([*r[:4], *(f"{v:.6g}" for v in r[4:])])


def mark_fault_lines(ax, frequencies_hz: dict) -> None:
    """Dashed lines at 1-3 x BPFO, BPFI and 2xBSF [Hz] (``frequencies_hz``: ``Recording.frequencies_hz``) on a
    spectrum's axes, each family labelled once for the legend."""
    for key, col, lab in (("bpfo", "tab:red", "BPFO"), ("bpfi", "tab:green", "BPFI"),
                          ("two_bsf", "tab:purple", "2xBSF")):
        for k in (1, 2, 3):
            ax.axvline(k * frequencies_hz[key], color=col, ls="--", lw=0.8, label=lab if k == 1 else None)


def _envelope_figures(recs: list[Recording], out: Path) -> None:
    """Per class, one recording's squared envelope spectrum next to a simulation of the same bearing and speed
    (``training.compare.simulated_counterpart``), both demodulated in the baseline's band."""
    from matplotlib.figure import Figure  # not pyplot: the caller's backend stays as it is

    from acbb_sim.physics.spectra import squared_envelope_spectrum

    from .baseline import default_band
    from .compare import simulated_counterpart

    for label in LABELS:
        rec = next((r for r in recs if r.label == label), None)
        if rec is None:
            continue
        sim = simulated_counterpart(rec)
        real = rec.signal[: len(sim)]
        fig = Figure(figsize=(9, 6.6))
        ax = fig.subplots(2, 1, sharex=True)
        fr = rec.frequencies_hz
        for a, x, name in ((ax[0], real, f"measured: {rec.name}"), (ax[1], sim, "simulated (acbb simulate)")):
            f, s = squared_envelope_spectrum(x - x.mean(), rec.fs_hz, band=default_band(rec.fs_hz))
            keep = f <= 6 * fr["bpfi"]
            a.plot(f[keep], s[keep] / s[keep].max(), lw=0.7, color="k")
            mark_fault_lines(a, fr)
            a.set_title(name)
            a.set_ylabel("normalised squared envelope [-]")
        ax[1].set_xlabel("frequency [Hz]")
        fig.tight_layout(rect=(0, 0.06, 1, 1))  # room below for the legend, which covers no data there
        fig.legend(*ax[0].get_legend_handles_labels(), loc="lower center", ncol=3, frameon=False)
        fig.savefig(out / f"envelope_{label}.png", dpi=100)


def _subset_scores(y_true, y_pred, y_base, keep, labels, per_rec) -> dict:
    """Model and envelope-baseline scores on the windows of the label-consistent recordings (``keep``, (N,) bool).

    Also the all-window ceilings they set, those of a model right on every label-consistent window and on none of
    the others (whose spectra contradict their labels): ``all_windows_ceiling``, its all-window accuracy (the
    subset's share of the windows), and ``balanced_ceiling``, its all-window balanced accuracy (the mean over the
    classes present of the share of each class's windows in the subset); and ``n_right_outside``, the windows
    outside the subset this model calls by their label.
    """
    held = [c for c in range(len(labels)) if np.any(y_true == c)]
    out = {"n_recordings": sum(r["label_consistent"] for r in per_rec), "n_windows": int(keep.sum()),
           "all_windows_ceiling": float(keep.mean()),
           "balanced_ceiling": float(np.mean([keep[y_true == c].mean() for c in held])),
           "n_right_outside": int(np.sum((y_true == y_pred) & ~keep)), "n_windows_outside": int(np.sum(~keep))}
    if not keep.any():
        return out | {"accuracy": None, "macro_f1": None, "per_class_recall": dict.fromkeys(labels),
                      "baseline_envelope_accuracy": None, "baseline_envelope_macro_f1": None}
    m = report(y_true[keep], y_pred[keep], None, None, labels, prefix="subset")
    b = report(y_true[keep], y_base[keep], None, None, labels, prefix="subset")
    held = [v["recall"] for v in m["subset_per_class"].values() if v["support"]]
    return out | alarm_scores(y_true[keep], y_pred[keep], labels) | {
                  "accuracy": m["subset_accuracy"], "macro_f1": m["subset_macro_f1"],
                  "balanced_accuracy": float(np.mean(held)),
                  # a class with no window in the subset has no recall (None), not a recall of 0
                  "per_class_recall": {k: v["recall"] if v["support"] else None
                                       for k, v in m["subset_per_class"].items()},
                  "baseline_envelope_accuracy": b["subset_accuracy"],
                  "baseline_envelope_macro_f1": b["subset_macro_f1"]}


def _score(x) -> str:
    return "n/a" if x is None else f"{x:.3f}"


def _one_minus(x):
    return None if x is None else 1.0 - x


def _prior_line(m: dict) -> str:
    train = (m.get("class_prior_train") or {}).get("healthy")
    train = "" if train is None else f" (its training prior: {train:.2f})"
    if m.get("healthy_prior") is None:
        return f"Each window is called by the network's own probabilities{train}."
    return (f"Each window is called under a prior of {m['healthy_prior']:.2f} for healthy{train}, the faults sharing "
            f"the rest (Bayes' rule; `--healthy-prior none`: the training prior).")


def _interval_line(m: dict) -> str:
    """The false-alarm rate's exact 95 % interval, with what it assumes (``evaluate.binomial_interval``)."""
    iv = m.get("false_alarm_interval")
    if iv is None:
        return ""
    rec = m.get("n_healthy_recordings")
    return (f" Taking the windows as independent, its exact 95 % interval is {iv[0]:.3f}-{iv[1]:.3f}; they come from "
            f"{rec if rec is not None else 'an unknown number of'} healthy recording{'' if rec == 1 else 's'}, "
            f"so the uncertainty is wider.")


def _summary(m: dict) -> str:
    base_alarms = m.get("baseline_envelope_false_alarm_rate")
    lines = [f"# Sim-to-real benchmark: {m['real']}", "",
             f"Model `{m['model']}` ({m['representation']}{', AdaBN' if m['adabn'] else ''}"
             f"{', ensemble of ' + str(m['n_members']) if m.get('n_members', 1) > 1 else ''}), trained on synthetic "
             f"dataset `{m['dataset_id']}` only. {m['n_recordings']} recordings, {m['n_windows']} windows.", "",
             _prior_line(m), "",
             "| | accuracy | macro-F1 | balanced accuracy | healthy recall | false alarms |",
             "|---|---|---|---|---|---|",
             f"| model | {m['accuracy']:.3f} | {m['macro_f1']:.3f} | {_score(m.get('balanced_accuracy'))} | "
             f"{_score(m.get('healthy_recall'))} | {_score(m.get('false_alarm_rate'))} |",
             f"| envelope baseline (no training) | {m['baseline_envelope_accuracy']:.3f} | "
             f"{m['baseline_envelope_macro_f1']:.3f} | | {_score(_one_minus(base_alarms))} | {_score(base_alarms)} |",
             f"| chance (uniform / majority class) | {m['chance_uniform_accuracy']:.3f} / "
             f"{m['chance_majority_accuracy']:.3f} | | | | |"]
    lc = m.get("label_consistent")
    if lc is not None:
        lines += [f"| model, label-consistent subset ({lc['n_recordings']} recordings, {lc['n_windows']} windows) | "
                  f"{_score(lc['accuracy'])} | {_score(lc['macro_f1'])} | {_score(lc.get('balanced_accuracy'))} | "
                  f"{_score(lc.get('healthy_recall'))} | {_score(lc.get('false_alarm_rate'))} |",
                  f"| envelope baseline, label-consistent subset | {_score(lc['baseline_envelope_accuracy'])} | "
                  f"{_score(lc['baseline_envelope_macro_f1'])} | | | |", "",
                  f"The label-consistent windows are {lc['n_windows']} of {m['n_windows']}: a model right on all of "
                  f"them and on none of the other {lc['n_windows_outside']}, whose recordings' spectra contradict "
                  f"their labels, scores {lc['all_windows_ceiling']:.3f} on all windows (balanced accuracy "
                  f"{_score(lc.get('balanced_ceiling'))}). This one calls "
                  f"{lc['n_right_outside']} of those {lc['n_windows_outside']} by their label."]
    lines += ["", "False alarms: the share of healthy windows called faulty (n/a where a set holds no healthy window; "
                  "missed faults: the share of faulty windows called healthy)."]
    lines += ["", f"Mean recall over the classes present (balanced accuracy, which the class mix does not move): "
                  f"{m['balanced_accuracy']:.3f}."] if m.get("balanced_accuracy") is not None else []
    if m.get("n_healthy_windows"):
        lines += ["", f"Healthy windows: {m['n_healthy_windows']}; healthy recall {m['healthy_recall']:.3f}, "
                      f"**false alarms {m['false_alarm_rate']:.3f}** ({m['n_false_alarms']} healthy windows called "
                      f"faulty; envelope baseline {_score(m.get('baseline_envelope_false_alarm_rate'))})."
                      + _interval_line(m)]
    else:
        lines += ["", "No healthy recording: the false-alarm rate is not measured on this set."]
    if m.get("missed_fault_rate") is not None:
        lines += [f"Faulty windows called healthy (missed faults): {m['missed_fault_rate']:.3f}. Windows with no "
                  f"class at {UNSURE_BELOW:.0%} or more of the pooled probability (unsure): {m['unsure_share']:.3f}."]
    if m.get("real_ece") is not None:
        lines += [f"Calibration on these windows (the probabilities they are called by): expected calibration error "
                  f"{m['real_ece']:.3f} (0: a top probability of p is right a share p of the time; reliability.png)."]
    lines += ["", "| class | model recall | baseline recall | windows |", "|---|---|---|---|"]
    for lab in m["labels"]:
        lines.append(f"| {lab} | {m['per_class_recall'][lab]:.3f} | {m['baseline_envelope_per_class_recall'][lab]:.3f}"
                     f" | {m['per_class'][lab]['support']} |")
    tau = {k: v for k, v in (m.get("size_kendall_tau") or {}).items() if v is not None}
    lines += ["", f"Recording-level majority vote accuracy: {m['recording_majority_accuracy']:.3f}"
                  + (f"; healthy recordings called faulty by their majority vote: {m['recording_false_alarms']} of "
                     f"{m['n_healthy_recordings']}." if m.get("n_healthy_recordings") else "."),
              ("Size rank (Kendall's tau of predicted against true size, per class): "
               + ", ".join(f"{k} {v:.2f}" for k, v in tau.items()) + ".") if tau else "",
              f"Size MAE where known: {m['size_mae_mm']:.3f} mm (one constant, the training mean "
              f"{m['size_mean_mm_train']:.3f} mm, for every window: {m['size_mae_mm_constant']:.3f} mm)."
              if m.get("size_mae_mm") is not None else "", "",
              *([f"Left out, shorter than one window: {', '.join(d['recording'] for d in m['dropped_recordings'])}.",
                 ""] if m.get("dropped_recordings") else []),
              *([f"Outside the machine the model was trained on (another bearing, or a speed it never saw): "
                 f"{', '.join(r['recording'] for r in m['per_recording'] if r.get('warnings'))} (metrics.json, "
                 f"per_recording warnings).", ""] if any(r.get("warnings") for r in m["per_recording"]) else []),
              "![confusion matrix](confusion_matrix.png)", ""]
    return "\n".join(lines)
