"""Diagnose unlabelled recordings with a trained model (``acbb diagnose``): the decision a user acts on.

``acbb benchmark`` scores a model on recordings whose labels are known; a user monitoring a machine has recordings
whose state is the question. ``diagnose`` reads the same way the benchmark does (each recording resampled to the
model's training rate and cut into windows of its shaft revolutions, each member's calibrated probabilities pooled,
each window called under the prior of a monitored machine: ``training.benchmark.window_calls``), so a window is
called here exactly as the benchmark calls it, and then gives per recording:

- the **decision**: the class most of its windows are called (``training.benchmark.recording_decision``, the
  benchmark's recording-level vote; a tie goes to the class of the higher mean probability), with the share of
  windows behind it;
- each class's share of the windows and its mean probability;
- the share of *unsure* windows (no class at half of the probability or more);
- for a fault decision, the median predicted defect size over the windows called that fault [mm];
- the training-free envelope baseline's call (``training.baseline.envelope_diagnosis``, majority over windows) and
  the characteristic frequencies at the recording's speed, for a reader who wants to check the fault lines; with an
  output folder, a figure of the recording's squared envelope spectrum with those lines marked and of its windows'
  probabilities (``diagnosis_figure``).

Nothing is learnt from the recordings: the weights, temperatures and normalisation are the checkpoint's.
"""

from __future__ import annotations

import csv
import sys
from collections import Counter
from pathlib import Path

import numpy as np

from acbb_sim.dataset.checks import folder_lock, open_run_folder, remove_new_folder, write_json
from acbb_sim.dataset.recordings import Recording

from .baseline import envelope_diagnosis
from .benchmark import UNSURE_BELOW, _inputs, _load_members, mark_fault_lines, recording_decision, window_calls
from .domain import recording_warnings
from .evaluate import HEALTHY_PRIOR, training_prior

__all__ = ["diagnose", "recording_decision", "DIAGNOSIS_FILE", "WINDOWS_FILE"]

DIAGNOSIS_FILE = "diagnosis.json"  # OUT/diagnosis.json: one entry per recording (``diagnose``)
WINDOWS_FILE = "windows.csv"  # OUT/windows.csv: one row per window, as the benchmark's windows.csv without labels


