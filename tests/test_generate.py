"""``acbb_sim.dataset.generate``: the plan, determinism across n_jobs and backends, resume after interruption, folder
safety, shards readable by pyarrow and pandas, dataset card and info, shard checksums, and what is refused before
any work (impossible conditions, resources, another writer) or fails in it."""

import copy
import dataclasses
import hashlib
import json
import os
import shutil
import signal
import subprocess
import sys
import time
from collections import Counter
from pathlib import Path

import numpy as np
import pyarrow.parquet as pq
import pytest
import scipy.stats
import yaml
from conftest import CHEAP_GRID, grid, one_error_line

from acbb_sim import __version__
from acbb_sim.cli.acbb import main
from acbb_sim.dataset import generate as gen
from acbb_sim.dataset import rebuild, shards
from acbb_sim.dataset.checks import static_load_rating_n
from acbb_sim.dataset.folder import DatasetFolderError
from acbb_sim.dataset.generate import generate
from acbb_sim.dataset.grid import GridError, grid_from_dict, load_grid
from acbb_sim.dataset.plan import make_plan
from acbb_sim.dataset.sampling import defect_length_span, sample_config, sample_seed
from acbb_sim.dataset.shards import shard_schema
from acbb_sim.dataset.simulate import FAULTS, ROW_COLUMNS, simulate

ROOT = Path(__file__).resolve().parents[1]

# A tiny grid: one operating point of the CWRU bearing (cheap quasi-static table), 7 conditions x 2 samples of
# 0.02 s at 12 kHz, with every per-sample randomisation switched on.
TINY = {
    "schema_version": 1,
    "dataset_id": "tiny",
    "seed": 42,
    "bearing": "skf6205",
    "model": "high_speed",
    "signal": {"fs_hz": 12000, "duration_s": 0.02},
    "grid": {"speed_rpm": [1797], "radial_load_n": [300], "axial_load_n": [0],
             "fault": ["healthy", "outer_race", "inner_race", "ball"], "defect_length_mm": [0.178, 0.533]},
    "samples_per_condition": 2,
    "shard_size": 3,
    "noise": {"snr_db": [0, 20]},
    "transfer_path": {"enabled": True},
    "variation": {"slip_std": [0.0, 0.02]},
    "defect": {"angle_deg": [60, 120]},
    "splits": {"fractions": {"train": 0.6, "validation": 0.2, "test": 0.2}},
}


def tiny(**changes):
    d = copy.deepcopy(TINY)
    d.update(changes)
    return grid_from_dict(d)


def snapshot(folder: Path) -> dict:
    """Every file of a dataset folder, by relative path -> bytes."""
    return {str(p.relative_to(folder)): p.read_bytes() for p in sorted(folder.rglob("*")) if p.is_file()}


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    """The tiny grid generated in this process, one job: the reference for every equality test."""
    out = tmp_path_factory.mktemp("ref") / "ds"
    info = generate(tiny(), out, n_jobs=1, progress=False)
    return out, info


# ----------------------------------------------------------------------------------------------
# Plan (no simulation)


