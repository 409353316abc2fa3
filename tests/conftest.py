import copy
import importlib.util
import json
import os
import shutil
import sys
from pathlib import Path

import numpy as np
import pyarrow.parquet as pq
import pytest
import yaml

SHARED = Path(__file__).resolve().parents[1].parent / "shared"
# The real-data root of the test session (docs/real-data.md): ACBB_REAL_DATA where set (or ACBB_REALDATA, the name
# the tests read before), else ../shared/realdata beside the repository. The shipped manifests (`# root: data`) read
# their recordings under it; tests that need recordings skip, naming the folder, when it lacks them.
REALDATA = Path(os.environ.get("ACBB_REAL_DATA") or os.environ.get("ACBB_REALDATA") or SHARED / "realdata")
SCRIPTS = Path(__file__).resolve().parents[1] / "scripts"


@pytest.fixture(scope="session", autouse=True)
def real_data_root():
    """``ACBB_REAL_DATA`` set to ``REALDATA`` for the whole session (subprocesses included); a test of the manifest
    rules removes or replaces it with ``monkeypatch``."""
    mp = pytest.MonkeyPatch()
    mp.setenv("ACBB_REAL_DATA", str(REALDATA))
    yield REALDATA
    mp.undo()


@pytest.fixture(scope="session")
def load_script():
    """``load_script(name)`` -> the module ``scripts/<name>.py`` (scripts are not a package); ``name`` may name a
    subfolder, as in ``load_script("experiments/dev_sets")``."""

    def load(name: str):
        stem = Path(name).name
        spec = importlib.util.spec_from_file_location(stem, SCRIPTS / f"{name}.py")
        mod = importlib.util.module_from_spec(spec)
        sys.modules[stem] = mod  # dataclasses resolve annotations through sys.modules
        spec.loader.exec_module(mod)
        return mod

    return load


@pytest.fixture(scope="session")
def qin():
    from acbb_sim.physics.bearing import get_preset

    return get_preset("qin2020")


@pytest.fixture(scope="session")
def skf():
    from acbb_sim.physics.bearing import get_preset

    return get_preset("skf6205")


# ------------------------------------------------------------------------------------------------------------
# Fixtures and helpers of the tests of several modules. The imports of the package are inside the functions, so
# that a test session of one light module does not import the simulator or torch.

# A dataset of runs that are interrupted, damaged or run side by side (tests/test_generate.py, test_data.py,
# test_train.py, test_evaluate.py, test_checks.py, test_cli.py): 2 speeds x 4 classes x 1 sample of 0.05 s at 12 kHz
# (600 samples), one sample per shard: a few seconds
GRID = {
    "schema_version": 1, "dataset_id": "damaged", "seed": 5, "bearing": "skf6205", "model": "original",
    "signal": {"fs_hz": 12000, "duration_s": 0.05},
    "grid": {"speed_rpm": [1730, 1797], "radial_load_n": [300], "axial_load_n": [0],
             "fault": ["healthy", "outer_race", "inner_race", "ball"], "defect_length_mm": [0.356]},
    "samples_per_condition": 1, "shard_size": 1, "noise": {"snr_db": 10, "rms_m_s2": 1.0},
    "splits": {"fractions": {"train": 0.34, "validation": 0.33, "test": 0.33}},
}


# 4 conditions x 1 sample of 0.01 s of the CWRU bearing, cheap: for runs that are refused or fail, and bad values
# (tests/test_generate.py, test_grid.py)
CHEAP_GRID = {
    "schema_version": 1, "dataset_id": "err", "seed": 1, "bearing": "skf6205", "model": "high_speed",
    "signal": {"fs_hz": 12000, "duration_s": 0.01},
    "grid": {"speed_rpm": [1797], "radial_load_n": [300], "axial_load_n": [0],
             "fault": ["healthy", "outer_race", "inner_race", "ball"], "defect_length_mm": [0.178]},
    "samples_per_condition": 1, "splits": {"fractions": {"train": 0.5, "validation": 0.25, "test": 0.25}},
}

def grid(**changes):
    from acbb_sim.dataset.grid import grid_from_dict

    d = copy.deepcopy(GRID)
    d.update(changes)
    return grid_from_dict(d)


