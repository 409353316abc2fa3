"""The diagnosis trainer: data streaming, representations, model, training loop, evaluation, CLI."""

import dataclasses
import json
import re
import shutil

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq
import pytest
import torch
import torch.nn.functional as F
import yaml

from training.data import (
    LABELS,
    DatasetError,
    ShardWindows,
    WindowSpec,
    iter_rows,
    read_dataset_info,
    scan_split,
    split_files,
)
from training.evaluate import evaluate_checkpoint, load_checkpoint, report
from training.features import envelope_order, represent
from training.model import MODEL_PRESETS, WDCNN
from training.train import load_config, train
from training.windows import window_starts

torch.set_num_threads(2)

# Small windows: the fixture's rows are 0.05 s at 25.6 kHz = 1280 samples.
# These tests pin the sample-count, raw-input path (the trainer's defaults are revolution windows of the
# log envelope-order spectrum; tests of those are below).
TINY = {"window_length": 512, "train_hop": 256, "batch_size": 16, "epochs": 1, "threads": 2, "representation": "raw",
        "window_revolutions": None, "envelope_log": False, "envelope_band": None}


def _write_dataset(out, rows_by_split, dataset_id="test-fixture", row_group_size=None):
    from acbb_sim.dataset.shards import rows_to_table

    for split, rows in rows_by_split.items():
        if rows:
            table = rows_to_table(rows, {"split": split})
            pq.write_table(table, out / "data" / f"{split}-00000-of-00001.parquet", row_group_size=row_group_size)
    splits = {s: {"samples_written": len(r)} for s, r in rows_by_split.items()}
    info = {"dataset_id": dataset_id, "format_version": 1, "splits": splits}  # the keys acbb generate writes
    (out / "dataset_info.json").write_text(json.dumps(info))
    return out


@pytest.fixture(scope="session")
def fixture_dataset(tmp_path_factory):
    """40 real simulations (qin2020, 2 speeds x 4 classes x 5 seeds), split by seed: 24 / 8 / 8 rows."""
    from acbb_sim.dataset.simulate import SimulationConfig, simulate_batch
    from acbb_sim.physics.bearing import get_preset

    bearing = get_preset("qin2020")
    cfgs, meta = [], []
    for speed in (10000.0, 20000.0):
        for c, fault in enumerate(LABELS):
            for k in range(5):
                size = 0.0 if fault == "healthy" else (0.2, 0.3, 0.4, 0.2, 0.4)[k]
                cfgs.append(SimulationConfig(bearing=bearing, speed_rpm=speed, radial_load_n=500, axial_load_n=500,
                                             fault=fault, defect_length_mm=size, duration_s=0.05, fs_hz=25600.0,
                                             seed=len(cfgs), snr_db=10.0, transfer_modes=None, slip_std=0.01))
                split = "train" if k < 3 else ("validation" if k == 3 else "test")
                meta.append({"sample_id": len(meta), "condition_id": c, "split": split})
    rows = simulate_batch(cfgs)
    by_split = {"train": [], "validation": [], "test": []}
    for r, m in zip(rows, meta, strict=True):
        assert r["status"] == "ok"
        by_split[m["split"]].append(r | m)
    out = tmp_path_factory.mktemp("fixture")
    (out / "data").mkdir()
    return _write_dataset(out, by_split, row_group_size=8)


def _copy(src, dst):
    shutil.copytree(src, dst)
    return dst


def _synthetic_rows(n_rows, n_samples, start_id=0, seed=0):
    """Schema-complete rows with random signals (no physics): for memory and error tests."""
    rng = np.random.default_rng(seed)
    rows = []
    for i in range(n_rows):
        fault = LABELS[i % 4]
        rows.append({
            "accel_y_m_s2": rng.standard_normal(n_samples).astype(np.float32), "accel_x_m_s2": np.zeros(1, np.float32),
            "fs_hz": 51200.0, "duration_s": n_samples / 51200.0, "fault": fault,
            "defect_length_mm": 0.0 if fault == "healthy" else 0.3, "speed_rpm": 10000.0, "radial_load_n": 500.0,
            "axial_load_n": 500.0, "bearing": "qin2020", "model": "high_speed", "seed": start_id + i,
            "bpfo_hz": 1363.5, "bpfi_hz": 1803.0, "bsf_hz": 560.0, "ftf_hz": 71.8, "shaft_hz": 166.7,
            "status": "ok", "sample_id": start_id + i, "condition_id": i % 4, "split": "train"})
    return rows


# --- data -------------------------------------------------------------------------------------------------------

def test_window_starts_count():
    assert list(window_starts(1280, 512, 256)) == [0, 256, 512, 768]
    assert list(window_starts(1280, 512, 512, shift=100)) == [100, 612]
    assert window_starts(500, 512, 256).size == 0


def test_scan_split_counts_windows_and_classes(fixture_dataset):
    s = scan_split(fixture_dataset, "train", WindowSpec(window_length=512, hop=256))
    assert s.n_rows == 24 and s.n_windows == 24 * 4
    assert s.class_counts == dict.fromkeys(LABELS, 6 * 4)
    assert s.size_mean_mm == pytest.approx(0.3)  # sizes 0.2, 0.3, 0.4 equally often
    items = list(ShardWindows(s.files, WindowSpec(window_length=512, hop=256)))
    assert len(items) == s.n_windows
    x, y, size, sid = items[0]
    assert x.shape == (1, 512) and x.dtype == torch.float32
    assert float(x.mean()) == pytest.approx(0, abs=1e-5) and float(x.std(unbiased=False)) == pytest.approx(1, 1e-4)


def test_shuffle_is_seeded_and_changes_with_epoch(fixture_dataset):
    files = split_files(fixture_dataset, "train")
    spec = WindowSpec(window_length=512, hop=256)

    def order(seed, epoch):
        ds = ShardWindows(files, spec, shuffle=True, buffer_size=16, seed=seed)
        ds.set_epoch(epoch)
        return [int(s) for *_, s in ds]

    a = order(0, 0)
    assert a == order(0, 0)
    assert a != order(0, 1) and a != order(1, 0)
    assert sorted(a) == sorted(order(0, 1))  # every window once per epoch