def test_plan_ids_splits_and_shards():
    g = load_grid(ROOT / "datasets" / "qin2020.yaml")
    plan = make_plan(g)
    assert len(plan.conditions) == 3 * (1 + 3 * 3)  # healthy is not multiplied by the defect lengths
    ids = sorted(i for s in plan.shards for i in s.sample_ids)
    assert ids == list(range(plan.n_samples))  # every sample planned exactly once
    for s in plan.shards:
        assert len(s.sample_ids) <= g.shard_size
        assert {plan.conditions[i // g.samples_per_condition].split for i in s.sample_ids} == {s.split}
    # every class in every split (there are >= 3 conditions per class)
    for name in g.splits.names:
        assert {c.fault for c in plan.conditions if c.split == name} == set(FAULTS)
    # deterministic, and the split does not depend on shard size or sample count
    again = make_plan(g.with_shard_size(7))
    assert [c.split for c in again.conditions] == [c.split for c in plan.conditions]
    assert make_plan(g) == plan


def test_plan_balanced_shard_sizes():
    plan = make_plan(tiny(samples_per_condition=5, shard_size=4))
    for name in ("train", "validation", "test"):
        sizes = [len(s.sample_ids) for s in plan.shards if s.split == name]
        assert max(sizes) - min(sizes) <= 1 and max(sizes) <= 4
        count = len(sizes)
        assert [s.name for s in plan.shards if s.split == name] == [
            f"{name}-{i:05d}-of-{count:05d}.parquet" for i in range(count)]


def test_group_by_speed_keeps_each_speed_in_one_split():
    d = copy.deepcopy(TINY)
    d["grid"]["speed_rpm"] = [1730, 1750, 1772, 1797]
    d["splits"] = {"fractions": {"train": 0.5, "validation": 0.25, "test": 0.25}, "group_by": ["speed_rpm"]}
    plan = make_plan(grid_from_dict(d))
    split_of_speed = {}
    for c in plan.conditions:
        assert split_of_speed.setdefault(c.speed_rpm, c.split) == c.split
    assert sorted(Counter(split_of_speed.values()).values()) == [1, 1, 2]


def test_healthy_copies_give_healthy_as_many_samples_as_a_fault_class():
    g = load_grid(ROOT / "datasets" / "qin2020.yaml")
    d = g.to_dict()
    assert "healthy_copies" not in d["grid"]  # unset: the resolved grid, and so the fingerprint, as before
    d["grid"]["healthy_copies"] = 3
    g3 = grid_from_dict(d)
    assert g3.to_dict()["grid"]["healthy_copies"] == 3 and g3.fingerprint() != g.fingerprint()
    plan, plan3 = make_plan(g), make_plan(g3)
    count = Counter(c.fault for c in plan3.conditions)
    assert count["healthy"] == 3 * Counter(c.fault for c in plan.conditions)["healthy"]
    assert set(count.values()) == {count["healthy"]}  # 3 lengths: every class the same number of conditions
    ids = sorted(i for s in plan3.shards for i in s.sample_ids)
    assert ids == list(range(plan3.n_samples))
    # the product's conditions keep their ids and splits, and so their samples: the copies only add rows
    n = len(plan.conditions)
    assert plan3.conditions[:n] == plan.conditions
    assert all(c.fault == "healthy" for c in plan3.conditions[n:])
    spc = g.samples_per_condition
    for i in (0, 5 * spc + 1, n * spc - 1):
        assert sample_config(g3, plan3.conditions, i) == sample_config(g, plan.conditions, i)

    def healthy_splits(plan):  # operating point -> the splits its healthy copies went to
        out = {}
        for c in plan.conditions:
            if c.fault == "healthy":
                out.setdefault((c.speed_rpm, c.radial_load_n, c.axial_load_n), []).append(c.split)
        return out

    # grouped by defect length (the default), a copy is a split group of its own, as a fault's lengths are: the
    # 9 healthy groups are allotted like 9 fault groups, so each split holds healthy rows of more operating points
    split3 = healthy_splits(plan3)
    assert sorted(Counter(s for v in split3.values() for s in v).values()) == [2, 2, 5]  # fractions 0.6/0.2/0.2
    assert any(len(set(v)) > 1 for v in split3.values())
    # grouped without the length, the copies of a point share its split
    d["splits"] = dict(d["splits"], group_by=["speed_rpm", "radial_load_n", "axial_load_n", "fault"])
    assert all(len(set(v)) == 1 for v in healthy_splits(make_plan(grid_from_dict(d))).values())


@pytest.mark.parametrize("value, message", [(0, "grid.healthy_copies: must be >= 1, got 0"),
                                            (2.0, "grid.healthy_copies: must be an integer, got 2.0"),
                                            ("3", "grid.healthy_copies: must be an integer")])
def test_healthy_copies_errors_name_the_key(value, message):
    d = copy.deepcopy(TINY)
    d["grid"]["healthy_copies"] = value
    with pytest.raises(GridError, match=message.replace(".", r"\.")):
        grid_from_dict(d)


def test_defect_length_fill_draws_each_sample_between_the_midpoints_with_the_neighbouring_lengths():
    lengths = (0.5, 1.5, 3.3)
    assert defect_length_span(lengths, 1.5, 1.0) == pytest.approx((np.sqrt(0.75), np.sqrt(4.95)))
    assert defect_length_span(lengths, 0.5, 1.0) == pytest.approx((0.5, np.sqrt(0.75)))  # never below the smallest
    assert defect_length_span(lengths, 3.3, 1.0) == pytest.approx((np.sqrt(4.95), 3.3))  # nor above the largest
    assert defect_length_span(lengths, 1.5, 0.5) == pytest.approx((1.5 / 3**0.25, 1.5 * 2.2**0.25))
    assert defect_length_span(lengths, 1.5, 0.0) == (1.5, 1.5) and defect_length_span((0.3,), 0.3, 1.0) == (0.3, 0.3)
    d = copy.deepcopy(TINY) | {"samples_per_condition": 200, "noise": {"snr_db": 10}}
    d["grid"] = dict(d["grid"], defect_length_mm=list(lengths))
    d["variation"] = {"defect_length_fill": 1.0}
    g = grid_from_dict(d)
    assert g.to_dict()["variation"]["defect_length_fill"] == 1.0
    assert "defect_length_fill" not in tiny().to_dict()["variation"]  # unset: the fingerprint as before
    plan = make_plan(g)
    spc = g.samples_per_condition
    drawn = {}  # (fault, grid length) -> the samples' lengths
    for c in plan.conditions:
        for k in range(spc):
            cfg, labels = sample_config(g, plan.conditions, c.condition_id * spc + k)
            drawn.setdefault((c.fault, c.defect_length_mm), []).append(cfg.defect_length_mm)
    assert set(drawn[("healthy", 0.0)]) == {0.0}
    for (fault, length), v in drawn.items():
        if fault == "healthy":
            continue
        low, high = defect_length_span(lengths, length, 1.0)
        v = np.log(v)
        assert low <= np.exp(v.min()) and np.exp(v.max()) <= high and len(set(v)) == spc
        assert min(lengths) <= low < high <= max(lengths)
        u = (v - np.log(low)) / (np.log(high) - np.log(low))  # log-uniform: u uniform on [0, 1]
        assert scipy.stats.kstest(u, "uniform").pvalue > 1e-3
    # the same sample draws the same length in every fault class (its own stream), and the fill 0 grid's own
    d0 = copy.deepcopy(d)
    d0["variation"] = {}
    g0 = grid_from_dict(d0)
    cfg0, _ = sample_config(g0, make_plan(g0).conditions, 3 * spc + 7)
    cfg1, _ = sample_config(g, plan.conditions, 3 * spc + 7)
    assert cfg0.defect_length_mm == plan.conditions[3].defect_length_mm != cfg1.defect_length_mm
    assert dataclasses.replace(cfg1, defect_length_mm=cfg0.defect_length_mm) == cfg0


def test_sample_streams_and_fixed_values():
    g = tiny()
    plan = make_plan(g)
    expected = int(np.random.SeedSequence(42, spawn_key=(3,)).generate_state(1, np.uint64)[0]) >> 1
    assert sample_seed(42, 3) == expected
    seeds = {sample_seed(42, i) for i in range(1000)}
    assert len(seeds) == 1000 and max(seeds) < 2**63
    cfg, labels = sample_config(g, plan.conditions, 5)
    assert cfg.seed == sample_seed(42, 5) and labels["sample_id"] == 5 and labels["condition_id"] == 2
    assert 0 <= cfg.snr_db <= 20 and 60 <= cfg.defect_angle_deg <= 120 and 0 <= cfg.slip_std <= 0.02
    # the transfer path is drawn by the generator from its option's stream, default ranges or not (1-3 modes)
    assert 1 <= len(cfg.transfer_modes) <= 3 and all(2e3 <= m.frequency_hz <= 15e3 for m in cfg.transfer_modes)
    assert sample_config(g, plan.conditions, 5) == (cfg, labels)
    fixed = tiny(noise={"snr_db": 7.5}, defect={"angle_deg": 90}, variation={})
    cfg, _ = sample_config(fixed, make_plan(fixed).conditions, 5)
    assert (cfg.snr_db, cfg.defect_angle_deg, cfg.slip_std, cfg.speed_rpm) == (7.5, 90.0, 0.0, 1797.0)


def test_custom_transfer_path_is_stored_in_the_row():
    g = tiny(transfer_path={"enabled": True, "n_modes": [2, 2], "frequency_hz": [3000, 4000]})
    cfg, _ = sample_config(g, make_plan(g).conditions, 0)
    modes = json.loads(simulate(cfg)["transfer_path"])
    assert len(cfg.transfer_modes) == 2 and [[m.frequency_hz, m.damping_ratio, m.weight]
                                             for m in cfg.transfer_modes] == modes  # exactly: JSON keeps every bit
    assert all(3000 <= m[0] <= 4000 for m in modes)


def test_every_row_column_has_a_type_and_a_description():
    g = tiny()
    names = shard_schema(g).names
    assert set(ROW_COLUMNS) <= set(names) and set(shards.EXTRA_COLUMNS) <= set(names)
    assert all(shards.COLUMN_DOCS.get(n) for n in names)
    assert "accel_x_m_s2" not in shard_schema(tiny(signal={"fs_hz": 12000, "duration_s": 0.02,
                                                           "channels": ["accel_y_m_s2"]})).names


def test_every_row_column_of_a_simulated_row_fits_the_shard_schema():
    """A row with every optional realism feature switched on converts to the shard schema (a column typed as a
    number but filled with text fails only when a shard is written)."""
    import pyarrow as pa

    g = tiny(noise={"snr_db": [0, 20], "rms_m_s2": [0.5, 2.0], "structural": [0.2, 1.0]},
             interference={"shaft_am": [0, 1], "shaft_power": [0.5, 8], "line_am": [0, 0.6], "random_am": [0, 0.5],
                           "tone_count": [2, 2], "tone_hz": [5, 600], "tone_am": [0, 0.2]},
             variation={"ball_track_fraction": [0.2, 1.0], "ball_track_memory": [0.5, 4.0]})
    plan = make_plan(g)
    i = next(i for i in range(plan.n_samples) if sample_config(g, plan.conditions, i)[1]["condition_id"] >= 0
             and plan.conditions[sample_config(g, plan.conditions, i)[1]["condition_id"]].fault == "ball")
    cfg, labels = sample_config(g, plan.conditions, i)
    row = simulate(cfg) | labels
    assert row["status"] == "ok" and len(json.loads(row["tones"])) == 2 and 0.2 <= row["noise_structural"] <= 1
    schema = shard_schema(g)
    table = pa.Table.from_pylist([{c: row.get(c) for c in schema.names}], schema=schema)
    assert table.num_rows == 1


# ----------------------------------------------------------------------------------------------
# End to end


def test_dataset_folder_reads_back(reference):
    import pandas as pd

    out, info = reference
    plan = make_plan(tiny())
    assert info["state"] == "complete" and info["acbb_sim_version"] == __version__
    assert info["progress"] == {"shards_total": len(plan.shards), "shards_done": len(plan.shards),
                                "samples_planned": 14, "samples_written": 14, "samples_failed": 0}
    files = sorted(p.name for p in (out / "data").iterdir())
    assert files == sorted(s.name for s in plan.shards)
    assert json.loads((out / "dataset_info.json").read_text()) == info
    frames = []
    for shard in plan.shards:
        path = out / "data" / shard.name
        t = pq.read_table(path)
        assert t.schema.remove_metadata() == shard_schema(tiny())
        meta = json.loads(t.schema.metadata[b"acbb_shard"])  # the shard's own summary; acbb_dataset: the dataset's
        assert meta["split"] == shard.split and meta["grid_sha256"] == info["grid_sha256"]
        assert json.loads(t.schema.metadata[b"acbb_dataset"])["dataset_id"] == info["dataset_id"]
        assert json.loads(t.schema.metadata[b"acbb_grid"]) == info["grid"]
        assert t.column("sample_id").to_pylist() == list(shard.sample_ids)
        df = pd.read_parquet(path)
        assert (df["split"] == shard.split).all() and (df["status"] == "ok").all()
        frames.append(df)
    df = pd.concat(frames)
    assert len(df) == 14 and df["sample_id"].is_unique
    assert all(len(a) == 240 and a.dtype == np.float32 for a in df["accel_y_m_s2"])  # 0.02 s at 12 kHz
    # splits by condition: no condition in two splits
    assert (df.groupby("condition_id")["split"].nunique() == 1).all()
    # counts per split and class agree with dataset_info.json
    for split, s in info["splits"].items():
        got = df[df["split"] == split]["fault"].value_counts().to_dict()
        assert got == s["counts_by_fault"] and s["samples_written"] == sum(got.values())
    assert set(df["fault"]) == set(FAULTS)
    # the folder as one dataset, as pyarrow sees it (the hidden temporary names would be ignored)
    assert pq.read_table(out / "data").num_rows == 14


def test_row_is_reproducible_alone(reference, tmp_path):
    out, _ = reference
    g = tiny()
    row = pq.read_table(out / "data" / make_plan(g).shards[0].name).to_pylist()[0]
    cfg, _ = sample_config(g, make_plan(g).conditions, row["sample_id"])
    again = simulate(cfg)
    np.testing.assert_array_equal(np.asarray(again["accel_y_m_s2"]), np.asarray(row["accel_y_m_s2"], np.float32))
    # and from the command line, with the row's own values (the transfer path the generator drew, as JSON)
    assert row["transfer_path"].startswith("[[")
    one = tmp_path / "one.parquet"
    argv = ["simulate", "--preset", row["bearing"], "--speed-rpm", repr(row["speed_rpm"]),
            "--radial-load-n", repr(row["radial_load_n"]), "--axial-load-n", repr(row["axial_load_n"]),
            "--fault", row["fault"], "--defect-length-mm", repr(row["defect_length_mm"]),
            "--defect-angle-deg", repr(row["defect_angle_deg"]), "--duration-s", repr(row["duration_s"]),
            "--fs-hz", repr(row["fs_hz"]), "--snr-db", repr(row["snr_db"]), "--slip-std", repr(row["slip_std"]),
            "--transfer-path", row["transfer_path"], "--seed", str(row["seed"]), "--out", str(one)]
    assert main(argv) == 0
    np.testing.assert_array_equal(pq.read_table(one).column("accel_y_m_s2").to_pylist()[0], row["accel_y_m_s2"])
    # and from the row itself, without retyping it
    two = tmp_path / "two.parquet"
    assert main(["simulate", "--from-row", f"{out}:{row['sample_id']}", "--out", str(two)]) == 0
    np.testing.assert_array_equal(pq.read_table(two).column("accel_y_m_s2").to_pylist()[0], row["accel_y_m_s2"])


# ----------------------------------------------------------------------------------------------
# Every row reproducible from its columns, on the shipped CWRU grid


def _cwru_copy(folder: Path) -> Path:
    """``datasets/cwru.yaml`` with every realism option it has, cut to its slowest speed (the profile's speed jitter
    scales with it), one load and one defect size, 2 samples of 0.05 s per condition: 8 rows in about a second."""
    d = yaml.safe_load((ROOT / "datasets" / "cwru.yaml").read_text())
    d["grid"] |= {"speed_rpm": [min(d["grid"]["speed_rpm"])], "radial_load_n": d["grid"]["radial_load_n"][:1],
                  "defect_length_mm": d["grid"]["defect_length_mm"][1:2]}
    d |= {"samples_per_condition": 2, "signal": d["signal"] | {"duration_s": 0.05}}
    assert d["realism"] == "standard" and d["grid"]["fault"] == list(FAULTS)
    return _grid_file(folder, d)


@pytest.fixture(scope="module")
def cwru(tmp_path_factory):
    folder = tmp_path_factory.mktemp("cwru")
    grid = load_grid(_cwru_copy(folder))
    generate(grid, folder / "ds", n_jobs=1, progress=False)
    return folder / "ds", grid


def test_from_row_rebuilds_rows_of_every_class_of_the_cwru_grid_bit_for_bit(cwru, tmp_path, capsys):
    out, _ = cwru
    stored = pq.read_table(out / "data").to_pylist()
    assert sorted({r["fault"] for r in stored}) == sorted(FAULTS) and len(stored) == 8
    for row in stored:
        one = tmp_path / f"{row['sample_id']}.parquet"
        assert main(["simulate", "--from-row", f"{out}:{row['sample_id']}", "--out", str(one)]) == 0
        assert "identical to the stored row" in capsys.readouterr().out
        again = pq.read_table(one).to_pylist()[0]
        assert "accel_x_m_s2" not in row and again["accel_x_m_s2"] is None  # the grid keeps (and makes) y only
        assert np.array_equal(np.asarray(again["accel_y_m_s2"], np.float32),
                              np.asarray(row["accel_y_m_s2"], np.float32))
        assert {k: v for k, v in again.items() if not k.startswith("accel_")} == \
            {k: v for k, v in row.items() if not k.startswith("accel_")}


def test_every_simulation_value_of_a_cwru_row_is_in_its_columns(cwru):
    import dataclasses

    from acbb_sim.dataset.simulate import SimulationConfig, config_from_row

    out, grid = cwru
    plan = make_plan(grid)
    fields = {f.name for f in dataclasses.fields(SimulationConfig)} - {"extra"}  # extra: no input of the simulation
    # one column per field; the bearing by name (its definition is in dataset_info.json), the modes as transfer_path,
    # the channels made as the signal columns that hold a signal
    assert fields - {"transfer_modes", "channels"} <= set(ROW_COLUMNS) and "transfer_path" in ROW_COLUMNS
    for row in pq.read_table(out / "data").to_pylist():
        want, labels = sample_config(grid, plan.conditions, row["sample_id"])
        got = config_from_row(row, grid.bearing)
        for name in sorted(fields):
            assert getattr(got, name) == getattr(want, name), (row["sample_id"], name)
        assert rebuild.config_from_row(row, grid) == (want, labels)


def test_a_row_with_every_option_keeps_every_value_through_parquet():
    """The options the CWRU grid leaves at their defaults (tones, random AM, a structural floor, pink noise, the
    solver and defect switches), drawn, through the shard schema and back."""
    import pyarrow as pa

    from acbb_sim.dataset.simulate import config_from_row

    g = tiny(noise={"snr_db": [0, 20], "rms_m_s2": [0.5, 2.0], "structural": [0.2, 1.0], "color": "pink"},
             interference={"shaft_am": [0, 0.5], "line_am": [0, 0.6], "line_hz": 50, "random_am": [0, 0.5],
                           "random_am_hz": 25, "tone_count": [2, 2], "tone_am": [0, 0.1], "line_harmonics": [1, 3],
                           "line_harmonic_am": [0, 0.1], "shaft_harmonics": [1, 2], "shaft_harmonic_am": [0, 0.1]},
             transfer_path={"enabled": True, "frequency_hz": [1500, 5500]},
             variation={"ball_track_fraction": [0.2, 1.0], "ball_track_memory": [0.5, 4.0], "slip_std": 0.01},
             defect={"cap": "full", "coupling": True, "excitation": "half_sine", "angle_deg": [0, 180]},
             solver={"race_control": "equal", "gyro_sign": "absolute", "steps_per_transit": 12, "settle_s": 0.003})
    plan = make_plan(g)
    cfg, labels = sample_config(g, plan.conditions, 11)  # a ball fault
    assert cfg.fault == "ball" and len(cfg.tones) == 2 + 2 + 2 and len(cfg.transfer_modes) >= 1
    row = simulate(cfg) | labels
    schema = shard_schema(g)
    stored = pa.Table.from_pylist([{c: row.get(c) for c in schema.names}], schema=schema).to_pylist()[0]
    assert config_from_row(stored, g.bearing) == cfg


def test_dataset_info_holds_a_grid_that_rebuilds_the_dataset(cwru, tmp_path):
    out, grid = cwru
    info = json.loads((out / "dataset_info.json").read_text())
    assert grid_from_dict(info["grid"]).fingerprint() == grid.fingerprint() == info["grid_sha256"]
    as_yaml = tmp_path / "grid.yaml"  # the stored grid as a grid file of its own
    as_yaml.write_text(yaml.safe_dump(info["grid"]))
    assert load_grid(as_yaml).fingerprint() == grid.fingerprint()
    # generate-dataset takes the folder's dataset_info.json as the grid, and rebuilds the folder byte for byte
    assert main(["generate", "--grid", str(out / "dataset_info.json"), "--out", str(tmp_path / "again"),
                 "--n-jobs", "1", "--no-progress"]) == 0
    assert snapshot(tmp_path / "again") == snapshot(out)


@pytest.mark.parametrize("spec, extra, message", [
    ("{empty}:0", [], "--from-row: {empty} is not an acbb-sim dataset folder (no dataset_info.json)"),
    ("{out}:99", [], "--from-row: no sample 99 in {out}: its sample ids are 0 to 7"),
    ("{out}", [], "--from-row: must be DATASET:SAMPLE_ID"),
    ("{out}:first", [], "--from-row: must be DATASET:SAMPLE_ID"),
    ("{out}:0", ["--seed", "3", "--fs-hz", "1000"], "--from-row: every simulation option comes from the row; "
                                                    "drop --fs-hz, --seed"),
])
def test_from_row_errors_are_one_line(cwru, tmp_path, capsys, spec, extra, message):
    out, _ = cwru
    names = {"out": str(out), "empty": str(tmp_path)}
    argv = ["simulate", "--from-row", spec.format(**names), *extra, "--out", str(tmp_path / "x.parquet")]
    assert main(argv) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and message.format(**names) in err[0], err
    assert not (tmp_path / "x.parquet").exists()


def test_from_row_of_a_failed_sample_says_it_has_no_signal(tmp_path, monkeypatch, capsys):
    real = gen.simulate_batch

    def fail_sample_3(configs, parallel=True):
        rows = real(configs, parallel=parallel)
        for r in rows:
            if r["seed"] == sample_seed(42, 3):
                r.update(status="diverged", accel_y_m_s2=None, accel_x_m_s2=None)
        return rows

    monkeypatch.setattr(gen, "simulate_batch", fail_sample_3)
    generate(tiny(), tmp_path / "ds", n_jobs=1, progress=False)
    monkeypatch.undo()
    assert main(["simulate", "--from-row", f"{tmp_path / 'ds'}:3", "--out", str(tmp_path / "x.parquet")]) == 2
    assert "sample 3 of" in capsys.readouterr().err and not (tmp_path / "x.parquet").exists()
    with pytest.raises(DatasetFolderError, match=r"failed when it was generated \(status 'diverged'\): it has no "
                                                 r"signal to rebuild"):
        rebuild.rebuild_row(tmp_path / "ds", 3)


def test_n_jobs_2_is_bit_identical(reference, tmp_path, monkeypatch):
    out, _ = reference
    monkeypatch.setattr(gen, "CHUNK_SAMPLES", 2)  # shards assembled from several tasks, in any order
    generate(tiny(), tmp_path / "ds", n_jobs=2, progress=False)
    assert snapshot(tmp_path / "ds") == snapshot(out)


@pytest.mark.parametrize("backend", ["threads", "loky"])
def test_local_backends_are_bit_identical(reference, tmp_path, monkeypatch, backend):
    out, _ = reference
    monkeypatch.setattr(gen, "CHUNK_SAMPLES", 2)
    generate(tiny(), tmp_path / "ds", n_jobs=2, backend=backend, progress=False)
    assert snapshot(tmp_path / "ds") == snapshot(out)


def test_auto_backend_choice():
    assert gen.resolve_backend("auto", 1) == "threads" and gen.resolve_backend("auto", 4) == "threads"
    assert gen.resolve_backend("auto", 5) == "loky" and gen.resolve_backend("dask", 2) == "dask"
    with pytest.raises(ValueError, match="--backend: must be one of auto, threads, loky, dask, got 'mpi'"):
        gen.resolve_backend("mpi", 2)


def test_dask_backend_is_bit_identical(reference, tmp_path, monkeypatch):
    distributed = pytest.importorskip("distributed")
    out, _ = reference
    monkeypatch.setattr(gen, "CHUNK_SAMPLES", 1)
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, host="127.0.0.1",
                                  dashboard_address=None) as cluster:
        rc = main(["generate", "--grid", str(_grid_file(tmp_path, TINY)), "--out", str(tmp_path / "ds"),
                   "--backend", "dask", "--scheduler", cluster.scheduler_address, "--no-progress"])
    assert rc == 0
    assert snapshot(tmp_path / "ds") == snapshot(out)


@pytest.mark.parametrize("n_jobs", [1, 2])  # 2: the threads backend, interrupted while worker threads run
def test_interrupted_run_resumes_to_identical_dataset(reference, tmp_path, monkeypatch, n_jobs):
    out, _ = reference
    real = gen._write_shard
    calls = []

    def interrupt_after_two(*args):
        if len(calls) == 2:
            raise KeyboardInterrupt
        calls.append(args[2].name)
        return real(*args)

    monkeypatch.setattr(gen, "_write_shard", interrupt_after_two)
    with pytest.raises(KeyboardInterrupt):
        generate(tiny(), tmp_path / "ds", n_jobs=n_jobs, progress=False)
    info = json.loads((tmp_path / "ds" / "dataset_info.json").read_text())
    assert info["state"] == "running"
    assert sorted(p.name for p in (tmp_path / "ds" / "data").glob("*.parquet")) == sorted(calls)
    monkeypatch.setattr(gen, "_write_shard", real)

    written = []
    monkeypatch.setattr(gen, "_write_shard", lambda *a: written.append(a[2].name) or real(*a))
    generate(tiny(), tmp_path / "ds", n_jobs=1, progress=False)
    assert not set(written) & set(calls)  # finished shards were skipped
    assert snapshot(tmp_path / "ds") == snapshot(out)


def _grid_file(folder: Path, d: dict) -> Path:
    path = folder / "grid.yaml"
    path.write_text(yaml.safe_dump(d, sort_keys=False))
    return path


def _generation_with_a_first_shard(tmp_path, **popen_kw):
    """An uninterrupted tiny dataset (28 one-sample shards, ``tmp_path/full``) and a ``generate-dataset`` process of
    the same grid into ``tmp_path/part``, returned once it has written its first shard: (grid, full, part, proc)."""
    d = copy.deepcopy(TINY)
    d.update(samples_per_condition=4, shard_size=1)  # 28 one-sample shards: time to stop it mid-run
    grid_path = _grid_file(tmp_path, d)
    full = tmp_path / "full"
    generate(grid_from_dict(d), full, n_jobs=1, progress=False)
    part = tmp_path / "part"
    cmd = [sys.executable, "-m", "acbb_sim.cli", "generate", "--grid", str(grid_path), "--out", str(part),
           "--n-jobs", "1", "--no-progress"]
    proc = subprocess.Popen(cmd, cwd=ROOT, stdout=subprocess.DEVNULL, **popen_kw)
    deadline = time.monotonic() + 120
    while not list(part.glob("data/*.parquet")):
        if proc.poll() is not None or time.monotonic() > deadline:
            proc.kill()
            pytest.fail("the run ended (or never wrote a shard) before it could be stopped")
        time.sleep(0.005)
    return grid_path, full, part, proc


def _resumes_to(grid_path, part, full):
    done = list((part / "data").glob("*.parquet"))
    assert 0 < len(done) < 28
    assert main(["generate", "--grid", str(grid_path), "--out", str(part), "--n-jobs", "1", "--no-progress"]) == 0
    assert snapshot(part) == snapshot(full)


def test_kill_9_and_resume_equals_uninterrupted(tmp_path):
    grid_path, full, part, proc = _generation_with_a_first_shard(tmp_path, stderr=subprocess.DEVNULL,
                                                                 start_new_session=True)
    os.killpg(proc.pid, signal.SIGKILL)
    proc.wait()
    (part / "data" / ".train-00003-of-00016.parquet.tmp-999999").write_bytes(b"half a shard")  # as if killed mid-write
    _resumes_to(grid_path, part, full)


@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGHUP])
def test_sigterm_takes_the_ctrl_c_path_and_resume_equals_uninterrupted(tmp_path, sig):
    grid_path, full, part, proc = _generation_with_a_first_shard(tmp_path, stderr=subprocess.PIPE, text=True)
    try:
        proc.send_signal(sig)
        _, err = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 128 + sig, err
    assert f"acbb: terminated ({signal.Signals(sig).name})" in err and "Traceback" not in err
    assert not [p for p in part.rglob("*") if ".tmp" in p.name]  # nothing half-written
    _resumes_to(grid_path, part, full)