def diagnose(model_path, recordings: list[Recording], out_dir=None, *, healthy_prior: float | None = HEALTHY_PRIOR,
             batch_size: int = 256, overwrite: bool = False) -> list[dict]:
    """Call each window of each recording and decide each recording (module docstring).

    Parameters
    ----------
    model_path : a checkpoint, a run folder, or a list of them pooled as one ensemble (``acbb benchmark --model``)
    recordings : list of Recording, at any rate (each is resampled to the model's training rate); ``label`` unused
    out_dir : folder for ``diagnosis.json``, ``windows.csv`` and one ``diagnosis_<recording>.png`` each, or None
        (nothing written). A folder that holds an earlier diagnosis (or a run's or a report's results:
        ``acbb_sim.dataset.checks.RUN_ARTEFACTS``) is refused unless ``overwrite``, which removes them first; one
        writer at a time (``folder_lock``); nothing is written until every recording is called, and a failure
        while writing leaves no part of this diagnosis behind
    healthy_prior : the decision's prior of a healthy bearing (None: the training prior)

    Returns
    -------
    list of dict, one per recording: ``recording``, ``n_windows``, ``decision``, ``decision_share``,
    ``window_share`` and ``mean_probability`` (per class), ``unsure_share``, ``size_mm_median`` (None for healthy),
    ``envelope_baseline``, ``frequencies_hz``, ``speed_rpm``, ``fs_hz`` (the recording's own rate), ``warnings``
    (``training.domain.recording_warnings``: another bearing, or a speed outside the trained range)
    """
    if healthy_prior is not None and not 0.0 < healthy_prior < 1.0:
        raise ValueError(f"--healthy-prior: must be a probability strictly between 0 and 1 (or none: the training "
                         f"prior), got {healthy_prior!r}")
    if not recordings:
        raise ValueError("diagnose: no recording given")
    models, ckpt, members = _load_members(model_path)
    labels = list(ckpt["labels"])
    train_prior = training_prior(ckpt, labels)
    temps = [float(c.get("temperature") or 1.0) for c in members]
    fs_train = ckpt.get("train_fs_hz") or 12000.0
    if out_dir is not None:  # a bad or occupied --out fails before any window is called
        open_run_folder(out_dir, "--out", overwrite, check_only=True, inputs=_paths(model_path))
    results, rows, names, figures = [], [], Counter(), []
    for rec in recordings:
        names[rec.name] += 1  # two files of one name (day1/acc.npy, day2/acc.npy): acc, acc-2
        name = rec.name if names[rec.name] == 1 else f"{rec.name}-{names[rec.name]}"
        at = rec.resampled(fs_train)
        x, raw = _inputs(at, members)
        if not len(raw):
            raise ValueError(f"{rec.name}: {len(rec.signal)} samples at {rec.fs_hz:g} Hz, shorter than one window "
                             f"of the model ({raw.shape[-1]} samples at {fs_train:g} Hz)")
        prob, size = window_calls(models, x, temps, labels, healthy_prior, train_prior, ckpt["normalisation"],
                                  batch_size)
        pred = prob.argmax(-1)
        decision, share = recording_decision(prob, labels)
        called = pred == labels.index(decision)
        base = Counter(envelope_diagnosis(w, at.fs_hz, at.frequencies_hz)[0] for w in raw).most_common(1)[0][0]
        results.append({
            "recording": name, "path": rec.meta.get("path"), "fs_hz": rec.fs_hz, "speed_rpm": rec.speed_rpm,
            "n_windows": int(len(pred)), "decision": decision, "decision_share": share,
            "window_share": {lab: float(np.mean(pred == k)) for k, lab in enumerate(labels)},
            "mean_probability": {lab: float(v) for lab, v in zip(labels, prob.mean(0), strict=True)},
            "unsure_share": float(np.mean(prob.max(-1) < UNSURE_BELOW)),
            "size_mm_median": None if decision == "healthy" else float(np.median(size[called])),
            "envelope_baseline": base,
            "frequencies_hz": {k: float(v) for k, v in at.frequencies_hz.items()},
            "healthy_prior": healthy_prior,
            # outside the bearing or the speeds the model was trained on (training.domain): printed, and kept here
            "warnings": recording_warnings(rec.bearing, rec.speed_rpm, ckpt.get("train_machine"))})
        rows += [[name, i, labels[pred[i]], *(f"{p:.6f}" for p in prob[i]), f"{size[i]:.4f}"]
                 for i in range(len(pred))]
        if out_dir is not None:  # the figure's spectrum only: the resampled recording is not kept
            figures.append((figure_spectrum(at), prob, results[-1], f"diagnosis_{name}.png"))
    if out_dir is not None:
        with folder_lock(out_dir, "--out"):  # one writer per folder
            _write(Path(out_dir), overwrite, model_path, labels, results, rows, figures)
    return results


def _write(out: Path, overwrite: bool, model_path, labels: list[str], results: list[dict], rows: list[list],
           figures: list[tuple]) -> None:
    """``diagnose``'s files in ``out``: the folder checked again under its lock, then filled; on any failure what this
    call wrote is removed (and the folder, where this call created it)."""
    created = open_run_folder(out, "--out", overwrite, inputs=_paths(model_path))
    try:
        for spectrum, prob, result, name in figures:
            diagnosis_figure(spectrum, prob, labels, result, out / name)
        write_json(out / DIAGNOSIS_FILE, {"model": [str(p) for p in _paths(model_path)], "labels": labels,
                                          "recordings": results})
        tmp = out / f".{WINDOWS_FILE}.tmp"
        with open(tmp, "w", newline="") as f:
            w = csv.writer(f)
            w.writerow(["recording", "window", "predicted", *(f"p_{lab}" for lab in labels), "size_mm"])
            w.writerows(rows)
        tmp.replace(out / WINDOWS_FILE)
    except BaseException:
        remove_new_folder(out, created)
        raise


