"""Held-out metrics for a trained model and for the classical-feature baseline, and ``acbb evaluate``.

``report`` is the pure part: predictions in, metrics out (scikit-learn). Sizes are scored on the rows whose true
class is a fault (healthy rows have no defect), with the size head's prediction whatever class was predicted.
"""

from __future__ import annotations

import dataclasses
import json
import re
from pathlib import Path

import numpy as np
import pyarrow.parquet as pq
import torch
from sklearn.ensemble import RandomForestClassifier, RandomForestRegressor
from sklearn.metrics import accuracy_score, confusion_matrix, f1_score, precision_recall_fscore_support
from torch.utils.data import DataLoader

from acbb_sim.dataset.checks import folder_lock, open_run_folder, remove_new_folder, write_json

from .data import Augment, ShardWindows, WindowSpec, iter_rows, read_dataset_info, scan_split
from .features import FEATURE_NAMES, classical_features
from .model import WDCNN, ModelConfig

__all__ = ["pool_members", "HEALTHY_PRIOR", "training_prior", "shift_prior", "fit_temperature", "calibrated_nll",
           "report", "alarm_scores", "binomial_interval", "calibration_error", "plot_reliability", "size_rank_scores",
           "predict", "per_recording", "recording_metrics", "baseline", "plot_confusion",
           "load_checkpoint", "weights_sha256", "ENSEMBLE_FILE", "ensemble_checkpoints", "ensemble_test_metrics",
           "ensemble_report", "evaluate_checkpoint"]

ENSEMBLE_FILE = "ensemble.json"  # RUN/ensemble.json: the members of a seed ensemble (acbb train --seeds N)


def pool_members(logits) -> np.ndarray:
    """An ensemble's class probabilities from its members' logits, shape (M, N, K) -> (N, K).

    The normalised geometric mean of the members' probabilities, which is the softmax of their mean logit
    (log-linear opinion pooling, Genest & Zidek, Statistical Science 1 (1986) 114; a product of experts, Hinton,
    Neural Computation 14 (2002) 1771): a class one member rules out stays unlikely, where the arithmetic mean
    lets the other member's confidence carry it. Measured against the arithmetic mean on the four development
    sets with four default pairs, without retraining (docs/experiments.md, "Pooling the pair by the geometric
    mean", 2026-12-22): +0.002 to +0.005 on their
    mean accuracy, the drive end's macro-F1 +0.02; a fifth pair, of a fresh seed, −0.000; the hybrid pairs of seed 0
    +0.024 (drive end) and +0.081 (fan end).
    """
    z = np.mean(np.asarray(logits, dtype=np.float64), axis=0)  # (N, K)
    z -= z.max(axis=-1, keepdims=True)
    p = np.exp(z)
    return p / p.sum(axis=-1, keepdims=True)


HEALTHY_PRIOR = 0.5
"""The prior probability of a healthy bearing that the decision on real recordings assumes (``shift_prior``).

The network is trained on class-balanced data (``TrainConfig.balance_classes``), so its probabilities answer "which
of four equally likely classes?": a healthy machine is a priori one case in four. A machine under monitoring is
healthy far more often than that; 0.5 says only "as likely healthy as faulty", the three faults sharing the other
half in their training proportions. It is a statement about the machine, not a value fitted to any recording set
(docs/experiments.md, "The decision under a healthy prior, and calibrated members"); ``acbb benchmark
--healthy-prior`` sets another, ``none`` keeps the training prior."""


def training_prior(ckpt: dict, labels) -> np.ndarray:
    """The class prior a checkpoint's network was trained under, shape (K,), summing to 1.

    ``ckpt["class_prior"]`` where the trainer stored it; else uniform for a class-balanced run (checkpoints before
    that key), which is what class weighting makes of any class mix.
    """
    if ckpt.get("class_prior") is not None:
        prior = np.asarray(ckpt["class_prior"], dtype=np.float64)
    else:
        prior = np.full(len(labels), 1.0 / len(labels))
    return prior / prior.sum()


