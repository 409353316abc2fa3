"""``training.data``: a dataset's splits scanned and streamed as windows (shard checksums, clear errors on a
bad or changed dataset), window specs in samples and in shaft revolutions, the augmentations and the input cache."""

import json
import shutil
from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq
import pytest
import torch
from conftest import TINY, _write_dataset, grid, one_error_line, synthetic_rows

from acbb_sim.cli.acbb import main
from acbb_sim.dataset import generate as gen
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
from training.train import load_config, train

torch.set_num_threads(2)

TRAIN = {"representation": "raw", "window_length": 256, "train_hop": 128, "epochs": 1, "batch_size": 8,
         "threads": 1, "baseline": False, "window_revolutions": None, "envelope_log": False, "envelope_band": None}
SETS = [f"--set={k}={'null' if v is None else str(v).lower() if isinstance(v, bool) else v}" for k, v in TRAIN.items()]


def snapshot(folder: Path) -> dict:
    return {str(p.relative_to(folder)): p.read_bytes() for p in sorted(folder.rglob("*")) if p.is_file()}


def _copy(src: Path, dst: Path) -> Path:
    shutil.copytree(src, dst)
    return dst




# --- scanning and streaming -----------------------------------------------------------------------------------------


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
        rows = synthetic_rows(32 * n_row_groups, 16384)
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


@pytest.mark.parametrize("whiten", ["none", "whitened"])
def test_rows_made_in_threads_are_the_same_windows_in_the_same_order(fixture_dataset, whiten):
    """threads > 1 makes a row group's rows in a thread pool: every window, label, size and sample id is the one the
    serial pass yields, in the same order, epoch after epoch, cached or not, with every augmentation that draws."""
    from training.data import Augment

    files = split_files(fixture_dataset, "train")
    spec = WindowSpec(representation="envelope_order", window_revolutions=5, overlap=0.5, envelope_log=True,
                      envelope_band=(0.15, 0.45), envelope_whiten=whiten)
    for augment, cache in ((Augment(speed_error=0.02, slow_am=0.1, shaft_lines=0.1, knocks=1.0,
                                   broad_am=0.2), 2**26),
                           (Augment(noise_std=0.1, gain=0.2, max_shift=16), 0)):
        serial = ShardWindows(files, spec, shuffle=True, buffer_size=16, seed=3, augment=augment, cache_bytes=cache)
        threaded = ShardWindows(files, spec, shuffle=True, buffer_size=16, seed=3, augment=augment,
                                cache_bytes=cache, threads=2)
        for epoch in (0, 1):
            serial.set_epoch(epoch)
            threaded.set_epoch(epoch)
            a, b = list(serial), list(threaded)
            assert len(a) == len(b) > 0
            assert all(x.dtype == y.dtype and torch.equal(x, y)
                       for p, q in zip(a, b, strict=True) for x, y in zip(p, q, strict=True))
        assert threaded._cached_bytes == serial._cached_bytes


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


# --- augmentation ---------------------------------------------------------------------------------------------------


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


def modulated_row_faults(files, got, modulation, spec=AUGMENT_SPEC) -> set:
    """Asserts that each row's inputs in ``got`` (``augmented_inputs``) are the clean reader's on ``sig *
    modulation(sig, meta)``; returns the rows' classes."""
    faults = set()
    for f in files:
        for rg in range(pq.ParquetFile(f).num_row_groups):
            for sig, meta in iter_rows(f, rg, spec.channels):
                w = spec.cut(sig * modulation(sig, meta), meta["fs_hz"], meta["speed_rpm"])
                want = spec.inputs(w, np.full(len(w), meta["fs_hz"]), np.full(len(w), meta["speed_rpm"]))
                mine = np.stack([x for i, x in got if i == int(meta["sample_id"])])
                np.testing.assert_allclose(mine, want, atol=1e-6)
                faults.add(meta["fault"])
    return faults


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


