"""``acbb_sim.dataset.background``: hybrid datasets (``background:``), simulated faults laid on measured healthy
recordings; time-range manifests; a background manifest read under the real-data root; the benchmark's refusal to
score what a model was trained on."""

import json
import shutil

import numpy as np
import pyarrow.parquet as pq
import pytest

from acbb_sim.cli.acbb import main
from acbb_sim.dataset.background import Draw, overlaps, segment
from acbb_sim.dataset.generate import generate
from acbb_sim.dataset.grid import grid_from_dict, load_grid
from acbb_sim.dataset.plan import make_plan
from acbb_sim.dataset.recordings import RealDataError, load_manifest
from acbb_sim.dataset.validate import GridError

FS = 12000.0
RPM_BG = 1796.0
HEADER = "path,label,fs_hz,speed_rpm,bearing,signal_key,defect_size_mm,start_s,end_s\n"


def _recording(folder, name="bg.npy", seconds=3.0, fs=48000.0, seed=0):
    """A 'healthy machine': white noise plus lines at 1x and 3x its shaft rate (1796 rpm), sampled at ``fs``."""
    t = np.arange(int(seconds * fs)) / fs
    f_shaft = RPM_BG / 60.0
    x = np.random.default_rng(seed).normal(0.0, 0.05, t.size) + 0.2 * np.sin(2 * np.pi * f_shaft * t) \
        + 0.3 * np.sin(2 * np.pi * 3 * f_shaft * t)
    np.save(folder / name, x)
    return x


def _background_manifest(folder, rows=None, name="background.csv"):
    rows = rows or ["bg.npy,healthy,48000,1796,skf6205,,,0,1.5"]
    (folder / name).write_text(HEADER + "\n".join(rows) + "\n")
    return folder / name


def _grid(folder, **background):
    """A tiny hybrid grid at 12 kHz: 2 speeds x (healthy + outer race) x 2 samples of 0.2 s."""
    bg = {"manifest": "background.csv", "units": "m/s2"} | background
    return {"schema_version": 1, "dataset_id": "tiny-hybrid", "seed": 11, "bearing": "skf6205", "model": "original",
            "signal": {"fs_hz": FS, "duration_s": 0.2, "channels": ["accel_y_m_s2"]},
            "grid": {"speed_rpm": [1730, 1797], "radial_load_n": [300], "axial_load_n": [0],
                     "fault": ["healthy", "outer_race"], "defect_length_mm": [0.356]},
            "samples_per_condition": 2, "shard_size": 4, "background": bg,
            "splits": {"fractions": {"train": 0.5, "test": 0.5}}}


@pytest.fixture()
def folder(tmp_path):
    _recording(tmp_path)
    _background_manifest(tmp_path)
    return tmp_path


# ------------------------------------------------------------------------------------------------------------
# Manifests with time ranges


def test_manifest_time_range_crops_the_recording_and_records_it(folder):
    x = np.load(folder / "bg.npy")
    (rec,) = load_manifest(folder / "background.csv")
    assert rec.meta["start_s"] == 0.0 and rec.meta["end_s"] == 1.5
    np.testing.assert_array_equal(rec.signal, x[:72000])
    (folder / "late.csv").write_text(HEADER + "bg.npy,healthy,48000,1796,skf6205,,,2.0,\n")
    (late,) = load_manifest(folder / "late.csv")
    np.testing.assert_array_equal(late.signal, x[96000:])
    assert late.meta["end_s"] == pytest.approx(3.0) and late.meta["sha256"] == rec.meta["sha256"]


@pytest.mark.parametrize("start, end, message", [
    ("2", "1", "end_s (1 s) must be > start_s (2 s)"),
    ("0", "4", "end_s (4 s) is past the end of the recording (3 s)"),
    ("-1", "", "start_s: must be >= 0"),
    ("x", "", "start_s: must be a number"),
])
def test_bad_time_ranges_are_named(folder, start, end, message):
    (folder / "m.csv").write_text(HEADER + f"bg.npy,healthy,48000,1796,skf6205,,,{start},{end}\n")
    with pytest.raises(RealDataError, match="m.csv line 2") as err:
        load_manifest(folder / "m.csv")
    assert message in str(err.value)


# ------------------------------------------------------------------------------------------------------------
# The grid section