def shift_prior(prob, labels, healthy_prior: float | None, train_prior) -> np.ndarray:
    """Class probabilities under another class prior: Bayes' rule, ``p'(c|x) ~ p(c|x) pi'(c) / pi(c)``.

    The prior adjustment of a classifier's outputs (Saerens, Latinne & Decaestecker, Neural Computation 14 (2002)
    21, eq. 2.4): the likelihoods the network learned are kept, only the prior changes. The new prior ``pi'`` gives
    ``healthy`` the probability ``healthy_prior`` and the fault classes the rest, in their training proportions.

    Parameters
    ----------
    prob : array_like, shape (N, K)
        Class probabilities under the training prior (rows sum to 1).
    labels : sequence of str, length K
        Class names; one of them is ``"healthy"``.
    healthy_prior : float in (0, 1), or None
        The new prior of ``healthy``; None returns ``prob`` unchanged.
    train_prior : array_like, shape (K,)
        The training prior ``pi`` (``training_prior``).

    Returns
    -------
    ndarray, shape (N, K)
        Rows summing to 1; the same argmax as ``prob`` when ``healthy_prior`` equals the training prior of healthy.
    """
    prob = np.asarray(prob, dtype=np.float64)
    if healthy_prior is None:
        return prob
    if not 0.0 < healthy_prior < 1.0:
        raise ValueError(f"healthy prior: must lie strictly between 0 and 1, got {healthy_prior!r}")
    pi = np.asarray(train_prior, dtype=np.float64)
    h = list(labels).index("healthy")
    faults = np.arange(len(pi)) != h
    new = np.where(faults, (1.0 - healthy_prior) * pi / pi[faults].sum(), healthy_prior)
    p = prob * (new / pi)
    return p / p.sum(axis=-1, keepdims=True)


def calibrated_nll(logits, y_true, temperature: float, n_classes: int) -> float:
    """The class-balanced mean negative log-likelihood of ``softmax(logits / temperature)`` [nats].

    Each window weighs the inverse of its class's count, so every class counts alike: the network is trained under a
    uniform class prior (class weighting), and an unweighted NLL on a split with fewer healthy windows would fit the
    split's class mix into the temperature.

    Parameters
    ----------
    logits : array_like, shape (N, K)
    y_true : array_like of int, shape (N,)
    temperature : float > 0
    n_classes : int
        K.
    """
    z = np.asarray(logits, dtype=np.float64) / temperature
    z = z - z.max(axis=-1, keepdims=True)
    logp = z - np.log(np.exp(z).sum(axis=-1, keepdims=True))
    y = np.asarray(y_true, dtype=int)
    counts = np.bincount(y, minlength=n_classes).astype(float)
    w = 1.0 / counts[y]
    return float(-(w * logp[np.arange(len(y)), y]).sum() / w.sum())


def fit_temperature(logits, y_true, n_classes: int) -> float:
    """Temperature scaling: the ``T`` that minimises ``calibrated_nll`` on held-out windows (Guo, Pleiss, Sun &
    Weinberger, "On calibration of modern neural networks", ICML 2017, Sec. 4.2).

    One scalar per network, fitted on the synthetic validation split after training; it divides the logits, so the
    argmax of one network is unchanged and only how sure it says it is moves. Searched on ``log T`` in
    [log 0.05, log 20] (bounded Brent); returns 1.0 for fewer than two classes present (nothing to calibrate on).

    Parameters
    ----------
    logits : array_like, shape (N, K)
        The network's logits on the held-out windows.
    y_true : array_like of int, shape (N,)
        Their classes.
    n_classes : int
        K.
    """
    from scipy.optimize import minimize_scalar

    if len(np.unique(np.asarray(y_true))) < 2:
        return 1.0
    res = minimize_scalar(lambda u: calibrated_nll(logits, y_true, float(np.exp(u)), n_classes),
                          bounds=(np.log(0.05), np.log(20.0)), method="bounded", options={"xatol": 1e-4})
    return float(np.exp(res.x))


def calibration_error(prob, y_true, n_bins: int = 15) -> dict:
    """How far the top-class probability is from how often that class is right: the expected calibration error.

    Naeini, Cooper & Hauskrecht, AAAI 2015; Guo et al., ICML 2017, Sec. 2: the windows are binned by their top
    probability ``conf`` into ``n_bins`` equal bins of [0, 1]; ``ECE = sum_b (n_b / N) |acc_b - conf_b|``, with
    ``acc_b`` the share of bin ``b``'s windows whose top class is the true one and ``conf_b`` their mean top
    probability. 0 for probabilities that mean what they say; a model that says 0.9 and is right half of the time
    adds 0.4 for those windows.

    Parameters
    ----------
    prob : array_like, shape (N, K), rows summing to 1;  y_true : array_like of int, shape (N,), N >= 1
    n_bins : int

    Returns
    -------
    dict
        ``ece`` (float, dimensionless, in [0, 1]) and ``bins``: per non-empty bin ``[low, high, n, mean confidence,
        accuracy]``, the points of a reliability diagram.
    """
    prob, y_true = np.asarray(prob, dtype=float), np.asarray(y_true)
    if prob.ndim != 2 or len(prob) != len(y_true) or len(prob) == 0:
        raise ValueError(f"calibration_error: need (N >= 1, K) probabilities and N classes, got {prob.shape} and "
                         f"{y_true.shape}")
    conf, right = prob.max(-1), prob.argmax(-1) == y_true
    which = np.minimum((conf * n_bins).astype(int), n_bins - 1)  # conf 1.0 in the last bin
    ece, bins = 0.0, []
    for b in range(n_bins):
        sel = which == b
        if sel.any():
            c, a = float(conf[sel].mean()), float(right[sel].mean())
            ece += sel.mean() * abs(a - c)
            bins.append([b / n_bins, (b + 1) / n_bins, int(sel.sum()), c, a])
    return {"ece": float(ece), "bins": bins}


