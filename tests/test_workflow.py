"""Workflows over the trainer: ``acbb train --seeds N`` (a seed ensemble), run folders as ``acbb benchmark
--model``, and ``acbb sim2real`` end to end on a tiny grid and a tiny manifest of .npy recordings."""

import json
import shutil

import numpy as np
import pytest

from acbb_sim.cli.acbb import main
from training.evaluate import load_checkpoint
from training.train import load_config

# 2 speeds x 4 classes x 2 samples of 0.1 s at 12 kHz (1200 samples): a couple of seconds to simulate.
GRID = ("schema_version: 1\ndataset_id: tiny-workflow\nseed: 3\nbearing: skf6205\nmodel: original\n"
        "signal: {fs_hz: 12000, duration_s: 0.1}\n"
        "grid: {speed_rpm: [1730, 1797], radial_load_n: [300], axial_load_n: [0],"
        " fault: [healthy, outer_race, inner_race, ball], defect_length_mm: [0.356]}\n"
        "samples_per_condition: 2\nnoise: {snr_db: 10, rms_m_s2: 1.0}\n"
        "splits: {fractions: {train: 0.34, validation: 0.33, test: 0.33}}\n")
# Small, fast training: 512-sample windows (the rows are 1200 samples), one epoch, no classical baseline.
# window_revolutions null: windows in samples, so 0.1 s rows hold several.
TINY = {"representation": "envelope_order", "window_length": 512, "train_hop": 256, "epochs": 1, "batch_size": 16,
        "threads": 1, "baseline": False, "window_revolutions": None, "envelope_whiten": "none"}
SETS = [f"--set={k}={'null' if v is None else str(v).lower() if isinstance(v, bool) else v}" for k, v in TINY.items()]


def _manifest(folder, name="tiny_manifest.csv", n=6000):
    """Four .npy recordings of white noise, one per class, at 12 kHz: 6000 // 512 = 11 windows each."""
    folder.mkdir(parents=True, exist_ok=True)
    rng = np.random.default_rng(0)
    rows = []
    for i, label in enumerate(["healthy", "outer_race", "inner_race", "ball"]):
        np.save(folder / f"r{i}.npy", rng.normal(size=n))
        rows.append(f"r{i}.npy,{label},12000,1797,skf6205,,{'' if label == 'healthy' else 0.356}")
    (folder / name).write_text("path,label,fs_hz,speed_rpm,bearing,signal_key,defect_size_mm\n"
                               + "\n".join(rows) + "\n")
    return f"manifest:{folder / name}"


@pytest.fixture(autouse=True)
def _no_figures(monkeypatch):
    """The report's PNGs (tests/test_benchmark.py checks them) take most of a benchmark's seconds: skipped here."""
    import training.benchmark

    monkeypatch.setattr(training.benchmark, "_envelope_figures", lambda recs, out: None)
    monkeypatch.setattr(training.benchmark, "plot_confusion", lambda *args, **kwargs: None)


@pytest.fixture(scope="module")
def tiny(tmp_path_factory):
    """The tiny grid file, its dataset, and a two-seed ensemble trained on it through ``acbb train --seeds 2``."""
    from acbb_sim.dataset.generate import generate
    from acbb_sim.dataset.grid import load_grid

    d = tmp_path_factory.mktemp("workflow")
    (d / "g.yaml").write_text(GRID)
    generate(load_grid(d / "g.yaml"), d / "ds", n_jobs=1, progress=False)
    assert main(["train", "--data", str(d / "ds"), "--out", str(d / "ens"), "--seeds", "2", *SETS]) == 0
    return d


