"""Train the diagnosis CNN on a dataset folder: ``acbb train --data DIR --out RUN``.

One story, top to bottom: config -> data -> model -> optimiser -> loop (weight averaging over the epochs, or early
stopping on the validation split) -> checkpoint -> held-out evaluation with the classical baseline beside it. The
run folder gets ``model.pt``, ``metrics.json``, ``confusion_matrix.png`` and ``config.yaml`` (the resolved config).
"""

from __future__ import annotations

import dataclasses
import json
import math
import time
from dataclasses import asdict
from pathlib import Path

import numpy as np
import torch
import torch.nn.functional as F
import yaml
from torch.utils.data import DataLoader
from tqdm import tqdm

from acbb_sim.dataset.checks import folder_lock, open_run_folder, remove_new_folder, warn, write_json

from .data import LABELS, Augment, ShardWindows, WindowSpec, read_dataset_info, scan_split
from .domain import trained_machine
from .evaluate import (
    baseline,
    calibrated_nll,
    fit_temperature,
    plot_confusion,
    predict,
    recording_metrics,
    report,
    weights_sha256,
)
from .heap import hold_freed_heap
from .keys import SELECT_ON, TRAIN_SPLITS, TrainConfig, check_recommended, resolve
from .model import MODEL_PRESETS, NORMS, WDCNN, reestimate_batchnorm

__all__ = ["TrainConfig", "load_config", "train", "SELECT_ON", "TRAIN_SPLITS"]


# -----------------------------------------------------------------------------------------------------------------
# Config: the keys, their defaults and checks are declared once (training.keys); the sources are merged here.

def _check_model_keys(model: dict, representation: str) -> None:
    """``model.<field>`` overrides against the architecture of ``representation`` (``MODEL_PRESETS``)."""
    preset = MODEL_PRESETS[representation]
    for k, v in model.items():
        if not hasattr(preset, k) or k in ("in_channels", "n_classes"):
            raise ValueError(f"config.model.{k}: unknown key")
        _coerce(k, v, getattr(preset, k), "config.model.")
    if model.get("norm", "batch") not in NORMS:
        raise ValueError(f"config.model.norm: must be one of {', '.join(NORMS)}, got {model['norm']!r}")


def _coerce(key: str, value, default, where: str):
    """A ``model.<field>`` value checked against the type of the preset's value."""
    if isinstance(default, bool):
        ok = isinstance(value, bool)
    elif isinstance(default, int):
        ok = isinstance(value, int) and not isinstance(value, bool)
    elif isinstance(default, float):
        ok = isinstance(value, int | float) and not isinstance(value, bool)
    elif isinstance(default, tuple):
        ok = isinstance(value, list | tuple)
    else:
        ok = isinstance(value, str)
    if not ok:
        raise ValueError(f"{where}{key}: expected {type(default).__name__}, got {value!r}")


def recommended_config(data_dir) -> dict:
    """The training keys a dataset recommends (``dataset_info.json`` -> ``training``, from its grid), or {}; each key
    checked against the key table (``training.keys.check_recommended``), the errors naming the file."""
    if not data_dir:
        return {}
    path = Path(data_dir) / "dataset_info.json"
    try:
        rec = json.loads(path.read_text()).get("training") or {}
    except (OSError, json.JSONDecodeError):
        return {}  # read_dataset_info reports a bad folder with its own message when training starts
    return check_recommended(rec, f"{path}: training.") if isinstance(rec, dict) else {}


def load_config(path=None, overrides: dict | None = None) -> TrainConfig:
    """Defaults <- the dataset's recommended keys (``recommended_config(overrides["data"])``) <- YAML file ``path``
    <- ``overrides`` (flat keys; ``model.<field>`` for the architecture), validated against the key table
    (``training.keys.resolve``) and the architecture's fields (``model``)."""
    values = recommended_config((overrides or {}).get("data"))
    if path is not None:
        text = Path(path).read_text() if Path(path).is_file() else None
        if text is None:
            raise FileNotFoundError(f"--config: no such file {path}")
        try:
            from_file = yaml.safe_load(text) or {}
        except yaml.YAMLError as exc:
            raise ValueError(f"--config {path}: not valid YAML ({getattr(exc, 'problem', None) or exc})") from None
        if not isinstance(from_file, dict):
            raise ValueError(f"{path}: must be a mapping of config keys")
        values |= from_file
    for key, v in (overrides or {}).items():
        if key.startswith("model."):
            values.setdefault("model", {})[key.removeprefix("model.")] = v
        else:
            values[key] = v
    cfg = resolve(values, "config.")
    _check_model_keys(cfg.model, cfg.representation)
    return cfg