def one_error_line(capsys, *parts: str) -> str:
    """The one line ``acbb: error: ...`` a failed command printed (warnings and notes aside), which holds every one
    of ``parts``; no traceback."""
    err = capsys.readouterr().err
    lines = [ln for ln in err.strip().splitlines() if not ln.startswith(("acbb: warning:", "acbb: note:"))]
    assert len(lines) == 1 and lines[0].startswith("acbb: error:"), err
    assert "Traceback" not in err
    for part in parts:
        assert part in lines[0], lines[0]
    return lines[0]


@pytest.fixture(scope="module")
def dataset(tmp_path_factory):
    from acbb_sim.dataset import generate as gen

    out = tmp_path_factory.mktemp("damaged") / "ds"
    gen.generate(grid(), out, n_jobs=1, progress=False)
    return out


# The trainer's fixture dataset and a run trained on it (tests/test_data.py, test_train.py, test_cli_train.py,
# test_workflow.py). Small windows: the fixture's rows are 0.05 s at 25.6 kHz = 1280 samples. These tests pin the
# sample-count, raw-input path (the trainer's defaults are revolution windows of the log envelope-order spectrum;
# tests/test_data.py and test_train.py test those too).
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
    from training.data import LABELS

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


@pytest.fixture(scope="session")
def tiny_run(fixture_dataset, tmp_path_factory):
    from training.train import load_config, train

    out = tmp_path_factory.mktemp("run")
    metrics = train(load_config(None, {**TINY, "data": str(fixture_dataset), "out": str(out)}))
    return out, metrics


# A small generated dataset, its card and its plots (tests/test_card.py, test_shards.py, test_plotting.py)
SMALL = {
    "schema_version": 1, "dataset_id": "newcomer", "seed": 7, "bearing": "skf6205", "model": "high_speed",
    "signal": {"fs_hz": 12000, "duration_s": 0.02},
    "grid": {"speed_rpm": [1797], "radial_load_n": [300], "axial_load_n": [0], "fault": ["healthy", "outer_race"],
             "defect_length_mm": [0.178]},
    "samples_per_condition": 2, "shard_size": 2, "noise": {"snr_db": [0, 20], "rms_m_s2": 0.05},
    "transfer_path": {"enabled": True},
    "splits": {"fractions": {"train": 0.5, "test": 0.5}},
}


@pytest.fixture(scope="module")
def small(tmp_path_factory):
    from acbb_sim.dataset.generate import generate
    from acbb_sim.dataset.grid import grid_from_dict

    out = tmp_path_factory.mktemp("newcomer") / "ds"
    info = generate(grid_from_dict(SMALL), out, n_jobs=1, progress=False)
    return out, info


# Manifests under a real-data root, and a stand-in for the shipped datasets/ folder with a hybrid grid
# (tests/test_recordings.py, test_shipped.py, test_background.py, test_cli.py, test_benchmark.py)
REPO = Path(__file__).resolve().parents[1]
HEADER = "path,label,fs_hz,speed_rpm,bearing,signal_key,defect_size_mm,start_s,end_s\n"
ROOT_LINE = "# root: data\n"


def _signal(path: Path, seed: int, seconds=3.0, fs=48000.0) -> np.ndarray:
    """A 'healthy machine' at 1796 rpm: noise plus shaft lines, written as ``path`` (.npy)."""
    t = np.arange(int(seconds * fs)) / fs
    x = np.random.default_rng(seed).normal(0.0, 0.05, t.size) + 0.2 * np.sin(2 * np.pi * 1796 / 60 * t)
    path.parent.mkdir(parents=True, exist_ok=True)
    np.save(path, x)
    return x


def _grid() -> dict:
    """A tiny hybrid grid at 12 kHz (2 speeds x healthy + outer race x 2 samples of 0.2 s) on ``real/bg.csv``."""
    return {"schema_version": 1, "dataset_id": "tiny-hybrid", "seed": 11, "bearing": "skf6205", "model": "original",
            "signal": {"fs_hz": 12000.0, "duration_s": 0.2, "channels": ["accel_y_m_s2"]},
            "grid": {"speed_rpm": [1730, 1797], "radial_load_n": [300], "axial_load_n": [0],
                     "fault": ["healthy", "outer_race"], "defect_length_mm": [0.356]},
            "samples_per_condition": 2, "shard_size": 4, "background": {"manifest": "real/bg.csv"},
            "splits": {"fractions": {"train": 0.5, "test": 0.5}}}