def test_rerun_of_complete_dataset_is_a_no_op(reference, monkeypatch):
    out, info = reference
    before = snapshot(out)
    monkeypatch.setattr(gen, "_simulate_chunk", lambda *a: pytest.fail("nothing should be simulated"))
    assert generate(tiny(), out, n_jobs=1, progress=False) == info
    assert snapshot(out) == before


def test_different_grid_refused_unless_overwrite(reference, tmp_path, capsys):
    out, _ = reference
    before = snapshot(out)
    other = copy.deepcopy(TINY)
    other["seed"] = 43
    grid = _grid_file(tmp_path, other)
    rc = main(["generate", "--grid", str(grid), "--out", str(out), "--no-progress", "--n-jobs", "1"])
    err = capsys.readouterr().err.strip().splitlines()
    assert rc == 2 and len(err) == 1 and "different grid" in err[0] and "--overwrite" in err[0]
    assert snapshot(out) == before
    # --shard-size changes the layout, so it is a different dataset too
    with pytest.raises(DatasetFolderError, match="different grid"):
        generate(tiny().with_shard_size(5), out, progress=False)
    # a copy of the folder, overwritten with the other grid
    copy_dir = tmp_path / "copy"
    for rel, data in before.items():
        (copy_dir / rel).parent.mkdir(parents=True, exist_ok=True)
        (copy_dir / rel).write_bytes(data)
    info = generate(grid_from_dict(other), copy_dir, n_jobs=1, overwrite=True, progress=False)
    assert info["grid"]["seed"] == 43 and info["state"] == "complete"
    assert snapshot(copy_dir) != before