def _log_and_spectrum(m: np.ndarray, n: int) -> tuple[np.ndarray, np.ndarray]:
    """A positive modulation of ``n`` samples -> its log and the magnitude spectrum of that log."""
    assert m.shape == (n,) and np.all(m > 0)
    g = np.log(m)
    return g, np.abs(np.fft.rfft(g - g.mean()))


def test_slow_modulation_is_slow_positive_and_bounded():
    """``slow_modulation``: mean 1 in expectation, positive, its log band-limited to SLOW_AM_ORDERS shaft orders
    with a std of s <= bound, s from U(0, bound) of the row's own stream (the same row, the same modulation)."""
    from training.data import SLOW_AM_ORDERS, slow_modulation

    fs, rpm, n = 12000.0, 1800.0, 24000
    stds = []
    for sid in range(40):
        m = slow_modulation(n, fs, rpm, 0.2, 7, sid)
        g, spec = _log_and_spectrum(m, n)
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

    def inputs(augment, epoch=0):
        return augmented_inputs(files, augment, epoch)

    got = inputs(Augment(slow_am=0.3))
    faults = modulated_row_faults(files, got, lambda sig, meta: slow_modulation(
        sig.shape[-1], meta["fs_hz"], meta["speed_rpm"], 0.3, 3, int(meta["sample_id"])))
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


def test_broad_modulation_is_band_limited_positive_and_bounded():
    """``broad_modulation``: mean 1 in expectation, positive, its log band-limited to BROAD_AM_ORDERS shaft orders
    (with energy above SLOW_AM_ORDERS, unlike slow_modulation) with a std of s <= bound, s from U(0, bound) of the
    row's own stream, not slow_modulation's (the same row, the same modulation; another row, another one)."""
    from training.data import BROAD_AM_ORDERS, SLOW_AM_ORDERS, broad_modulation, slow_modulation

    fs, rpm, n = 12000.0, 1800.0, 24000
    f = np.fft.rfftfreq(n, 1 / fs)
    stds = []
    for sid in range(40):
        m = broad_modulation(n, fs, rpm, 0.5, 7, sid)
        g, spec = _log_and_spectrum(m, n)
        assert spec[f > BROAD_AM_ORDERS * rpm / 60 + 1e-9].max() < 1e-9 * spec.max()
        above_slow = (f > 2 * SLOW_AM_ORDERS * rpm / 60) & (f <= BROAD_AM_ORDERS * rpm / 60)
        assert np.sum(spec[above_slow] ** 2) > 0.5 * np.sum(spec**2)  # broadband: most of it above the slow band
        stds.append(g.std())
        np.testing.assert_array_equal(m, broad_modulation(n, fs, rpm, 0.5, 7, sid))
        assert not np.allclose(m, slow_modulation(n, fs, rpm, 0.5, 7, sid))
    assert max(stds) <= 0.5 + 1e-12 and min(stds) < 0.1 < 0.4 < max(stds)  # s spread over [0, bound]
    assert not np.allclose(broad_modulation(n, fs, rpm, 0.5, 7, 0), broad_modulation(n, fs, rpm, 0.5, 7, 1))
    big = [broad_modulation(n, fs, rpm, 0.2, 8, sid).mean() for sid in range(200)]
    assert abs(np.mean(big) - 1.0) < 0.01