def plot_reliability(bins: list, path, title: str) -> None:
    """A reliability diagram (``calibration_error``'s bins): each bin's accuracy against its mean confidence, the
    diagonal where they agree, the bins' window counts beneath."""
    from matplotlib.figure import Figure

    fig = Figure(figsize=(5, 5.6))
    ax, hist = fig.subplots(2, 1, sharex=True, gridspec_kw={"height_ratios": [3, 1]})
    ax.plot([0, 1], [0, 1], color="0.6", lw=0.8, ls="--", label="probability = accuracy")
    if bins:
        b = np.asarray(bins, dtype=float)
        ax.plot(b[:, 3], b[:, 4], marker="o", color="k", lw=1.0, label="windows binned by top probability")
        hist.bar((b[:, 0] + b[:, 1]) / 2, b[:, 2], width=b[0, 1] - b[0, 0], color="0.7", edgecolor="0.4")
    ax.set_ylabel("share right")
    ax.set_xlim(0, 1)
    ax.set_ylim(0, 1.02)
    ax.legend(loc="upper left", frameon=False)
    ax.set_title(title)
    hist.set_xlabel("top-class probability")
    hist.set_ylabel("windows")
    fig.tight_layout()
    fig.savefig(path, dpi=100)


def report(y_true, y_pred, size_true_mm, size_pred_mm, labels, prefix: str = "test") -> dict:
    """Accuracy, macro-F1, per-class precision/recall/F1, confusion matrix, and size MAE/RMSE [mm].

    Parameters
    ----------
    y_true, y_pred : array_like of int, shape (N,)
        Class ids (indices into ``labels``).
    size_true_mm, size_pred_mm : array_like, shape (N,)
        Defect length [mm]; ``size_pred_mm`` may be None (no size model).
    labels : sequence of str
        Label vocabulary; ``labels[0]`` must be ``healthy``.
    """
    y_true, y_pred = np.asarray(y_true), np.asarray(y_pred)
    ids = list(range(len(labels)))
    p, r, f, n = precision_recall_fscore_support(y_true, y_pred, labels=ids, zero_division=0)
    out = {
        f"{prefix}_n_windows": int(y_true.size),
        f"{prefix}_accuracy": float(accuracy_score(y_true, y_pred)),
        f"{prefix}_macro_f1": float(f1_score(y_true, y_pred, labels=ids, average="macro", zero_division=0)),
        f"{prefix}_per_class": {lab: {"precision": float(p[i]), "recall": float(r[i]), "f1": float(f[i]),
                                      "support": int(n[i])} for i, lab in enumerate(labels)},
        "labels": list(labels),
        "confusion_matrix": confusion_matrix(y_true, y_pred, labels=ids).tolist(),  # rows true, columns predicted
    }
    if size_pred_mm is not None:
        faulty = y_true != labels.index("healthy")
        e = np.asarray(size_pred_mm, dtype=float)[faulty] - np.asarray(size_true_mm, dtype=float)[faulty]
        out[f"{prefix}_size_mae_mm"] = float(np.mean(np.abs(e))) if e.size else None
        out[f"{prefix}_size_rmse_mm"] = float(np.sqrt(np.mean(e**2))) if e.size else None
    return out


def alarm_scores(y_true, y_pred, labels) -> dict:
    """What a monitoring user acts on: how often a healthy machine is called faulty, and a fault healthy.

    Parameters
    ----------
    y_true, y_pred : array_like of int, shape (N,)
        Class ids (indices into ``labels``, which holds ``healthy``).
    labels : sequence of str

    Returns
    -------
    dict
        ``n_healthy_windows``; ``healthy_recall``, the share of healthy windows called healthy, and
        ``false_alarm_rate``, the share called faulty (any fault class; 1 - the recall), with ``n_false_alarms``;
        ``missed_fault_rate``, the share of faulty windows called healthy. A rate over no window is None, not 0.
        ``false_alarm_interval``: the exact 95 % interval of the false-alarm rate ([low, high],
        :func:`binomial_interval`), None without healthy windows.
    """
    y_true, y_pred = np.asarray(y_true), np.asarray(y_pred)
    h = list(labels).index("healthy")
    healthy = y_true == h
    n_h, n_f = int(healthy.sum()), int((~healthy).sum())
    alarms = int(np.sum(healthy & (y_pred != h)))
    return {"n_healthy_windows": n_h, "n_false_alarms": alarms,
            "healthy_recall": (n_h - alarms) / n_h if n_h else None,
            "false_alarm_rate": alarms / n_h if n_h else None,
            "false_alarm_interval": list(binomial_interval(alarms, n_h)) if n_h else None,
            "missed_fault_rate": float(np.sum(~healthy & (y_pred == h))) / n_f if n_f else None}


