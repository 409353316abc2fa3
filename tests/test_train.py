"""``training.train``: the config, the training loop end to end on small datasets, what a run writes and
what a failed run removes, and the loss."""

import json
import os
import re
import shutil
from pathlib import Path

import numpy as np
import pytest
import torch
import torch.nn.functional as F
from conftest import TINY, _write_dataset, grid, synthetic_rows

from acbb_sim.dataset import generate as gen
from acbb_sim.dataset.checks import folder_lock, held_lock
from training.data import LABELS, ShardWindows, WindowSpec, scan_split
from training.evaluate import evaluate_checkpoint, load_checkpoint
from training.train import draw_as_a_validation_would, load_config, train

torch.set_num_threads(2)


TRAIN = {"representation": "raw", "window_length": 256, "train_hop": 128, "epochs": 1, "batch_size": 8,
         "threads": 1, "baseline": False, "window_revolutions": None, "envelope_log": False, "envelope_band": None}


def _copy(src: Path, dst: Path) -> Path:
    shutil.copytree(src, dst)
    return dst


def _train_shard(folder: Path) -> Path:
    return sorted((folder / "data").glob("train-*.parquet"))[0]


def _spec():
    from training.data import WindowSpec

    return WindowSpec(window_length=256, hop=128)


def _train_cfg(data: Path, out: Path, **changes):
    from training.train import load_config

    return load_config(None, {**TRAIN, "data": str(data), "out": str(out), **changes})




# --- config ---------------------------------------------------------------------------------------------------------


def test_config_yaml_and_overrides(tmp_path):
    f = tmp_path / "c.yaml"
    f.write_text("representation: envelope_order\nepochs: 3\nmodel: {dropout: 0.3}\n")
    cfg = load_config(f, {"epochs": 5, "model.hidden": 50})
    assert cfg.representation == "envelope_order" and cfg.epochs == 5 and cfg.model == {"dropout": 0.3, "hidden": 50}
    with pytest.raises(ValueError, match="config.epoch: unknown key"):
        load_config(None, {"epoch": 3})
    with pytest.raises(ValueError, match="config.lr: expected float"):
        load_config(None, {"lr": "fast"})
    with pytest.raises(ValueError, match="config.model.depth: unknown key"):
        load_config(None, {"model.depth": 3})
    for key, bad in (("size_loss_weight", -1.0), ("lr", 0.0), ("weight_decay", float("nan"))):
        with pytest.raises(ValueError, match=f"config.{key}: must be a finite number"):
            load_config(None, {key: bad})
    assert load_config(None, {"size_loss_weight": 0.0}).size_loss_weight == 0.0


def test_defaults_are_revolution_windows_of_the_log_envelope_and_follow_the_dataset(fixture_dataset, tmp_path):
    cfg = load_config(None, {})
    assert (cfg.representation, cfg.window_revolutions, cfg.envelope_log, cfg.envelope_band) == \
        ("envelope_order", 5.0, True, (0.15, 0.45))
    d = _copy(fixture_dataset, tmp_path / "d")
    info = json.loads((d / "dataset_info.json").read_text())
    (d / "dataset_info.json").write_text(json.dumps(info | {"training": {"envelope_band": None,
                                                                         "window_revolutions": 4}}))
    cfg = load_config(None, {"data": str(d)})
    assert cfg.envelope_band is None and cfg.window_revolutions == 4.0  # the dataset's recommendation
    cfg = load_config(None, {"data": str(d), "window_revolutions": 3})
    assert cfg.window_revolutions == 3.0  # --set wins
    with pytest.raises(ValueError, match="window_revolutions: must be a number > 0"):
        load_config(None, {"window_revolutions": -1})
    with pytest.raises(ValueError, match="train_overlap: must be in"):
        load_config(None, {"train_overlap": 1.0})


# --- training end to end --------------------------------------------------------------------------------------------


