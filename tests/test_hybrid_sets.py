"""``scripts/experiments/hybrid_sets.py``: without the CWRU recordings it says so and scores nothing; with them, each
workflow's grid and held-out sets go to ``acbb sim2real`` (stubbed here: the workflows take minutes) and the table
and summary come from what it returns."""

import json

import pytest


def test_without_the_recordings_nothing_is_scored(load_script, tmp_path, capsys):
    hybrid = load_script("experiments/hybrid_sets")
    assert hybrid.main(["--real-dir", str(tmp_path), "--out", str(tmp_path / "out")]) == 0
    assert "cwru/12k_DE not found: nothing to score" in capsys.readouterr().err
    assert not (tmp_path / "out").exists()


def test_each_workflow_is_scored_on_its_held_out_sets(load_script, tmp_path, capsys, monkeypatch):
    import acbb_sim.cli.workflow

    hybrid = load_script("experiments/hybrid_sets")
    (tmp_path / "real" / "cwru" / "12k_DE").mkdir(parents=True)
    calls = []

    def sim2real(grid, specs, out, **kw):
        calls.append((grid.relative_to(hybrid.ROOT).as_posix(), specs, out.name, kw))
        rows = []
        for k, _ in enumerate(specs):
            report = tmp_path / out.name / f"report{k}"
            report.mkdir(parents=True)
            per = [{"label": "healthy", "n_windows": 15}, {"label": "ball", "n_windows": 40}]
            (report / "metrics.json").write_text(json.dumps({"per_recording": per}))
            rows.append({"accuracy": 0.8, "macro_f1": 0.7, "label_consistent_accuracy": None,
                         "baseline_envelope_accuracy": 0.5, "n_windows": 55, "report": str(report),
                         "per_class_recall": {"healthy": 1.0, "outer_race": 0.5, "inner_race": 0.25, "ball": 0.0}})
        return {"seconds": {"generate": 1.0, "train": 2.0, "benchmark": 3.0, "total": 6.0},
                "synthetic_test_accuracy": 0.9, "rows": rows}

    monkeypatch.setattr(acbb_sim.cli.workflow, "sim2real", sim2real)
    argv = ["--real-dir", str(tmp_path / "real"), "--out", str(tmp_path / "out"), "--set", "epochs=1", "--tag", "t"]
    assert hybrid.main(argv + ["--only", "hybrid_de", "--only", "synthetic"]) == 0
    assert [c[0] for c in calls] == ["datasets/cwru.yaml", "datasets/cwru_hybrid.yaml"]
    de = f"manifest:{hybrid.MANIFESTS / 'cwru12k_de_heldout_manifest.csv'}"
    fe = f"manifest:{hybrid.MANIFESTS / 'cwru12k_fe_heldout_manifest.csv'}"
    assert calls[0][1] == [de, fe] and calls[1][1] == [de]
    for _, _, _, kw in calls:
        assert kw["overrides"] == {"epochs": 1} and kw["run_name"] == "run-t"
        assert kw["real_dir"] == str(tmp_path / "real")
    out = capsys.readouterr().out.splitlines()
    rows = [line.split() for line in out if line.startswith("CWRU 12k")]
    # set (4 words), workflow, accuracy, macro-F1, label-consistent, envelope baseline, windows, healthy windows
    assert sorted(r[4] for r in rows) == ["hybrid_de", "synthetic", "synthetic"]
    assert all(r[5:10] == ["0.800", "0.700", "-", "0.500", "55"] for r in rows)
    assert all(r[10] == "15" for r in rows)  # the healthy windows scored, read from the report
    assert any(line.startswith("hybrid_de: generate 1 s, train 2 s, benchmark 3 s") for line in out)
    summary = json.loads((tmp_path / "out" / "hybrid_sets-t.json").read_text())
    assert summary["set"] == ["epochs=1"] and len(summary["rows"]) == 3
    with pytest.raises(SystemExit):
        hybrid.main(argv + ["--only", "nope"])
