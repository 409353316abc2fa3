"""``scripts/experiments/class_levels.py``: the per-class RMS levels of a small generated dataset, as text and as the
docs table with its stamp."""

import json

import numpy as np


def test_best_threshold_accuracy(load_script):
    levels = load_script("experiments/class_levels")
    rms = np.array([1.0, 2.0, 3.0, 4.0])
    assert levels.best_threshold_accuracy(rms, np.array([False, False, True, True])) == 1.0  # separable by level
    assert levels.best_threshold_accuracy(rms, np.array([True, False, False, True])) < 1.0
    assert levels.best_threshold_accuracy(np.ones(4), np.array([True, False, True, False])) == 0.5  # chance


def test_levels_and_the_docs_table_of_a_small_dataset(load_script, small, capsys):
    levels = load_script("experiments/class_levels")
    out, info = small  # healthy and outer race, 2 rows each, 1797 rpm
    assert levels.main([str(out)]) == 0
    text = capsys.readouterr().out.splitlines()
    assert text[0].startswith("RMS of accel_y_m_s2 [m/s^2], quantiles 0, 0.05")
    assert text[1] == "all speeds" and text[4] == "1797 rpm"
    for line in text[2:4] + text[5:7]:
        label, n, *q = line.split()
        assert label in ("healthy", "outer_race") and n == "2" and len(q) == 7
        assert all(float(a) <= float(b) for a, b in zip(q, q[1:], strict=False))  # quantiles in order
    accuracy = [float(line.rsplit(" ", 1)[1]) for line in text if line.startswith("best RMS-threshold")]
    assert len(accuracy) == 2 and all(0.5 <= a <= 1.0 for a in accuracy)
    assert levels.main([str(out), "--markdown"]) == 0
    table = capsys.readouterr().out.splitlines()
    fingerprint = json.loads((out / "dataset_info.json").read_text())["grid_sha256"][:12]
    assert table[0] == f"<!-- from-data: grid=datasets/newcomer.yaml fingerprint={fingerprint} -->"
    assert table[1] == "| class | rows | 1 797 rpm | all | RMS-threshold balanced accuracy vs rest |"
    assert [row.split(" | ")[:2] for row in table[3:]] == [["| healthy", "2"], ["| outer_race", "2"]]