def test_end_to_end_writes_checkpoint_and_metrics(tiny_run, fixture_dataset):
    out, metrics = tiny_run
    on_disk = json.loads((out / "metrics.json").read_text())
    for key in ("test_accuracy", "test_macro_f1", "test_size_mae_mm", "confusion_matrix", "labels",
                "baseline_test_accuracy", "test_per_class", "test_size_rmse_mm"):
        assert key in on_disk
    assert on_disk["labels"] == list(LABELS)
    assert np.sum(on_disk["confusion_matrix"]) == 8 * 2  # 8 test rows x 2 non-overlapping windows
    cm = np.asarray(on_disk["confusion_matrix"])
    assert on_disk["test_accuracy"] == pytest.approx(np.trace(cm) / cm.sum())  # the metric is the matrix's
    # the classical baseline (features + random forest on the same windows) separates these SNR-10 dB simulations
    assert on_disk["baseline_test_accuracy"] >= 0.75
    assert (out / "confusion_matrix.png").stat().st_size > 5000
    model, ckpt = load_checkpoint(out / "model.pt")
    assert ckpt["dataset_id"] == "test-fixture" and ckpt["labels"] == list(LABELS)
    assert ckpt["representation"] == "raw" and ckpt["window"]["window_length"] == 512
    assert ckpt["config"]["epochs"] == 1 and "size_mean_mm" in ckpt["normalisation"]
    logits, _ = model(torch.zeros(2, 1, 512))
    assert logits.shape == (2, 4)
    # re-evaluation of the checkpoint reproduces the test metrics
    again = evaluate_checkpoint(out / "model.pt", fixture_dataset, out / "eval", with_baseline=False)
    assert again["confusion_matrix"] == metrics["confusion_matrix"]
    assert again["test_size_mae_mm"] == pytest.approx(metrics["test_size_mae_mm"], rel=1e-5)


def test_same_seed_same_metrics(tiny_run, fixture_dataset, tmp_path):
    _, first = tiny_run
    second = train(load_config(None, {**TINY, "data": str(fixture_dataset), "out": str(tmp_path / "again"),
                                      "baseline": False}))
    for key in ("test_accuracy", "test_macro_f1", "test_size_mae_mm", "confusion_matrix"):
        assert second[key] == first[key], key
    assert second["history"][0]["train_loss"] == first["history"][0]["train_loss"]
    third = train(load_config(None, {**TINY, "data": str(fixture_dataset), "out": str(tmp_path / "other"),
                                     "baseline": False, "seed": 1}))
    assert third["history"][0]["train_loss"] != first["history"][0]["train_loss"]


def test_epoch_log_rounds_its_numbers(fixture_dataset, tmp_path, capsys):
    train(load_config(None, {**TINY, "data": str(fixture_dataset), "out": str(tmp_path), "baseline": False}))
    (line,) = [x for x in capsys.readouterr().out.splitlines() if x.startswith("epoch 1:")]
    assert re.search(r"val size MAE \d+\.\d{4} mm", line), line  # the validation split has faulty windows
    assert not re.search(r"\d\.\d{5}", line), line  # no float printed to 17 digits


def test_envelope_order_run_with_augmentation(fixture_dataset, tmp_path):
    m = train(load_config(None, {**TINY, "data": str(fixture_dataset), "out": str(tmp_path), "baseline": False,
                                 "representation": "envelope_order", "envelope_whiten": "none", "noise_std": 0.1,
                                 "gain": 0.1,
                                 "max_shift": 64}))
    assert m["representation"] == "envelope_order"
    _, ckpt = load_checkpoint(tmp_path / "model.pt")
    assert ckpt["window"]["representation"] == "envelope_order"
    assert (ckpt["config"]["noise_std"], ckpt["config"]["gain"], ckpt["config"]["max_shift"]) == (0.1, 0.1, 64)