def test_train_seeds_writes_members_and_ensemble_json(tiny):
    ens = tiny / "ens"
    info = json.loads((ens / "ensemble.json").read_text())
    assert info["n_members"] == 2 and info["seeds"] == [0, 1]
    assert [m["path"] for m in info["members"]] == ["seed-0/model.pt", "seed-1/model.pt"]
    for m in info["members"]:
        run = ens / f"seed-{m['seed']}"
        assert (run / "model.pt").is_file() and (run / "config.yaml").is_file()
        assert m["test_accuracy"] == json.loads((run / "metrics.json").read_text())["test_accuracy"]
    assert info["test_accuracy_mean"] == pytest.approx(np.mean([m["test_accuracy"] for m in info["members"]]))
    assert info["config"]["seed"] == 0 and info["config"]["out"] == str(ens) and info["config"]["epochs"] == 1
    assert not (ens / "model.pt").exists()  # the members are in seed-<s>/, not a model of their own


def test_default_run_is_a_plain_and_a_whitened_network(tiny, tmp_path):
    """``acbb train`` with the default ``envelope_whiten`` (a list of two views) trains one network per view into
    an ensemble folder; the members differ only in their view; ``acbb benchmark`` averages both, each member
    reading its own input; the ensemble's synthetic test accuracy is that of the averaged probabilities."""
    import torch

    from training.benchmark import benchmark
    from training.evaluate import ensemble_report, ensemble_test_metrics
    from training.train import load_config, train

    sets = [s for s in SETS if not s.startswith("--set=envelope_whiten")]
    run = tmp_path / "pair"
    assert main(["train", "--data", str(tiny / "ds"), "--out", str(run), *sets]) == 0
    info = json.loads((run / "ensemble.json").read_text())
    assert info["views"] == ["none", "whitened"] and info["n_members"] == 2 and info["seeds"] == [0]
    assert [m["path"] for m in info["members"]] == ["seed-0-none/model.pt", "seed-0-whitened/model.pt"]
    a, b = (torch.load(run / m["path"], weights_only=True) for m in info["members"])
    assert (a["config"]["envelope_whiten"], b["config"]["envelope_whiten"]) == ("none", "whitened")
    assert (a["window"]["envelope_whiten"], b["window"]["envelope_whiten"]) == ("none", "whitened")
    assert {k: v for k, v in a["config"].items() if k not in ("envelope_whiten", "out")} == \
           {k: v for k, v in b["config"].items() if k not in ("envelope_whiten", "out")}
    paths = [run / m["path"] for m in info["members"]]
    assert info["test_accuracy"] == ensemble_test_metrics(paths, tiny / "ds")["test_accuracy"]
    # training pools the members' test predictions it has in hand; read back from disk, they pool the same
    from_disk = ensemble_report(paths, tiny / "ds")
    written = json.loads((run / "metrics.json").read_text())
    assert {k: written[k] for k in from_disk} == json.loads(json.dumps(from_disk))
    # the pair the user gets has the files a single model has: metrics.json (the pooled model's) and the confusion
    pooled = json.loads((run / "metrics.json").read_text())
    assert pooled["test_accuracy"] == info["test_accuracy"] and pooled["n_members"] == 2
    assert np.sum(pooled["confusion_matrix"]) == pooled["test_n_windows"]
    assert (run / "confusion_matrix.png").is_file() and "test_recording_accuracy" in pooled
    # the pooled probabilities' calibration on the synthetic test split, and its reliability diagram
    assert 0.0 <= pooled["test_ece"] <= 1.0
    assert sum(b[2] for b in pooled["test_reliability"]) == pooled["test_n_windows"]
    assert (run / "reliability.png").is_file()
    one = json.loads((run / "seed-0-none" / "metrics.json").read_text())
    same = ensemble_test_metrics([paths[0], paths[0]], tiny / "ds")  # an ensemble of one model twice is that model
    assert same["test_accuracy"] == pytest.approx(one["test_accuracy"])
    assert same["test_n_windows"] == one["test_n_windows"]
    assert main(["evaluate", "--model", str(run), "--data", str(tiny / "ds"), "--no-baseline"]) == 0
    again = json.loads((run / "evaluate" / "metrics.json").read_text())
    assert again["n_members"] == 2 and again["test_accuracy"] == info["test_accuracy"]
    real = _manifest(tmp_path / "real")
    folder = benchmark(run, real, tmp_path / "folder")
    files = benchmark(paths, real, tmp_path / "files")
    assert folder["n_members"] == 2
    folder.pop("model"), files.pop("model")
    assert folder == files
    plain = benchmark(paths[0], real, tmp_path / "plain")
    assert plain["n_members"] == 1
    # one network per view: train() itself trains one and says how to train the pair
    with pytest.raises(ValueError, match="envelope_whiten lists 2 views"):
        train(load_config(None, {"data": str(tiny / "ds"), "out": str(tmp_path / "x")}))
    for bad in (["none", "none"], [], "yes", ["none", 3]):
        with pytest.raises(ValueError, match="envelope_whiten"):
            load_config(None, {"envelope_whiten": bad})
    assert load_config(None, {"envelope_whiten": ["whitened"]}).envelope_whiten == "whitened"
    assert load_config(None, {"representation": "raw"}).views == ("none",)


