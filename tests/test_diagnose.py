"""``acbb diagnose`` (``training.diagnose``): unlabelled recordings called as the benchmark calls them."""

import csv
import json

import numpy as np
import pytest


def test_recording_decision_is_the_majority_of_windows_with_ties_to_the_higher_mean_probability():
    from training.diagnose import recording_decision

    labels = ["healthy", "outer_race", "inner_race", "ball"]
    # three windows: two called ball, one healthy -> ball, 2 of 3
    p = np.array([[0.1, 0.0, 0.0, 0.9], [0.4, 0.0, 0.0, 0.6], [0.7, 0.1, 0.1, 0.1]])
    assert recording_decision(p, labels) == ("ball", pytest.approx(2 / 3))
    # a tie, one window each: the class of the higher mean probability (healthy 0.55 against ball 0.45)
    tie = np.array([[0.3, 0.0, 0.0, 0.7], [0.8, 0.0, 0.0, 0.2]])
    assert recording_decision(tie, labels) == ("healthy", 0.5)
    with pytest.raises(ValueError, match="shape"):
        recording_decision(np.zeros((0, 4)), labels)
    with pytest.raises(ValueError, match="shape"):
        recording_decision(np.ones((2, 3)) / 3, labels)


def _recordings(folder, lengths):
    folder.mkdir(exist_ok=True)
    paths = []
    for i, n in enumerate(lengths):
        np.save(folder / f"r{i}.npy", np.random.default_rng(n).normal(size=n))
        paths.append(folder / f"r{i}.npy")
    return paths


def test_diagnose_calls_every_window_as_the_benchmark_does(tiny_model, tmp_path):
    """The same recordings through ``acbb benchmark`` (a manifest, labels given) and ``diagnose`` (no labels): the
    same call and probabilities for every window, and each recording's decision its majority vote."""
    from acbb_sim.cli.diagnose import load_recordings
    from training.benchmark import benchmark
    from training.diagnose import diagnose

    paths = _recordings(tmp_path / "rec", [6000, 3000, 4600])
    lines = ["path,label,fs_hz,speed_rpm,bearing"] + [f"{p.name},healthy,12000,1797,skf6205" for p in paths]
    (tmp_path / "rec" / "m.csv").write_text("\n".join(lines) + "\n")
    m = benchmark(tiny_model, f"manifest:{tmp_path / 'rec' / 'm.csv'}", tmp_path / "report")
    with open(tmp_path / "report" / "windows.csv", newline="") as f:
        bench = list(csv.DictReader(f))

    recs = load_recordings([str(p) for p in paths], 12000, 1797, "skf6205", None, "m/s2")
    results = diagnose(tiny_model, recs, tmp_path / "diag")
    with open(tmp_path / "diag" / "windows.csv", newline="") as f:
        mine = list(csv.DictReader(f))
    assert len(mine) == len(bench) == m["n_windows"] == sum(r["n_windows"] for r in results)
    labels = m["labels"]
    for a, b in zip(mine, bench, strict=True):
        assert (a["recording"], a["window"], a["predicted"]) == (b["recording"], b["window"], b["predicted"])
        assert [float(a[f"p_{k}"]) for k in labels] == pytest.approx([float(b[f"p_{k}"]) for k in labels], abs=1e-5)
    for r, per in zip(results, m["per_recording"], strict=True):
        assert r["recording"] == per["recording"]
        votes = per["predicted"]
        assert r["window_share"] == pytest.approx({k: v / per["n_windows"] for k, v in votes.items()})
        if sorted(votes.values())[-1] > sorted(votes.values())[-2]:  # no tie: the benchmark's majority vote
            assert r["decision"] == per["majority_vote"]
        assert r["decision_share"] == pytest.approx(max(votes.values()) / per["n_windows"])
        assert (r["size_mm_median"] is None) == (r["decision"] == "healthy")
    saved = json.loads((tmp_path / "diag" / "diagnosis.json").read_text())
    assert [s["decision"] for s in saved["recordings"]] == [r["decision"] for r in results]
    assert saved["labels"] == labels


def test_diagnose_prior_moves_the_calls_towards_healthy(tiny_model, tmp_path):
    from acbb_sim.cli.diagnose import load_recordings
    from training.diagnose import diagnose

    recs = load_recordings([str(p) for p in _recordings(tmp_path, [6000])], 12000, 1797, "skf6205", None, "m/s2")
    low, high = (diagnose(tiny_model, recs, healthy_prior=p)[0] for p in (0.05, 0.95))
    assert high["mean_probability"]["healthy"] > low["mean_probability"]["healthy"]
    assert high["window_share"]["healthy"] >= low["window_share"]["healthy"]
    with pytest.raises(ValueError, match="healthy-prior"):
        diagnose(tiny_model, recs, healthy_prior=1.0)