def test_foreign_folder_is_never_touched(tmp_path):
    (tmp_path / "mine.txt").write_text("precious")
    for overwrite in (False, True):
        with pytest.raises(DatasetFolderError, match="not an acbb-sim dataset"):
            generate(tiny(), tmp_path, n_jobs=1, overwrite=overwrite, progress=False)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["mine.txt"]


def test_a_dataset_info_that_is_no_dataset_description_is_refused_and_kept(tmp_path):
    """A ``dataset_info.json`` that is not JSON, not a mapping, or of another format: ``read_description`` gives None,
    and both readers of it, the generator's folder check and the row rebuild, refuse by name and touch nothing."""
    from acbb_sim.dataset.folder import read_description
    from acbb_sim.dataset.rebuild import load_row

    for k, text in enumerate(["{not json", "[1, 2]", '{"format": "another tool"}']):
        out = tmp_path / f"d{k}"
        out.mkdir()
        (out / "dataset_info.json").write_text(text)
        assert read_description(out / "dataset_info.json") is None
        with pytest.raises(DatasetFolderError, match="is not an acbb-sim dataset description"):
            generate(tiny(), out, n_jobs=1, overwrite=True, progress=False)
        with pytest.raises(DatasetFolderError, match="--from-row: .* is not an acbb-sim dataset description"):
            load_row(out, 0)
        assert (out / "dataset_info.json").read_text() == text and len(list(out.iterdir())) == 1
    assert read_description(tmp_path / "none.json") is None