def test_streaming_memory_is_flat(tmp_path):
    """Peak RSS growth while streaming does not scale with the dataset (8 MB vs 64 MB of signal)."""
    import gc

    import psutil

    proc = psutil.Process()

    def build(name, n_row_groups):
        out = tmp_path / name
        (out / "data").mkdir(parents=True)
        rows = _synthetic_rows(32 * n_row_groups, 16384)
        return _write_dataset(out, {"train": rows}, row_group_size=32), 32 * n_row_groups * 16384 * 4

    def peak_growth(folder):
        gc.collect()
        ds = ShardWindows(split_files(folder, "train"), WindowSpec(), shuffle=True, buffer_size=256)
        rss0, peak, n = proc.memory_info().rss, 0, 0
        for x, *_ in torch.utils.data.DataLoader(ds, batch_size=64):
            n += len(x)
            peak = max(peak, proc.memory_info().rss - rss0)
        return peak, n

    small, small_bytes = build("small", 4)
    big, big_bytes = build("big", 32)
    peak_growth(small)  # warm the allocator
    g_small, n_small = peak_growth(small)
    g_big, n_big = peak_growth(big)
    assert n_big == 8 * n_small == 32 * 32 * 8  # 8 windows of 2048 per 16384-sample row
    assert g_big < 0.25 * big_bytes, (g_small, g_big)
    assert g_big < g_small + 12e6, (g_small, g_big)  # a buffer that kept every window grows by ~30 MB here


# --- representations and model ------------------------------------------------------------------------------------

@pytest.mark.parametrize(("fs_hz", "speed_rpm"), [(25600.0, 10000.0), (51200.0, 10000.0), (51200.0, 25000.0)])
def test_envelope_order_peaks_at_modulation_order(fs_hz, speed_rpm):
    """An AM carrier modulated at 8.2 shaft orders peaks at order 8.2 whatever the speed and sample rate."""
    n = 4096
    t = np.arange(n) / fs_hz
    f_m = 8.2 * speed_rpm / 60
    x = (1 + 0.5 * np.cos(2 * np.pi * f_m * t)) * np.sin(2 * np.pi * 6000 * t)
    spec = envelope_order(x[None], fs_hz, speed_rpm, max_order=32.0, n_orders=512)
    orders = np.linspace(32 / 512, 32, 512)
    assert spec.shape == (1, 512)
    res = fs_hz / n / (speed_rpm / 60)  # SES bin width in orders
    assert abs(orders[np.argmax(spec[0])] - 8.2) <= res / 2 + 1 / 16


@pytest.mark.parametrize("rep", ["raw", "envelope_order"])
def test_represent_is_gain_invariant(rep):
    x = np.random.default_rng(0).standard_normal((3, 1, 2048))
    a = represent(x, rep, [51200.0] * 3, [10000.0] * 3)
    b = represent(250.0 * x + 3.0, rep, [51200.0] * 3, [10000.0] * 3)
    np.testing.assert_allclose(a, b, atol=1e-4)


def test_log_envelope_compresses_lines_and_stays_scale_free():
    """log1p(SES / median): the same peak, gain-invariant, and a weak second line no longer vanishes beside a
    strong one (in the z-scored linear spectrum its peak is 0.12 of the strong line's; in log 0.52)."""
    fs, rpm, n = 51200.0, 10000.0, 4096
    t = np.arange(n) / fs
    fr = rpm / 60
    rng = np.random.default_rng(0)
    env = 1 + 0.5 * np.cos(2 * np.pi * 3.5 * fr * t) + 0.07 * np.cos(2 * np.pi * 11.0 * fr * t)
    x = env * np.sin(2 * np.pi * 6000 * t) + 0.05 * rng.standard_normal(n)
    orders = np.linspace(32 / 512, 32, 512)
    lin = envelope_order(x[None], fs, rpm)[0]
    log = envelope_order(x[None], fs, rpm, log=True)[0]
    np.testing.assert_allclose(log, envelope_order(40.0 * x[None], fs, rpm, log=True)[0], atol=1e-4)
    assert abs(orders[np.argmax(log)] - 3.5) <= 0.25 and abs(orders[np.argmax(lin)] - 3.5) <= 0.25
    near = np.abs(orders - 11.0) <= 0.25
    weak_lin, weak_log = lin[near].max() / lin.max(), log[near].max() / log.max()
    assert weak_log > 3 * weak_lin and weak_log > 0.3, (weak_lin, weak_log)


def test_whitened_views_stack_plain_first_and_count_channels():
    x = np.random.default_rng(0).standard_normal((3, 2, 2048))
    fs, rpm = [12000.0] * 3, [1797.0] * 3
    off = represent(x, "envelope_order", fs, rpm, envelope_band=(0.15, 0.45))
    on = represent(x, "envelope_order", fs, rpm, envelope_band=(0.15, 0.45), envelope_whiten="whitened")
    both = represent(x, "envelope_order", fs, rpm, envelope_band=(0.15, 0.45), envelope_whiten="both",
                     amplitude=True)
    assert both.shape == (3, 6, 512)
    np.testing.assert_allclose(both[:, :2], off, atol=1e-6)
    np.testing.assert_allclose(both[:, 2:4], on, atol=1e-6)
    assert not np.allclose(on, off, atol=1e-2)
    for mode, n in (("none", 2), ("whitened", 2), ("both", 4)):
        spec = WindowSpec(representation="envelope_order", channels=("accel_y_m_s2", "accel_x_m_s2"),
                          envelope_whiten=mode)
        assert spec.input_channels == n == spec.inputs(x, fs, rpm).shape[1]
    with pytest.raises(ValueError, match="envelope_whiten"):
        represent(x, "envelope_order", fs, rpm, envelope_whiten="yes")
    with pytest.raises(ValueError, match="envelope_whiten"):
        WindowSpec(representation="envelope_order", envelope_whiten=True)


