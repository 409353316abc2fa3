"""``training.evaluate``: the test report's metrics, checkpoints (refusing what is not one, the locks while
evaluating), pooling members, the healthy prior, temperature calibration, and the alarm and size scores."""

from pathlib import Path

import numpy as np
import pytest
import torch
from conftest import one_error_line

from acbb_sim.cli.acbb import main
from acbb_sim.dataset.checks import FolderBusyError, folder_lock, held_lock
from training.data import LABELS
from training.evaluate import report

TRAIN = {"representation": "raw", "window_length": 256, "train_hop": 128, "epochs": 1, "batch_size": 8,
         "threads": 1, "baseline": False, "window_revolutions": None, "envelope_log": False, "envelope_band": None}


def _train_cfg(data: Path, out: Path, **changes):
    from training.train import load_config

    return load_config(None, {**TRAIN, "data": str(data), "out": str(out), **changes})


# --- the report and the checkpoint ----------------------------------------------------------------------------------


def test_report_metrics():
    m = report([0, 1, 2, 3, 1], [0, 1, 2, 2, 1], [0, 0.2, 0.3, 0.4, 0.5], [0.9, 0.25, 0.3, 0.4, 0.5], LABELS)
    assert m["test_accuracy"] == pytest.approx(0.8)
    assert m["confusion_matrix"][3] == [0, 0, 1, 0]
    assert m["test_per_class"]["ball"]["recall"] == 0.0
    assert m["test_size_mae_mm"] == pytest.approx(0.05 / 4)  # the healthy row is not scored


@pytest.mark.parametrize("content", ["text", "tensor", "dict"])
def test_a_file_that_is_not_a_checkpoint(tmp_path, capsys, content):
    pt = tmp_path / "model.pt"
    if content == "text":
        pt.write_text("not a checkpoint")
    else:
        torch.save(torch.zeros(3) if content == "tensor" else {"model_state": {}}, pt)
    assert main(["evaluate", "--model", str(pt), "--data", str(tmp_path), "--out", str(tmp_path / "ev")]) == 2
    one_error_line(capsys, "not a training checkpoint")
    assert not (tmp_path / "ev").exists()


def test_evaluate_holds_the_dataset_and_report_locks(dataset, tmp_path, monkeypatch):
    """``acbb evaluate`` reads the dataset under its shared lock and writes its report folder under an exclusive
    one: a generation of the dataset, or a second evaluate into the same folder, is refused at once."""
    import training.evaluate
    import training.train

    run = tmp_path / "run"
    training.train.train(_train_cfg(dataset, run))
    with folder_lock(dataset, "--out"), pytest.raises(FolderBusyError, match="--data: .* is being written"):
        training.evaluate.evaluate_checkpoint(run, dataset, with_baseline=False)
    with folder_lock(run / "evaluate", "--out"), pytest.raises(FolderBusyError, match="--out: .* is being used"):
        training.evaluate.evaluate_checkpoint(run, dataset, with_baseline=False)
    assert not (run / "evaluate").exists()
    seen = []
    real = training.evaluate._predict_members

    def spy(paths, data_dir, *args, **kw):
        seen.append(held_lock(data_dir) is not None and held_lock(run / "evaluate") is not None)
        return real(paths, data_dir, *args, **kw)

    monkeypatch.setattr(training.evaluate, "_predict_members", spy)
    m = training.evaluate.evaluate_checkpoint(run, dataset, with_baseline=False)
    assert seen == [True] and (run / "evaluate" / "metrics.json").is_file() and m["test_n_windows"] > 0


# --- pooling members, the healthy prior, calibration ----------------------------------------------------------------


def test_pool_members_is_the_normalised_geometric_mean():
    from training.evaluate import pool_members

    a, b = np.array([0.9, 0.1, 1e-6]), np.array([0.02, 0.49, 0.49])
    pooled = pool_members(np.log([[a], [b]]) + np.array([[[3.0]], [[-7.0]]]))  # logits: log p + any constant
    want = np.sqrt(a * b) / np.sqrt(a * b).sum()
    np.testing.assert_allclose(pooled, [want], rtol=1e-12)
    assert pooled.argmax() == 1 and ((a + b) / 2).argmax() == 0  # class 0, ruled out by b, does not win
    np.testing.assert_allclose(pool_members(np.log([[a]])), [a / a.sum()], rtol=1e-12)  # one member: itself