def test_the_pair_fits_the_baseline_once_and_both_members_report_it(tiny, tmp_path):
    """The classical baseline reads the raw windows, whatever the member's input view: the second member of a seed
    takes the first one's fit, which is the fit ``baseline()`` makes afresh (on one thread or two: the forests'
    trees depend on the seed only)."""
    from training.data import WindowSpec, split_files
    from training.evaluate import baseline

    sets = [s for s in SETS if not s.startswith(("--set=envelope_whiten", "--set=baseline"))]
    run = tmp_path / "pair"
    assert main(["train", "--data", str(tiny / "ds"), "--out", str(run), "--set=baseline=true", *sets]) == 0
    a, b = (json.loads((run / m / "metrics.json").read_text()) for m in ("seed-0-none", "seed-0-whitened"))
    keys = [k for k in a if k.startswith("baseline_")]
    assert "baseline_test_accuracy" in keys and all(a[k] == b[k] for k in keys)
    assert b["seconds_by_stage"]["baseline"] < 1.0 <= a["seconds_by_stage"]["baseline"] + 1.0
    spec = WindowSpec(window_length=512, representation="envelope_order")
    files = [split_files(tiny / "ds", s) for s in ("train", "test")]
    for n_jobs in (1, 2):
        fresh = json.loads(json.dumps(baseline(*files, spec, ["healthy", "outer_race", "inner_race", "ball"], seed=0,
                                               n_jobs=n_jobs)))
        assert all(fresh[k] == a[k] for k in keys)


def test_member_seeds_differ_only_in_the_seed(tiny):
    import torch

    a, b = (torch.load(tiny / "ens" / f"seed-{s}" / "model.pt", weights_only=True) for s in (0, 1))
    assert a["config"]["seed"] == 0 and b["config"]["seed"] == 1
    assert {k: v for k, v in a["config"].items() if k not in ("seed", "out")} == \
           {k: v for k, v in b["config"].items() if k not in ("seed", "out")}
    assert any(not torch.equal(a["model_state"][k], b["model_state"][k]) for k in a["model_state"])


def test_benchmark_on_a_run_folder_equals_benchmark_on_its_checkpoints(tiny, tmp_path):
    from training.benchmark import benchmark

    ens = tiny / "ens"
    real = _manifest(tmp_path / "real")
    folder = benchmark(ens, real, tmp_path / "folder")
    files = benchmark([ens / "seed-0" / "model.pt", ens / "seed-1" / "model.pt"], real, tmp_path / "files")
    assert folder["n_members"] == 2 and folder.pop("model") == str(ens)
    files.pop("model")
    assert folder == files
    # members without ensemble.json (a pair whose training was stopped): refused, never scored as the model
    bare = tmp_path / "bare"
    for s in (0, 1):
        shutil.copytree(ens / f"seed-{s}", bare / f"seed-{s}")
    from training.evaluate import ensemble_checkpoints

    with pytest.raises(ValueError, match=r"holds ensemble members \(seed-0, seed-1\) but no ensemble.json"):
        ensemble_checkpoints(bare)
    assert main(["benchmark", "--model", str(bare), "--real", real, "--out", str(tmp_path / "r")]) == 2
    assert not (tmp_path / "r").exists()
    named = benchmark([bare / "seed-0" / "model.pt", bare / "seed-1" / "model.pt"], real, tmp_path / "named")
    named.pop("model")
    assert named == files  # named one by one, the same members are the ensemble
    # a folder with model.pt is that one model
    from training.benchmark import _load_members

    models, ckpt, _ = _load_members(ens / "seed-0")
    assert len(models) == 1 and ckpt["config"]["seed"] == 0