def binomial_interval(k: int, n: int, level: float = 0.95) -> tuple[float, float]:
    """The exact (Clopper-Pearson) interval of a rate from ``k`` events in ``n`` trials.

    Clopper & Pearson, Biometrika 26 (1934) 404: ``low`` is the rate at which ``k`` or more events have probability
    ``(1 - level) / 2``, ``high`` the rate at which ``k`` or fewer have it; by the beta-binomial identity
    ``low = B^-1((1 - level) / 2; k, n - k + 1)`` and ``high = B^-1((1 + level) / 2; k + 1, n - k)`` (0 for ``k =
    0``, 1 for ``k = n``). The trials are taken as independent; the windows of one recording are not, so for
    windows the interval is a lower bound of the uncertainty: the figure it qualifies rests on few recordings.

    Returns
    -------
    (low, high) : tuple of float, dimensionless, 0 <= low <= k / n <= high <= 1
    """
    from scipy.stats import beta

    if not 0 <= k <= n or n < 1:
        raise ValueError(f"binomial_interval: need 0 <= k <= n and n >= 1, got k={k}, n={n}")
    tail = (1.0 - level) / 2.0
    low = 0.0 if k == 0 else float(beta.ppf(tail, k, n - k + 1))
    high = 1.0 if k == n else float(beta.ppf(1.0 - tail, k + 1, n - k))
    return low, high


def size_rank_scores(y_true, size_true_mm, size_pred_mm, labels) -> dict:
    """Does the predicted size follow the true one: Kendall's tau-b of predicted against true defect size over the
    windows of each fault class with a known size (Kendall 1945; ``scipy.stats.kendalltau``), per class.

    Parameters
    ----------
    y_true : (N,) int;  size_true_mm, size_pred_mm : (N,) float [mm], NaN where unknown
    labels : sequence of str

    Returns
    -------
    dict
        Fault label -> tau (None where the class has fewer than two distinct known sizes).
    """
    from scipy.stats import kendalltau

    y_true = np.asarray(y_true)
    s_true, s_pred = np.asarray(size_true_mm, float), np.asarray(size_pred_mm, float)
    out = {}
    for k, lab in enumerate(labels):
        if lab == "healthy":
            continue
        sel = (y_true == k) & np.isfinite(s_true) & np.isfinite(s_pred)
        if len(np.unique(s_true[sel])) < 2:
            out[lab] = None
            continue
        out[lab] = float(kendalltau(s_true[sel], s_pred[sel]).statistic)
    return out


@torch.no_grad()
def predict(model: WDCNN, loader, size_mean_mm: float, size_std_mm: float, device="cpu") -> dict:
    """Run the model over a loader of ``(x, label, size_mm, sample_id)``; returns numpy arrays."""
    model.eval()
    out = {"y_true": [], "y_pred": [], "logits": [], "size_true_mm": [], "size_pred_mm": [], "sample_id": []}
    for x, y, size, sid in loader:
        logits, s = model(x.to(device))  # (B, K), (B,)
        out["y_true"].append(y.numpy())
        out["y_pred"].append(logits.argmax(-1).cpu().numpy())
        out["logits"].append(logits.float().cpu().numpy())
        out["size_true_mm"].append(size.numpy())
        out["size_pred_mm"].append((s.cpu() * size_std_mm + size_mean_mm).numpy())
        out["sample_id"].append(sid.numpy())
    return {k: np.concatenate(v) for k, v in out.items()}


def per_recording(pred: dict) -> dict:
    """Window predictions -> one per recording (``sample_id``): mean logits and mean predicted size."""
    ids, inv = np.unique(pred["sample_id"], return_inverse=True)
    n = np.bincount(inv).astype(float)

    def mean(a):  # (N, ...) -> (R, ...)
        out = np.zeros((ids.size, *a.shape[1:]))
        np.add.at(out, inv, a)
        return out / n.reshape(-1, *([1] * (a.ndim - 1)))

    logits = mean(pred["logits"])
    return {"y_true": np.rint(mean(pred["y_true"].astype(float))).astype(int), "y_pred": logits.argmax(-1),
            "size_true_mm": mean(pred["size_true_mm"]), "size_pred_mm": mean(pred["size_pred_mm"])}