def test_shift_prior_by_hand():
    from training.evaluate import shift_prior

    labels = ["healthy", "outer_race", "inner_race", "ball"]
    uniform = np.full(4, 0.25)
    p = np.array([[0.3, 0.1, 0.1, 0.5]])
    # prior 0.5 for healthy, 1/6 for each fault: likelihood ratios x2 and x2/3, then normalised (sum 16/15)
    np.testing.assert_allclose(shift_prior(p, labels, 0.5, uniform), [[0.5625, 0.0625, 0.0625, 0.3125]], rtol=1e-12)
    np.testing.assert_allclose(shift_prior(p, labels, 0.25, uniform), p, rtol=1e-12)  # the training prior: itself
    np.testing.assert_allclose(shift_prior(p, labels, None, uniform), p)
    # a training prior of its own: healthy 0.1, faults 0.3 each -> 0.5 and 1/6 each: ratios 5 and 5/9
    got = shift_prior(p, labels, 0.5, [0.1, 0.3, 0.3, 0.3])
    want = p * [5.0, 5 / 9, 5 / 9, 5 / 9]
    np.testing.assert_allclose(got, want / want.sum(), rtol=1e-12)
    # the faults keep their relative odds whatever the prior
    assert got[0, 3] / got[0, 1] == pytest.approx(5.0)
    for bad in (0.0, 1.0, -0.2, 1.5):
        with pytest.raises(ValueError, match="strictly between 0 and 1"):
            shift_prior(p, labels, bad, uniform)


def test_fit_temperature_recovers_an_overconfident_scale():
    from training.evaluate import calibrated_nll, fit_temperature

    rng = np.random.default_rng(0)
    z = rng.normal(scale=2.0, size=(20000, 4))  # the true log-odds
    p = np.exp(z) / np.exp(z).sum(1, keepdims=True)
    y = (rng.random((len(z), 1)) > np.cumsum(p, 1)).sum(1)  # y ~ softmax(z)
    t = fit_temperature(3.0 * z, y, 4)  # a network three times too sure
    assert t == pytest.approx(3.0, rel=0.05)
    assert calibrated_nll(3.0 * z, y, t, 4) < calibrated_nll(3.0 * z, y, 1.0, 4)
    assert fit_temperature(z, y, 4) == pytest.approx(1.0, rel=0.05)
    assert fit_temperature(z, np.zeros(len(z), int), 4) == 1.0  # one class: nothing to calibrate on


def test_calibrated_nll_weighs_every_class_alike():
    from training.evaluate import calibrated_nll

    logits = np.log([[0.5, 0.5], [0.5, 0.5], [0.9, 0.1], [0.2, 0.8]])
    y = np.array([0, 0, 0, 1])
    # class 0: mean of -log 0.5, -log 0.5, -log 0.9; class 1: -log 0.8; then the mean of the two classes
    want = 0.5 * (np.mean(-np.log([0.5, 0.5, 0.9])) - np.log(0.8))
    assert calibrated_nll(logits, y, 1.0, 2) == pytest.approx(want, rel=1e-12)


# --- alarm and size scores ------------------------------------------------------------------------------------------


def test_alarm_scores_against_a_hand_counted_confusion_matrix():
    from training.evaluate import alarm_scores

    labels = ["healthy", "outer_race", "inner_race", "ball"]
    # rows true, columns predicted:   healthy  OR  IR  ball
    #   healthy (5)                      2      1   0    2     -> 3 false alarms of 5
    #   outer_race (3)                   1      2   0    0     -> 1 missed fault
    #   inner_race (2)                   0      0   2    0
    #   ball (2)                         1      0   0    1     -> 1 missed fault
    y_true = [0, 0, 0, 0, 0, 1, 1, 1, 2, 2, 3, 3]
    y_pred = [0, 1, 3, 0, 3, 1, 0, 1, 2, 2, 3, 0]
    a = alarm_scores(y_true, y_pred, labels)
    assert (a["n_healthy_windows"], a["n_false_alarms"]) == (5, 3)
    assert a["false_alarm_rate"] == pytest.approx(3 / 5) and a["healthy_recall"] == pytest.approx(2 / 5)
    assert a["missed_fault_rate"] == pytest.approx(2 / 7)
    # no healthy window: no rate (None), not a rate of 0; no faulty window likewise
    none = alarm_scores([1, 2], [0, 2], labels)
    assert none["false_alarm_rate"] is None and none["healthy_recall"] is None and none["n_false_alarms"] == 0
    assert none["missed_fault_rate"] == pytest.approx(0.5)
    assert alarm_scores([0, 0], [0, 3], labels)["missed_fault_rate"] is None
    assert none["false_alarm_interval"] is None
    low, high = a["false_alarm_interval"]
    assert low < 3 / 5 < high