def mask_orders(x: torch.Tensor, n_masks: int, max_bins: int, gen: torch.Generator) -> torch.Tensor:
    """``x (B, C, L)`` with ``n_masks`` spans per window, each of U{1..max_bins} bins at a uniform start, set to 0
    in every channel (frequency masking, Park et al., Interspeech 2019); a new tensor."""
    B, _, L = x.shape
    idx = torch.arange(L)
    keep = torch.ones(B, L, dtype=torch.bool)
    for _ in range(n_masks):
        width = torch.randint(1, max_bins + 1, (B, 1), generator=gen)
        start = (torch.rand(B, 1, generator=gen) * (L - width + 1)).long()
        keep &= ~((idx[None, :] >= start) & (idx[None, :] < start + width))
    return x * keep[:, None, :].to(x.dtype)


def draw_as_a_validation_would() -> None:
    """Take from torch's global random stream what one validation pass (``validate``) takes: the one int64 a
    ``DataLoader`` iterator draws as its base seed when it starts (``torch.utils.data.dataloader._BaseDataLoaderIter``;
    nothing else of a pass in eval mode draws). A validation skipped by ``val_every`` draws it too, so the dropout
    masks after it, and so the weights, are those of validating every epoch, bit for bit (``tests/test_train.py``)."""
    torch.empty((), dtype=torch.int64).random_()


def validate(model, loader, size_mean_mm, size_std_mm, size_loss_weight, device) -> dict:
    """Validation losses (unweighted cross-entropy ``val_ce``; + size MSE: ``val_loss``), accuracy, size MAE [mm];
    ``TrainConfig.select_on`` picks which loss chooses the epoch kept."""
    pred = predict(model, loader, size_mean_mm, size_std_mm, device)
    logits, y = torch.from_numpy(pred["logits"]), torch.from_numpy(pred["y_true"])
    faulty = pred["y_true"] != LABELS.index("healthy")
    z_err = (pred["size_pred_mm"][faulty] - pred["size_true_mm"][faulty]) / size_std_mm
    ce = float(F.cross_entropy(logits, y))
    loss = ce + size_loss_weight * float(np.mean(z_err**2) if faulty.any() else 0)
    m = report(pred["y_true"], pred["y_pred"], pred["size_true_mm"], pred["size_pred_mm"], LABELS, "val")
    return {"val_loss": loss, "val_ce": ce, "val_accuracy": m["val_accuracy"], "val_size_mae_mm": m["val_size_mae_mm"]}


def _terms(logits, s, y, size_mm, size_mean_mm, size_std_mm, class_weight, label_smoothing):
    """Cross-entropy (class-weighted, label-smoothed) and the MSE of the standardised size over the faulty windows,
    for logits ``(B, K)`` and sizes ``s (B,)`` against labels ``y (B,)`` and sizes ``size_mm (B,)`` [mm]."""
    ce = F.cross_entropy(logits, y, weight=class_weight, label_smoothing=label_smoothing)
    faulty = y != LABELS.index("healthy")
    mse = F.mse_loss(s[faulty], (size_mm[faulty] - size_mean_mm) / size_std_mm) if faulty.any() else s.sum() * 0
    return ce, mse


def _loss(model, x, y, size_mm, size_mean_mm, size_std_mm, size_loss_weight, class_weight=None,
          label_smoothing=0.0, mix=None):
    """(Class-weighted) cross-entropy + weighted MSE of the standardised size, masked to the faulty windows.

    ``mix = (lam, perm)``: mixup (Zhang et al., ICLR 2018): the input is ``lam x + (1 - lam) x[perm]`` and the loss
    the same blend of the losses against ``(y, size_mm)`` and ``(y[perm], size_mm[perm])``.
    """
    if mix is None:
        logits, s = model(x)  # (B, K), (B,)
        ce, mse = _terms(logits, s, y, size_mm, size_mean_mm, size_std_mm, class_weight, label_smoothing)
    else:
        lam, perm = mix
        logits, s = model(lam * x + (1 - lam) * x[perm])
        ce_a, mse_a = _terms(logits, s, y, size_mm, size_mean_mm, size_std_mm, class_weight, label_smoothing)
        ce_b, mse_b = _terms(logits, s, y[perm], size_mm[perm], size_mean_mm, size_std_mm, class_weight,
                             label_smoothing)
        ce, mse = lam * ce_a + (1 - lam) * ce_b, lam * mse_a + (1 - lam) * mse_b
    return ce + size_loss_weight * mse, ce