def test_amplitude_input_run_and_checkpoint(fixture_dataset, tmp_path):
    from training.evaluate import window_spec

    m = train(load_config(None, {**TINY, "data": str(fixture_dataset), "out": str(tmp_path), "baseline": False,
                                 "amplitude_input": True}))
    cm = np.asarray(m["confusion_matrix"])
    assert cm.shape == (4, 4) and m["test_accuracy"] == pytest.approx(np.trace(cm) / cm.sum())
    model, ckpt = load_checkpoint(tmp_path / "model.pt")
    assert ckpt["window"]["amplitude"] is True and ckpt["model_config"]["in_channels"] == 2
    assert window_spec(ckpt).amplitude


def _impulse_rows(n_per_class, split, seed):
    """Rows whose classes differ only in the repetition rate of decaying 6 kHz bursts under white noise (none,
    BPFO, BPFI, 2 x BSF of the fixture's row columns): separable by an envelope spectrum, not by level."""
    rng = np.random.default_rng(seed)
    fs, n = 51200.0, 8192
    t = np.arange(n) / fs
    rate = {"healthy": None, "outer_race": 1363.5, "inner_race": 1803.0, "ball": 1120.0}
    rows = synthetic_rows(4 * n_per_class, n, start_id=seed * 1000, seed=seed)
    for i, row in enumerate(rows):
        f0 = rate[row["fault"]]
        x = rng.standard_normal(n)
        if f0 is not None:
            burst = np.zeros(n)
            for t0 in np.arange(rng.uniform(0, 1 / f0), t[-1], 1 / f0):
                k = int(t0 * fs)
                burst[k:] += np.exp(-(t[k:] - t[k]) * 3000) * np.sin(2 * np.pi * 6000 * (t[k:] - t[k]))
            x = x + 2.0 * burst / burst.std()
            x = x / x.std()  # the same RMS as a healthy row
        row.update(accel_y_m_s2=x.astype(np.float32), split=split, condition_id=i % 4)
    return rows


def test_training_beats_chance_on_a_separable_fixture(tmp_path):
    """Two epochs on rows separable by their envelope spectrum: test accuracy at least 0.75 (chance 0.25)."""
    out = tmp_path / "ds"
    (out / "data").mkdir(parents=True)
    _write_dataset(out, {"train": _impulse_rows(12, "train", 1), "validation": _impulse_rows(3, "validation", 2),
                         "test": _impulse_rows(4, "test", 3)}, dataset_id="separable")
    m = train(load_config(None, {"data": str(out), "out": str(tmp_path / "run"), "representation": "envelope_order",
                                 "envelope_whiten": "none", "window_revolutions": None, "window_length": 4096,
                                 "train_hop": 2048,
                                 "envelope_band": None, "epochs": 2, "batch_size": 8, "threads": 2,
                                 "baseline": False, "patience": 5}))
    assert m["epochs_run"] == 2
    assert m["test_accuracy"] >= 0.75, m["confusion_matrix"]


def test_weight_averaging_keeps_the_mean_of_the_epochs_with_its_own_batch_norm(fixture_dataset, tmp_path):
    """average_from=k: every epoch runs (no early stop), the kept weights are the mean of those after epochs
    k..epochs, and the batch-norm statistics are re-estimated for them (they differ from the last epoch's); with
    batch norm, which the default envelope-order model no longer has (model.norm: group)."""
    cfg = {"data": str(fixture_dataset), "batch_size": 8, "threads": 2, "epochs": 3, "patience": 1,
           "baseline": False, "model": {"norm": "batch"}, "envelope_whiten": "none"}
    last = train(load_config(None, {**cfg, "out": str(tmp_path / "a"), "average_from": 5}))  # > epochs: the last
    both = train(load_config(None, {**cfg, "out": str(tmp_path / "b"), "average_from": 2}))
    assert last["best_epoch"] == both["best_epoch"] == 3 and len(both["history"]) == 3
    sa = torch.load(tmp_path / "a" / "model.pt", weights_only=True)["model_state"]
    sb = torch.load(tmp_path / "b" / "model.pt", weights_only=True)["model_state"]
    w = "backbone.0.0.weight"
    assert not torch.equal(sa[w], sb[w])  # averaged over two epochs, not the last one's weights
    bn = "backbone.0.1.running_var"
    assert torch.all(sb[bn] > 0) and not torch.equal(sb[bn], torch.ones_like(sb[bn]))
    with pytest.raises(ValueError, match="average_from: must be 0"):
        load_config(None, {"average_from": -1})