@pytest.fixture()
def shipped(tmp_path, monkeypatch):
    """A stand-in for the shipped datasets/ folder: the hybrid grid ``hy`` on a root-relative manifest naming a
    bearing YAML beside it, and ``hy_local`` on a manifest relative to itself; and a real-data root."""
    import acbb_sim.dataset.shipped

    data = tmp_path / "shipped"
    (data / "real").mkdir(parents=True)
    (data / "quick.yaml").write_text("{}\n")
    shutil.copyfile(REPO / "datasets" / "real" / "skf6205_cwru.yaml", data / "real" / "b.yaml")
    (data / "hy.yaml").write_text("# a hybrid grid\n" + yaml.safe_dump(_grid(), sort_keys=False))
    (data / "real" / "bg.csv").write_text("# shipped background\n" + ROOT_LINE + HEADER
                                          + "machine/bg.npy,healthy,48000,1796,b.yaml,,,0,1.5\n")
    _signal(data / "real" / "local.npy", seed=4)
    (data / "hy_local.yaml").write_text(yaml.safe_dump(_grid() | {"background": {"manifest": "real/local.csv"}}))
    (data / "real" / "local.csv").write_text(HEADER + "local.npy,healthy,48000,1796,b.yaml,,,0,1.5\n")
    root = tmp_path / "data_root"
    _signal(root / "machine" / "bg.npy", seed=5)
    monkeypatch.setattr(acbb_sim.dataset.shipped, "datasets_dir", lambda: data)
    monkeypatch.delenv("ACBB_REAL_DATA", raising=False)
    return {"data": data, "root": root}


# A model trained one epoch on a tiny CWRU-like dataset (tests/test_benchmark.py and the tests of the scripts that
# read a model: test_calibrate_runs.py, test_occlusion.py), trained once per session: the tests only read it
@pytest.fixture(scope="session")
def tiny_model(tmp_path_factory):
    from acbb_sim.dataset.generate import generate
    from acbb_sim.dataset.grid import load_grid
    from training.train import load_config, train

    d = tmp_path_factory.mktemp("bench")
    grid = d / "g.yaml"
    grid.write_text(
        "schema_version: 1\ndataset_id: tiny-cwru\nseed: 3\nbearing: skf6205\nmodel: original\n"
        "signal: {fs_hz: 12000, duration_s: 0.1}\n"
        "grid: {speed_rpm: [1730, 1760, 1797], radial_load_n: [300], axial_load_n: [0],"
        " fault: [healthy, outer_race, inner_race, ball], defect_length_mm: [0.356]}\n"
        "samples_per_condition: 2\nnoise: {snr_db: 10, rms_m_s2: 1.0}\n"
        "splits: {fractions: {train: 0.34, validation: 0.33, test: 0.33}}\n")
    generate(load_grid(grid), d / "ds", n_jobs=1)
    # windows of 512 samples (not shaft revolutions: 5 turns would not fit in these 0.1 s rows), which the tests count
    train(load_config(None, {"data": str(d / "ds"), "out": str(d / "run"), "representation": "envelope_order",
                             "envelope_whiten": "none", "window_revolutions": None, "window_length": 512,
                             "train_hop": 256, "epochs": 1,
                             "batch_size": 16, "threads": 1}))
    return d / "run" / "model.pt"


def synthetic_rows(n_rows, n_samples, start_id=0, seed=0):
    """Schema-complete rows with random signals (no physics): for memory and error tests."""
    import numpy as np

    from training.data import LABELS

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


def noise_manifest(tmp_path, n=6000):
    """A manifest of four 0.5 s noise recordings at 12 kHz / 1797 rpm, one per class (SKF 6205): ``manifest:PATH``."""
    import numpy as np

    rng = np.random.default_rng(0)
    rows = []
    for i, label in enumerate(["healthy", "outer_race", "inner_race", "ball"]):
        np.save(tmp_path / f"r{i}.npy", rng.normal(size=n))
        rows.append(f"r{i}.npy,{label},12000,1797,skf6205,,{['', 0.178, 0.356, 0.533][i]}")
    (tmp_path / "m.csv").write_text("path,label,fs_hz,speed_rpm,bearing,signal_key,defect_size_mm\n"
                                    + "\n".join(rows) + "\n")
    return f"manifest:{tmp_path / 'm.csv'}"