def test_background_grid_resolves_recordings_and_drops_the_profiles_noise(folder):
    d = _grid(folder) | {"realism": "standard"}
    # the profile's speed offset is half the widest gap between grid speeds: 1730 and 1797 alone (+-33.5 rpm) would
    # need the 1796 rpm background warped to 1696.5 rpm, beyond the 5 % tolerance, and is refused by name
    with pytest.raises(GridError, match=r"no background recording within 0.05 of 1696.5 rpm"):
        grid_from_dict(d, base_dir=folder)
    d["grid"] = d["grid"] | {"speed_rpm": [1730, 1747, 1764, 1780, 1797]}  # the CWRU speeds: +-8.5 rpm
    g = grid_from_dict(d, base_dir=folder)
    assert g.variation.speed_jitter_rpm == pytest.approx(8.5)
    (r,) = g.background.recordings
    assert r.name == "bg" and r.start_s == 0.0 and r.end_s == 1.5 and len(r.sha256) == 64
    assert g.noise.snr_db is None and g.noise.floor_rel is None  # the recording is the floor
    assert g.transfer_path.enabled and g.interference.shaft_am.high == 1.0  # the rest of the profile stays
    assert g.background.floor_rel.low == 0.006 and g.background.floor_rel.high == 0.25
    d = g.to_dict()["background"]
    assert d["recordings"][0]["sha256"] == r.sha256 and d["order_resample"] is True


def test_fingerprint_follows_the_recordings_content_not_their_location(folder, tmp_path_factory):
    a = grid_from_dict(_grid(folder), base_dir=folder)
    other = tmp_path_factory.mktemp("moved")
    (other / "bg.npy").write_bytes((folder / "bg.npy").read_bytes())
    _background_manifest(other)
    assert grid_from_dict(_grid(other), base_dir=other).fingerprint() == a.fingerprint()
    _recording(other, seed=1)  # another recording under the same name
    assert grid_from_dict(_grid(other), base_dir=other).fingerprint() != a.fingerprint()


@pytest.mark.parametrize("rows, grid_change, message", [
    (["bg.npy,outer_race,48000,1796,skf6205,,0.3,0,1.5"], {}, "background.csv line 2: label must be healthy"),
    (["nope.npy,healthy,48000,1796,skf6205,,,0,1.5"], {}, "signal file not found"),
    (["bg.npy,healthy,48000,1796,skf6205,,,0,0.1"], {}, "a 0.2 s sample at 1730 rpm needs"),
    (["bg.npy,healthy,48000,1200,skf6205,,,0,1.5"], {}, "no background recording within 0.05 of 1730 rpm"),
    (["bg.npy,healthy,8000,1796,skf6205,,,0,1.5"], {}, "sampled at 8000 Hz, below signal.fs_hz"),
    (None, {"signal": {"fs_hz": FS, "duration_s": 0.2}}, "signal.channels: a background is one measured sensor"),
    (None, {"background": {"units": "g"}}, "background.manifest: required key is missing"),
    (None, {"background": {"manifest": "background.csv", "units": "volt"}}, "background.units: must be one of"),
])
def test_bad_backgrounds_are_clear_errors(folder, rows, grid_change, message):
    if rows:
        _background_manifest(folder, rows)
    with pytest.raises(GridError) as err:
        grid_from_dict(_grid(folder) | grid_change, base_dir=folder)
    assert message in str(err.value)


# ------------------------------------------------------------------------------------------------------------
# Segments and mixing


def test_order_resampling_moves_shaft_lines_to_the_samples_speed(folder):
    g = grid_from_dict(_grid(folder), base_dir=folder)
    (rec,) = g.background.recordings
    n, speed = 12000, 1730.0
    for ratio, rpm in ((speed / RPM_BG, speed), (1.0, RPM_BG)):
        x = segment(rec, Draw(0, 0.1, ratio, 10.0), n, FS)
        spec = np.abs(np.fft.rfft(x * np.hanning(n)))
        f = np.fft.rfftfreq(n, 1 / FS)
        peak = f[np.argmax(spec * (f > 60))]  # the 3x line (the strongest above 1x)
        assert abs(peak - 3 * rpm / 60) <= 1.0, (ratio, peak)  # 1 Hz bins; 3x 1730 vs 1796 rpm is 3.3 Hz apart


