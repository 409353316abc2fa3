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


def test_over_floor_recovers_the_signal_power_it_was_made_from(load_script):
    """Rows made as the generator makes them, (1 + g) (a + n + f) with a of power S, n at the row's SNR below it and
    a floor of RMS F: the estimate gives back 10 log10(S / F^2)."""
    levels = load_script("experiments/class_levels")
    rng = np.random.default_rng(0)
    n, want_db = 200_000, np.array([-20.0, -3.0, 0.0, 12.0])
    snr, floor = np.array([1.0, 5.0, 10.0, 19.0]), np.array([0.5, 2.0, 1.0, 20.0])
    gain = np.array([0.0, 0.05, -0.1, 0.2])
    rms = []
    for d, s, f, g in zip(want_db, snr, floor, gain, strict=True):
        a = rng.standard_normal(n) * f * 10 ** (d / 20)
        noise = rng.standard_normal(n) * np.std(a) * 10 ** (-s / 20)
        rms.append(np.std((1 + g) * (a + noise + f * rng.standard_normal(n))))
    got = levels.over_floor_db(np.array(rms), snr, floor, gain)
    assert np.allclose(got[1:], want_db[1:], atol=0.1)  # sampling error of the variance: ~0.01 dB here
    assert abs(got[0] - want_db[0]) < 1.0  # 1 % of the floor's power: its sampling error weighs more
    assert levels.over_floor_db([1.0], [10.0], [0.0], [0.0])[0] == np.inf  # no floor
    assert levels.over_floor_db([0.5], [10.0], [1.0], [0.0])[0] == -120.0  # quieter than the floor: clipped


def test_over_floor_of_a_small_dataset(load_script, small, capsys):
    levels = load_script("experiments/class_levels")
    out, _ = small
    assert levels.main([str(out), "--over-floor"]) == 0
    text = capsys.readouterr().out.splitlines()
    assert text[0].startswith("bearing signal over the absolute floor [dB]")
    assert [line.split()[0] for line in text[1:]] == ["healthy", "outer_race"]
    assert all(len(line.split()) == 8 for line in text[1:])