def test_binomial_interval_meets_its_defining_tails():
    """Clopper-Pearson: at ``low`` k or more events have probability 2.5 %, at ``high`` k or fewer (checked by the
    binomial law itself, not the beta quantiles the function uses); the closed forms at k = 0 and k = n."""
    from scipy.stats import binom

    from training.evaluate import binomial_interval

    for k, n in ((2, 45), (3, 45), (1, 30), (7, 10)):
        low, high = binomial_interval(k, n)
        assert low < k / n < high
        assert binom.sf(k - 1, n, low) == pytest.approx(0.025, rel=1e-6)
        assert binom.cdf(k, n, high) == pytest.approx(0.025, rel=1e-6)
    # no event in 30 trials: [0, 1 - 0.025 ** (1 / 30)] = [0, 0.1157]; all events: the mirror image
    assert binomial_interval(0, 30) == pytest.approx((0.0, 1 - 0.025 ** (1 / 30)), abs=1e-12)
    assert binomial_interval(30, 30) == pytest.approx((0.025 ** (1 / 30), 1.0), abs=1e-12)
    # the figures the false-alarm target reads: 2 and 3 of 45 healthy windows overlap almost wholly
    assert binomial_interval(2, 45) == pytest.approx((0.0054, 0.1515), abs=5e-4)
    with pytest.raises(ValueError, match="k=5, n=3"):
        binomial_interval(5, 3)


def test_calibration_error_against_hand_counted_bins():
    """ECE (Guo et al. 2017): four windows at top probability 0.9 of which two are right, four at 0.6 of which three
    are: |0.5 - 0.9| * 4/8 + |0.75 - 0.6| * 4/8 = 0.275; probabilities that mean what they say give about 0."""
    from training.evaluate import calibration_error

    p = np.array([[0.9, 0.1]] * 4 + [[0.4, 0.6]] * 4)
    y = np.array([0, 0, 1, 1, 1, 1, 1, 0])
    c = calibration_error(p, y, n_bins=10)
    assert c["ece"] == pytest.approx(0.5 * 0.4 + 0.5 * 0.15)
    assert [(b[2], round(b[3], 6), b[4]) for b in c["bins"]] == [(4, 0.6, 0.75), (4, 0.9, 0.5)]
    # calibrated by construction: each window's class drawn from its own probabilities
    rng = np.random.default_rng(0)
    q = rng.dirichlet([1.0, 1.0, 1.0], size=20000)
    draw = (rng.random(len(q))[:, None] > np.cumsum(q, axis=1)).sum(1)
    assert calibration_error(q, draw)["ece"] < 0.02
    # a top probability of exactly 1 goes to the last bin
    assert calibration_error(np.array([[1.0, 0.0]]), np.array([0]))["bins"] == [[14 / 15, 1.0, 1, 1.0, 1.0]]
    with pytest.raises(ValueError, match="calibration_error"):
        calibration_error(np.zeros((0, 2)), np.zeros(0))


def test_size_rank_scores_per_class():
    from training.evaluate import size_rank_scores

    labels = ["healthy", "outer_race", "inner_race", "ball"]
    nan = float("nan")
    y = [0, 1, 1, 1, 2, 2, 2, 3]
    s_true = [nan, 0.5, 1.5, 3.3, 0.5, 1.5, 3.3, 0.5]
    s_pred = [0.2, 0.6, 1.0, 2.9, 0.4, 2.0, 1.0, 0.7]
    tau = size_rank_scores(y, s_true, s_pred, labels)
    assert tau["outer_race"] == pytest.approx(1.0)  # the predicted order follows the true one
    assert tau["inner_race"] == pytest.approx(1 / 3)  # pairs: (0.5,1.5) +, (0.5,3.3) +, (1.5,3.3) -: (2 - 1) / 3
    assert tau["ball"] is None and "healthy" not in tau  # one size only: no rank