def figure_spectrum(rec: Recording) -> tuple[np.ndarray, np.ndarray]:
    """The part of a recording ``diagnosis_figure`` draws: its squared envelope spectrum, demodulated in the envelope
    baseline's band (``training.baseline.default_band``), up to 4 x BPFI, normalised to its peak.

    Parameters
    ----------
    rec : the recording at the model's rate

    Returns
    -------
    f : (K,) frequencies [Hz], 0 < f <= 4 x BPFI;  ses : (K,) the squared envelope spectrum over its maximum [-]
    """
    from acbb_sim.physics.spectra import squared_envelope_spectrum

    from .baseline import default_band

    f, ses = squared_envelope_spectrum(rec.signal - rec.signal.mean(), rec.fs_hz, band=default_band(rec.fs_hz))
    keep = (f > 0) & (f <= 4 * rec.frequencies_hz["bpfi"])
    return f[keep], ses[keep] / ses[keep].max()


def diagnosis_figure(spectrum: tuple[np.ndarray, np.ndarray], prob: np.ndarray, labels: list[str], result: dict,
                     path) -> None:
    """One recording's figure: its squared envelope spectrum with the first three harmonics of BPFO, BPFI and 2xBSF
    marked, and below it each window's class probabilities in the order of the windows, with the decision in the
    title.

    Parameters
    ----------
    spectrum : ``figure_spectrum`` of the recording;  prob : (B, n_classes) its windows' probabilities
    labels : the classes;  result : its entry of ``diagnose`` (``frequencies_hz``, ``speed_rpm`` and the decision)
    path : the PNG to write
    """
    from matplotlib.figure import Figure  # not pyplot: the caller's backend stays as it is

    fig = Figure(figsize=(9, 6.6))
    ax = fig.subplots(2, 1)
    f, ses = spectrum
    ax[0].plot(f, ses, lw=0.7, color="k")
    mark_fault_lines(ax[0], result["frequencies_hz"])
    ax[0].set_xlabel("frequency [Hz]")
    ax[0].set_ylabel("normalised squared envelope [-]")
    ax[0].legend(loc="upper right", frameon=False)
    ax[0].set_title(f"{result['recording']}: {result['decision']} ({result['decision_share']:.0%} of "
                    f"{result['n_windows']} windows) at {result['speed_rpm']:g} rpm")
    colours = {"healthy": "tab:blue", "outer_race": "tab:red", "inner_race": "tab:green", "ball": "tab:purple"}
    for k, lab in enumerate(labels):
        ax[1].plot(np.arange(len(prob)), prob[:, k], marker=".", lw=0.8, color=colours.get(lab), label=lab)
    ax[1].axhline(UNSURE_BELOW, color="0.6", lw=0.6, ls=":")
    ax[1].set_ylim(-0.02, 1.02)
    ax[1].set_xlabel("window (in time order)")
    ax[1].xaxis.get_major_locator().set_params(integer=True)
    ax[1].set_ylabel("probability (the decision's prior)")
    fig.tight_layout(rect=(0, 0.05, 1, 1))  # room below for the legend, which covers no data there
    fig.legend(*ax[1].get_legend_handles_labels(), loc="lower center", ncol=len(labels), frameon=False)
    path = Path(path)
    tmp = path.with_name(f".{path.name}.tmp")  # complete or absent: a stopped run leaves no half-written figure
    fig.savefig(tmp, dpi=100, format="png")
    tmp.replace(path)


def _paths(model_path) -> list:
    return list(model_path) if isinstance(model_path, list | tuple) else [model_path]


def print_diagnosis(results: list[dict], file=None) -> None:
    """The decision of each recording, then its classes' window shares and mean probabilities (to ``file``, default
    standard output)."""
    file = sys.stdout if file is None else file
    for r in results:
        prior = r["healthy_prior"]
        size = "" if r["size_mm_median"] is None else f", defect size ~{r['size_mm_median']:.2f} mm (median)"
        print(f"{r['recording']}: {r['decision']} ({r['decision_share']:.0%} of {r['n_windows']} windows"
              f"{size}; unsure windows {r['unsure_share']:.0%}; "
              + ("the network's own prior" if prior is None else f"prior of healthy {prior:.2f}")
              + f"; envelope baseline: {r['envelope_baseline']})", file=file)
        for lab, share in r["window_share"].items():
            print(f"  {lab:11s} windows {share:6.1%}   mean probability {r['mean_probability'][lab]:.3f}", file=file)
        f = r["frequencies_hz"]
        print("  at " + f"{r['speed_rpm']:g} rpm: " + ", ".join(f"{k} {v:.1f} Hz" for k, v in f.items()), file=file)
        for w in r.get("warnings") or []:
            print(f"  warning: {w}", file=file)