@pytest.mark.parametrize("rep", ["raw", "envelope_order"])
def test_amplitude_channel_carries_the_level_only(rep):
    x = np.random.default_rng(0).standard_normal((3, 1, 2048))
    a = represent(x, rep, [51200.0] * 3, [10000.0] * 3, amplitude=True)
    b = represent(250.0 * x + 3.0, rep, [51200.0] * 3, [10000.0] * 3, amplitude=True)
    assert a.shape[1] == 2
    np.testing.assert_allclose(a[:, 0], b[:, 0], atol=1e-4)  # the signal channel stays scale-free
    np.testing.assert_allclose(b[:, 1] - a[:, 1], np.log10(250.0), atol=1e-5)  # the level channel moves by log10(g)
    np.testing.assert_allclose(a[:, 1], np.broadcast_to(np.log10(x.std(axis=-1)), a[:, 1].shape), atol=1e-5)


@pytest.mark.parametrize(("rep", "length"), [("raw", 2048), ("envelope_order", 512), ("raw", 512)])
def test_model_shapes(rep, length):
    model = WDCNN(MODEL_PRESETS[rep]).eval()
    logits, size = model(torch.zeros(5, 1, length))
    assert logits.shape == (5, 4) and size.shape == (5,)


def test_report_metrics():
    m = report([0, 1, 2, 3, 1], [0, 1, 2, 2, 1], [0, 0.2, 0.3, 0.4, 0.5], [0.9, 0.25, 0.3, 0.4, 0.5], LABELS)
    assert m["test_accuracy"] == pytest.approx(0.8)
    assert m["confusion_matrix"][3] == [0, 0, 1, 0]
    assert m["test_per_class"]["ball"]["recall"] == 0.0
    assert m["test_size_mae_mm"] == pytest.approx(0.05 / 4)  # the healthy row is not scored


# --- config -----------------------------------------------------------------------------------------------------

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


# --- training end to end ----------------------------------------------------------------------------------------

@pytest.fixture(scope="session")
def tiny_run(fixture_dataset, tmp_path_factory):
    out = tmp_path_factory.mktemp("run")
    metrics = train(load_config(None, {**TINY, "data": str(fixture_dataset), "out": str(out)}))
    return out, metrics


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


def test_augmentation_adds_the_stated_noise_delay_and_gain(fixture_dataset):
    """Raw windows, so inputs are the z-scored signal: noise of 0.5 x the window's std leaves a correlation of
    1 / sqrt(1 + 0.25) = 0.894 with the clean window; a delay moves each window by 0..max_shift samples along its
    own row; a gain alone changes nothing after the z-score; all of it is drawn from (seed, epoch, sample_id)."""
    from training.data import Augment

    files = split_files(fixture_dataset, "train")
    spec = WindowSpec(window_length=512, hop=512)

    def windows(augment, seed=0, epoch=0):
        ds = ShardWindows(files, spec, augment=augment, seed=seed)
        ds.set_epoch(epoch)
        return torch.stack([item[0] for item in ds]).numpy()[:, 0]  # (W, 512)

    clean = windows(None)
    noisy = windows(Augment(noise_std=0.5))
    r = np.array([np.corrcoef(a, b)[0, 1] for a, b in zip(clean, noisy, strict=True)])
    assert 0.85 < np.median(r) < 0.93 and r.min() > 0.7
    np.testing.assert_array_equal(noisy, windows(Augment(noise_std=0.5)))  # same seed and epoch: same draws
    assert not np.array_equal(noisy, windows(Augment(noise_std=0.5), epoch=1))
    np.testing.assert_allclose(windows(Augment(gain=0.3)), clean, atol=1e-5)
    shifted = windows(Augment(max_shift=64))
    rows = [np.asarray(sig[0], dtype=np.float64) for f in files for rg in range(pq.ParquetFile(f).num_row_groups)
            for sig, _ in iter_rows(f, rg, spec.channels)]
    delays = []
    for w, row in zip(shifted[::2], rows, strict=True):  # the first window of each row (2 windows per row)
        z = lambda v: (v - v.mean()) / v.std()  # noqa: E731
        errs = [np.abs(z(row[d:d + 512]) - w).max() for d in range(65)]
        delays.append(int(np.argmin(errs)))
        assert min(errs) < 1e-4
    assert len(set(delays)) > 3 and max(delays) <= 64


AUGMENT_SPEC = WindowSpec(representation="envelope_order", window_revolutions=2.0, envelope_log=True)


def augmented_inputs(files, augment, epoch=0, spec=AUGMENT_SPEC, seed=3):
    """``(sample_id, input)`` of every training window of ``files`` under ``augment`` in ``epoch``."""
    ds = ShardWindows(files, spec, augment=augment, seed=seed)
    ds.set_epoch(epoch)
    return [(int(item[3]), item[0].numpy()) for item in ds]


def test_speed_error_order_tracks_each_row_at_its_own_offset_speed(fixture_dataset):
    """With ``speed_error`` e, a row's windows are cut and order-tracked at its speed x (1 + eps), eps from
    U(-e, e) drawn once per row from (seed, sample_id): its inputs are those of the clean reader at that speed,
    every row at its own eps, the same in every epoch (so they are cached), and e = 0 leaves the inputs
    untouched."""
    from training.data import Augment

    files = split_files(fixture_dataset, "train")
    spec = AUGMENT_SPEC

    def inputs(augment, epoch=0):
        return augmented_inputs(files, augment, epoch)

    assert all(np.array_equal(a, b) for (_, a), (_, b) in zip(inputs(None), inputs(Augment(speed_error=0.0)),
                                                              strict=True))
    got = inputs(Augment(speed_error=0.05))
    eps_seen = set()
    for f in files:
        for rg in range(pq.ParquetFile(f).num_row_groups):
            for sig, meta in iter_rows(f, rg, spec.channels):
                sid = int(meta["sample_id"])
                rng = np.random.default_rng(np.random.SeedSequence(3, spawn_key=(sid,)))
                eps = 0.05 * (2.0 * rng.random() - 1.0)
                rpm = meta["speed_rpm"] * (1.0 + eps)
                w = spec.cut(sig, meta["fs_hz"], rpm)
                want = spec.inputs(w, np.full(len(w), meta["fs_hz"]), np.full(len(w), rpm))
                mine = np.stack([x for i, x in got if i == sid])
                np.testing.assert_allclose(mine, want, atol=1e-6)
                w0 = spec.cut(sig, meta["fs_hz"], meta["speed_rpm"])
                clean = spec.inputs(w0, np.full(len(w0), meta["fs_hz"]), np.full(len(w0), meta["speed_rpm"]))
                k = min(len(clean), len(mine))
                assert np.abs(mine[:k] - clean[:k]).max() > 1e-2  # the offset moves the spectrum
                eps_seen.add(round(eps, 6))
    assert len(eps_seen) > 3 and max(abs(e) for e in eps_seen) <= 0.05
    assert all(np.array_equal(a, b) for (_, a), (_, b) in zip(got, inputs(Augment(speed_error=0.05), epoch=1),
                                                              strict=True))
    assert not Augment(speed_error=0.05).per_epoch and Augment(noise_std=0.1).per_epoch
    with pytest.raises(ValueError, match="speed_error"):
        load_config(None, {"data": str(fixture_dataset), "out": "x", "speed_error": 0.5})