def _plain(obj):
    """JSON-able Python values (numpy scalars -> float/int, tuples -> lists)."""
    return json.loads(json.dumps(obj, default=lambda v: v.item() if hasattr(v, "item") else str(v)))


MIN_TRAIN_WINDOWS = 100  # fewer training windows than this: the accuracy says little (warned)


def _warn_small_or_one_class(class_counts: dict, n_windows: int) -> None:
    present = [k for k, v in class_counts.items() if v > 0]
    if len(present) < 2:
        warn(f"split 'train' holds one class only ({', '.join(present) or 'none'}): the classifier learns nothing "
             f"and its accuracy is meaningless; generate a grid with several faults")
    elif n_windows < MIN_TRAIN_WINDOWS:
        warn(f"split 'train' holds {n_windows} windows, fewer than {MIN_TRAIN_WINDOWS}: the metrics say little; "
             f"use more samples per condition or longer signals")


def check_device(cfg: TrainConfig) -> None:
    """``--device cuda`` on a machine without one: a clear error before anything is read or written."""
    if cfg.device == "cuda" and not torch.cuda.is_available():
        raise ValueError("--device cuda: no CUDA device is available on this machine (torch "
                         f"{torch.__version__}); use --device cpu or auto")


def train(cfg: TrainConfig, *, overwrite: bool = False, baseline_metrics: dict | None = None,
          predictions: dict | None = None) -> dict:
    """Train, checkpoint and evaluate; returns the metrics written to ``RUN/metrics.json``.

    A run folder that already holds results is only replaced with ``overwrite``; a run that fails leaves no
    folder it created. ``baseline_metrics``: the ``baseline_*`` keys of a run of the same dataset, windows and seed
    (another input view of an ensemble: the baseline reads the raw windows, not the view), taken instead of fitting
    the forests again. ``predictions``: a dict that receives the test split's ``predict`` output under ``"test"``.
    """
    check_device(cfg)
    if len(cfg.views) > 1:
        raise ValueError(f"train: envelope_whiten lists {len(cfg.views)} views ({', '.join(cfg.views)}), one network "
                         f"each: train them with acbb_sim.cli.workflow.train_ensemble (as acbb train does), or give "
                         f"one")
    info = read_dataset_info(cfg.data)  # the input first: a bad --data is named before a bad --out
    out = Path(cfg.out)
    # one writer per run folder, and the dataset not replaced while it is read (folder_lock)
    with folder_lock(out, "--out"), folder_lock(cfg.data, "--data", shared=True):
        info = read_dataset_info(cfg.data)  # again, under the lock: the dataset as it stays while this run reads it
        created = open_run_folder(out, "--out", overwrite)
        try:
            return _train(cfg, info, out, baseline_metrics, predictions)
        except BaseException:
            remove_new_folder(out, created)
            raise


def window_options(cfg: TrainConfig) -> dict:
    """The ``WindowSpec`` fields a config sets for its evaluation windows (its first view; training windows add the
    hop and overlap)."""
    band = cfg.envelope_band if cfg.envelope_band is None or isinstance(cfg.envelope_band, str) \
        else tuple(cfg.envelope_band)
    return dict(window_length=cfg.window_length, channels=cfg.channels, representation=cfg.representation,
                max_order=cfg.max_order, n_orders=cfg.n_orders, envelope_band=band,
                amplitude=cfg.amplitude_input, envelope_log=cfg.envelope_log, envelope_whiten=cfg.views[0],
                low_order_floor=cfg.low_order_floor, envelope_segments=cfg.envelope_segments,
                window_revolutions=cfg.window_revolutions,
                samples_per_revolution=cfg.samples_per_revolution)