def test_folder_without_checkpoint_is_a_clear_error(tiny, tmp_path, capsys):
    from training.benchmark import benchmark

    empty = tmp_path / "empty"
    empty.mkdir()
    real = _manifest(tmp_path / "real")
    with pytest.raises(FileNotFoundError, match="no checkpoint in this folder"):
        benchmark(empty, real, tmp_path / "r")
    assert main(["benchmark", "--model", str(empty), "--real", real, "--out", str(tmp_path / "r")]) == 2
    err = capsys.readouterr().err
    assert err.startswith("acbb: error:") and "no checkpoint" in err and "ensemble.json" in err
    assert not (tmp_path / "r").exists()


def test_sim2real_end_to_end(tiny, tmp_path, capsys):
    out = tmp_path / "s2r"
    reals = [_manifest(tmp_path / "a", "tiny_manifest.csv"), _manifest(tmp_path / "b", "other set.csv", n=3000)]
    argv = ["sim2real", "--grid", str(tiny / "g.yaml"), "--out", str(out), "--seeds", "2", "--n-jobs", "1", *SETS]
    assert main(argv + [a for r in reals for a in ("--real", r)]) == 0
    captured = capsys.readouterr()
    for stage in ("1/3: generate", "2/3: train", "3/3: benchmark 1/2", "3/3: benchmark 2/2"):
        assert stage in captured.err
    s = json.loads((out / "summary.json").read_text())
    assert [r["real"] for r in s["rows"]] == reals
    assert [r["name"] for r in s["rows"]] == ["tiny_manifest", "other_set"]
    assert [r["n_windows"] for r in s["rows"]] == [4 * (6000 // 512), 4 * (3000 // 512)]
    for r, k in zip(s["rows"], ("1-tiny_manifest", "2-other_set"), strict=True):
        assert r["report"] == str(out / f"report-{k}")
        m = json.loads((out / f"report-{k}" / "metrics.json").read_text())
        assert m["n_members"] == 2 and r["accuracy"] == m["accuracy"] and r["macro_f1"] == m["macro_f1"]
        assert r["baseline_envelope_accuracy"] == m["baseline_envelope_accuracy"]
        assert r["n_recordings"] == 4 and r["per_class_recall"] == m["per_class_recall"]
        assert r["balanced_accuracy"] == m["balanced_accuracy"]
        assert (r["healthy_recall"], r["false_alarm_rate"]) == (m["healthy_recall"], m["false_alarm_rate"])
        assert r["size_kendall_tau"] == m["size_kendall_tau"]
        lc = m.get("label_consistent")
        assert r["label_consistent_accuracy"] == (lc.get("accuracy") if isinstance(lc, dict) else None)
        assert r["all_windows_ceiling"] == (lc.get("all_windows_ceiling") if isinstance(lc, dict) else None)
        assert r["balanced_ceiling"] == (lc.get("balanced_ceiling") if isinstance(lc, dict) else None)
    assert set(s["seconds"]) == {"generate", "train", "benchmark", "total"}
    assert s["seconds"]["total"] >= s["seconds"]["generate"] + s["seconds"]["train"] + s["seconds"]["benchmark"]
    assert s["n_members"] == 2 and s["dataset_id"] == "tiny-workflow"
    assert (out / "dataset" / "dataset_info.json").is_file() and (out / "run" / "ensemble.json").is_file()
    md = (out / "summary.md").read_text()
    assert ("| real set | accuracy | macro-F1 | balanced accuracy | healthy recall | false alarms | envelope "
            "baseline") in md and "recall ball" in md
    assert md.count("report-1-tiny_manifest/summary.md") == 1 and "| total |" in md
    assert s["healthy_prior"] == 0.5 and "under a prior of 0.50 for healthy" in md
    assert "wrote" in captured.out and "tiny_manifest.csv: accuracy" in captured.out


def test_sim2real_resumes_a_complete_dataset(tiny, tmp_path, capsys):
    # The dataset already there (same grid): nothing is simulated again; one model without --seeds.
    out = tmp_path / "s2r"
    shutil.copytree(tiny / "ds", out / "dataset")
    shutil.copytree(tiny / "ens", out / "run")  # a previous run with --seeds 2: its ensemble.json goes
    before = {p.name: p.stat().st_mtime_ns for p in (out / "dataset" / "data").iterdir()}
    from acbb_sim.cli.workflow import sim2real

    s = sim2real(tiny / "g.yaml", [_manifest(tmp_path / "a")], out, overrides=TINY, n_jobs=1, progress=False)
    assert {p.name: p.stat().st_mtime_ns for p in (out / "dataset" / "data").iterdir()} == before
    assert s["n_members"] == 1 and (out / "run" / "model.pt").is_file() and len(s["rows"]) == 1
    assert not (out / "run" / "ensemble.json").exists()
    assert json.loads((out / "report-1-tiny_manifest" / "metrics.json").read_text())["n_members"] == 1
    assert (out / "report-1-tiny_manifest" / "metrics.json").is_file()


def test_train_seeds_refuses_a_folder_with_a_single_model(tiny, tmp_path, capsys):
    run = tmp_path / "run"
    run.mkdir()
    (run / "model.pt").write_bytes(b"")
    assert main(["train", "--data", str(tiny / "ds"), "--out", str(run), "--seeds", "2", *SETS]) == 2
    assert "holds a single model (model.pt)" in capsys.readouterr().err
    assert not (run / "seed-0").exists()


def test_sim2real_checks_its_input_before_the_long_stages(tiny, tmp_path, capsys):
    out = tmp_path / "s2r"
    base = ["sim2real", "--grid", str(tiny / "g.yaml"), "--out", str(out)]
    assert main(base + ["--real", "s3:bucket"]) == 2
    assert "cwru:DIR or manifest:FILE.csv" in capsys.readouterr().err
    assert main(base + ["--real", f"manifest:{tmp_path / 'nope.csv'}"]) == 2
    assert "no such file" in capsys.readouterr().err
    assert main(base + ["--real", _manifest(tmp_path / "a"), "--set", "data=elsewhere"]) == 2
    assert "--set data: sim2real sets it" in capsys.readouterr().err
    assert main(base + ["--real", _manifest(tmp_path / "a"), "--set", "epochz=1"]) == 2
    assert "config.epochz: unknown key" in capsys.readouterr().err
    assert main(base + ["--real", _manifest(tmp_path / "a"), "--seeds", "0"]) == 2
    (tmp_path / "bad.csv").write_text("path,label\nx.npy,healthy\n")  # a manifest missing columns
    assert main(base + ["--real", f"manifest:{tmp_path / 'bad.csv'}"]) == 2
    assert "missing column(s)" in capsys.readouterr().err
    assert not out.exists()


def test_sim2real_follows_the_grids_recommended_training_keys(tmp_path):
    """A grid's `training:` section reaches dataset_info.json, and sim2real (like acbb train) trains with it."""
    from acbb_sim.cli.workflow import sim2real

    (tmp_path / "g.yaml").write_text(GRID + "training: {n_orders: 256}\n")
    s = sim2real(tmp_path / "g.yaml", [_manifest(tmp_path / "a")], tmp_path / "s2r", overrides=TINY, n_jobs=1,
                 progress=False, run_name="small")
    info = json.loads((tmp_path / "s2r" / "dataset" / "dataset_info.json").read_text())
    assert info["training"] == {"n_orders": 256}
    assert s["config"]["n_orders"] == 256 and s["run"].endswith("small")
    assert (tmp_path / "s2r" / "summary-small.json").is_file()
    assert (tmp_path / "s2r" / "report-1-tiny_manifest-small" / "metrics.json").is_file()


def test_summary_shows_the_subset_and_its_all_window_ceiling():
    from acbb_sim.cli.workflow import _summary_md

    row = {"name": "cwru", "report": "/x/report-1-cwru", "real": "cwru:x", "accuracy": 0.79, "macro_f1": 0.77,
           "baseline_envelope_accuracy": 0.6, "label_consistent_accuracy": 0.988, "all_windows_ceiling": 0.781,
           "balanced_ceiling": 0.875, "n_windows": 2162, "n_recordings": 37,
           "per_class_recall": {"healthy": 0.9, "ball": 0.7}}
    s = {"rows": [row, {**row, "name": "mfpt", "label_consistent_accuracy": None, "all_windows_ceiling": None,
                         "balanced_ceiling": None}],
         "grid": "g", "dataset_id": "d", "dataset": "D", "run": "r", "n_members": 2, "synthetic_test_accuracy": 0.95,
         "seconds": {"generate": 1.0, "train": 2.0, "benchmark": 3.0, "total": 6.0}}
    md = _summary_md(s)
    assert "| envelope baseline | label-consistent | all-window ceiling | balanced ceiling | windows |" in md
    assert "| 0.600 | 0.988 | 0.781 | 0.875 | 2162 |" in md and "| 0.600 | - | - | - | 2162 |" in md
    # healthy recall and false alarms as columns; a set without healthy windows shows none (-), not 0
    s["rows"][0] |= {"balanced_accuracy": 0.8, "healthy_recall": 0.9, "false_alarm_rate": 0.1}
    md = _summary_md(s)
    assert "| 0.790 | 0.770 | 0.800 | 0.900 | 0.100 | 0.600 |" in md and "| 0.790 | 0.770 | - | - | - | 0.600 |" in md
    assert "called by the network's own (training) prior" in md  # a summary without the key: no prior stated


def test_train_with_the_defaults_on_revolution_windows(fixture_dataset, tmp_path, monkeypatch):
    """Default recipe end to end: 0.05 s rows at 10 000 / 20 000 rpm hold 8.3 / 16.7 turns -> 1 / 3 windows of 5;
    one network on the plain and one on the whitened envelope spectrum (what acbb train does); the freed heap is
    given back after each member, so the next one does not start on it."""
    from acbb_sim.cli import workflow
    from acbb_sim.cli.workflow import train_run

    released, real = [], workflow.release_memory
    monkeypatch.setattr(workflow, "release_memory", lambda: released.append(real()))
    run = train_run(load_config(None, {"data": str(fixture_dataset), "out": str(tmp_path / "run"), "epochs": 1,
                                       "batch_size": 8, "threads": 2}))
    assert run["n_members"] == 2 and [m["view"] for m in run["members"]] == ["none", "whitened"]
    for member in run["members"]:
        m = json.loads((tmp_path / "run" / member["path"]).with_name("metrics.json").read_text())
        assert m["n_validation_windows"] == 4 * 1 + 4 * 3
        _, ckpt = load_checkpoint(tmp_path / "run" / member["path"])
        assert ckpt["window"]["window_revolutions"] == 5.0 and ckpt["window"]["envelope_log"]
        assert ckpt["window"]["envelope_whiten"] == member["view"]
    assert released == [None, None]  # once after each member