def recording_metrics(pred: dict, labels) -> dict:
    """Accuracy and size MAE per recording (windows of one row pooled), beside the per-window figures."""
    rec = per_recording(pred)
    m = report(rec["y_true"], rec["y_pred"], rec["size_true_mm"], rec["size_pred_mm"], labels, "test_recording")
    return {"test_n_recordings": m["test_recording_n_windows"], "test_recording_accuracy": m["test_recording_accuracy"],
            "test_recording_size_mae_mm": m["test_recording_size_mae_mm"]}


def _feature_table(files, spec: WindowSpec, labels):
    """Classical features of every window (first channel, not normalised), streamed row by row."""
    X, y, size = [], [], []
    for path in files:
        for rg in range(pq.ParquetFile(path).num_row_groups):
            for sig, m in iter_rows(path, rg, spec.channels[:1]):
                w = spec.cut(sig, m["fs_hz"], m["speed_rpm"])[:, 0]  # (W, n): the row's windows, in one batch
                X.append(classical_features(w, m["fs_hz"], m["bpfo_hz"], m["bpfi_hz"], m["bsf_hz"]))
                y += [labels.index(m["fault"])] * len(w)
                size += [m["defect_length_mm"] if m["fault"] != "healthy" else 0.0] * len(w)
    return np.concatenate(X) if X else np.empty((0, len(FEATURE_NAMES))), np.array(y), np.array(size)


def baseline(train_files, test_files, spec: WindowSpec, labels, seed: int = 0, n_jobs: int = 1) -> dict:
    """Random forests on classical features (``FEATURE_NAMES``), trained and tested on the given splits.

    Windows are cut as for the CNN's evaluation (non-overlapping, of ``window_length`` samples or
    ``window_revolutions`` turns). Returns ``baseline_test_*`` metrics (``report``) plus the feature names. The
    forests are grown on ``n_jobs`` threads; their trees depend on ``seed`` only, not on ``n_jobs``.
    """
    spec = WindowSpec(spec.window_length, None, spec.channels, "raw", window_revolutions=spec.window_revolutions)
    Xtr, ytr, str_ = _feature_table(train_files, spec, labels)
    Xte, yte, ste = _feature_table(test_files, spec, labels)
    clf = RandomForestClassifier(n_estimators=300, min_samples_leaf=2, random_state=seed, n_jobs=n_jobs).fit(Xtr, ytr)
    faulty = ytr != labels.index("healthy")
    size_pred = None
    if faulty.any():
        reg = RandomForestRegressor(n_estimators=300, min_samples_leaf=2, random_state=seed, n_jobs=n_jobs)
        size_pred = reg.fit(Xtr[faulty], str_[faulty]).predict(Xte)
    out = report(yte, clf.predict(Xte), ste, size_pred, list(labels), prefix="baseline_test")
    out.pop("labels")
    out["baseline_confusion_matrix"] = out.pop("confusion_matrix")
    out["baseline_features"] = list(FEATURE_NAMES)
    out["baseline_model"] = "RandomForestClassifier/Regressor(n_estimators=300, min_samples_leaf=2)"
    return out


def plot_confusion(cm, labels, path, title: str = "") -> None:
    """Confusion matrix (rows true, columns predicted) as a PNG, counts and row-normalised shading."""
    from matplotlib.figure import Figure  # not pyplot: the caller's backend stays as it is

    cm = np.asarray(cm)
    frac = cm / np.maximum(cm.sum(axis=1, keepdims=True), 1)
    fig = Figure(figsize=(5, 4.4), dpi=120)
    ax = fig.subplots()
    ax.imshow(frac, cmap="Blues", vmin=0, vmax=1)
    for i in range(cm.shape[0]):
        for j in range(cm.shape[1]):
            ax.text(j, i, str(cm[i, j]), ha="center", va="center", color="white" if frac[i, j] > 0.5 else "black")
    ax.set_xticks(range(len(labels)), labels, rotation=30, ha="right")
    ax.set_yticks(range(len(labels)), labels)
    ax.set_xlabel("predicted")
    ax.set_ylabel("true")
    ax.set_title(title, fontsize=9)
    fig.tight_layout()
    fig.savefig(path)


def weights_sha256(state: dict) -> str:
    """SHA-256 of a model's weights: every tensor of ``state`` in key order, its name, dtype, shape and bytes (on
    the CPU, contiguous), so that one flipped bit of any weight changes it."""
    import hashlib

    h = hashlib.sha256()
    for key in sorted(state):
        t = state[key].detach().cpu().contiguous()
        h.update(f"{key}|{t.dtype}|{tuple(t.shape)}|".encode())
        h.update(t.numpy().tobytes() if t.dtype != torch.bfloat16 else t.float().numpy().tobytes())
    return h.hexdigest()