def test_val_every_validates_every_nth_and_the_last_epoch_and_keeps_the_same_weights(fixture_dataset, tmp_path):
    """val_every: with weight averaging the validation split only reports, so it may be read every n-th epoch (and
    after the last); a skipped validation takes what a validation takes from torch's random stream, so the dropout
    masks and the weights are the same bit for bit. Early stopping validates every epoch whatever val_every."""
    cfg = {"data": str(fixture_dataset), "batch_size": 8, "threads": 2, "epochs": 3, "average_from": 1,
           "baseline": False, "envelope_whiten": "none", "model": {"dropout": 0.5}}
    every = train(load_config(None, {**cfg, "out": str(tmp_path / "a"), "val_every": 1}))
    second = train(load_config(None, {**cfg, "out": str(tmp_path / "b"), "val_every": 2}))
    assert ["val_loss" in h for h in every["history"]] == [True, True, True]
    assert ["val_loss" in h for h in second["history"]] == [False, True, True]  # epoch 2, and the last
    assert [h["train_loss"] for h in second["history"]] == [h["train_loss"] for h in every["history"]]
    assert second["best_epoch"] == 3 and second["n_validation_windows"] == every["n_validation_windows"]
    a, b = (torch.load(tmp_path / r / "model.pt", weights_only=True) for r in ("a", "b"))
    assert (a["config"]["val_every"], b["config"]["val_every"]) == (1, 2)
    assert a["weights_sha256"] == b["weights_sha256"]
    assert all(torch.equal(a["model_state"][k], b["model_state"][k]) for k in a["model_state"])
    # the emulated draw is what makes them equal: without it the stream, and so the weights, would differ
    torch.manual_seed(0)
    draw_as_a_validation_would()
    after_draw = torch.rand(3)
    torch.manual_seed(0)
    list(torch.utils.data.DataLoader(list(range(4)), batch_size=2))  # what a validation pass does to the stream
    assert torch.equal(after_draw, torch.rand(3))
    stop = train(load_config(None, {**cfg, "out": str(tmp_path / "c"), "val_every": 2, "average_from": 0}))
    assert all("val_loss" in h for h in stop["history"])
    assert load_config(None, {}).val_every == 4
    with pytest.raises(ValueError, match="config.val_every: must be an integer >= 1, got 0"):
        load_config(None, {"val_every": 0})


def test_order_masks_zero_spans_and_need_the_order_axis():
    from training.train import mask_orders

    gen = torch.Generator().manual_seed(0)
    x = torch.ones(64, 2, 512)
    y = mask_orders(x, 2, 16, gen)
    zeros = (y == 0).sum(-1)  # (64, 2)
    assert torch.equal(zeros[:, 0], zeros[:, 1])  # the same span in every channel of a window
    assert zeros.min() >= 1 and zeros.max() <= 32 and len(set(zeros[:, 0].tolist())) > 5
    assert torch.equal(x, torch.ones(64, 2, 512))  # a new tensor; the input is untouched
    with pytest.raises(ValueError, match="order_masks: masks shaft-order spans"):
        load_config(None, {"order_masks": 2, "representation": "raw"})