def test_hybrid_rows_are_background_plus_scaled_simulation(folder, tmp_path):
    """Healthy rows are the segment exactly; fault rows minus the segment are the simulation of the same grid
    without a background times the documented gain; every row carries its provenance."""
    from acbb_sim.dataset.background import mix
    from acbb_sim.dataset.sampling import reference_level_m_s2

    d = _grid(folder)
    g = grid_from_dict(d, base_dir=folder)
    plain = grid_from_dict({k: v for k, v in d.items() if k != "background"}, base_dir=folder)
    generate(g, tmp_path / "hy", n_jobs=1, progress=False)
    generate(plain, tmp_path / "plain", n_jobs=1, progress=False)
    hy = pq.read_table(tmp_path / "hy" / "data").to_pandas().sort_values("sample_id").reset_index(drop=True)
    pl = pq.read_table(tmp_path / "plain" / "data").to_pandas().sort_values("sample_id").reset_index(drop=True)
    (rec,) = g.background.recordings
    plan = make_plan(g)
    assert len(hy) == 8
    for (_, h), (_, p) in zip(hy.iterrows(), pl.iterrows(), strict=True):
        assert h["background_recording"] == "bg" and 0.0 <= h["background_start_s"] <= 1.5 - 0.2
        assert h["background_speed_ratio"] == pytest.approx(h["speed_rpm"] / RPM_BG)
        seg = segment(rec, Draw(0, h["background_start_s"], h["background_speed_ratio"], 0.0), 2400, FS)
        x = np.asarray(h["accel_y_m_s2"], dtype=np.float64)
        if h["fault"] == "healthy":
            assert np.isnan(h["background_floor_rel"])
            np.testing.assert_allclose(x, seg, rtol=1e-6, atol=1e-7)
        else:
            assert 0.006 <= h["background_floor_rel"] <= 0.25
            cond = plan.conditions[h["condition_id"]]
            ref = reference_level_m_s2(g, cond.speed_rpm, cond.radial_load_n, cond.axial_load_n)
            sim = np.asarray(p["accel_y_m_s2"], dtype=np.float64)
            want = mix(sim, seg, h["background_floor_rel"], ref)
            # the documented law: the segment stands at floor_rel x the reference fault
            assert np.std(want - seg) == pytest.approx(np.std(sim) * np.std(seg) / (h["background_floor_rel"] * ref))
            np.testing.assert_allclose(x, want, rtol=1e-5, atol=1e-5 * np.abs(want).max())
            assert np.std(x - seg) > 0.1 * np.std(seg)  # the fault is really there
    info = json.loads((tmp_path / "hy" / "dataset_info.json").read_text())
    assert info["grid"]["background"]["recordings"][0]["sha256"] == rec.sha256
    card = (tmp_path / "hy" / "README.md").read_text()
    assert "## Measured background (hybrid dataset)" in card and rec.sha256 in card


def test_hybrid_generation_is_the_same_for_any_n_jobs_and_backend(folder, tmp_path):
    g = grid_from_dict(_grid(folder), base_dir=folder)
    generate(g, tmp_path / "one", n_jobs=1, progress=False)
    generate(g, tmp_path / "two", n_jobs=2, backend="loky", progress=False)
    for p in sorted((tmp_path / "one" / "data").iterdir()):
        assert pq.read_table(p).equals(pq.read_table(tmp_path / "two" / "data" / p.name)), p.name