def load_checkpoint(path, device="cpu") -> tuple[WDCNN, dict]:
    """The model (in eval mode) and the checkpoint dict written by ``training.train``.

    A checkpoint that stores ``weights_sha256`` (since 2026-12-23) is checked against it, and any checkpoint's
    weights against non-finite values: damage is named, never scored."""
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"{path}: no such checkpoint")
    hint = "give a model.pt written by acbb train"
    try:
        ckpt = torch.load(path, map_location=device, weights_only=True)
    except Exception as exc:  # not a torch file, a pickle of other objects, truncated, ...
        first = str(exc).strip().splitlines()[0][:160] if str(exc).strip() else type(exc).__name__
        raise ValueError(f"{path}: not a training checkpoint ({first}); {hint}") from None
    if not isinstance(ckpt, dict):
        raise ValueError(f"{path}: not a training checkpoint (holds a {type(ckpt).__name__}); {hint}")
    for key in ("model_state", "model_config", "labels", "window", "normalisation"):
        if key not in ckpt:
            raise ValueError(f"{path}: not a training checkpoint (missing {key!r}); {hint}")
    state = ckpt["model_state"]
    if not isinstance(state, dict) or not all(isinstance(v, torch.Tensor) for v in state.values()):
        raise ValueError(f"{path}: not a training checkpoint (model_state is not a set of tensors); {hint}")
    stored = ckpt.get("weights_sha256")
    if stored is not None and stored != weights_sha256(state):
        raise ValueError(f"{path}: the weights do not match the checkpoint's checksum: the file is damaged; train the "
                         f"model again (or restore the file from a copy)")
    bad = [k for k, v in state.items() if v.is_floating_point() and not bool(torch.isfinite(v).all())]
    if bad:
        raise ValueError(f"{path}: non-finite weights in {', '.join(bad[:3])}{', ...' if len(bad) > 3 else ''}: a "
                         f"damaged or diverged model; train it again")
    try:
        mc = dict(ckpt["model_config"])
        mc["widths"] = tuple(mc["widths"])
        model = WDCNN(ModelConfig(**mc)).to(device)
        model.load_state_dict(ckpt["model_state"])
    except (KeyError, TypeError, ValueError, RuntimeError) as exc:
        first = str(exc).strip().splitlines()[0][:160] if str(exc).strip() else type(exc).__name__
        raise ValueError(f"{path}: a damaged or incompatible checkpoint ({first}); {hint}") from None
    return model.eval(), ckpt


def ensemble_checkpoints(folder) -> list[Path]:
    """The checkpoints of a run folder: ``model.pt``; else the members of ``ensemble.json``.

    Raises ``FileNotFoundError`` when the folder holds neither, ``ValueError`` when it holds ``seed-*/model.pt``
    members without the ``ensemble.json`` that ``train_ensemble`` writes when all of them are done.
    """
    folder = Path(folder)
    if (folder / "model.pt").is_file():
        return [folder / "model.pt"]
    if (folder / ENSEMBLE_FILE).is_file():
        info = json.loads((folder / ENSEMBLE_FILE).read_text())
        paths = [folder / m["path"] for m in info.get("members", [])]
        if not paths:
            raise ValueError(f"{folder / ENSEMBLE_FILE}: lists no members")
        return paths
    seeded = [p for p in folder.glob("seed-*/model.pt") if re.fullmatch(r"seed-\d+(-[a-z]+)?", p.parent.name)]
    if seeded:  # members without the manifest train_ensemble writes last: never scored as the whole model
        names = sorted(p.parent.name for p in seeded)
        raise ValueError(f"{folder}: holds ensemble members ({', '.join(names[:4])}{', ...' if len(names) > 4 else ''}"
                         f") but no {ENSEMBLE_FILE}: an ensemble whose training did not finish. Train it again "
                         f"(acbb train --overwrite), or name the members' model.pt files to score them as an ensemble")
    raise FileNotFoundError(f"{folder}: no checkpoint in this folder (expected model.pt or {ENSEMBLE_FILE})")


def window_spec(ckpt: dict) -> WindowSpec:
    w = dict(ckpt["window"])
    w["channels"] = tuple(w["channels"])
    if isinstance(w.get("envelope_band"), list | tuple):
        w["envelope_band"] = tuple(w["envelope_band"])
    return WindowSpec(**w)


# WindowSpec fields that change a window's input, not its cut
VIEW_FIELDS = ("envelope_whiten", "envelope_band", "envelope_log", "low_order_floor", "envelope_segments")