def test_mixup_loss_is_the_blend_of_both_targets_and_smoothing_matches_its_formula():
    """training.train._loss: with mix = (lam, perm) the network reads lam x + (1 - lam) x[perm] and the loss is the
    same blend of the losses against both windows' labels and sizes; label smoothing e is the cross-entropy against
    (1 - e) one-hot + e / K."""
    from training.train import _loss

    class Probe(torch.nn.Module):  # records its input, returns fixed logits and sizes
        def forward(self, x):
            self.seen = x
            return logits, sizes

    torch.manual_seed(0)
    logits, sizes = torch.randn(6, 4), torch.randn(6)
    x = torch.randn(6, 1, 8)
    y, size_mm = torch.tensor([0, 1, 2, 3, 1, 2]), torch.tensor([0.0, 0.2, 0.4, 0.6, 0.3, 0.5])
    perm, lam = torch.tensor([5, 4, 3, 2, 1, 0]), 0.3
    probe = Probe()
    loss, ce = _loss(probe, x, y, size_mm, 0.35, 0.15, 2.0, mix=(lam, perm))
    assert torch.allclose(probe.seen, lam * x + (1 - lam) * x[perm])
    la, ca = _loss(probe, x, y, size_mm, 0.35, 0.15, 2.0)
    lb, cb = _loss(probe, x, y[perm], size_mm[perm], 0.35, 0.15, 2.0)
    assert torch.isclose(loss, lam * la + (1 - lam) * lb) and torch.isclose(ce, lam * ca + (1 - lam) * cb)
    _, smoothed = _loss(probe, x, y, size_mm, 0.35, 0.15, 0.0, label_smoothing=0.1)
    target = 0.9 * F.one_hot(y, 4) + 0.1 / 4
    assert torch.isclose(smoothed, -(target * F.log_softmax(logits, 1)).sum(1).mean())
    assert smoothed > ca - 1.0 and not torch.isclose(smoothed, ca)
    for bad in ({"label_smoothing": 1.0}, {"label_smoothing": -0.1}, {"mixup": -1.0}, {"mixup": float("nan")}):
        with pytest.raises(ValueError, match=next(iter(bad))):
            load_config(None, bad)


def test_training_with_mixup_and_smoothing_is_reproducible(fixture_dataset, tmp_path):
    kw = {"data": str(fixture_dataset), "epochs": 2, "envelope_whiten": "none", "batch_size": 8, "threads": 2,
          "baseline": False, "mixup": 0.4, "label_smoothing": 0.1}
    a = train(load_config(None, {**kw, "out": str(tmp_path / "a")}))
    b = train(load_config(None, {**kw, "out": str(tmp_path / "b")}))
    c = train(load_config(None, {**kw, "out": str(tmp_path / "c"), "mixup": 0.0}))
    assert a["history"][-1]["train_loss"] == b["history"][-1]["train_loss"]
    assert a["history"][-1]["train_loss"] != c["history"][-1]["train_loss"]


def test_select_on_is_validated_and_class_loss_is_reported(fixture_dataset, tmp_path):
    m = train(load_config(None, {"data": str(fixture_dataset), "out": str(tmp_path / "r"), "epochs": 2,
                                 "envelope_whiten": "none",
                                 "batch_size": 8, "threads": 2, "select_on": "class", "baseline": False,
                                 "average_from": 0}))
    h = m["history"]
    assert m["best_epoch"] == 1 + min(range(len(h)), key=lambda i: h[i]["val_ce"])
    assert all(r["val_ce"] <= r["val_loss"] for r in h)
    with pytest.raises(ValueError, match="select_on: must be one of total, class"):
        load_config(None, {"select_on": "accuracy"})