def test_a_folder_left_with_only_an_empty_data_dir_is_generated_into(tmp_path):
    """A run stopped between making the folder's data/ and describing it leaves an empty data/ (a SIGTERM there, found
    by scripts/soak.py): the rerun generates into it; data/ holding anything else is still a foreign folder."""
    out = tmp_path / "ds"
    (out / "data").mkdir(parents=True)
    generate(tiny(), out, n_jobs=1, progress=False)
    assert (out / "dataset_info.json").is_file() and list((out / "data").glob("*.parquet"))
    other = tmp_path / "other"
    (other / "data").mkdir(parents=True)
    (other / "data" / "mine.txt").write_text("precious")
    with pytest.raises(DatasetFolderError, match="not an acbb-sim dataset"):
        generate(tiny(), other, n_jobs=1, progress=False)
    assert [p.name for p in (other / "data").iterdir()] == ["mine.txt"]


def test_failed_samples_are_counted_not_written(tmp_path, monkeypatch):
    real = gen.simulate_batch

    def fail_sample_3(configs, parallel=True):
        rows = real(configs, parallel=parallel)
        bad = sample_seed(42, 3)
        for r in rows:
            if r["seed"] == bad:
                r.update(status="diverged", accel_y_m_s2=None, accel_x_m_s2=None)
        return rows

    monkeypatch.setattr(gen, "simulate_batch", fail_sample_3)
    info = generate(tiny(), tmp_path / "ds", n_jobs=1, progress=False)
    assert info["progress"]["samples_written"] == 13 and info["progress"]["samples_failed"] == 1
    assert [(f["sample_id"], f["status"]) for f in info["failed_samples"]] == [(3, "diverged")]
    ids = pq.read_table(tmp_path / "ds" / "data").column("sample_id").to_pylist()
    assert 3 not in ids and len(ids) == 13