def test_slow_modulation_is_slow_positive_and_bounded():
    """``slow_modulation``: mean 1 in expectation, positive, its log band-limited to SLOW_AM_ORDERS shaft orders
    with a std of s <= bound, s from U(0, bound) of the row's own stream (the same row, the same modulation)."""
    from training.data import SLOW_AM_ORDERS, slow_modulation

    fs, rpm, n = 12000.0, 1800.0, 24000
    stds = []
    for sid in range(40):
        m = slow_modulation(n, fs, rpm, 0.2, 7, sid)
        assert m.shape == (n,) and np.all(m > 0)
        g = np.log(m)
        spec = np.abs(np.fft.rfft(g - g.mean()))
        f = np.fft.rfftfreq(n, 1 / fs)
        assert spec[f > SLOW_AM_ORDERS * rpm / 60 + 1e-9].max() < 1e-9 * spec.max()
        stds.append(g.std())
        np.testing.assert_array_equal(m, slow_modulation(n, fs, rpm, 0.2, 7, sid))
    assert max(stds) <= 0.2 + 1e-12 and min(stds) < 0.05 < 0.15 < max(stds)  # s spread over [0, bound]
    big = [slow_modulation(n, fs, rpm, 0.2, 8, sid).mean() for sid in range(200)]
    assert abs(np.mean(big) - 1.0) < 0.01


def test_slow_am_modulates_each_row_once_in_every_class(fixture_dataset):
    """With ``slow_am``, each row (healthy ones too) is multiplied by its own slow modulation before it is cut:
    its inputs are the clean reader's on ``sig * slow_modulation(...)``, the same in every epoch (cached), and the
    lowest orders of the envelope spectrum rise where the clean input is flat."""
    from training.data import Augment, slow_modulation

    files = split_files(fixture_dataset, "train")
    spec = AUGMENT_SPEC

    def inputs(augment, epoch=0):
        return augmented_inputs(files, augment, epoch)

    got = inputs(Augment(slow_am=0.3))
    faults = set()
    for f in files:
        for rg in range(pq.ParquetFile(f).num_row_groups):
            for sig, meta in iter_rows(f, rg, spec.channels):
                sid = int(meta["sample_id"])
                mod = slow_modulation(sig.shape[-1], meta["fs_hz"], meta["speed_rpm"], 0.3, 3, sid)
                w = spec.cut(sig * mod, meta["fs_hz"], meta["speed_rpm"])
                want = spec.inputs(w, np.full(len(w), meta["fs_hz"]), np.full(len(w), meta["speed_rpm"]))
                mine = np.stack([x for i, x in got if i == sid])
                np.testing.assert_allclose(mine, want, atol=1e-6)
                faults.add(meta["fault"])
    assert "healthy" in faults
    assert all(np.array_equal(a, b) for (_, a), (_, b) in zip(got, inputs(Augment(slow_am=0.3), epoch=1),
                                                              strict=True))
    assert not Augment(slow_am=0.3).per_epoch and Augment(slow_am=0.3).enabled
    clean = np.stack([x for _, x in inputs(None)])
    mine = np.stack([x for _, x in got])
    low = slice(1, 4)  # the bins below half an order (1/16 order each)
    assert np.median(mine[:, 0, low].mean(-1) - clean[:, 0, low].mean(-1)) > 0.5
    with pytest.raises(ValueError, match="slow_am"):
        load_config(None, {"data": str(fixture_dataset), "out": "x", "slow_am": -0.1})


def test_shaft_modulation_puts_lines_at_whole_orders_clear_of_the_fault_lines():
    """``shaft_modulation``: positive, its log periodic in the shaft rate (lines only at whole shaft orders 1..16),
    no line within SHAFT_LINE_CLEAR orders of a given fault line, log std s <= bound with s spread over [0, bound],
    the same for the same row, and no modulation at all with bound 0."""
    from training.data import SHAFT_LINE_CLEAR, SHAFT_LINE_ORDERS, shaft_modulation

    fs, rpm, n = 12000.0, 1800.0, 24000  # 30 Hz shaft, 2 s: every harmonic falls on an FFT bin
    fault = np.array([3.1, 5.2, 9.9])  # [orders]: 3x, 5x and 10x must never be present
    f = np.fft.rfftfreq(n, 1 / fs)
    stds, present = [], set()
    for sid in range(60):
        m = shaft_modulation(n, fs, rpm, 0.4, 5, sid, fault)
        assert m.shape == (n,) and np.all(m > 0)
        np.testing.assert_array_equal(m, shaft_modulation(n, fs, rpm, 0.4, 5, sid, fault))
        g = np.log(m)
        stds.append(g.std())
        spec = np.abs(np.fft.rfft(g - g.mean()))
        if spec.max() == 0:
            continue
        lines = f[spec > 1e-6 * spec.max()] / (rpm / 60)  # [orders]
        np.testing.assert_allclose(lines, np.round(lines), atol=1e-9)  # whole orders only
        assert lines.max() <= SHAFT_LINE_ORDERS
        assert np.min(np.abs(lines[:, None] - fault[None, :])) >= SHAFT_LINE_CLEAR
        present |= set(np.round(lines).astype(int).tolist())
    assert max(stds) <= 0.4 + 1e-9 and min(stds) < 0.1 < 0.3 < max(stds)
    assert present == set(range(1, SHAFT_LINE_ORDERS + 1)) - {3, 5, 10}  # every other harmonic occurs
    np.testing.assert_array_equal(shaft_modulation(n, fs, rpm, 0.0, 5, 1, fault), np.ones(n))