def test_broad_am_below_lines_stops_short_of_the_lowest_fault_line():
    """``broad_am_band: below_lines``: the band ends SHAFT_LINE_CLEAR orders below the row's lowest fault line (here
    BPFO, 3.58 orders), the modulation then has no energy at or above it and the same spectral density below as the
    12-order one (its log std times sqrt(band / 12)); an unknown band is refused by name."""
    from training.data import BROAD_AM_ORDERS, SHAFT_LINE_CLEAR, broad_am_orders, broad_modulation

    rpm = 1800.0
    meta = {"speed_rpm": rpm, "bpfo_hz": 3.58 * 30, "bpfi_hz": 5.42 * 30, "bsf_hz": 2.36 * 30}
    band = broad_am_orders("below_lines", meta)
    assert band == pytest.approx(3.58 - SHAFT_LINE_CLEAR) and broad_am_orders("measured", meta) == BROAD_AM_ORDERS
    fs, n = 12000.0, 24000
    f = np.fft.rfftfreq(n, 1 / fs)
    narrow = [np.log(broad_modulation(n, fs, rpm, 0.5, 7, sid, band)) for sid in range(40)]
    wide = [np.log(broad_modulation(n, fs, rpm, 0.5, 7, sid)) for sid in range(40)]
    for g in narrow:
        spec = np.abs(np.fft.rfft(g - g.mean()))
        assert spec[f >= 3.58 * rpm / 60].max() < 1e-9 * spec.max()
    ratio = np.array([a.std() / b.std() for a, b in zip(narrow, wide, strict=True)])
    assert ratio == pytest.approx(np.sqrt(band / BROAD_AM_ORDERS), rel=1e-6)
    with pytest.raises(ValueError, match="broad_am_band"):
        broad_am_orders("wide", meta)


def test_broad_am_modulates_each_row_once_in_every_class(fixture_dataset):
    """With ``broad_am``, each row (healthy ones too) is multiplied by its own broadband modulation before it is
    cut: its inputs are the clean reader's on ``sig * broad_modulation(...)``, the same in every epoch (cached); a
    bound below 0 is refused by name."""
    from training.data import Augment, broad_modulation

    files = split_files(fixture_dataset, "train")
    got = augmented_inputs(files, Augment(broad_am=0.4))
    faults = modulated_row_faults(files, got, lambda sig, meta: broad_modulation(
        sig.shape[-1], meta["fs_hz"], meta["speed_rpm"], 0.4, 3, int(meta["sample_id"])))
    assert "healthy" in faults
    assert all(np.array_equal(a, b) for (_, a), (_, b) in zip(got, augmented_inputs(files, Augment(broad_am=0.4),
                                                                                  epoch=1), strict=True))
    assert not Augment(broad_am=0.4).per_epoch and Augment(broad_am=0.4).enabled
    clean = np.stack([x for _, x in augmented_inputs(files, None)])
    assert not np.allclose(clean, np.stack([x for _, x in got]))
    with pytest.raises(ValueError, match="broad_am"):
        load_config(None, {"data": str(fixture_dataset), "out": "x", "broad_am": -0.1})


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

    def modulation(sig, meta):
        lines = np.array([meta["bpfo_hz"], meta["bpfi_hz"], 2 * meta["bsf_hz"]]) / (meta["speed_rpm"] / 60)
        np.testing.assert_allclose(row_fault_orders(meta)[:3], lines)
        return shaft_modulation(sig.shape[-1], meta["fs_hz"], meta["speed_rpm"], 0.5, 3, int(meta["sample_id"]),
                                row_fault_orders(meta))

    assert "healthy" in modulated_row_faults(files, got, modulation)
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


# --- errors ---------------------------------------------------------------------------------------------------------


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


# --- shard checksums, and a dataset changed under a training --------------------------------------------------------


def _train_shard(folder: Path) -> Path:
    return sorted((folder / "data").glob("train-*.parquet"))[0]


def _flip_a_byte(path: Path) -> None:
    data = bytearray(path.read_bytes())
    data[64] ^= 0xFF  # in the first data page: the footer, and so the schema and the shard's summary, still read
    path.write_bytes(bytes(data))
    assert json.loads(pq.read_schema(path).metadata[b"acbb_shard"])["file"] == path.name


def _spec():
    from training.data import WindowSpec

    return WindowSpec(window_length=256, hop=128)