def _train(cfg: TrainConfig, info: dict, out: Path, baseline_metrics: dict | None, predictions: dict | None) -> dict:
    t_start = time.time()
    hold_freed_heap()
    torch.manual_seed(cfg.seed)  # seed once: weights, dropout; the data streams seed themselves from cfg.seed
    torch.set_num_threads(cfg.threads)
    torch.use_deterministic_algorithms(True, warn_only=True)
    device = ("cuda" if torch.cuda.is_available() else "cpu") if cfg.device == "auto" else cfg.device

    # Data: a metadata pass over each split (checks schema, labels, emptiness), then streaming datasets.
    window = window_options(cfg)
    train_spec = WindowSpec(hop=cfg.train_hop, overlap=cfg.train_overlap, **window)
    eval_spec = WindowSpec(**window)
    splits = {"train": scan_split(cfg.data, cfg.train_splits, train_spec)}
    splits |= {s: scan_split(cfg.data, s, eval_spec) for s in ("validation", "test")}
    if "validation" in cfg.train_splits:
        tqdm.write("train_splits: trained on train + validation; the validation figures below are not held out")
    size_mean, size_std = splits["train"].size_mean_mm, splits["train"].size_std_mm  # size-head standardisation
    counts = torch.tensor([splits["train"].class_counts[lab] for lab in LABELS], dtype=torch.float32)
    class_weight = (counts.sum() / (len(LABELS) * counts.clamp(min=1))).to(device) if cfg.balance_classes else None
    augment = Augment(cfg.noise_std, cfg.gain, cfg.max_shift, cfg.speed_error, cfg.slow_am, cfg.shaft_lines,
                      cfg.knocks, cfg.broad_am, cfg.broad_am_band)
    train_ds = ShardWindows(splits["train"].files, train_spec, shuffle=True, buffer_size=cfg.shuffle_buffer,
                            augment=augment, seed=cfg.seed, cache_bytes=cfg.cache_mb * 2**20, threads=cfg.threads)
    batch_size = cfg.batch_size
    n_train = splits["train"].n_windows
    if n_train < batch_size:  # a smaller batch rather than no training; the config keeps what was asked
        batch_size = n_train
        warn(f"split 'train': {n_train} windows, fewer than one batch (batch_size = {cfg.batch_size}); training "
             f"with batches of {batch_size}")
    _warn_small_or_one_class(splits["train"].class_counts, n_train)
    loader = DataLoader(train_ds, batch_size=batch_size, num_workers=cfg.num_workers, drop_last=True)
    val_loader = DataLoader(ShardWindows(splits["validation"].files, eval_spec, cache_bytes=cfg.cache_mb * 2**20,
                                         threads=cfg.threads), batch_size=256)  # read every epoch: cached too
    test_loader = DataLoader(ShardWindows(splits["test"].files, eval_spec, threads=cfg.threads), batch_size=256)
    steps_per_epoch = n_train // batch_size

    # Model and optimiser: AdamW, linear warm-up then cosine decay over every step of every epoch.
    model_cfg = dataclasses.replace(MODEL_PRESETS[cfg.representation], in_channels=eval_spec.input_channels,
                                    n_classes=len(LABELS), **{k: tuple(v) if isinstance(v, list) else v
                                                              for k, v in cfg.model.items()})
    model = WDCNN(model_cfg).to(device)
    opt = torch.optim.AdamW(model.parameters(), lr=cfg.lr, weight_decay=cfg.weight_decay)
    total_steps = cfg.epochs * steps_per_epoch
    warmup = min(cfg.warmup_steps, total_steps // 4)

    def lr_factor(step: int) -> float:
        if step < warmup:
            return (step + 1) / warmup
        progress = min((step - warmup) / max(total_steps - warmup, 1), 1.0)  # steps_per_epoch is an estimate
        return 0.5 * (1 + math.cos(math.pi * progress))

    sched = torch.optim.lr_scheduler.LambdaLR(opt, lr_factor)

    averaged = torch.optim.swa_utils.AveragedModel(model) if cfg.average_from else None
    gen = torch.Generator().manual_seed(cfg.seed)  # the masks' and mixup pairs' own stream
    mix_rng = np.random.default_rng(cfg.seed)  # mixup's blend weights
    mask_bins = max(1, int(round(cfg.order_mask_width * cfg.n_orders / cfg.max_order)))
    # Loop: one pass over the training windows per epoch; keep the running average of the weights from epoch
    # cfg.average_from on, or (average_from 0) the weights of the best validation loss (cfg.select_on).
    history, best, best_state, best_epoch, bad_epochs = [], math.inf, None, -1, 0
    for epoch in range(cfg.epochs):
        t0 = time.time()
        train_ds.set_epoch(epoch)
        model.train()
        run_loss, run_n = 0.0, 0
        bar = tqdm(loader, total=steps_per_epoch, desc=f"epoch {epoch + 1}/{cfg.epochs}", leave=False,
                   mininterval=1.0)
        for step, (x, y, size, _) in enumerate(bar, start=1):  # x (B, C, L)
            if cfg.order_masks:
                x = mask_orders(x, cfg.order_masks, mask_bins, gen)
            mix = None
            if cfg.mixup:
                lam = float(mix_rng.beta(cfg.mixup, cfg.mixup))
                mix = (lam, torch.randperm(len(y), generator=gen).to(device))
            loss, ce = _loss(model, x.to(device), y.to(device), size.to(device), size_mean, size_std,
                             cfg.size_loss_weight, class_weight, cfg.label_smoothing, mix)
            if not math.isfinite(loss.item()):  # never a model from a diverged run: stop, keep nothing
                raise ValueError(f"training diverged: the loss is {loss.item()} at epoch {epoch + 1}, step "
                                 f"{step}; nothing is kept. Lower lr (now {cfg.lr:g}) or check the dataset for "
                                 f"non-finite or huge values")
            opt.zero_grad(set_to_none=True)
            loss.backward()
            opt.step()
            sched.step()
            run_loss, run_n = run_loss + loss.item() * len(y), run_n + len(y)
            bar.set_postfix(loss=f"{loss.item():.3f}", ce=f"{ce.item():.3f}")
        if cfg.average_from and (epoch + 1) % cfg.val_every and epoch + 1 < cfg.epochs:  # validation only reports
            draw_as_a_validation_would()
            history.append({"epoch": epoch + 1, "train_loss": run_loss / max(run_n, 1), "seconds": time.time() - t0})
            tqdm.write(f"epoch {epoch + 1}: train loss {history[-1]['train_loss']:.4f}, "
                       f"{history[-1]['seconds']:.1f} s (validated every {cfg.val_every} epochs)")
        else:
            val = validate(model, val_loader, size_mean, size_std, cfg.size_loss_weight, device)
            history.append({"epoch": epoch + 1, "train_loss": run_loss / max(run_n, 1), **val,
                            "seconds": time.time() - t0})
            mae = "n/a" if val["val_size_mae_mm"] is None else f"{val['val_size_mae_mm']:.4f}"  # None: no faulty
            tqdm.write(f"epoch {epoch + 1}: train loss {history[-1]['train_loss']:.4f}, val loss "
                       f"{val['val_loss']:.4f} (cross-entropy {val['val_ce']:.4f}), val acc "
                       f"{val['val_accuracy']:.4f}, val size MAE {mae} mm, {history[-1]['seconds']:.1f} s")
        if cfg.average_from:
            if epoch + 1 >= min(cfg.average_from, cfg.epochs):  # fewer epochs than that: the last one alone
                averaged.update_parameters(model)
            continue
        score = val[SELECT_ON[cfg.select_on]]
        if score < best or best_state is None:
            best, best_epoch, bad_epochs = score, epoch + 1, 0
            best_state = {k: v.detach().cpu().clone() for k, v in model.state_dict().items()}
        else:
            bad_epochs += 1
            if bad_epochs >= cfg.patience:
                tqdm.write(f"early stop: no better validation {cfg.select_on} loss for {cfg.patience} epochs")
                break
    t_trained = time.time()
    if cfg.average_from:  # the running average of the weights, with batch-norm statistics of its own
        reestimate_batchnorm(averaged, (x.to(device) for x, *_ in loader))
        best_state = {k.removeprefix("module."): v.detach().cpu().clone()
                      for k, v in averaged.state_dict().items() if k != "n_averaged"}
        best_epoch = cfg.epochs
    model.load_state_dict(best_state)
    # Calibration: one temperature for the kept weights, fitted on the validation split (training.evaluate.
    # fit_temperature: the logit scale of lowest class-balanced log-loss on held-out synthetic windows); the
    # benchmark divides the logits by it before pooling the members and calling each window.
    val_pred = predict(model, val_loader, size_mean, size_std, device)
    temperature = fit_temperature(val_pred["logits"], val_pred["y_true"], len(LABELS))
    val_nll = {"val_nll_uncalibrated": calibrated_nll(val_pred["logits"], val_pred["y_true"], 1.0, len(LABELS)),
               "val_nll_calibrated": calibrated_nll(val_pred["logits"], val_pred["y_true"], temperature, len(LABELS))}
    tqdm.write(f"calibration: temperature {temperature:.3f} on the validation split (class-balanced NLL "
               f"{val_nll['val_nll_uncalibrated']:.4f} -> {val_nll['val_nll_calibrated']:.4f})")

    # Checkpoint: everything needed to rebuild the model and its input pipeline on new recordings; plain Python
    # values only, so `torch.load(weights_only=True)` reads it.
    ckpt = _plain({
        "model_config": asdict(model_cfg),
        "config": asdict(cfg),
        "labels": list(LABELS),
        "representation": cfg.representation,
        "window": asdict(eval_spec),
        "normalisation": {"window": "z-score per window and channel (mean 0, std 1)",
                          "size_mean_mm": size_mean, "size_std_mm": size_std},
        "dataset_id": info["dataset_id"],
        # the rate the model was trained at: `acbb benchmark` resamples real recordings to it, because window length
        # (samples), the envelope band (fractions of fs) and the order resolution all depend on it
        "train_fs_hz": (info.get("grid") or {}).get("signal", {}).get("fs_hz"),
        # the bearing (its fault lines' orders) and the speed range simulated: `acbb benchmark` and `acbb diagnose`
        # warn of a recording outside them (training.domain)
        "train_machine": trained_machine(info),
        "schema_version": info["format_version"],  # dataset format version (acbb_sim.dataset.generate)
        # a hybrid dataset's measured background recordings (name, checksum, time range): `acbb benchmark` refuses
        # to score a recording range that overlaps one of them
        "background": [{k: r[k] for k in ("name", "path", "sha256", "start_s", "end_s")}
                       for r in ((info.get("grid") or {}).get("background") or {}).get("recordings", [])],
        "best_epoch": best_epoch,
        "temperature": temperature,  # divides the logits (calibration on the validation split)
        # the class prior the network's probabilities are under: uniform when the classes are weighted to balance,
        # else the training windows' class shares; the decision on real recordings moves it to the machine's
        # (training.evaluate.shift_prior)
        "class_prior": ((torch.ones(len(LABELS)) / len(LABELS)) if cfg.balance_classes
                        else counts / counts.sum()).tolist(),
    }) | {"model_state": best_state, "weights_sha256": weights_sha256(best_state)}  # checked on every load
    tmp = out / ".model.pt.tmp"  # complete or absent: a full disk or a signal mid-write leaves no truncated model
    try:
        torch.save(ckpt, tmp)
        tmp.replace(out / "model.pt")
    finally:
        tmp.unlink(missing_ok=True)
    (out / "config.yaml").write_text(yaml.safe_dump(json.loads(json.dumps(asdict(cfg))), sort_keys=False))

    # Evaluation on the held-out test split, with the classical baseline fitted on the same train split.
    t_calibrated = time.time()
    pred = predict(model, test_loader, size_mean, size_std, device)
    t_tested = time.time()
    metrics = {"dataset_id": info["dataset_id"], "representation": cfg.representation, "best_epoch": best_epoch,
               "epochs_run": len(history), "n_train_windows": splits["train"].n_windows,
               "n_validation_windows": splits["validation"].n_windows, "temperature": temperature, **val_nll}
    metrics |= report(pred["y_true"], pred["y_pred"], pred["size_true_mm"], pred["size_pred_mm"], LABELS, "test")
    metrics |= recording_metrics(pred, LABELS)
    if predictions is not None:
        predictions["test"] = pred
    if cfg.baseline and baseline_metrics:
        metrics |= {k: v for k, v in baseline_metrics.items() if k.startswith("baseline_")}
    elif cfg.baseline:
        metrics |= baseline(splits["train"].files, splits["test"].files, eval_spec, LABELS, seed=cfg.seed,
                            n_jobs=cfg.threads)
    else:
        metrics["baseline_test_accuracy"] = None
    metrics["history"] = history
    # where the time went [s]: the first epoch also computes (and caches) the training and validation inputs
    metrics["seconds_by_stage"] = {"first_epoch": history[0]["seconds"],
                                   "later_epochs": sum(h["seconds"] for h in history[1:]),
                                   "weights_and_calibration": t_calibrated - t_trained,
                                   "test_split": t_tested - t_calibrated, "baseline": time.time() - t_tested}
    metrics["seconds_per_epoch"] = float(np.mean([h["seconds"] for h in history]))
    metrics["seconds_total"] = time.time() - t_start
    write_json(out / "metrics.json", metrics, indent=2)
    plot_confusion(metrics["confusion_matrix"], LABELS, out / "confusion_matrix.png",
                   f"{cfg.representation} on {info['dataset_id']} (test)\nacc {metrics['test_accuracy']:.3f}, "
                   f"baseline {metrics['baseline_test_accuracy'] or float('nan'):.3f}")
    return metrics