def window_cut(spec: WindowSpec) -> WindowSpec:
    """A window spec less its input view (``VIEW_FIELDS``: pre-whitening, demodulation band, log compression,
    low-order floor): what decides the windows a signal is cut into, on which an ensemble's members must agree."""
    defaults = {f.name: f.default for f in dataclasses.fields(WindowSpec) if f.name in VIEW_FIELDS}
    return dataclasses.replace(spec, **defaults)


def _predict_members(paths, data_dir, split: str, batch_size: int, device: str) -> tuple[dict, dict, WindowSpec]:
    """The members' predictions on ``data_dir``'s ``split``, pooled: their calibrated class probabilities by
    ``pool_members`` (as ``acbb benchmark`` scores an ensemble, under the training prior) and the mean of their
    sizes, each member reading its own input view.

    Returns ``predict``'s dict (``logits`` = log of the pooled probabilities), the first member's checkpoint and its
    window spec. Members must cut the same windows and share labels; their specs may differ only in
    ``VIEW_FIELDS``, which change the input, not the windows.
    """
    paths = [Path(p) for p in paths]
    preds, temperatures, first, spec0 = [], [], None, None
    for path in paths:
        model, ckpt = load_checkpoint(path, device)
        spec, labels, norm = window_spec(ckpt), list(ckpt["labels"]), ckpt["normalisation"]
        if first is None:
            first, spec0 = ckpt, spec
        elif window_cut(spec) != window_cut(spec0) or labels != list(first["labels"]) or norm != first["normalisation"]:
            raise ValueError(f"{path}: cuts other windows, or has other labels or size normalisation, than "
                             f"{paths[0]}: an ensemble's members may differ only in their seed and input view "
                             f"({', '.join(VIEW_FIELDS)})")
        ds = ShardWindows(scan_split(data_dir, split, spec, labels).files, spec, labels, augment=Augment(),
                          threads=torch.get_num_threads())
        preds.append(predict(model, DataLoader(ds, batch_size=batch_size), norm["size_mean_mm"], norm["size_std_mm"],
                             device))
        temperatures.append(float(ckpt.get("temperature") or 1.0))
    return pool_predictions(preds, temperatures, [str(p) for p in paths], split), first, spec0


def pool_predictions(preds, temperatures, names, split: str = "test") -> dict:
    """Members' ``predict`` dicts on the same windows -> the ensemble's: class probabilities pooled by
    ``pool_members`` from the logits each divided by its member's temperature (as ``acbb benchmark`` scores an
    ensemble, under the training prior), sizes averaged. ``logits`` of the result is the log of the pooled
    probabilities. ``names`` (one per member) name a member whose windows differ from the first's."""
    out, sizes, logits = preds[0], 0.0, []
    for pred, temperature, name in zip(preds, temperatures, names, strict=True):
        if not np.array_equal(pred["sample_id"], out["sample_id"]):
            raise ValueError(f"{name}: its windows of the {split} split are not those of {names[0]}")
        sizes = sizes + pred["size_pred_mm"] / len(preds)
        logits.append(pred["logits"] / temperature)  # (N, K), calibrated
    prob = pool_members(logits)
    return dict(out, y_pred=prob.argmax(-1), logits=np.log(np.maximum(prob, 1e-30)), size_pred_mm=sizes)


def ensemble_test_metrics(paths, data_dir, split: str = "test", batch_size: int = 256) -> dict:
    """Accuracy and macro-F1 of an ensemble on ``data_dir``'s ``split`` (``_predict_members``: its members' class
    probabilities pooled by ``pool_members``); ``{"test_accuracy", "test_macro_f1", "test_n_windows"}``."""
    m = ensemble_report(paths, data_dir, split, batch_size)
    return {k: m[k] for k in ("test_accuracy", "test_macro_f1", "test_n_windows")}


def ensemble_report(paths, data_dir, split: str = "test", batch_size: int = 256, *, predictions=None) -> dict:
    """What ``report`` and ``recording_metrics`` say of an ensemble (its pooled probabilities and mean size) on
    ``data_dir``'s ``split``: accuracy, macro-F1, per class, confusion matrix, size MAE, per recording; keys
    ``test_*`` whatever the split, as a single model's ``metrics.json`` has them, plus ``labels``.

    ``predictions``: the members' own ``predict`` dicts on that split, in the order of ``paths`` (training has
    them in hand), pooled as they are instead of computing every member's inputs again."""
    device = "cuda" if torch.cuda.is_available() else "cpu"
    if predictions is None:
        pred, ckpt, _ = _predict_members(paths, data_dir, split, batch_size, device)
    else:
        ckpts = [load_checkpoint(p, device)[1] for p in paths]
        pred = pool_predictions(predictions, [float(c.get("temperature") or 1.0) for c in ckpts],
                                [str(p) for p in paths], split)
        ckpt = ckpts[0]
    labels = list(ckpt["labels"])
    m = report(pred["y_true"], pred["y_pred"], pred["size_true_mm"], pred["size_pred_mm"], labels, prefix="test")
    cal = calibration_error(np.exp(pred["logits"]), pred["y_true"])  # the pooled, calibrated probabilities
    return m | recording_metrics(pred, labels) | {"labels": labels, "test_ece": cal["ece"],
                                                  "test_reliability": cal["bins"]}


