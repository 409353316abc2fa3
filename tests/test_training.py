"""The diagnosis trainer: data streaming, representations, model, training loop, evaluation, CLI."""

import json
import shutil

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq
import pytest
import torch

from training.data import (
    LABELS,
    DatasetError,
    ShardWindows,
    WindowSpec,
    read_dataset_info,
    scan_split,
    split_files,
    window_starts,
)
from training.evaluate import evaluate_checkpoint, load_checkpoint, report
from training.features import envelope_order, represent
from training.model import MODEL_PRESETS, WDCNN
from training.train import load_config, train

torch.set_num_threads(2)

# Small windows: the fixture's rows are 0.05 s at 25.6 kHz = 1280 samples.
TINY = {"window_length": 512, "train_hop": 256, "batch_size": 16, "epochs": 1, "threads": 2}


def _write_dataset(out, rows_by_split, dataset_id="test-fixture", row_group_size=None):
    from acbb_sim.simulate import rows_to_table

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
    from acbb_sim.bearing import get_preset
    from acbb_sim.simulate import SimulationConfig, simulate_batch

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
    assert 0 <= on_disk["test_accuracy"] <= 1 and 0 <= on_disk["baseline_test_accuracy"] <= 1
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


def test_envelope_order_run_with_augmentation(fixture_dataset, tmp_path):
    m = train(load_config(None, {**TINY, "data": str(fixture_dataset), "out": str(tmp_path), "baseline": False,
                                 "representation": "envelope_order", "noise_std": 0.1, "gain": 0.1,
                                 "max_shift": 64}))
    assert m["representation"] == "envelope_order" and 0 <= m["test_accuracy"] <= 1
    _, ckpt = load_checkpoint(tmp_path / "model.pt")
    assert ckpt["window"]["representation"] == "envelope_order"


def test_amplitude_input_run_and_checkpoint(fixture_dataset, tmp_path):
    from training.evaluate import window_spec

    m = train(load_config(None, {**TINY, "data": str(fixture_dataset), "out": str(tmp_path), "baseline": False,
                                 "amplitude_input": True}))
    assert 0 <= m["test_accuracy"] <= 1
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
    with pytest.raises(DatasetError, match="shorter than window_length = 2048"):
        scan_split(fixture_dataset, "train", WindowSpec())
    d = _copy(fixture_dataset, tmp_path / "d")
    (d / "dataset_info.json").write_text(json.dumps({"dataset_id": "x"}))
    with pytest.raises(DatasetError, match="missing key.*format_version"):
        train(load_config(None, {**TINY, "data": str(d), "out": str(tmp_path / "run")}))


def test_cli_train_evaluate_and_errors(fixture_dataset, tiny_run, tmp_path, capsys):
    from acbb_sim.cli import main

    run = tmp_path / "cli"
    argv = ["train", "--data", str(fixture_dataset), "--out", str(run), "--epochs", "1", "--seed", "0",
            "--set", "window_length=512", "--set", "train_hop=256", "--set", "batch_size=16", "--set", "baseline=false"]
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
    from acbb_sim.generate import generate
    from acbb_sim.grid import load_grid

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