def test_shaft_lines_modulate_each_row_once_and_raise_whole_orders(fixture_dataset):
    """With ``shaft_lines``, each row (healthy ones too) is multiplied by its own shaft modulation (at its bearing's
    fault lines, ``row_fault_orders``) before it is cut: its inputs are the clean reader's on ``sig *
    shaft_modulation(...)``, the same in every epoch (cached), and the bins at whole orders rise against the clean
    input's more than the bins half an order beside them (by 0.27 here; another modulation, slow_am, gives -0.10)."""
    from training.data import Augment, row_fault_orders, shaft_modulation

    files = split_files(fixture_dataset, "train")
    spec = AUGMENT_SPEC
    got = augmented_inputs(files, Augment(shaft_lines=0.5))
    faults = set()
    for f in files:
        for rg in range(pq.ParquetFile(f).num_row_groups):
            for sig, meta in iter_rows(f, rg, spec.channels):
                sid = int(meta["sample_id"])
                fr = meta["speed_rpm"] / 60
                lines = np.array([meta["bpfo_hz"], meta["bpfi_hz"], 2 * meta["bsf_hz"]]) / fr
                np.testing.assert_allclose(row_fault_orders(meta)[:3], lines)
                mod = shaft_modulation(sig.shape[-1], meta["fs_hz"], meta["speed_rpm"], 0.5, 3, sid,
                                       row_fault_orders(meta))
                w = spec.cut(sig * mod, meta["fs_hz"], meta["speed_rpm"])
                want = spec.inputs(w, np.full(len(w), meta["fs_hz"]), np.full(len(w), meta["speed_rpm"]))
                mine = np.stack([x for i, x in got if i == sid])
                np.testing.assert_allclose(mine, want, atol=1e-6)
                faults.add(meta["fault"])
    assert "healthy" in faults
    assert all(np.array_equal(a, b) for (_, a), (_, b) in zip(got, augmented_inputs(files, Augment(shaft_lines=0.5),
                                                                                     epoch=1), strict=True))
    assert not Augment(shaft_lines=0.5).per_epoch and Augment(shaft_lines=0.5).enabled
    clean = np.stack([x for _, x in augmented_inputs(files, None)])
    mine = np.stack([x for _, x in got])
    per_order = round(spec.n_orders / spec.max_order)  # bins per shaft order
    whole = per_order * np.arange(1, 17)  # the bins at 1x .. 16x
    rise = (mine - clean)[:, 0].mean(axis=0)  # (L,)
    assert rise[whole].mean() - rise[whole - per_order // 2].mean() > 0.15
    with pytest.raises(ValueError, match="shaft_lines"):
        load_config(None, {"data": str(fixture_dataset), "out": "x", "shaft_lines": -0.1})


def test_amplitude_input_run_and_checkpoint(fixture_dataset, tmp_path):
    from training.evaluate import window_spec

    m = train(load_config(None, {**TINY, "data": str(fixture_dataset), "out": str(tmp_path), "baseline": False,
                                 "amplitude_input": True}))
    cm = np.asarray(m["confusion_matrix"])
    assert cm.shape == (4, 4) and m["test_accuracy"] == pytest.approx(np.trace(cm) / cm.sum())
    model, ckpt = load_checkpoint(tmp_path / "model.pt")
    assert ckpt["window"]["amplitude"] is True and ckpt["model_config"]["in_channels"] == 2
    assert window_spec(ckpt).amplitude


# --- errors -----------------------------------------------------------------------------------------------------

def _rewrite(path, fn):
    t = pq.read_table(path)
    pq.write_table(fn(t), path)


@pytest.mark.parametrize(("mutate", "match"), [
    (lambda t: t.drop_columns(["fault"]), "missing column 'fault'"),
    (lambda t: t.drop_columns(["accel_y_m_s2"]), "missing signal column 'accel_y_m_s2'"),
    (lambda t: t.set_column(t.schema.get_field_index("speed_rpm"), "speed_rpm",
                            pa.array([str(v) for v in t.column("speed_rpm").to_pylist()])),
     "column 'speed_rpm' has type string, expected floating"),
    (lambda t: t.set_column(t.schema.get_field_index("fault"), "fault", pa.array(["cage"] * t.num_rows)),
     r"fault label\(s\) \['cage'\] not in the label vocabulary"),
])
def test_schema_mismatch_is_a_clear_error(fixture_dataset, tmp_path, mutate, match):
    d = _copy(fixture_dataset, tmp_path / "d")
    _rewrite(d / "data" / "test-00000-of-00001.parquet", mutate)
    with pytest.raises(DatasetError, match=match):
        train(load_config(None, {**TINY, "data": str(d), "out": str(tmp_path / "run")}))


def test_empty_split_is_a_clear_error(fixture_dataset, tmp_path):
    d = _copy(fixture_dataset, tmp_path / "d")
    (d / "data" / "validation-00000-of-00001.parquet").unlink()
    with pytest.raises(DatasetError, match="split 'validation' is empty"):
        train(load_config(None, {**TINY, "data": str(d), "out": str(tmp_path / "run")}))
    _rewrite(d / "data" / "test-00000-of-00001.parquet",
             lambda t: t.set_column(t.schema.get_field_index("status"), "status", pa.array(["unstable"] * t.num_rows)))
    with pytest.raises(DatasetError, match="split 'test' is empty"):
        scan_split(d, "test", WindowSpec(window_length=512))


def test_short_rows_and_missing_info(fixture_dataset, tmp_path):
    with pytest.raises(DatasetError, match="shorter than one window: window_length = 2048"):
        scan_split(fixture_dataset, "train", WindowSpec())
    # 0.05 s at 10 000 rpm is 8.3 revolutions: the error names the revolutions, the samples, the speed
    with pytest.raises(DatasetError, match=r"window_revolutions = 10 \(1536 samples at 10000 rpm"):
        scan_split(fixture_dataset, "train", WindowSpec(window_revolutions=10))
    d = _copy(fixture_dataset, tmp_path / "d")
    (d / "dataset_info.json").write_text(json.dumps({"dataset_id": "x"}))
    with pytest.raises(DatasetError, match="missing key.*format_version"):
        train(load_config(None, {**TINY, "data": str(d), "out": str(tmp_path / "run")}))


def test_a_dataset_of_a_newer_format_is_refused(fixture_dataset, tmp_path, capsys):
    from acbb_sim import DATA_FORMAT_VERSION
    from acbb_sim.cli.acbb import main

    d = _copy(fixture_dataset, tmp_path / "d")
    info = json.loads((d / "dataset_info.json").read_text())
    assert read_dataset_info(d)["format_version"] <= DATA_FORMAT_VERSION  # a format this code knows: read
    (d / "dataset_info.json").write_text(json.dumps({**info, "format_version": DATA_FORMAT_VERSION + 1}))
    with pytest.raises(DatasetError, match=f"data format {DATA_FORMAT_VERSION + 1} by a newer acbb-sim"):
        read_dataset_info(d)
    assert main(["train", "--data", str(d), "--out", str(tmp_path / "run"), "--epochs", "1"]) == 2
    assert "upgrade acbb-sim" in capsys.readouterr().err
    assert not (tmp_path / "run").exists()
    (d / "dataset_info.json").write_text(json.dumps({**info, "format_version": "7"}))
    with pytest.raises(DatasetError, match="format_version must be an integer"):
        read_dataset_info(d)


def test_cli_train_evaluate_and_errors(fixture_dataset, tiny_run, tmp_path, capsys):
    from acbb_sim.cli.acbb import main

    run = tmp_path / "cli"
    argv = ["train", "--data", str(fixture_dataset), "--out", str(run), "--epochs", "1", "--seed", "0",
            "--set", "window_length=512", "--set", "train_hop=256", "--set", "batch_size=16", "--set", "baseline=false",
            "--set", "representation=raw", "--set", "window_revolutions=null", "--set", "envelope_log=false",
            "--set", "envelope_band=null"]
    assert main(argv) == 0
    assert "test accuracy" in capsys.readouterr().out
    assert json.loads((run / "metrics.json").read_text())["confusion_matrix"] == tiny_run[1]["confusion_matrix"]
    assert main(["evaluate", "--model", str(run / "model.pt"), "--data", str(fixture_dataset), "--no-baseline"]) == 0
    assert (run / "evaluate" / "metrics.json").is_file()
    capsys.readouterr()
    assert main(["train", "--data", str(tmp_path / "nope"), "--out", str(run)]) == 2
    err = capsys.readouterr().err
    assert err.startswith("acbb: error:") and "not a dataset folder" in err and err.count("\n") == 1
    assert main(["train", "--data", str(fixture_dataset), "--out", str(run), "--input", "fft"]) == 2
    assert "invalid choice" in capsys.readouterr().err


def test_reads_a_generated_dataset(tmp_path):
    """The trainer reads what `acbb generate` writes (the real producer, not a hand-made fixture)."""
    from acbb_sim.dataset.generate import generate
    from acbb_sim.dataset.grid import load_grid

    grid = tmp_path / "g.yaml"
    grid.write_text(
        "schema_version: 1\ndataset_id: tiny\nseed: 1\nbearing: qin2020\nmodel: original\n"
        "signal: {fs_hz: 25600, duration_s: 0.05}\n"
        "grid: {speed_rpm: [10000, 12000, 14000], radial_load_n: [500], axial_load_n: [500],"
        " fault: [healthy, outer_race, inner_race, ball], defect_length_mm: [0.3]}\n"
        "samples_per_condition: 2\nsplits: {fractions: {train: 0.34, validation: 0.33, test: 0.33}}\n")
    out = tmp_path / "ds"
    generate(load_grid(grid), out, n_jobs=1)
    info = read_dataset_info(out)
    assert info["dataset_id"] == "tiny"
    s = scan_split(out, "train", WindowSpec(window_length=512))
    assert s.n_rows > 0 and sum(s.class_counts.values()) == s.n_windows


def test_envelope_band_config_and_effect():
    from training.train import load_config

    assert load_config(None, {"envelope_band": [0.15, 0.45]}).envelope_band == (0.15, 0.45)
    with pytest.raises(ValueError, match="envelope_band"):
        load_config(None, {"envelope_band": [0.45, 0.15]})
    # A 100 Hz modulation of a 4 kHz carrier plus a strong 300 Hz tone: the band-passed envelope keeps the
    # modulation line and drops the tone's influence.
    fs, n = 12000.0, 4096
    t = np.arange(n) / fs
    x = (1 + 0.8 * np.cos(2 * np.pi * 100 * t)) * np.sin(2 * np.pi * 4000 * t) + 5 * np.sin(2 * np.pi * 300 * t)
    full = envelope_order(x[None], np.array([fs]), np.array([1500.0]))[0]
    banded = envelope_order(x[None], np.array([fs]), np.array([1500.0]), band=(0.15, 0.45))[0]
    orders = np.linspace(0, 32.0, 512)
    k = np.argmin(np.abs(orders - 4.0))  # 100 Hz at 25 Hz shaft = order 4
    assert banded[k] > full[k]


# --- windows in shaft revolutions -------------------------------------------------------------------------------

def _order_signal(fs_hz, speed_rpm, seconds, orders=(3.5848,), seed=0, carrier_order=None):
    """A carrier at 0.25 fs (or at ``carrier_order`` cycles per shaft turn) amplitude-modulated at the given shaft
    orders, in white noise: the same envelope in the order domain at any speed."""
    rng = np.random.default_rng(seed)
    t = np.arange(int(seconds * fs_hz)) / fs_hz
    theta = 2 * np.pi * speed_rpm / 60 * t  # shaft angle [rad]
    am = 1 + sum(0.8 * np.cos(o * theta) for o in orders)
    carrier = np.sin(2 * np.pi * 0.25 * fs_hz * t) if carrier_order is None else np.sin(carrier_order * theta)
    return am * carrier + 0.3 * rng.standard_normal(t.size)


def test_revolution_windows_count_and_length_at_two_speeds():
    spec = WindowSpec(window_revolutions=5)
    assert spec.length_for(12000, 1797) == round(5 * 12000 * 60 / 1797) == 2003
    assert spec.length_for(51200, 600) == 25600  # 0.5 s: 12.5x the samples, the same 5 turns
    # 1 s rows: 29.95 and 10 revolutions -> 5 and 2 non-overlapping windows; 50 % overlap -> 10 and 3
    assert list(spec.n_windows([12000, 51200], [12000, 51200], [1797, 600])) == [5, 2]
    train_spec = WindowSpec(window_revolutions=5, overlap=0.5)
    assert list(train_spec.n_windows([12000, 51200], [12000, 51200], [1797, 600])) == [10, 3]
    w = train_spec.cut(np.arange(51200.0)[None], 51200, 600)
    assert w.shape == (3, 1, 25600) and w[1, 0, 0] == 12800
    assert spec.n_windows(20000, 51200, 600) == 0  # shorter than one window


@pytest.mark.parametrize("rep", ["envelope_order", "raw"])
def test_revolution_windows_make_the_input_speed_invariant(rep):
    """The same order-domain signal at 1797 rpm / 12 kHz and at 600 rpm / 51.2 kHz gives the same model input;
    with sample-count windows it does not (2048 samples are 5.1 turns at the one and 0.4 at the other)."""
    x = {}
    for fs, rpm in ((12000.0, 1797.0), (51200.0, 600.0)):
        sig = _order_signal(fs, rpm, 0.6 if rpm > 1000 else 1.2, carrier_order=None if rep != "raw" else 20)
        for mode, spec in (("rev", WindowSpec(representation=rep, window_revolutions=8, samples_per_revolution=128)),
                           ("samples", WindowSpec(representation=rep, window_length=2048))):
            w = spec.cut(sig[None], fs, rpm)[:1]  # (1, 1, n)
            x[mode, rpm] = spec.inputs(w, [fs], [rpm])[0, 0]
    corr = {m: np.corrcoef(x[m, 1797.0], x[m, 600.0])[0, 1] for m in ("rev", "samples")}
    assert x["rev", 1797.0].shape == x["rev", 600.0].shape
    if rep == "envelope_order":  # the line at 3.58 orders lands in the same bin, resolved at 1/8 order
        orders = np.linspace(32 / 512, 32, 512)
        assert all(abs(orders[np.argmax(x["rev", r])] - 3.5848) < 0.13 for r in (1797.0, 600.0))
        assert corr["rev"] > 0.9 and corr["rev"] > corr["samples"] + 0.2
    else:  # raw: order-tracked to 128 samples per turn, the same waveform (a carrier at 20 cycles per turn)
        assert x["rev", 1797.0].size == 8 * 128
        assert corr["rev"] > 0.9 and corr["rev"] > corr["samples"] + 0.5


def test_envelope_resolution_is_one_over_the_revolutions():
    """Two lines 0.3 orders apart are resolved with 8-revolution windows and merged with 2-revolution ones, at
    both speeds."""
    orders = np.linspace(32 / 512, 32, 512)
    between = np.argmin(abs(orders - 3.75))
    for fs, rpm in ((12000.0, 1797.0), (51200.0, 600.0)):
        sig = _order_signal(fs, rpm, 1.0, orders=(3.6, 3.9))
        dips = {}
        for rev in (8, 2):
            spec = WindowSpec(representation="envelope_order", window_revolutions=rev)
            e = spec.inputs(spec.cut(sig[None], fs, rpm)[:1], [fs], [rpm])[0, 0]
            peak = e[np.argmin(abs(orders - 3.6))]
            dips[rev] = e[between] < peak - 0.5 * (peak - np.median(e))
        assert dips == {8: True, 2: False}, (fs, rpm)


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


def test_train_with_the_defaults_on_revolution_windows(fixture_dataset, tmp_path):
    """Default recipe end to end: 0.05 s rows at 10 000 / 20 000 rpm hold 8.3 / 16.7 turns -> 1 / 3 windows of 5;
    one network on the plain and one on the whitened envelope spectrum (what acbb train does)."""
    from acbb_sim.cli.workflow import train_run

    run = train_run(load_config(None, {"data": str(fixture_dataset), "out": str(tmp_path / "run"), "epochs": 1,
                                       "batch_size": 8, "threads": 2}))
    assert run["n_members"] == 2 and [m["view"] for m in run["members"]] == ["none", "whitened"]
    for member in run["members"]:
        m = json.loads((tmp_path / "run" / member["path"]).with_name("metrics.json").read_text())
        assert m["n_validation_windows"] == 4 * 1 + 4 * 3
        _, ckpt = load_checkpoint(tmp_path / "run" / member["path"])
        assert ckpt["window"]["window_revolutions"] == 5.0 and ckpt["window"]["envelope_log"]
        assert ckpt["window"]["envelope_whiten"] == member["view"]


def test_kurtogram_band_picks_the_resonance_per_window():
    """envelope_band="kurtogram": each window is demodulated in its own most impulsive band, so a fault comb whose
    resonance lies outside a fixed band still shows."""
    fs, rpm = 12000.0, 1797.0
    rng = np.random.default_rng(1)
    t = np.arange(int(fs)) / fs
    x = 0.5 * rng.standard_normal(t.size)
    period = 60 / rpm / 3.5848
    for t0 in np.arange(0, 1, period):  # impacts at BPFO ringing at 1 kHz, below a fixed [0.15, 0.45] fs band
        k = t >= t0
        x[k] += 3 * np.exp(-(t[k] - t0) * 800) * np.sin(2 * np.pi * 1000 * (t[k] - t0))
    orders = np.linspace(32 / 512, 32, 512)
    line = np.argmin(abs(orders - 3.5848))
    peak = {}
    for band in ((0.15, 0.45), "kurtogram"):
        spec = WindowSpec(representation="envelope_order", window_revolutions=5, envelope_band=band)
        e = spec.inputs(spec.cut(x[None], fs, rpm), np.full(5, fs), np.full(5, rpm))[:, 0]
        peak[band if isinstance(band, str) else "fixed"] = np.mean(e[:, line - 1:line + 2].max(axis=1))
    assert peak["kurtogram"] > 4 and peak["kurtogram"] > peak["fixed"] + 2


def test_input_cache_gives_the_same_windows_every_epoch(fixture_dataset):
    """With cache_bytes the inputs are computed once and each epoch yields exactly what recomputing would;
    augmented inputs are never cached (they are drawn anew each epoch)."""
    files = split_files(fixture_dataset, "train")
    spec = WindowSpec(representation="envelope_order", window_revolutions=5, overlap=0.5)
    plain = ShardWindows(files, spec, shuffle=True, buffer_size=16, seed=3)
    cached = ShardWindows(files, spec, shuffle=True, buffer_size=16, seed=3, cache_bytes=2**26)
    for epoch in (0, 1):
        plain.set_epoch(epoch)
        cached.set_epoch(epoch)
        a, b = list(plain), list(cached)
        assert len(a) == len(b) > 0
        assert all(torch.equal(x, y) for p, q in zip(a, b, strict=True) for x, y in zip(p, q, strict=True))
    assert cached._cached_bytes > 0 and len(cached._cache) == sum(pq.ParquetFile(f).num_row_groups for f in files)
    small = ShardWindows(files, spec, cache_bytes=1)  # nothing fits: nothing kept, same windows
    assert len(list(small)) == len(list(ShardWindows(files, spec))) and small._cached_bytes == 0
    from training.data import Augment

    aug = ShardWindows(files, spec, augment=Augment(noise_std=0.1), cache_bytes=2**26)
    list(aug)
    assert aug._cached_bytes == 0


def test_shipped_default_config_is_the_dataclass_default():
    """training/configs/default.yaml documents the defaults: it is what the key table writes (regenerated by
    scripts/readme_tables.py), it lists every key but data and out, and loading it changes nothing."""
    from pathlib import Path

    from training.keys import TRAIN_KEYS, default_yaml

    path = Path(__file__).resolve().parents[1] / "training" / "configs" / "default.yaml"
    assert path.read_text() == default_yaml(), "run python scripts/readme_tables.py"
    assert list(yaml.safe_load(path.read_text())) == [k.name for k in TRAIN_KEYS if k.name not in ("data", "out")]
    assert load_config(path) == load_config(None)


def _impulse_rows(n_per_class, split, seed):
    """Rows whose classes differ only in the repetition rate of decaying 6 kHz bursts under white noise (none,
    BPFO, BPFI, 2 x BSF of the fixture's row columns): separable by an envelope spectrum, not by level."""
    rng = np.random.default_rng(seed)
    fs, n = 51200.0, 8192
    t = np.arange(n) / fs
    rate = {"healthy": None, "outer_race": 1363.5, "inner_race": 1803.0, "ball": 1120.0}
    rows = _synthetic_rows(4 * n_per_class, n, start_id=seed * 1000, seed=seed)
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
    after the last); the first epoch, before any validation, trains alike. Early stopping needs every epoch's
    validation loss."""
    cfg = {"data": str(fixture_dataset), "batch_size": 8, "threads": 2, "epochs": 3, "average_from": 1,
           "baseline": False, "envelope_whiten": "none"}
    every = train(load_config(None, {**cfg, "out": str(tmp_path / "a")}))
    second = train(load_config(None, {**cfg, "out": str(tmp_path / "b"), "val_every": 2}))
    assert ["val_loss" in h for h in every["history"]] == [True, True, True]
    assert ["val_loss" in h for h in second["history"]] == [False, True, True]  # epoch 2, and the last
    assert second["history"][0]["train_loss"] == every["history"][0]["train_loss"]
    assert second["best_epoch"] == 3 and second["n_validation_windows"] == every["n_validation_windows"]
    a, b = (torch.load(tmp_path / r / "model.pt", weights_only=True) for r in ("a", "b"))
    assert (a["config"]["val_every"], b["config"]["val_every"]) == (1, 2)
    assert load_config(None, {}).val_every == 1
    with pytest.raises(ValueError, match="config.val_every: must be an integer >= 1, got 0"):
        load_config(None, {"val_every": 0})
    with pytest.raises(ValueError, match=r"config.val_every: early stopping \(average_from 0\)"):
        load_config(None, {"val_every": 2, "average_from": 0})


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


def test_group_norm_normalises_each_window_by_itself():
    """model.norm: group: no batch norm left, and a window's output (even in training mode) does not depend on the
    other windows of its batch, as it does under batch norm; an unknown norm is a clear error."""
    import torch

    from training.model import MODEL_PRESETS, WDCNN
    from training.train import load_config

    torch.manual_seed(0)
    x = torch.randn(6, 1, 512)
    out = {}
    for norm in ("batch", "group"):
        model = WDCNN(dataclasses.replace(MODEL_PRESETS["envelope_order"], norm=norm, dropout=0.0)).train()
        has_bn = any(isinstance(m, torch.nn.modules.batchnorm._BatchNorm) for m in model.modules())
        assert has_bn == (norm == "batch")
        with torch.no_grad():
            alone = model(x[:2])[0]
            shared = model(torch.cat([x[:2], 5 * x[2:] + 3]))[0][:2]
        out[norm] = float((alone - shared).abs().max())
    assert out["group"] < 1e-5 < out["batch"]
    with pytest.raises(ValueError, match="config.model.norm: must be one of batch, group"):
        load_config(None, {"data": "x", "out": "y", "model": {"norm": "layer"}})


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


def test_classical_features_of_a_batch_are_those_of_each_window():
    """The baseline computes a recording's windows in one batch: each row's features are those of the window alone
    (to rounding), and one window keeps its (6,) shape."""
    from training.features import FEATURE_NAMES, classical_features

    rng = np.random.default_rng(7)
    t = np.arange(2003) / 12000.0
    w = rng.standard_normal((5, t.size)) * (1.0 + 0.5 * np.sin(2 * np.pi * 107.0 * t))  # modulated at "BPFO"
    one = np.array([classical_features(r, 12000.0, 107.0, 162.0, 70.0) for r in w])
    assert one.shape == (5, len(FEATURE_NAMES))
    np.testing.assert_allclose(classical_features(w, 12000.0, 107.0, 162.0, 70.0), one, rtol=1e-12, atol=1e-15)
    assert one[:, 3].min() > one[:, 4].max()  # the BPFO band holds more of the SES than the BPFI band
