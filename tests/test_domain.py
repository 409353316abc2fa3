"""``training.domain``: the machine a model was trained for, and the warnings for a recording outside it."""

import json

import numpy as np
import pytest
import torch


def test_trained_machine_is_the_grids_bearing_and_speed_range(tiny_model):
    """The checkpoint holds the simulated bearing's fault-line orders (skf6205: BPFO 3.585, BPFI 5.415, 2 x BSF
    4.713, the CWRU data centre's published orders) and the grid's speed range, its offsets included."""
    from training.domain import trained_machine

    machine = torch.load(tiny_model, weights_only=True)["train_machine"]
    assert machine["bearing"] == "skf6205" and machine["speed_rpm"] == [1730.0, 1797.0]  # no speed offsets here
    assert machine["fault_orders"] == pytest.approx({"bpfo": 3.5848, "bpfi": 5.4152, "two_bsf": 4.7135}, abs=1e-3)
    info = json.loads((tiny_model.parents[1] / "ds" / "dataset_info.json").read_text())
    info["grid"]["variation"] = {"speed_jitter_rpm": 8.5}
    assert trained_machine(info)["speed_rpm"] == [1721.5, 1805.5]
    assert trained_machine({"grid": {}}) is None  # a dataset that does not say: nothing is claimed


def test_recording_warnings_name_another_bearing_and_a_speed_outside_the_range():
    from acbb_sim.physics.bearing import load_bearing
    from training.domain import SPEED_MARGIN, recording_warnings

    machine = {"bearing": "skf6205", "fault_orders": {"bpfo": 3.5848, "bpfi": 5.4152, "two_bsf": 4.7135},
               "speed_rpm": [1730.0, 1797.0]}
    same = load_bearing("skf6205")
    assert recording_warnings(same, 1760.0, machine) == []
    assert recording_warnings(same, 1797.0 * (1 + SPEED_MARGIN) - 1, machine) == []  # inside the margin
    (slow,) = recording_warnings(same, 900.0, machine)
    assert "900 rpm is outside the 1730-1797 rpm" in slow
    (other,) = recording_warnings(load_bearing("qin2020"), 1760.0, machine)
    assert "bearing qin2020" in other and "8.165" in other and "trained on skf6205" in other
    assert len(recording_warnings(load_bearing("qin2020"), 12000.0, machine)) == 2
    assert recording_warnings(load_bearing("qin2020"), 12000.0, None) == []  # an older checkpoint: no claim


def test_benchmark_and_diagnose_warn_of_a_recording_of_another_bearing(tiny_model, tmp_path, capsys):
    """Both commands print the warning, keep it beside the recording (metrics.json, diagnosis.json) and still call
    it; a recording of the trained bearing and speed gets none."""
    from acbb_sim.cli.acbb import main
    from training.benchmark import benchmark

    rng = np.random.default_rng(0)
    for name in ("a", "b"):
        np.save(tmp_path / f"{name}.npy", rng.normal(size=6000))
    (tmp_path / "m.csv").write_text("path,label,fs_hz,speed_rpm,bearing\na.npy,healthy,12000,1797,skf6205\n"
                                    "b.npy,healthy,12000,1797,qin2020\n")
    m = benchmark(tiny_model, f"manifest:{tmp_path / 'm.csv'}", tmp_path / "report")
    err = capsys.readouterr().err
    assert "acbb: warning: b: bearing qin2020" in err and "warning: a:" not in err
    warns = {r["recording"]: r["warnings"] for r in m["per_recording"]}
    assert warns["a"] == [] and len(warns["b"]) == 1
    assert "Outside the machine the model was trained on" in (tmp_path / "report" / "summary.md").read_text()

    assert main(["diagnose", "--model", str(tiny_model), "--recording", str(tmp_path / "b.npy"), "--fs-hz", "12000",
                 "--speed-rpm", "600", "--bearing", "qin2020", "--out", str(tmp_path / "diag")]) == 0
    out = capsys.readouterr().out
    assert "warning: bearing qin2020" in out and "warning: 600 rpm is outside" in out
    saved = json.loads((tmp_path / "diag" / "diagnosis.json").read_text())["recordings"][0]
    assert len(saved["warnings"]) == 2 and saved["decision"] in ("healthy", "outer_race", "inner_race", "ball")