def test_exception_in_one_sample_fails_only_that_sample(monkeypatch):
    g = tiny()
    plan = make_plan(g)
    specs = [sample_config(g, plan.conditions, i) for i in (0, 1)]
    configs = [s[0] for s in specs]
    real = gen.simulate_batch

    def batch(cfgs, parallel=True):
        if len(cfgs) > 1:
            raise ValueError("batch")  # the whole chunk fails: the worker retries one by one
        if cfgs[0].seed == configs[1].seed:
            raise ValueError("bad luck")
        return real(cfgs, parallel=parallel)

    monkeypatch.setattr(gen, "simulate_batch", batch)
    _, _, rows = gen._simulate_chunk(0, 0, configs, [s[1] for s in specs])
    assert rows[0]["status"] == "ok" and rows[1]["status"] == "exception: ValueError: bad luck"


def test_dry_run_writes_nothing(tmp_path, capsys):
    grid = _grid_file(tmp_path, TINY)
    out = tmp_path / "out"
    assert main(["generate", "--grid", str(grid), "--out", str(out), "--dry-run", "--shard-size", "4"]) == 0
    text = capsys.readouterr().out
    assert "7 conditions x 2 samples = 14 samples" in text and "(at most 4 samples)" in text
    assert "estimated disk size" in text and "estimated time" in text and "nothing written" in text
    assert not out.exists()