def test_train_splits_pool_train_and_validation_and_are_validated(fixture_dataset, tmp_path):
    """train_splits [train, validation]: the windows of both are trained on, with the size statistics of both;
    the test split, a list without train, and early stopping on a trained-on validation split are refused."""
    spec = WindowSpec(window_length=512, hop=256)
    tr, va = scan_split(fixture_dataset, "train", spec), scan_split(fixture_dataset, "validation", spec)
    both = scan_split(fixture_dataset, ("train", "validation"), spec)
    assert both.n_windows == tr.n_windows + va.n_windows and both.files == tr.files + va.files
    assert both.class_counts == {lab: tr.class_counts[lab] + va.class_counts[lab] for lab in LABELS}
    sizes = []  # every faulty window's size, from the rows themselves
    for files in (tr.files, va.files):
        for _, _, size, _ in ShardWindows(files, spec):
            if float(size) > 0:
                sizes.append(float(size))
    assert both.size_mean_mm == pytest.approx(np.mean(sizes)) and both.size_std_mm == pytest.approx(np.std(sizes))
    assert scan_split(fixture_dataset, ("train",), spec) == tr

    cfg = {**TINY, "data": str(fixture_dataset), "baseline": False}
    one = train(load_config(None, {**cfg, "out": str(tmp_path / "one")}))
    two = train(load_config(None, {**cfg, "out": str(tmp_path / "two"), "train_splits": ["train", "validation"]}))
    assert one["n_train_windows"] == tr.n_windows and two["n_train_windows"] == tr.n_windows + va.n_windows
    for bad in (["train", "test"], ["validation"], ["train", "train"], []):
        with pytest.raises(ValueError, match="train_splits: must list train"):
            load_config(None, {"train_splits": bad})
    with pytest.raises(ValueError, match="early stopping"):
        load_config(None, {"train_splits": ["train", "validation"], "average_from": 0})


# --- one dataset per training run -----------------------------------------------------------------------------------


def test_a_dataset_regenerated_between_the_split_scans_is_an_error(dataset, tmp_path, monkeypatch):
    import training.train
    from training.data import DatasetError, scan_split

    d = _copy(dataset, tmp_path / "ds")
    other = tmp_path / "other"
    gen.generate(grid(seed=6), other, n_jobs=1, progress=False)  # the same layout, another dataset
    with folder_lock(d, "--data", shared=True):  # as acbb train holds it
        scan_split(d, "train", _spec())
        shutil.copytree(other, d, dirs_exist_ok=True)  # regenerated by something that ignores the lock
        with pytest.raises(DatasetError, match="the dataset changed while this run read it .*grid_sha256"):
            scan_split(d, "validation", _spec())
    scan_split(d, "validation", _spec())  # a new run: the dataset it finds

    # through the trainer: regenerated after its first scan, before the next
    d2 = _copy(dataset, tmp_path / "ds2")
    real = training.train.scan_split
    calls = []

    def scan_then_regenerate(*args, **kw):
        out = real(*args, **kw)
        if not calls:
            shutil.copytree(other, d2, dirs_exist_ok=True)
        calls.append(args[1])
        return out

    monkeypatch.setattr(training.train, "scan_split", scan_then_regenerate)
    with pytest.raises(DatasetError, match="changed while this run read it"):
        training.train.train(_train_cfg(d2, tmp_path / "run"))
    assert len(calls) == 1 and not (tmp_path / "run").exists()  # the second scan refused it


def test_a_shard_replaced_while_training_stops_it_before_the_model_is_written(dataset, tmp_path, monkeypatch):
    import training.train
    from training.data import DatasetError

    d = _copy(dataset, tmp_path / "ds")
    shard = _train_shard(d)
    real = training.train.validate

    def replace_then_validate(*args, **kw):  # after the last (only) epoch's training pass: a train shard replaced
        tmp = shard.with_name("copy")
        shutil.copy2(shard, tmp)
        os.replace(tmp, shard)  # the same bytes, another file
        return real(*args, **kw)

    monkeypatch.setattr(training.train, "validate", replace_then_validate)
    with pytest.raises(DatasetError, match=rf"{shard}: replaced or changed while it was being read"):
        training.train.train(_train_cfg(d, tmp_path / "run"))
    assert not (tmp_path / "run").exists()


