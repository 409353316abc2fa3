"""The Python API (acbb_sim.cli.api, re-exported at the package top): each function is its command's step, with the
command's files and checks; ``import acbb_sim`` imports none of the heavy libraries."""

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import yaml

import acbb_sim

ROOT = Path(__file__).resolve().parents[1]

GRID = {
    "schema_version": 1, "dataset_id": "api-tiny", "seed": 5, "bearing": "skf6205", "model": "original",
    "signal": {"fs_hz": 12000, "duration_s": 0.1},
    "grid": {"speed_rpm": [1730, 1797], "radial_load_n": [300], "axial_load_n": [0],
             "fault": ["healthy", "outer_race", "inner_race", "ball"], "defect_length_mm": [0.356]},
    "samples_per_condition": 2, "noise": {"snr_db": 10, "rms_m_s2": 1.0},
    "splits": {"fractions": {"train": 0.5, "validation": 0.25, "test": 0.25}},
}


def test_import_is_light_and_lists_the_api():
    code = ("import sys, acbb_sim; heavy = [m for m in ('numpy', 'torch', 'numba', 'scipy') if m in sys.modules]; "
            "print(heavy)")
    out = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]"
    assert set(acbb_sim.API) <= set(dir(acbb_sim)) and set(acbb_sim.API) <= set(acbb_sim.__all__)
    with pytest.raises(AttributeError, match="no attribute 'simulate_everything'"):
        acbb_sim.simulate_everything  # noqa: B018


def test_simulate_signal_is_acbb_simulate():
    from acbb_sim.dataset.simulate import SimulationConfig, simulate
    from acbb_sim.physics.bearing import get_preset

    row = acbb_sim.simulate_signal(fault="outer_race", defect_length_mm=0.356, speed_rpm=1797, fs_hz=12000,
                                   duration_s=0.05, model="original", snr_db=10, seed=3)
    want = simulate(SimulationConfig(bearing=get_preset("skf6205"), speed_rpm=1797, radial_load_n=300.0,
                                     axial_load_n=0.0, fault="outer_race", defect_length_mm=0.356, model="original",
                                     duration_s=0.05, fs_hz=12000, seed=3, snr_db=10))
    assert row["fault"] == "outer_race" and row["accel_y_m_s2"].shape == (600,)
    np.testing.assert_array_equal(row["accel_y_m_s2"], want["accel_y_m_s2"])
    assert row["bpfo_hz"] == pytest.approx(want["bpfo_hz"])
    with pytest.raises(ValueError, match="defect_length_mm: must be > 0"):
        acbb_sim.simulate_signal(fault="ball")


def test_generate_load_train_benchmark(tmp_path):
    grid = tmp_path / "g.yaml"
    grid.write_text(yaml.safe_dump(GRID))
    info = acbb_sim.generate_dataset(grid, tmp_path / "ds", n_jobs=1, progress=False)
    assert info["state"] == "complete" and info == json.loads((tmp_path / "ds" / "dataset_info.json").read_text())
    df = acbb_sim.load_dataset(tmp_path / "ds")
    n = 2 * 4 * 2  # speeds x classes x samples
    assert len(df) == n and set(df["split"]) == {"train", "validation", "test"}
    assert sorted(df["fault"].unique()) == ["ball", "healthy", "inner_race", "outer_race"]
    assert all(len(s) == 1200 for s in df["accel_y_m_s2"])
    train = acbb_sim.load_dataset(tmp_path / "ds", split="train", columns=["fault", "speed_rpm"])
    assert list(train.columns) == ["fault", "speed_rpm"] and len(train) == (df["split"] == "train").sum()
    with pytest.raises(ValueError, match="split: must be train, validation or test"):
        acbb_sim.load_dataset(tmp_path / "ds", split="dev")
    with pytest.raises(FileNotFoundError, match="not a dataset folder"):
        acbb_sim.load_dataset(tmp_path)

    run = acbb_sim.train_model(tmp_path / "ds", tmp_path / "run", epochs=1, envelope_whiten="none",
                               window_revolutions=None, window_length=512, train_hop=256, batch_size=8, threads=1)
    assert run["n_members"] == 1 and (tmp_path / "run" / "model.pt").is_file()

    rng = np.random.default_rng(0)
    rows = []
    for i, label in enumerate(["healthy", "outer_race"]):
        np.save(tmp_path / f"r{i}.npy", rng.normal(size=3000))
        rows.append(f"r{i}.npy,{label},12000,1797,skf6205")
    (tmp_path / "m.csv").write_text("path,label,fs_hz,speed_rpm,bearing\n" + "\n".join(rows) + "\n")
    m = acbb_sim.benchmark_model(tmp_path / "run", f"manifest:{tmp_path / 'm.csv'}", tmp_path / "report")
    from training.evaluate import HEALTHY_PRIOR

    assert m["healthy_prior"] == HEALTHY_PRIOR and m["n_windows"] == 2 * (3000 // 512)
    assert (tmp_path / "report" / "summary.md").is_file()
    # the same recordings unlabelled: one decision each, its windows those the benchmark scored
    d = acbb_sim.diagnose_recordings(tmp_path / "run", [tmp_path / "r0.npy", tmp_path / "r1.npy"], fs_hz=12000,
                                     speed_rpm=1797)
    assert [r["n_windows"] for r in d] == [3000 // 512] * 2
    for r, per in zip(d, m["per_recording"], strict=True):
        votes = sorted(per["predicted"].values())
        assert r["decision_share"] == votes[-1] / per["n_windows"]
        assert votes[-1] == votes[-2] or r["decision"] == per["majority_vote"]  # a tie may go either way there