def test_acbb_diagnose_prints_each_recordings_decision(tiny_model, tmp_path, capsys):
    from acbb_sim.cli.acbb import main

    paths = _recordings(tmp_path / "rec", [6000, 4600])
    out = tmp_path / "out"
    assert main(["diagnose", "--model", str(tiny_model), "--recording", *map(str, paths), "--fs-hz", "12000",
                 "--speed-rpm", "1797", "--out", str(out)]) == 0
    text = capsys.readouterr().out
    saved = json.loads((out / "diagnosis.json").read_text())["recordings"]
    for r in saved:
        assert f"{r['recording']}: {r['decision']} ({r['decision_share']:.0%} of {r['n_windows']} windows" in text
    assert "prior of healthy 0.50" in text and "bpfo" in text and "wrote" in text
    assert all((out / f"diagnosis_{r['recording']}.png").stat().st_size > 0 for r in saved)


def test_diagnose_names_two_files_of_one_name_apart(tiny_model, tmp_path):
    from acbb_sim.cli.diagnose import load_recordings
    from training.diagnose import diagnose

    (a,) = _recordings(tmp_path / "day1", [6000])
    (b,) = _recordings(tmp_path / "day2", [4600])
    results = diagnose(tiny_model, load_recordings([str(a), str(b)], 12000, 1797, "skf6205", None, "m/s2"),
                       tmp_path / "out")
    assert [r["recording"] for r in results] == ["r0", "r0-2"]
    assert [r["path"] for r in results] == [str(a), str(b)]
    assert {p.name for p in (tmp_path / "out").glob("*.png")} == {"diagnosis_r0.png", "diagnosis_r0-2.png"}


def test_acbb_diagnose_names_what_is_wrong(tiny_model, tmp_path, capsys):
    from acbb_sim.cli.acbb import main

    (path,) = _recordings(tmp_path, [6000])
    cases = [
        (["--recording", str(path)], "--fs-hz and --speed-rpm are required"),
        (["--recording", str(tmp_path / "none.npy"), "--fs-hz", "12000", "--speed-rpm", "1797"], "file not found"),
        (["--recording", str(_recordings(tmp_path / "short", [300])[0]), "--fs-hz", "12000", "--speed-rpm", "1797"],
         "shorter than one window"),
        (["--recording", str(path), "--fs-hz", "12000", "--speed-rpm", "1797", "--bearing", "nope"], "--bearing"),
    ]
    for extra, message in cases:
        assert main(["diagnose", "--model", str(tiny_model), *extra]) == 2
        err = capsys.readouterr().err
        assert message in err and err.startswith("acbb: error:"), (extra, err)
    # the parser refuses a speed of 0 before anything is read
    assert main(["diagnose", "--model", str(tiny_model), "--recording", str(path), "--fs-hz", "12000",
                 "--speed-rpm", "0"]) == 2
    assert "--speed-rpm must be > 0, got 0" in capsys.readouterr().err


def test_acbb_diagnose_reads_a_manifest_without_labels(tiny_model, tmp_path, capsys):
    """--manifest: each recording its own speed; the label column may be absent, or a cell empty; a label that is
    given is still checked, and the error names its line."""
    from acbb_sim.cli.acbb import main
    from acbb_sim.dataset.recordings import load_manifest

    paths = _recordings(tmp_path, [6000, 4600])
    (tmp_path / "m.csv").write_text("path,fs_hz,speed_rpm,bearing\n"
                                    f"{paths[0].name},12000,1797,skf6205\n{paths[1].name},12000,1730,skf6205\n")
    recs = load_manifest(tmp_path / "m.csv", labelled=False)
    assert [(r.label, r.speed_rpm) for r in recs] == [(None, 1797.0), (None, 1730.0)]
    assert main(["diagnose", "--model", str(tiny_model), "--manifest", str(tmp_path / "m.csv"),
                 "--out", str(tmp_path / "out")]) == 0
    saved = json.loads((tmp_path / "out" / "diagnosis.json").read_text())["recordings"]
    assert [r["speed_rpm"] for r in saved] == [1797.0, 1730.0]
    assert "at 1730 rpm" in capsys.readouterr().out
    (tmp_path / "b.csv").write_text(f"path,label,fs_hz,speed_rpm,bearing\n{paths[0].name},,12000,1797,skf6205\n"
                                    f"{paths[1].name},cracked,12000,1797,skf6205\n")
    assert main(["diagnose", "--model", str(tiny_model), "--manifest", str(tmp_path / "b.csv")]) == 2
    err = capsys.readouterr().err
    assert "b.csv line 3: label must be one of healthy, outer_race, inner_race, ball or empty" in err
    # a labelled reading (the benchmark's) still requires the column
    with pytest.raises(ValueError, match="missing column"):
        load_manifest(tmp_path / "m.csv")


