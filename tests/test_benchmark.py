"""acbb benchmark end to end on a tiny model: a manifest of .npy files always; the shared CWRU files, through
``cwru:`` and through the committed 48 kHz manifest ``datasets/real/cwru48k_manifest.csv``, when present."""

import csv
import json
import math
import shutil
from pathlib import Path

import numpy as np
import pytest
from conftest import HEADER, REALDATA, ROOT_LINE, noise_manifest

from acbb_sim.cli.acbb import main
from acbb_sim.dataset.grid import load_grid
from acbb_sim.dataset.recordings import parse_real_spec

CWRU = REALDATA / "cwru"
# The committed manifest's paths are relative to the real-data root (`# root: data`): the conftest's REALDATA, set
# as ACBB_REAL_DATA for the session.
REPO = Path(__file__).resolve().parents[1]
MANIFEST48 = REPO / "datasets" / "real" / "cwru48k_manifest.csv"
CWRU48 = REALDATA / "cwru" / "48k_DE"
REQUIRED_KEYS = ("accuracy", "macro_f1", "per_class_recall", "confusion_matrix", "labels", "baseline_envelope_accuracy")


def test_benchmark_on_a_manifest(tiny_model, tmp_path, capsys):
    rng = np.random.default_rng(0)
    rows = []
    for i, label in enumerate(["healthy", "outer_race", "inner_race", "ball"]):
        np.save(tmp_path / f"r{i}.npy", rng.normal(size=6000))
        rows.append(f"r{i}.npy,{label},12000,1797,skf6205,,{['', 0.178, 0.356, 0.533][i]}")
    (tmp_path / "m.csv").write_text("path,label,fs_hz,speed_rpm,bearing,signal_key,defect_size_mm\n"
                                    + "\n".join(rows) + "\n")
    out = tmp_path / "report"
    assert main(["benchmark", "--model", str(tiny_model), "--real", f"manifest:{tmp_path / 'm.csv'}",
                 "--out", str(out)]) == 0
    m = json.loads((out / "metrics.json").read_text())
    for key in REQUIRED_KEYS + ("chance_uniform_accuracy", "per_recording"):
        assert key in m
    assert m["n_recordings"] == 4 and m["n_windows"] == 4 * (6000 // 512)
    assert np.sum(m["confusion_matrix"]) == m["n_windows"]
    assert (out / "confusion_matrix.png").is_file() and (out / "summary.md").is_file()
    assert (out / "envelope_outer_race.png").is_file()
    # the size yardstick: the training mean (0.356 mm, the tiny grid's one size) for every faulty window
    assert m["size_mean_mm_train"] == pytest.approx(0.356, abs=1e-6)
    assert m["size_mae_mm_constant"] == pytest.approx((0.178 + 0.0 + 0.177) / 3, abs=1e-6)
    assert "one constant, the training mean 0.356 mm" in (out / "summary.md").read_text()


def test_adabn_changes_only_batchnorm_statistics():
    import dataclasses

    import torch

    from training.benchmark import adapt_batchnorm
    from training.model import MODEL_PRESETS, WDCNN

    model = WDCNN(dataclasses.replace(MODEL_PRESETS["envelope_order"], norm="batch")).eval()
    before = {k: v.clone() for k, v in model.state_dict().items()}
    x = np.random.default_rng(1).normal(size=(32, 1, 512)).astype(np.float32)
    adapt_batchnorm(model, [x])
    after = model.state_dict()
    changed = {k for k in before if not torch.equal(before[k], after[k])}
    assert changed and all(("running_" in k or "num_batches" in k) for k in changed)
    assert not model.training


def test_adabn_on_a_model_without_batch_norm_is_a_clear_error(tiny_model, tmp_path, capsys):
    # the trainer's default envelope-order model normalises each window by itself (model.norm: group)
    np.save(tmp_path / "r.npy", np.random.default_rng(0).normal(size=6000))
    (tmp_path / "m.csv").write_text("path,label,fs_hz,speed_rpm,bearing\nr.npy,healthy,12000,1797,skf6205\n")
    assert main(["benchmark", "--model", str(tiny_model), "--real", f"manifest:{tmp_path / 'm.csv'}",
                 "--out", str(tmp_path / "report"), "--adabn"]) == 2
    assert "--adabn: the model has no batch norm to adapt" in capsys.readouterr().err
    assert not (tmp_path / "report" / "metrics.json").exists()


@pytest.mark.skipif(not CWRU.is_dir(), reason=f"real CWRU data not found at {CWRU}")
def test_benchmark_on_cwru(tiny_model, tmp_path):
    out = tmp_path / "cwru"
    assert main(["benchmark", "--model", str(tiny_model), "--real", f"cwru:{CWRU}", "--out", str(out)]) == 0
    m = json.loads((out / "metrics.json").read_text())
    assert m["n_recordings"] == 37
    _check_scores(m)
    assert sum(r["n_windows"] for r in m["per_recording"]) == m["n_windows"]
    assert {r["label"] for r in m["per_recording"]} == {"healthy", "outer_race", "inner_race", "ball"}
    # realdata/README.md scoring rule: all windows and the 29 label-consistent recordings side by side
    lc = m["label_consistent"]
    assert lc["n_recordings"] == 29 and sum(not r["label_consistent"] for r in m["per_recording"]) == 8
    assert lc["n_windows"] == sum(r["n_windows"] for r in m["per_recording"] if r["label_consistent"])
    assert "label-consistent subset (29 recordings" in (out / "summary.md").read_text()


def _check_scores(m: dict) -> None:
    """The headline scores are those of the confusion matrix and of the per-recording rows."""
    cm = np.asarray(m["confusion_matrix"])
    assert m["accuracy"] == pytest.approx(np.trace(cm) / cm.sum())
    n = np.array([r["n_windows"] for r in m["per_recording"]])
    for key, per in (("accuracy", "accuracy"), ("baseline_envelope_accuracy", "baseline_accuracy")):
        assert m[key] == pytest.approx(np.sum(n * [r[per] for r in m["per_recording"]]) / n.sum())
    recall = np.diag(cm) / np.maximum(cm.sum(axis=1), 1)
    assert list(m["per_class_recall"].values()) == pytest.approx(list(recall))


needs_cwru48 = pytest.mark.skipif(not CWRU48.is_dir(), reason=f"real CWRU 48 kHz data not found at {CWRU48}")


def _check_report(m: dict, out: Path, n_recordings: int) -> dict:
    for key in REQUIRED_KEYS:
        assert key in m, key
    assert m["n_recordings"] == n_recordings and m["labels"] == ["healthy", "outer_race", "inner_race", "ball"]
    assert set(m["per_class_recall"]) == set(m["labels"])
    assert np.asarray(m["confusion_matrix"]).shape == (4, 4) and np.sum(m["confusion_matrix"]) == m["n_windows"]
    _check_scores(m)
    assert sum(r["n_windows"] for r in m["per_recording"]) == m["n_windows"]
    assert (out / "summary.md").is_file() and (out / "envelope_inner_race.png").is_file()
    return {r["recording"]: r for r in m["per_recording"]}


@needs_cwru48
def test_benchmark_on_cwru48k_manifest_subset(tiny_model, tmp_path):
    # Four rows of the committed manifest (one per class, the shortest files), rewritten into tmp_path with
    # absolute paths to the same real files and bearing YAML: the full 14-recording run is the slow test below.
    from acbb_sim.dataset.recordings import read_manifest

    keep = ("normal_0_97", "48k_Drive_End_OR007@3_0_148", "48k_Drive_End_IR014_0_174", "48k_Drive_End_B007_0_122")
    shipped = read_manifest(MANIFEST48)
    rows = [r for r in shipped.rows if Path(r["path"]).stem in keep]
    fields = shipped.columns
    for r in rows:
        r["path"] = str((REALDATA / r["path"]).resolve())
        r["bearing"] = str(MANIFEST48.parent / r["bearing"])
    with open(tmp_path / "subset.csv", "w", newline="") as fh:
        w = csv.DictWriter(fh, fields)
        w.writeheader()
        w.writerows(rows)
    out = tmp_path / "report"
    assert main(["benchmark", "--model", str(tiny_model), "--real", f"manifest:{tmp_path / 'subset.csv'}",
                 "--out", str(out)]) == 0
    per = _check_report(json.loads((out / "metrics.json").read_text()), out, 4)
    assert [per[n]["label"] for n in keep] == ["healthy", "outer_race", "inner_race", "ball"]
    # resampled to the tiny model's training rate (12 kHz: 63 788 -> 15 947 samples), then 512-sample windows
    assert per["48k_Drive_End_IR014_0_174"]["n_windows"] == math.ceil(63788 / 4) // 512
    assert per["48k_Drive_End_B007_0_122"]["size_true_mm"] == 0.178 and per["normal_0_97"]["size_true_mm"] is None


@pytest.mark.slow
@needs_cwru48
def test_benchmark_on_cwru48k_manifest(tiny_model, tmp_path, monkeypatch):
    # The command of datasets/real/README.md, run from the repository root: the manifest's signals resolve under
    # --real-dir, its bearing YAML against the CSV. About 15-20 s on 2 cores, mostly the per-window envelope baseline.
    monkeypatch.chdir(REPO)
    monkeypatch.delenv("ACBB_REAL_DATA")
    out = tmp_path / "cwru48k"
    spec = "manifest:datasets/real/cwru48k_manifest.csv"
    assert main(["benchmark", "--model", str(tiny_model), "--real", spec, "--out", str(out),
                 "--real-dir", str(REALDATA)]) == 0
    m = json.loads((out / "metrics.json").read_text())
    per = _check_report(m, out, 14)
    assert m["real"] == spec
    assert sum(r["label"] == "outer_race" for r in per.values()) == 7  # OR @3, @6 and @12 are all listed
    assert per["48k_Drive_End_B021_0_226"]["size_true_mm"] == 0.533


def test_benchmark_bad_input(tiny_model, tmp_path, capsys):
    assert main(["benchmark", "--model", str(tiny_model), "--real", "s3:x", "--out", str(tmp_path / "r")]) != 0
    assert "cwru:DIR or manifest" in capsys.readouterr().err


def test_checkpoint_records_the_training_rate(tiny_model):
    # acbb benchmark resamples every real recording to this rate (window length, band and orders depend on it)
    import torch

    assert torch.load(tiny_model, weights_only=True)["train_fs_hz"] == 12000.0




def test_ensemble_pools_member_probabilities(tiny_model, tmp_path):
    import torch

    from acbb_sim.dataset.recordings import parse_real_spec
    from training.benchmark import _inputs, benchmark
    from training.evaluate import load_checkpoint, weights_sha256

    real = noise_manifest(tmp_path)
    ckpt = torch.load(tiny_model, weights_only=True)
    gen = torch.Generator().manual_seed(1)
    ckpt["model_state"] = {k: v + 0.5 * torch.randn(v.shape, generator=gen) if v.is_floating_point() else v
                           for k, v in ckpt["model_state"].items()}  # another member: other weights, same inputs
    ckpt["weights_sha256"] = weights_sha256(ckpt["model_state"])  # as training would have written it
    other = tmp_path / "other.pt"
    torch.save(ckpt, other)
    m = benchmark([tiny_model, other], real, tmp_path / "ens", healthy_prior=None)
    assert m["n_members"] == 2
    # by hand: the normalised geometric mean of the two members' softmax, window by window (the training prior)
    models = [load_checkpoint(p)[0] for p in (tiny_model, other)]
    truth, pred = [], []
    labels = list(ckpt["labels"])
    with torch.no_grad():
        for rec in parse_real_spec(real, fs_hz=12000.0):
            x = torch.from_numpy(_inputs(rec, [ckpt])[0][0])
            t = ckpt["temperature"]  # both members: the copy keeps the first one's calibration
            prob = torch.sqrt(torch.softmax(models[0](x)[0] / t, -1) * torch.softmax(models[1](x)[0] / t, -1))
            pred += prob.argmax(-1).tolist()
            truth += [labels.index(rec.label)] * len(x)
    cm = np.zeros((4, 4), int)
    np.add.at(cm, (truth, pred), 1)
    assert m["confusion_matrix"] == cm.tolist()
    single = benchmark(tiny_model, real, tmp_path / "one")  # the default prior, both
    twice = benchmark([tiny_model, tiny_model], real, tmp_path / "twice")
    assert twice["confusion_matrix"] == single["confusion_matrix"] and single["n_members"] == 1


def test_ensemble_members_must_match(tiny_model, tmp_path, capsys):
    import torch

    ckpt = torch.load(tiny_model, weights_only=True)
    ckpt["window"] = dict(ckpt["window"], window_length=1024)
    odd = tmp_path / "odd.pt"
    torch.save(ckpt, odd)
    assert main(["benchmark", "--model", str(tiny_model), str(odd), "--real", noise_manifest(tmp_path),
                 "--out", str(tmp_path / "r")]) != 0
    err = capsys.readouterr().err
    assert "differs from" in err and "'window'" in err and not (tmp_path / "r").exists()


def test_ensemble_accepts_a_checkpoint_from_before_a_window_field(tiny_model, tmp_path):
    # A checkpoint written before WindowSpec.envelope_whiten existed lacks the key; it means the default.
    import torch

    from training.benchmark import benchmark

    ckpt = torch.load(tiny_model, weights_only=True)
    ckpt["window"] = {k: v for k, v in ckpt["window"].items() if k != "envelope_whiten"}
    old = tmp_path / "old.pt"
    torch.save(ckpt, old)
    real = noise_manifest(tmp_path)
    assert benchmark([tiny_model, old], real, tmp_path / "r")["n_members"] == 2
    # members may read other views of the same windows (one network per envelope_whiten mode) ...
    ckpt["window"]["envelope_whiten"] = "whitened"
    torch.save(ckpt, old)
    assert benchmark([tiny_model, old], real, tmp_path / "r1")["n_members"] == 2
    # ... another demodulation band (a fixed one, or each window's kurtogram band) and log compression ...
    for i, (band, log) in enumerate([([0.05, 0.2], True), ("kurtogram", False)]):
        ckpt["window"]["envelope_band"], ckpt["window"]["envelope_log"] = band, log
        torch.save(ckpt, old)
        assert benchmark([tiny_model, old], real, tmp_path / f"rb{i}")["n_members"] == 2
    # ... but not other windows or another order axis
    ckpt["window"]["max_order"] = 16.0
    torch.save(ckpt, old)
    with pytest.raises(ValueError, match="differs from"):
        benchmark([tiny_model, old], real, tmp_path / "r2")


def _flagged_manifest(folder, rows):
    """A manifest of .npy noise recordings in ``folder``: rows of (label, n_samples, label_consistent or None); a
    recording's samples depend on its length only, so the same row gives the same signal in another manifest."""
    folder.mkdir(exist_ok=True)
    lines = ["path,label,fs_hz,speed_rpm,bearing,signal_key,defect_size_mm,label_consistent"]
    for i, (label, n, flag) in enumerate(rows):
        np.save(folder / f"s{i}.npy", np.random.default_rng(n).normal(size=n))
        size = "" if label == "healthy" else 0.356
        lines.append(f"s{i}.npy,{label},12000,1797,skf6205,,{size},{'' if flag is None else flag}")
    (folder / "m.csv").write_text("\n".join(lines) + "\n")
    return f"manifest:{folder / 'm.csv'}"


def test_benchmark_scores_the_label_consistent_subset(tiny_model, tmp_path):
    from training.benchmark import benchmark

    # different lengths, so that a subset computed on the wrong windows would show in n_windows and the scores
    rows = [("healthy", 6000, None), ("outer_race", 3000, "false"), ("inner_race", 4600, "true"),
            ("ball", 2600, "false"), ("ball", 5200, "true")]
    m = benchmark(tiny_model, _flagged_manifest(tmp_path / "all", rows), tmp_path / "all" / "report")
    assert [r["label_consistent"] for r in m["per_recording"]] == [True, False, True, False, True]
    assert m["n_windows"] == sum(n // 512 for _, n, _ in rows)  # all windows are still scored
    lc = m["label_consistent"]
    assert (lc["n_recordings"], lc["n_windows"]) == (3, 6000 // 512 + 4600 // 512 + 5200 // 512)
    # the subset block equals an all-windows run on the consistent recordings alone
    kept = _flagged_manifest(tmp_path / "alone", [r for r in rows if r[2] != "false"])
    alone = benchmark(tiny_model, kept, tmp_path / "alone" / "report")
    assert alone["n_windows"] == lc["n_windows"] and "label_consistent" not in alone
    for key in ("accuracy", "macro_f1", "baseline_envelope_accuracy", "baseline_envelope_macro_f1"):
        assert lc[key] == pytest.approx(alone[key]), key
    # no outer-race window is left in the subset: no recall (None), not a recall of 0
    assert lc["per_class_recall"].pop("outer_race") is None
    assert lc["per_class_recall"] == pytest.approx({k: v for k, v in alone["per_class_recall"].items()
                                                    if k != "outer_race"})
    # the all-window ceiling the subset sets, and the windows outside it called by their label
    outside = [r for r in m["per_recording"] if not r["label_consistent"]]
    assert lc["all_windows_ceiling"] == pytest.approx(lc["n_windows"] / m["n_windows"])
    # its balanced accuracy, hand-counted: healthy and inner race wholly in the subset, outer race not at all,
    # ball 5200 // 512 = 10 of the 10 + 2600 // 512 = 15 windows
    assert lc["balanced_ceiling"] == pytest.approx((1 + 0 + 1 + 10 / 15) / 4)
    assert lc["n_windows_outside"] == m["n_windows"] - lc["n_windows"] == sum(r["n_windows"] for r in outside)
    assert lc["n_right_outside"] == round(sum(r["accuracy"] * r["n_windows"] for r in outside))
    assert m["accuracy"] * m["n_windows"] == pytest.approx(lc["accuracy"] * lc["n_windows"] + lc["n_right_outside"])
    # balanced accuracy: the mean recall over the classes the set holds, from the confusion matrix
    cm = np.array(m["confusion_matrix"], float)
    held = cm.sum(1) > 0
    assert m["balanced_accuracy"] == pytest.approx(np.mean(np.diag(cm)[held] / cm.sum(1)[held]))
    summary = (tmp_path / "all" / "report" / "summary.md").read_text()
    assert f"(balanced accuracy, which the class mix does not move): {m['balanced_accuracy']:.3f}" in summary
    assert "label-consistent subset (3 recordings, 29 windows)" in summary
    assert f"scores {29 / m['n_windows']:.3f} on all windows" in summary


def test_benchmark_without_flags_has_no_subset_block(tiny_model, tmp_path):
    from training.benchmark import benchmark

    m = benchmark(tiny_model, noise_manifest(tmp_path), tmp_path / "r")
    assert "label_consistent" not in m and m["dropped_recordings"] == []
    assert all(r["label_consistent"] for r in m["per_recording"])
    assert "label-consistent" not in (tmp_path / "r" / "summary.md").read_text()


def test_benchmark_warns_about_a_recording_shorter_than_a_window(tiny_model, tmp_path, capsys):
    rows = [("healthy", 3000, None), ("outer_race", 300, "false"), ("inner_race", 3000, None)]
    out = tmp_path / "r"
    assert main(["benchmark", "--model", str(tiny_model), "--real", _flagged_manifest(tmp_path / "m", rows),
                 "--out", str(out)]) == 0
    err = capsys.readouterr().err
    assert "acbb: warning: s1: 300 samples, shorter than one window (512 samples); left out" in err
    m = json.loads((out / "metrics.json").read_text())
    assert m["dropped_recordings"] == [{"recording": "s1", "n_samples": 300}]
    assert m["n_recordings"] == 2 and [r["recording"] for r in m["per_recording"]] == ["s0", "s2"]
    assert "s1" in (out / "summary.md").read_text()
    # the only inconsistent recording was left out: no subset to report apart from all windows
    assert "label_consistent" not in m
    # none long enough: still an error, after a warning for each
    short = _flagged_manifest(tmp_path / "short", [("healthy", 300, None), ("ball", 400, None)])
    assert main(["benchmark", "--model", str(tiny_model), "--real", short, "--out", str(tmp_path / "s")]) != 0
    err = capsys.readouterr().err
    assert err.count("acbb: warning:") == 2 and "no recording is long enough for one window" in err


def test_benchmark_reports_false_alarms_and_every_window(tiny_model, tmp_path):
    from training.benchmark import UNSURE_BELOW, benchmark

    rows = [("healthy", 6000, "true"), ("healthy", 4000, "false"), ("outer_race", 3000, "true"),
            ("inner_race", 4600, "true"), ("ball", 5200, "true")]
    m = benchmark(tiny_model, _flagged_manifest(tmp_path / "all", rows), tmp_path / "all" / "report")
    cm = np.array(m["confusion_matrix"])
    h = m["labels"].index("healthy")
    assert m["n_healthy_windows"] == cm[h].sum() == 6000 // 512 + 4000 // 512
    assert m["n_false_alarms"] == cm[h].sum() - cm[h, h]
    assert m["false_alarm_rate"] == pytest.approx(1 - cm[h, h] / cm[h].sum())
    assert m["healthy_recall"] == pytest.approx(m["per_class_recall"]["healthy"])
    assert m["missed_fault_rate"] == pytest.approx(cm[1:, h].sum() / cm[1:].sum())
    healthy_recs = [r for r in m["per_recording"] if r["label"] == "healthy"]
    assert m["n_healthy_recordings"] == 2
    assert m["recording_false_alarms"] == sum(r["majority_vote"] != "healthy" for r in healthy_recs)
    # the subset: the same figures on the consistent recordings alone
    alone = benchmark(tiny_model, _flagged_manifest(tmp_path / "alone", [r for r in rows if r[2] == "true"]),
                      tmp_path / "alone" / "report")
    for key in ("false_alarm_rate", "healthy_recall", "n_healthy_windows", "balanced_accuracy"):
        assert m["label_consistent"][key] == pytest.approx(alone[key]), key
    # windows.csv: one row per window, the pooled probabilities, the call as their argmax
    with open(tmp_path / "all" / "report" / "windows.csv", newline="") as f:
        win = list(csv.DictReader(f))
    assert len(win) == m["n_windows"]
    p = np.array([[float(w[f"p_{lab}"]) for lab in m["labels"]] for w in win])
    assert np.allclose(p.sum(1), 1.0, atol=1e-4)
    assert [w["predicted"] for w in win] == [m["labels"][k] for k in p.argmax(1)]
    called = {lab: sum(w["predicted"] == lab and w["label"] == "healthy" for w in win) for lab in m["labels"]}
    assert called == dict(zip(m["labels"], cm[h].tolist(), strict=True))
    assert m["unsure_share"] == pytest.approx(np.mean(p.max(1) < UNSURE_BELOW), abs=1e-9)
    # each recording's vote is recording_decision of its windows' probabilities (acbb diagnose decides the same way)
    from training.benchmark import recording_decision

    for r in m["per_recording"]:
        mine = np.array([[float(w[f"p_{lab}"]) for lab in m["labels"]]
                         for w in win if w["recording"] == r["recording"]])
        assert r["majority_vote"] == recording_decision(mine, m["labels"])[0]
    summary = (tmp_path / "all" / "report" / "summary.md").read_text()
    assert "| healthy recall | false alarms |" in summary
    assert f"false alarms {m['false_alarm_rate']:.3f}" in summary
    # the rate's exact interval over the healthy windows, and how many recordings they come from
    from training.evaluate import binomial_interval

    low, high = binomial_interval(m["n_false_alarms"], m["n_healthy_windows"])
    assert m["false_alarm_interval"] == pytest.approx([low, high])
    assert f"exact 95 % interval is {low:.3f}-{high:.3f}" in summary
    assert f"{m['n_healthy_recordings']} healthy recording" in summary
    # the calibration of the probabilities the windows were called by, on these windows, and its diagram
    from training.evaluate import calibration_error

    assert m["real_ece"] == pytest.approx(calibration_error(p, [m["labels"].index(w["label"]) for w in win])["ece"],
                                          abs=1e-4)
    assert (tmp_path / "all" / "report" / "reliability.png").stat().st_size > 0
    assert f"expected calibration error {m['real_ece']:.3f}" in summary


def test_benchmark_without_healthy_windows_has_no_false_alarm_rate(tiny_model, tmp_path):
    from training.benchmark import benchmark

    m = benchmark(tiny_model, _flagged_manifest(tmp_path, [("outer_race", 3000, None), ("ball", 3000, None)]),
                  tmp_path / "r")
    assert m["false_alarm_rate"] is None and m["n_healthy_windows"] == 0
    assert "not measured on this set" in (tmp_path / "r" / "summary.md").read_text()


def test_benchmark_calls_windows_under_the_healthy_prior(tiny_model, tmp_path):
    import torch

    from training.benchmark import benchmark
    from training.evaluate import HEALTHY_PRIOR

    ckpt = torch.load(tiny_model, weights_only=True)
    assert ckpt["class_prior"] == [0.25] * 4  # balanced classes: the network's probabilities are under a uniform prior
    real = noise_manifest(tmp_path)
    own = benchmark(tiny_model, real, tmp_path / "own", healthy_prior=None)
    default = benchmark(tiny_model, real, tmp_path / "default")
    assert own["healthy_prior"] is None and default["healthy_prior"] == HEALTHY_PRIOR == 0.5
    assert default["class_prior_train"] == {lab: 0.25 for lab in own["labels"]}

    def probs(folder):
        with open(folder / "windows.csv", newline="") as f:
            win = list(csv.DictReader(f))
        return np.array([[float(w[f"p_{lab}"]) for lab in own["labels"]] for w in win]), [w["predicted"] for w in win]

    p_own, _ = probs(tmp_path / "own")
    p_default, called = probs(tmp_path / "default")
    want = p_own * [2.0, 2 / 3, 2 / 3, 2 / 3]
    np.testing.assert_allclose(p_default, want / want.sum(1, keepdims=True), atol=2e-6)  # windows.csv: 6 digits
    assert called == [own["labels"][k] for k in p_default.argmax(1)]
    h = own["labels"].index("healthy")
    assert np.array(default["confusion_matrix"])[:, h].sum() >= np.array(own["confusion_matrix"])[:, h].sum()
    assert "prior of 0.50 for healthy (its training prior: 0.25)" in (tmp_path / "default" / "summary.md").read_text()
    assert "network's own probabilities" in (tmp_path / "own" / "summary.md").read_text()


def test_healthy_prior_flag(tiny_model, tmp_path, capsys):
    from acbb_sim.cli.train import HEALTHY_PRIOR_DEFAULT, healthy_prior
    from training.evaluate import HEALTHY_PRIOR

    assert HEALTHY_PRIOR_DEFAULT == HEALTHY_PRIOR  # the CLI's copy, kept free of the torch import
    assert healthy_prior("none") is None and healthy_prior("0.9") == 0.9
    real = noise_manifest(tmp_path)
    for bad in ("1", "0", "-0.1", "half"):
        assert main(["benchmark", "--model", str(tiny_model), "--real", real, "--out", str(tmp_path / "r"),
                     "--healthy-prior", bad]) == 2
        assert "--healthy-prior: must be a probability strictly between 0 and 1, or none" in capsys.readouterr().err
    assert not (tmp_path / "r").exists()
    assert main(["benchmark", "--model", str(tiny_model), "--real", real, "--out", str(tmp_path / "r"),
                 "--healthy-prior", "none"]) == 0
    assert json.loads((tmp_path / "r" / "metrics.json").read_text())["healthy_prior"] is None


def test_training_stores_a_temperature_and_benchmark_divides_by_it(tiny_model, tmp_path):
    import torch

    from training.benchmark import benchmark

    ckpt = torch.load(tiny_model, weights_only=True)
    metrics = json.loads((tiny_model.parent / "metrics.json").read_text())
    assert 0.05 <= ckpt["temperature"] <= 20.0 and metrics["temperature"] == ckpt["temperature"]
    assert metrics["val_nll_calibrated"] <= metrics["val_nll_uncalibrated"] + 1e-9
    real = noise_manifest(tmp_path)
    a = benchmark(tiny_model, real, tmp_path / "a", healthy_prior=None)
    ckpt["temperature"] = 2.0 * ckpt["temperature"]
    hotter = tmp_path / "hotter.pt"
    torch.save(ckpt, hotter)
    b = benchmark(hotter, real, tmp_path / "b", healthy_prior=None)
    assert b["temperatures"] == [ckpt["temperature"]]
    assert a["confusion_matrix"] == b["confusion_matrix"]  # one network: the argmax does not move

    def probs(folder):
        with open(folder / "windows.csv", newline="") as f:
            return np.array([[float(w[f"p_{lab}"]) for lab in a["labels"]] for w in csv.DictReader(f)])

    pa = probs(tmp_path / "a")
    want = np.sqrt(pa) / np.sqrt(pa).sum(1, keepdims=True)  # twice the temperature: the square root, renormalised
    np.testing.assert_allclose(probs(tmp_path / "b"), want, atol=3e-6)


def test_a_damaged_checkpoint_is_named_never_scored(tiny_model, tmp_path, capsys):
    import torch

    from training.evaluate import load_checkpoint, weights_sha256

    ckpt = torch.load(tiny_model, weights_only=True)
    assert ckpt["weights_sha256"] == weights_sha256(ckpt["model_state"])
    assert not list(tiny_model.parent.glob("*.tmp"))  # written under a temporary name, then renamed
    key = next(k for k, v in ckpt["model_state"].items() if v.is_floating_point())
    flipped = {**ckpt, "model_state": dict(ckpt["model_state"])}
    w = flipped["model_state"][key].clone()
    w.view(-1)[0] += 1e-3  # one weight off
    flipped["model_state"][key] = w
    torch.save(flipped, tmp_path / "flipped.pt")
    with pytest.raises(ValueError, match="do not match the checkpoint's checksum: the file is damaged"):
        load_checkpoint(tmp_path / "flipped.pt")
    nan = {k: v for k, v in flipped.items() if k != "weights_sha256"}  # as a checkpoint from before the checksum
    nan["model_state"] = dict(nan["model_state"], **{key: torch.full_like(w, float("nan"))})
    torch.save(nan, tmp_path / "nan.pt")
    with pytest.raises(ValueError, match=f"non-finite weights in {key}"):
        load_checkpoint(tmp_path / "nan.pt")
    assert main(["benchmark", "--model", str(tmp_path / "nan.pt"), "--real", noise_manifest(tmp_path), "--out",
                 str(tmp_path / "r")]) == 2
    assert "non-finite weights" in capsys.readouterr().err and not (tmp_path / "r").exists()
    old = {k: v for k, v in ckpt.items() if k != "weights_sha256"}  # an intact checkpoint without the key loads
    torch.save(old, tmp_path / "old.pt")
    load_checkpoint(tmp_path / "old.pt")


def test_benchmark_refuses_the_background_by_checksum_whatever_the_root(shipped, tmp_path):
    # the background read under one root, the scored manifest under another copy of the same file: one recording
    from training.benchmark import BackgroundOverlapError, check_disjoint

    g = load_grid(shipped["data"] / "hy.yaml", real_dir=shipped["root"])
    background = [r.to_dict() for r in g.background.recordings]
    other = tmp_path / "copy_of_root"
    shutil.copytree(shipped["root"], other)
    held = tmp_path / "held.csv"
    held.write_text(ROOT_LINE + HEADER + "machine/bg.npy,healthy,48000,1796,skf6205,,,1.0,\n")
    with pytest.raises(BackgroundOverlapError, match=r"overlaps the measured background bg \(0-1.5 s\)"):
        check_disjoint(parse_real_spec(f"manifest:{held}", fs_hz=None, real_dir=other), background)
    held.write_text(ROOT_LINE + HEADER + "machine/bg.npy,healthy,48000,1796,skf6205,,,1.5,\n")
    check_disjoint(parse_real_spec(f"manifest:{held}", fs_hz=None, real_dir=other), background)  # the rest: fine