def test_from_row_rebuilds_hybrid_rows_while_their_recording_is_where_the_dataset_says(folder, tmp_path, capsys):
    from acbb_sim.dataset.rebuild import rebuild_row

    g = grid_from_dict(_grid(folder), base_dir=folder)
    generate(g, tmp_path / "hy", n_jobs=1, progress=False)
    stored = pq.read_table(tmp_path / "hy" / "data").to_pylist()
    assert {r["fault"] for r in stored} == {"healthy", "outer_race"}
    for row in stored:
        again, _ = rebuild_row(tmp_path / "hy", row["sample_id"])
        y = np.asarray(row["accel_y_m_s2"], np.float32)
        assert np.array_equal(np.asarray(again["accel_y_m_s2"], np.float32), y)
        assert again["accel_x_m_s2"] is None  # the grid keeps one channel: the other would be simulation only
        assert {k: again[k] for k in row if k.startswith("background_")} == \
            {k: row[k] for k in row if k.startswith("background_")}
    spec = f"{tmp_path / 'hy'}:{stored[0]['sample_id']}"
    assert main(["simulate", "--from-row", spec, "--out", str(tmp_path / "one.parquet")]) == 0
    assert "identical to the stored row" in capsys.readouterr().out
    # the stored grid names its recordings by checksum: another file under the same name is refused
    d = json.loads((tmp_path / "hy" / "dataset_info.json").read_text())["grid"]
    d["background"]["recordings"][0]["sha256"] = "0" * 64
    with pytest.raises(GridError, match=r"background.recordings\[0\]: 'bg' .* the recordings changed"):
        grid_from_dict(d)
    # a recording that is gone: one line naming it
    (folder / "bg.npy").rename(folder / "elsewhere.npy")
    assert main(["simulate", "--from-row", spec, "--out", str(tmp_path / "two.parquet")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and f"signal file not found: {folder.resolve() / 'bg.npy'}" in err[0], err
    assert not (tmp_path / "two.parquet").exists()


def test_overlaps_is_strict_at_a_shared_end():
    assert overlaps((0.0, 2.5), (2.4, float("inf"))) and not overlaps((0.0, 2.5), (2.5, float("inf")))


# ------------------------------------------------------------------------------------------------------------
# Honest evaluation: a model is never scored on its background


def test_benchmark_refuses_the_background_and_scores_the_rest(folder, tmp_path, capsys, monkeypatch):
    import training.benchmark

    monkeypatch.setattr(training.benchmark, "_envelope_figures", lambda recs, out: None)
    grid = _grid(folder) | {"splits": {"fractions": {"train": 0.5, "validation": 0.25, "test": 0.25}}}
    (folder / "g.yaml").write_text(json.dumps(grid))  # JSON is YAML
    generate(load_grid(folder / "g.yaml"), folder / "ds", n_jobs=1, progress=False)
    sets = ["--set=representation=envelope_order", "--set=window_length=512", "--set=train_hop=256",
            "--set=epochs=1", "--set=batch_size=8", "--set=threads=1", "--set=baseline=false",
            "--set=window_revolutions=null", "--set=envelope_whiten=none"]
    assert main(["train", "--data", str(folder / "ds"), "--out", str(folder / "run"), *sets]) == 0
    import torch

    capsys.readouterr()
    ckpt = torch.load(folder / "run" / "model.pt", weights_only=True)
    assert [b["name"] for b in ckpt["background"]] == ["bg"] and ckpt["background"][0]["end_s"] == 1.5
    # the whole file, and a range that reaches into the background: refused, with the names and ranges
    for name, rng in (("whole.csv", ","), ("edge.csv", "1.4,")):
        (folder / name).write_text(HEADER + f"bg.npy,healthy,48000,1796,skf6205,,,{rng}\n")
        assert main(["benchmark", "--model", str(folder / "run"), "--real", f"manifest:{folder / name}",
                     "--out", str(tmp_path / f"report-{name}")]) == 2
        err = capsys.readouterr().err
        assert "overlaps the measured background bg (0-1.5 s)" in err, err
        assert not (tmp_path / f"report-{name}").exists()
    # the held-out rest of the same file is scored
    (folder / "rest.csv").write_text(HEADER + "bg.npy,healthy,48000,1796,skf6205,,,1.5,\n")
    assert main(["benchmark", "--model", str(folder / "run"), "--real", f"manifest:{folder / 'rest.csv'}",
                 "--out", str(tmp_path / "rest")]) == 0
    m = json.loads((tmp_path / "rest" / "metrics.json").read_text())
    assert m["n_recordings"] == 1 and m["n_windows"] == int(1.5 * FS) // 512
    # sim2real checks the same before it generates anything
    out = tmp_path / "s2r"
    assert main(["sim2real", "--grid", str(folder / "g.yaml"), "--real", f"manifest:{folder / 'whole.csv'}",
                 "--out", str(out), *sets]) == 2
    assert "overlaps the measured background" in capsys.readouterr().err and not out.exists()


@pytest.mark.parametrize("ratio", [0.51, 0.96, 1.0, 1.04, 1.49])
@pytest.mark.parametrize("fs", [12000.0, 25600.0])
def test_the_latest_start_a_draw_can_give_still_yields_a_whole_segment(folder, ratio, fs):
    from acbb_sim.dataset.background import span_s

    (rec,) = grid_from_dict(_grid(folder), base_dir=folder).background.recordings
    n = int(round(0.2 * fs))
    start = rec.end_s - span_s(0.2, fs, ratio)  # draw's latest start (room * 1)
    assert len(segment(rec, Draw(0, start, ratio, 0.0), n, fs)) == n


def test_generate_reads_a_background_manifest_under_real_dir(shipped, tmp_path, capsys, monkeypatch):
    grid = shipped["data"] / "hy.yaml"
    assert main(["generate", "--grid", str(grid), "--out", str(tmp_path / "ds"), "--dry-run"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "background.manifest:" in err and "--real-dir DIR or set ACBB_REAL_DATA" in err
    assert "the first file it needs is machine/bg.npy" in err
    assert main(["generate", "--grid", str(grid), "--out", str(tmp_path / "ds"), "--dry-run",
                 "--real-dir", str(shipped["root"])]) == 0
    monkeypatch.setenv("ACBB_REAL_DATA", str(shipped["root"]))
    g = load_grid(grid)
    assert g.background.recordings[0].path == str((shipped["root"] / "machine" / "bg.npy").resolve())
    # the fingerprint does not depend on where the recordings lie
    other = tmp_path / "elsewhere"
    shutil.copytree(shipped["root"], other)
    assert load_grid(grid, real_dir=other).fingerprint() == g.fingerprint()