def test_diagnose_keeps_an_earlier_diagnosis_unless_overwrite_and_leaves_nothing_half_written(tiny_model, tmp_path,
                                                                                               monkeypatch):
    """--out holding an earlier diagnosis is refused before any window is called, its files untouched; with
    overwrite the earlier files (a figure of a recording not called again too) are replaced; a failure while writing
    removes what the call wrote and the folder it created."""
    import training.diagnose as dg
    from acbb_sim.cli.diagnose import load_recordings
    from acbb_sim.dataset.checks import OutputPathError

    paths = _recordings(tmp_path / "rec", [6000, 4600])
    recs = load_recordings([str(p) for p in paths], 12000, 1797, "skf6205", None, "m/s2")
    out = tmp_path / "out"
    dg.diagnose(tiny_model, recs, out)
    before = {p.name: p.read_bytes() for p in out.iterdir()}
    assert {"diagnosis.json", "windows.csv", "diagnosis_r0.png", "diagnosis_r1.png"} <= set(before)
    with pytest.raises(OutputPathError, match="already holds results"):
        dg.diagnose(tiny_model, recs[:1], out)
    assert {p.name: p.read_bytes() for p in out.iterdir()} == before
    dg.diagnose(tiny_model, recs[:1], out, overwrite=True)
    assert {p.name for p in out.iterdir()} == {"diagnosis.json", "windows.csv", "diagnosis_r0.png"}
    assert [r["recording"] for r in json.loads((out / "diagnosis.json").read_text())["recordings"]] == ["r0"]

    def broken(*args, **kwargs):
        raise OSError("disk full")

    monkeypatch.setattr(dg, "diagnosis_figure", broken)
    with pytest.raises(OSError, match="disk full"):
        dg.diagnose(tiny_model, recs, tmp_path / "new")
    assert not (tmp_path / "new").exists()


def test_units_g_reads_the_signal_times_standard_gravity():
    """--units g: a file in g is read as the same signal in m/s^2 times standard gravity, as a file in m/s^2."""
    import tempfile
    from pathlib import Path

    from acbb_sim.cli.diagnose import load_recordings, unit_factor
    from acbb_sim.dataset.recordings import G

    assert unit_factor("g") == G == 9.80665 and unit_factor("m/s2") == 1.0
    with tempfile.TemporaryDirectory() as d:
        x = np.random.default_rng(1).normal(size=4000)
        np.save(Path(d) / "in_g.npy", x)
        np.save(Path(d) / "in_ms2.npy", x * G)
        (a,) = load_recordings([str(Path(d) / "in_g.npy")], 12000, 1797, "skf6205", None, "g")
        (b,) = load_recordings([str(Path(d) / "in_ms2.npy")], 12000, 1797, "skf6205", None, "m/s2")
    np.testing.assert_allclose(a.signal, b.signal, rtol=1e-12)


def test_the_figure_keeps_the_envelope_spectrum_up_to_four_bpfi_not_the_recording(tiny_model, tmp_path, monkeypatch):
    """``figure_spectrum``: a 3 kHz carrier modulated at BPFO peaks at BPFO, normalised to 1, within (0, 4 x BPFI];
    ``diagnose`` hands the figure that spectrum, not the resampled recording (which it does not keep)."""
    import training.diagnose as dg
    from acbb_sim.cli.diagnose import load_recordings

    fs, n = 12000, 48000
    path = tmp_path / "am.npy"
    probe = load_recordings([str(_recordings(tmp_path / "probe", [n])[0])], fs, 1797, "skf6205", None, "m/s2")[0]
    bpfo = probe.frequencies_hz["bpfo"]
    t = np.arange(n) / fs
    sig = (1 + 0.8 * np.cos(2 * np.pi * bpfo * t)) * np.sin(2 * np.pi * 3000 * t)
    np.save(path, sig + 0.01 * np.random.default_rng(0).normal(size=n))
    rec = load_recordings([str(path)], fs, 1797, "skf6205", None, "m/s2")[0]
    f, ses = dg.figure_spectrum(rec)
    assert f.shape == ses.shape and f.min() > 0 and f.max() <= 4 * rec.frequencies_hz["bpfi"]
    assert ses.max() == pytest.approx(1.0)
    assert abs(f[ses.argmax()] - bpfo) <= 2 * fs / n  # within two bins of the modulation
    assert len(f) < n / 10

    seen = []
    monkeypatch.setattr(dg, "diagnosis_figure", lambda spectrum, *a, **k: seen.append(spectrum))
    dg.diagnose(tiny_model, [rec], tmp_path / "diag")
    (f2, ses2), = seen
    np.testing.assert_array_equal(f2, f)
    np.testing.assert_array_equal(ses2, ses)