def test_dataset_card_front_matter(reference):
    out, info = reference
    text = (out / "README.md").read_text()
    assert text.startswith("---\n")
    front = yaml.safe_load(text.split("---\n")[1])
    files = front["configs"][0]["data_files"]
    assert [f["split"] for f in files] == list(info["splits"])
    for f in files:  # each pattern matches exactly the split's shards
        assert sorted(p.name for p in out.glob(f["path"])) == info["splits"][f["split"]]["shards"]


def test_hugging_face_datasets_loads_the_folder(reference):
    # without the package, `import datasets` finds this repository's datasets/ folder (a namespace package)
    load_dataset = getattr(pytest.importorskip("datasets"), "load_dataset", None)
    if load_dataset is None:
        pytest.skip("Hugging Face datasets is not installed")
    out, info = reference
    ds = load_dataset("parquet", data_dir=str(out))
    assert {k: v.num_rows for k, v in ds.items()} == {k: v["samples_written"] for k, v in info["splits"].items()}


def test_a_channel_left_out_is_not_simulated_and_the_kept_one_is_unchanged():
    """signal.channels: the generator makes only the channels a grid keeps; y is the same bit for bit, with its own
    noise and floor streams, whether or not x is made beside it."""
    from acbb_sim.dataset.simulate import SimulationConfig, config_from_row
    from acbb_sim.physics.bearing import load_bearing

    kw = {"bearing": load_bearing("skf6205"), "speed_rpm": 1797, "radial_load_n": 300, "axial_load_n": 0,
          "fault": "inner_race", "defect_length_mm": 0.178, "duration_s": 0.02, "fs_hz": 12000, "seed": 5,
          "snr_db": 10.0, "noise_rms_m_s2": 0.3, "transfer_modes": None}
    both = simulate(SimulationConfig(**kw))
    y_only = simulate(SimulationConfig(**kw, channels=("accel_y_m_s2",)))
    np.testing.assert_array_equal(y_only["accel_y_m_s2"], both["accel_y_m_s2"])
    assert y_only["accel_x_m_s2"] is None and both["accel_x_m_s2"] is not None
    x_only = simulate(SimulationConfig(**kw, channels=("accel_x_m_s2",)))
    np.testing.assert_array_equal(x_only["accel_x_m_s2"], both["accel_x_m_s2"])
    assert config_from_row(y_only, kw["bearing"]).channels == ("accel_y_m_s2",)
    for bad in ((), ("accel_z_m_s2",), ("accel_y_m_s2", "accel_y_m_s2")):
        with pytest.raises(ValueError, match="channels: must be distinct names of accel_y_m_s2, accel_x_m_s2"):
            SimulationConfig(**kw, channels=bad)
    g = tiny(signal={"fs_hz": 12000, "duration_s": 0.02, "channels": ["accel_y_m_s2"]})
    cfg, _ = sample_config(g, make_plan(g).conditions, 0)
    assert cfg.channels == ("accel_y_m_s2",)


# ----------------------------------------------------------------------------------------------
# Shard checksums; overwrite and resume keep a user's files


def _copy(src: Path, dst: Path) -> Path:
    shutil.copytree(src, dst)
    return dst


def test_every_finished_shard_has_its_sha256_and_size_in_dataset_info(dataset):
    info = json.loads((dataset / "dataset_info.json").read_text())
    files = sorted((dataset / "data").glob("*.parquet"))
    assert sorted(info["shard_checksums"]) == [f.name for f in files] and len(files) == 8
    for f in files:
        assert info["shard_checksums"][f.name] == {"sha256": hashlib.sha256(f.read_bytes()).hexdigest(),
                                                   "bytes": f.stat().st_size}
    # the shard holds no checksum of its own: its metadata is what it was
    meta = pq.read_schema(files[0]).metadata
    assert set(meta) == {b"acbb_dataset", b"acbb_shard", b"acbb_grid", b"acbb_sim_version"}
    assert "checksum" not in json.loads(meta[b"acbb_shard"])


def test_generate_overwrite_and_resume_keep_a_users_files(dataset, tmp_path, capsys):
    d = _copy(dataset, tmp_path / "ds")
    (d / "notes.txt").write_text("mine")
    (d / "data" / "mine.parquet").write_bytes(b"mine")
    (d / "data" / "mine").mkdir()
    gen.generate(grid(), d, n_jobs=1, progress=False)  # a resume: a stray shard of another layout would go
    assert f"{d / 'data' / 'mine.parquet'} is not a shard of this dataset; left in place" in capsys.readouterr().err
    gen.generate(grid(seed=6), d, n_jobs=1, progress=False, overwrite=True)
    assert (d / "notes.txt").read_text() == "mine" and (d / "data" / "mine.parquet").read_bytes() == b"mine"
    assert (d / "data" / "mine").is_dir()
    assert json.loads((d / "dataset_info.json").read_text())["grid"]["seed"] == 6


# ----------------------------------------------------------------------------------------------
# Refused before any work, or failed: a scheduler without workers, every sample failed, impossible physics,
# another writer, resources


SIM = ["simulate", "--preset", "qin2020", "--speed-rpm", "10000", "--radial-load-n", "500", "--axial-load-n", "500",
       "--fault", "healthy", "--duration-s", "0.005", "--fs-hz", "51200"]

GRID = CHEAP_GRID  # refused or failed runs, and bad values (tests/conftest.py)