def test_a_flipped_byte_is_named_by_the_trainer_and_written_again_by_a_rerun(dataset, tmp_path, capsys, monkeypatch):
    from training.data import DatasetError, scan_split

    d = _copy(dataset, tmp_path / "ds")
    shard = _train_shard(d)
    _flip_a_byte(shard)
    with pytest.raises(DatasetError, match=rf"{shard}: damaged: its SHA-256 .* rerun generate-dataset"):
        scan_split(d, "train", _spec())
    assert main(["train", "--data", str(d), "--out", str(tmp_path / "run"), *SETS]) == 2
    one_error_line(capsys, str(shard), "damaged", "rerun generate-dataset")
    assert not (tmp_path / "run").exists()
    # the rerun finds it, says so, and simulates that shard alone again: the folder is the intact one again
    written = []
    real = gen._write_shard
    monkeypatch.setattr(gen, "_write_shard", lambda *a: written.append(a[2].name) or real(*a))
    gen.generate(grid(), d, n_jobs=1, progress=False)
    assert written == [shard.name]
    assert f"{shard} differs from the checksum recorded" in capsys.readouterr().err
    assert snapshot(d) == snapshot(dataset)


def test_a_truncated_shard_is_named_and_written_again(dataset, tmp_path, capsys):
    from training.data import DatasetError, scan_split

    d = _copy(dataset, tmp_path / "ds")
    shard = _train_shard(d)
    size = shard.stat().st_size
    with open(shard, "r+b") as f:
        f.truncate(size // 2)
    with pytest.raises(DatasetError, match=rf"{shard}: damaged: {size // 2} bytes, {size} when it was written"):
        scan_split(d, "train", _spec())
    assert main(["generate", "--grid", str(d / "dataset_info.json"), "--out", str(d), "--no-progress",
                 "--n-jobs", "1"]) == 0
    assert snapshot(d) == snapshot(dataset)
    scan_split(d, "train", _spec())


def test_a_dataset_written_before_the_checksums_loads_as_before(dataset, tmp_path, monkeypatch):
    from training.data import ShardWindows, scan_split

    d = _copy(dataset, tmp_path / "ds")
    info = json.loads((d / "dataset_info.json").read_text())
    del info["shard_checksums"]
    (d / "dataset_info.json").write_text(json.dumps(info, indent=1) + "\n")
    old = {s: scan_split(d, s, _spec()) for s in ("train", "validation", "test")}
    new = {s: scan_split(dataset, s, _spec()) for s in ("train", "validation", "test")}
    for s in old:
        assert [f.name for f in old[s].files] == [f.name for f in new[s].files]
        assert (old[s].n_rows, old[s].n_windows, old[s].class_counts) == \
            (new[s].n_rows, new[s].n_windows, new[s].class_counts)
        a = [x for x, *_ in ShardWindows(old[s].files, _spec(), shuffle=True, buffer_size=4, seed=1)]
        b = [x for x, *_ in ShardWindows(new[s].files, _spec(), shuffle=True, buffer_size=4, seed=1)]
        assert len(a) == len(b) and all(bool((x == y).all()) for x, y in zip(a, b, strict=True))
    # a damaged shard of such a folder is not known to be damaged, but pyarrow's error names it, in one line
    # (test_library_errors_name_the_file); a rerun of the generator records the checksums without simulating
    monkeypatch.setattr(gen, "_simulate_chunk", lambda *a: pytest.fail("nothing should be simulated"))
    gen.generate(grid(), d, n_jobs=1, progress=False)
    assert snapshot(d) == snapshot(dataset)


def test_a_shard_of_another_grid_is_named(dataset, tmp_path):
    from training.data import DatasetError, scan_split

    d = _copy(dataset, tmp_path / "ds")
    other = tmp_path / "other"
    gen.generate(grid(seed=6), other, n_jobs=1, progress=False)
    info = json.loads((d / "dataset_info.json").read_text())
    del info["shard_checksums"]  # (with them, the foreign shard is simply damaged)
    (d / "dataset_info.json").write_text(json.dumps(info))
    shard = _train_shard(d)
    shutil.copy(other / "data" / shard.name, shard)
    with pytest.raises(DatasetError, match=rf"{shard}: a shard of another dataset .*mixes two generations"):
        scan_split(d, "train", _spec())


# --- windows in shaft revolutions -----------------------------------------------------------------------------------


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


def test_knock_signal_is_a_poisson_train_of_rings_of_the_rows_own_stream():
    """``knock_signal``: zero for a bound of 0; the same row, the same knocks; the mean count per revolution
    ``bound / 2`` (rate from U(0, bound)); each ring's peak within ``KNOCK_PEAK`` times the level; and a window
    of noise with knocks more impulsive (kurtosis) than the noise alone."""
    from acbb_sim.physics.spectra import kurtosis
    from training.data import KNOCK_PEAK, knock_signal

    fs, rpm, n = 12000.0, 1800.0, 12000  # 30 revolutions
    assert not knock_signal(n, fs, rpm, 0.0, 1, 5, 1.0).any()
    np.testing.assert_array_equal(knock_signal(n, fs, rpm, 2.0, 1, 5, 1.0), knock_signal(n, fs, rpm, 2.0, 1, 5, 1.0))
    assert not np.array_equal(knock_signal(n, fs, rpm, 2.0, 1, 5, 1.0), knock_signal(n, fs, rpm, 2.0, 1, 6, 1.0))
    counts = []
    for sid in range(300):  # sparse knocks (0.1 per revolution on average), so that rings seldom overlap
        k = knock_signal(n, fs, rpm, 0.2, 3, sid, 0.5)
        counts.append(np.count_nonzero((k[1:] != 0) & (k[:-1] == 0)))  # a ring starts at sin(0) = 0
        if k.any():  # a ring alone reaches its peak, within the bounds (rings overlap seldom here)
            assert KNOCK_PEAK[0] * 0.5 * 0.99 <= np.abs(k).max() <= 2 * KNOCK_PEAK[1] * 0.5
    assert abs(np.mean(counts) / 30 - 0.1) < 0.015  # bound / 2 knocks per revolution on average
    kurt_gain = []
    for sid in range(50):
        noise = np.random.default_rng(sid).standard_normal(n) * 0.5
        k = knock_signal(n, fs, rpm, 2.0, 3, sid, 0.5)
        kurt_gain.append(kurtosis((noise + k)[None])[0] - kurtosis(noise[None])[0])
    assert np.median(kurt_gain) > 0.3 and min(kurt_gain) > -0.3


def test_knocks_add_to_each_row_once_in_every_class(fixture_dataset):
    """With ``knocks``, each row (healthy ones too) gets its own knocks before it is cut, scaled by the row's
    std: its inputs are the clean reader's on ``sig + knock_signal(...)``, the same in every epoch (cached)."""
    from training.data import Augment, knock_signal

    files = split_files(fixture_dataset, "train")
    got = augmented_inputs(files, Augment(knocks=3.0), 0)
    spec = AUGMENT_SPEC
    faults, changed = set(), 0
    for f in files:
        for rg in range(pq.ParquetFile(f).num_row_groups):
            for sig, meta in iter_rows(f, rg, spec.channels):
                k = knock_signal(sig.shape[-1], meta["fs_hz"], meta["speed_rpm"], 3.0, 3, int(meta["sample_id"]),
                                 float(np.std(sig)))
                w = spec.cut(sig + k, meta["fs_hz"], meta["speed_rpm"])
                want = spec.inputs(w, np.full(len(w), meta["fs_hz"]), np.full(len(w), meta["speed_rpm"]))
                mine = np.stack([x for i, x in got if i == int(meta["sample_id"])])
                np.testing.assert_allclose(mine, want, atol=1e-6)
                faults.add(meta["fault"])
                changed += bool(k.any())
    assert "healthy" in faults and changed > 0
    assert all(np.array_equal(a, b) for (_, a), (_, b) in zip(got, augmented_inputs(files, Augment(knocks=3.0), 1),
                                                              strict=True))
    assert not Augment(knocks=3.0).per_epoch and Augment(knocks=3.0).enabled
    with pytest.raises(ValueError, match="knocks"):
        load_config(None, {"data": str(fixture_dataset), "out": "x", "knocks": -1})