def evaluate_checkpoint(model_path, data_dir, out_dir=None, split: str = "test", with_baseline: bool = True,
                        batch_size: int = 256, overwrite: bool = False) -> dict:
    """Re-evaluate a checkpoint, or a run folder (``ensemble_checkpoints``: its model, or its ensemble's members,
    scored by their pooled class probabilities, ``pool_members``), on ``data_dir``'s ``split``; writes
    ``metrics.json`` and a confusion PNG.

    ``out_dir`` defaults to ``<run folder>/evaluate``; results already there are only replaced with
    ``overwrite``. The baseline is refitted on the dataset's train split when ``with_baseline``. A dataset at
    another sample rate than the model was trained at is refused (windows, envelope band and orders depend on it).
    """
    folder = Path(model_path).is_dir()
    paths = ensemble_checkpoints(model_path) if folder else [Path(model_path)]
    out_dir = Path(out_dir) if out_dir is not None else (Path(model_path) if folder else Path(model_path).parent) \
        / "evaluate"
    open_run_folder(out_dir, "--out", overwrite, check_only=True, inputs=[model_path])
    device = "cuda" if torch.cuda.is_available() else "cpu"
    _, ckpt = load_checkpoint(paths[0], device)  # the inputs first, model then data: each named before the locks
    read_dataset_info(data_dir)
    # one writer per report folder, and the dataset not replaced while it is read (as acbb train)
    with folder_lock(out_dir, "--out"), folder_lock(data_dir, "--data", shared=True):
        return _evaluate(paths, ckpt, device, model_path, data_dir, out_dir, split, with_baseline, batch_size,
                         overwrite)


def _evaluate(paths, ckpt, device, model_path, data_dir, out_dir, split, with_baseline, batch_size,
              overwrite) -> dict:
    info = read_dataset_info(data_dir)  # again, under the lock
    data_fs = (info.get("grid") or {}).get("signal", {}).get("fs_hz")
    train_fs = ckpt.get("train_fs_hz")
    if data_fs and train_fs and abs(float(data_fs) - float(train_fs)) > 1e-6 * float(train_fs):
        raise ValueError(f"--data: {data_dir} is sampled at {float(data_fs):g} Hz, the model {model_path} was trained "
                         f"at {float(train_fs):g} Hz; evaluate on a dataset at {float(train_fs):g} Hz (or benchmark "
                         f"real recordings, which are resampled)")
    pred, _, spec = _predict_members(paths, data_dir, split, batch_size, device)
    labels = list(ckpt["labels"])
    summary = scan_split(data_dir, split, spec, labels)
    metrics = {"dataset_id": info["dataset_id"], "trained_on_dataset_id": ckpt.get("dataset_id"), "split": split,
               "representation": spec.representation, "checkpoint": str(model_path), "n_members": len(paths)}
    metrics |= report(pred["y_true"], pred["y_pred"], pred["size_true_mm"], pred["size_pred_mm"], labels,
                      prefix="test")
    metrics |= recording_metrics(pred, labels)
    cal = calibration_error(np.exp(pred["logits"]), pred["y_true"])  # the pooled, calibrated probabilities
    metrics |= {"test_ece": cal["ece"], "test_reliability": cal["bins"]}
    if with_baseline:
        train_files = scan_split(data_dir, "train", spec, labels).files
        metrics |= baseline(train_files, summary.files, spec, labels, seed=int(ckpt["config"]["seed"]))
    created = open_run_folder(out_dir, "--out", overwrite, inputs=[model_path])
    try:
        write_json(out_dir / "metrics.json", metrics, indent=2)
        plot_confusion(metrics["confusion_matrix"], labels, out_dir / "confusion_matrix.png",
                       f"{spec.representation} on {info['dataset_id']} ({split})\nacc {metrics['test_accuracy']:.3f}")
        plot_reliability(cal["bins"], out_dir / "reliability.png",
                         f"{info['dataset_id']} ({split}): ECE {cal['ece']:.3f}")
    except BaseException:
        remove_new_folder(out_dir, created)
        raise
    return metrics