def test_dask_scheduler_without_workers(tmp_path, capsys, monkeypatch):
    distributed = pytest.importorskip("distributed")
    monkeypatch.setattr(gen, "DASK_WORKER_WAIT_S", 0.5)
    grid = tmp_path / "g.yaml"
    grid.write_text(json.dumps(GRID))
    with distributed.LocalCluster(n_workers=0, processes=False, dashboard_address=None) as cluster:
        assert main(["generate", "--grid", str(grid), "--out", str(tmp_path / "ds"), "--backend", "dask",
                     "--scheduler", cluster.scheduler_address, "--no-progress"]) == 2
    one_error_line(capsys, "has no workers")
    assert not (tmp_path / "ds").exists()  # not left in state "running"


def test_a_run_in_which_every_sample_failed_exits_non_zero(tmp_path, capsys, monkeypatch):
    def fail_all(configs, parallel=True):
        raise RuntimeError("boom")

    monkeypatch.setattr(gen, "simulate_batch", fail_all)
    grid = tmp_path / "g.yaml"
    grid.write_text(json.dumps(GRID))
    assert main(["generate", "--grid", str(grid), "--out", str(tmp_path / "ds"), "--no-progress"]) == 2
    one_error_line(capsys, "4 of 4 samples failed")
    assert json.loads((tmp_path / "ds" / "dataset_info.json").read_text())["state"] == "failed"


def test_impossible_and_doubtful_physics(tmp_path, capsys, skf):
    out = str(tmp_path / "s.parquet")
    assert main(SIM + ["--fault", "ball", "--defect-length-mm", "40", "--out", out]) == 2
    one_error_line(capsys, "ball's circumference")
    assert main(SIM + ["--fs-hz", "4000", "--out", out]) == 0
    assert "acbb: warning: fs_hz = 4000 Hz is below 2.5 x 3 x BPFI" in capsys.readouterr().err
    assert main(SIM + ["--radial-load-n", "20000", "--out", out]) == 0
    assert "exceed the static load rating of qin2020" in capsys.readouterr().err
    # ISO 76 estimate from the geometry against the SKF catalogue's C0 = 7.8 kN for a 6205
    assert static_load_rating_n(skf)[0] == pytest.approx(7800, rel=0.03)
    with pytest.raises(ValueError, match="defect_length_mm"):
        gen.generate(grid_from_dict(GRID | {"grid": GRID["grid"] | {"defect_length_mm": [200.0]}}), tmp_path / "ds",
                     n_jobs=1, progress=False)
    assert not (tmp_path / "ds").exists()
    # a dry run says the same before anything is simulated
    low_fs = grid_from_dict(GRID | {"signal": {"fs_hz": 1000, "duration_s": 0.05},
                                    "transfer_path": {"frequency_hz": [100, 400]}})
    gen.dry_run(low_fs, tmp_path / "ds")
    assert "acbb: warning: signal.fs_hz = 1000 Hz is below 2.5 x 3 x BPFI" in capsys.readouterr().err
    assert not (tmp_path / "ds").exists()


def test_two_writers_of_one_dataset_or_run(tmp_path, capsys):
    from acbb_sim.dataset.checks import folder_lock

    grid = tmp_path / "g.yaml"
    grid.write_text(json.dumps(GRID))
    out = tmp_path / "ds"
    with folder_lock(out):  # as another `acbb generate` would hold it
        assert main(["generate", "--grid", str(grid), "--out", str(out), "--no-progress", "--n-jobs", "1"]) == 2
    err = capsys.readouterr().err
    assert "is being used by another acbb process" in err and not out.exists()
    assert not list(tmp_path.glob(".*acbb-lock"))
    assert main(["generate", "--grid", str(grid), "--out", str(out), "--no-progress", "--n-jobs", "1"]) == 0
    before = {p: p.read_bytes() for p in out.rglob("*") if p.is_file()}
    with folder_lock(out, "--data", shared=True):  # a training reading the dataset: no --overwrite under it
        grid.write_text(json.dumps(dict(GRID, seed=GRID["seed"] + 1)))
        assert main(["generate", "--grid", str(grid), "--out", str(out), "--no-progress", "--n-jobs", "1",
                     "--overwrite"]) == 2
    assert "is being used by another acbb process" in capsys.readouterr().err
    assert {p: p.read_bytes() for p in out.rglob("*") if p.is_file()} == before  # nothing lost
    run = tmp_path / "run"
    with folder_lock(run):  # a second `acbb train` into one --out
        assert main(["train", "--data", str(out), "--out", str(run), "--epochs", "1"]) == 2
    assert "--out: " in capsys.readouterr().err and not run.exists()


def test_resources_are_checked_before_any_work(tmp_path, capsys, monkeypatch):
    import shutil
    from collections import namedtuple

    grid = tmp_path / "g.yaml"
    grid.write_text(json.dumps(dict(GRID, samples_per_condition=10**9)))  # 4e9 samples: the plan alone is ~800 GB
    for extra in (["--dry-run"], []):
        assert main(["generate", "--grid", str(grid), "--out", str(tmp_path / "ds"), "--no-progress", *extra]) == 2
        one_error_line(capsys, "the plan of 4,000,000,000 samples")
    assert not (tmp_path / "ds").exists()
    # a floor relative to the reference fault at 0.5 rpm: 8 revolutions are 960 s of signal at 51.2 kHz, simulated
    slow = dict(GRID, signal={"fs_hz": 51200, "duration_s": 0.01},
                grid=dict(GRID["grid"], speed_rpm=[0.5]), noise={"floor_rel": [0.01, 0.1]})
    grid.write_text(json.dumps(slow))
    monkeypatch.setattr("acbb_sim.dataset.checks.available_memory_bytes", lambda: 2e9)
    assert main(["generate", "--grid", str(grid), "--out", str(tmp_path / "ds"), "--no-progress"]) == 2
    one_error_line(capsys, "the reference-level simulation of the floor (960 s: 8 revolutions at 0.5 rpm")
    # a disk with less free space than the dataset needs: refused before the folder is made, --dry-run says so
    grid.write_text(json.dumps(dict(GRID, samples_per_condition=50)))
    usage = namedtuple("usage", "total used free")
    monkeypatch.setattr(shutil, "disk_usage", lambda p: usage(10**9, 10**9 - 1000, 1000))
    assert main(["generate", "--grid", str(grid), "--out", str(tmp_path / "ds"), "--no-progress"]) == 2
    one_error_line(capsys, "more, 1.0 kB are free on the disk of")
    assert not (tmp_path / "ds").exists()
    assert main(["generate", "--grid", str(grid), "--out", str(tmp_path / "ds"), "--dry-run"]) == 0
    assert "would refuse: the dataset needs about" in capsys.readouterr().out