def test_train_reads_the_dataset_description_under_the_dataset_lock(dataset, tmp_path, monkeypatch):
    """The description the run uses is read while it holds the dataset's lock (a first read before it only names a
    bad ``--data`` early): a generation between the two cannot slip in."""
    import training.train

    calls = []
    real = training.train.read_dataset_info

    def spy(data_dir):
        calls.append(held_lock(data_dir) is not None)
        return real(data_dir)

    monkeypatch.setattr(training.train, "read_dataset_info", spy)
    training.train.train(_train_cfg(dataset, tmp_path / "run"))
    assert calls[0] is False and calls[-1] is True


# --- a failed run removes only its own files ------------------------------------------------------------------------


def test_a_failed_run_removes_its_files_and_keeps_a_users(dataset, tmp_path, monkeypatch):
    import training.train

    def fail(*args, **kw):  # the last step: model.pt, config.yaml and metrics.json are written by now
        raise OSError(28, "No space left on device", str(tmp_path / "x.png"))

    monkeypatch.setattr(training.train, "plot_confusion", fail)
    # a user's file in the run folder before the run: it stays, the failed run's results go
    run = tmp_path / "run"
    run.mkdir()
    (run / "notes.txt").write_text("mine")
    with pytest.raises(OSError):
        training.train.train(_train_cfg(dataset, run))
    assert sorted(p.name for p in run.iterdir()) == ["notes.txt"]

    # a user's file put in a folder the run created, while it ran: it stays, and the folder with it
    def user_writes_then_fail(*args, **kw):
        (tmp_path / "new" / "mine.txt").write_text("mine")
        fail()

    monkeypatch.setattr(training.train, "plot_confusion", user_writes_then_fail)
    with pytest.raises(OSError):
        training.train.train(_train_cfg(dataset, tmp_path / "new"))
    assert sorted(p.name for p in (tmp_path / "new").iterdir()) == ["mine.txt"]


def test_a_failed_run_leaves_no_empty_folders_it_made(dataset, tmp_path, monkeypatch):
    """The parents a run made for a new ``--out`` go with it when it fails; a folder it did not make stays, and a
    run that succeeds keeps them all."""
    import training.train

    def fail(*args, **kw):
        raise OSError(28, "No space left on device", str(tmp_path / "x.png"))

    monkeypatch.setattr(training.train, "plot_confusion", fail)
    with pytest.raises(OSError):
        training.train.train(_train_cfg(dataset, tmp_path / "a" / "b" / "run"))
    assert not (tmp_path / "a").exists()
    (tmp_path / "keep").mkdir()
    with pytest.raises(OSError):
        training.train.train(_train_cfg(dataset, tmp_path / "keep" / "b" / "run"))
    assert (tmp_path / "keep").is_dir() and not list((tmp_path / "keep").iterdir())
    monkeypatch.undo()
    training.train.train(_train_cfg(dataset, tmp_path / "c" / "d" / "run"))
    assert (tmp_path / "c" / "d" / "run" / "model.pt").is_file()
    assert not list(tmp_path.rglob("*acbb-lock"))


def test_a_loss_that_turns_non_finite_stops_training_and_keeps_nothing(fixture_dataset, tmp_path, monkeypatch,
                                                                       capsys):
    import training.train as tr
    from acbb_sim.cli.acbb import main

    real_loss, calls = tr._loss, []

    def diverging(*args, **kwargs):
        loss, ce = real_loss(*args, **kwargs)
        calls.append(1)
        return (loss * float("nan") if len(calls) >= 3 else loss), ce

    monkeypatch.setattr(tr, "_loss", diverging)
    run = tmp_path / "run"
    assert main(["train", "--data", str(fixture_dataset), "--out", str(run), "--epochs", "2", "--input", "raw",
                 "--set", "window_revolutions=null", "--set", "window_length=512", "--set", "train_hop=256",
                 "--set", "batch_size=16", "--set", "envelope_whiten=none"]) == 2
    err = capsys.readouterr().err
    assert "training diverged: the loss is nan at epoch 1, step 3; nothing is kept" in err
    assert not run.exists() and len(calls) == 3
