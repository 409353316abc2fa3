"""``scripts/experiments/dev_sets.py``: the summary over the development sets and its means."""

import json

import pytest


def test_dev_sets_summary_keeps_the_other_workflows_rows(load_script, capsys):
    """scripts/experiments/dev_sets.py --only mfpt, then --only cwru with the same tag: one summary of all four sets; a
    summary of another recipe is replaced, with a note."""
    merge = load_script("experiments/dev_sets").merge_record

    def run(name, sets, recipe=("seed=0",), seeds=1):
        return {"set": list(recipe), "seeds": seeds, "seconds": {name: {"total": 1.0}},
                "rows": [{"set": s, "workflow": name, "accuracy": 0.5} for s in sets]}

    mfpt = run("mfpt", ["MFPT"])
    cwru = run("cwru", ["CWRU 12k DE", "CWRU 48k DE", "CWRU 12k FE"])
    both = merge(mfpt, cwru)
    assert [r["set"] for r in both["rows"]] == ["MFPT", "CWRU 12k DE", "CWRU 48k DE", "CWRU 12k FE"]
    assert set(both["seconds"]) == {"mfpt", "cwru"}
    again = merge(both, run("cwru", ["CWRU 12k DE"]))  # a rerun of one workflow replaces its own rows only
    assert [r["set"] for r in again["rows"]] == ["MFPT", "CWRU 12k DE"]
    other = run("cwru", ["CWRU 12k DE"], recipe=("seed=1",))
    assert merge(mfpt, other) == other and "another recipe" in capsys.readouterr().err


def test_dev_sets_means_over_the_five_sets(load_script):
    """The figures a choice is judged by: mean accuracy and mean recall per class over the five development
    sets, on all windows and with the label-consistent subsets in place, and the worst set's false alarms."""
    dev = load_script("experiments/dev_sets")
    assert len(dev.DEV_SETS) == 5 and "HIT-SM MFS" in dev.DEV_SETS

    def row(name, acc, rec, fa):
        return {"set": name, "accuracy": acc, "balanced_accuracy": rec, "false_alarm_rate": fa}

    rows = [row("CWRU 12k DE", 0.8, 0.7, 0.1), row("CWRU 12k DE label-consistent", 1.0, 0.9, 0.1),
            row("CWRU 48k DE", 0.6, 0.5, 0.2), row("CWRU 48k DE label-consistent", 0.9, 0.8, 0.2),
            row("CWRU 12k FE", 0.7, 0.6, 0.4), row("MFPT", 0.9, 0.9, None), row("HIT-SM MFS", 0.5, 0.5, 0.3)]
    lines = dev.development_means(rows)
    assert len(lines) == 2
    all_w, lc = lines
    assert f"{(0.8 + 0.6 + 0.7 + 0.9 + 0.5) / 5:9.3f} {'':9s} {(0.7 + 0.5 + 0.6 + 0.9 + 0.5) / 5:9.3f}" in all_w
    assert f"{(1.0 + 0.9 + 0.7 + 0.9 + 0.5) / 5:9.3f} {'':9s} {(0.9 + 0.8 + 0.6 + 0.9 + 0.5) / 5:9.3f}" in lc
    assert "   0.400 (the false-alarm figure: the worst set's)" in all_w
    assert dev.development_means(rows[:-1]) == []  # a set missing: no mean


def test_dev_sets_targets_table_marks_each_figure_met_or_short(load_script, tmp_path, capsys):
    """--targets: every target of TARGETS against each summary given, at-least and at-most bounds both ways, the
    five-set mean, the size tau of one class, a set absent ('-'), and the count of targets met per column."""
    dev = load_script("experiments/dev_sets")

    def row(name, **kw):
        return {"set": name, "accuracy": 0.5, "balanced_accuracy": 0.5, **kw}

    rows = [row("CWRU 12k DE", false_alarm_rate=0.0, healthy_recall=1.0, balanced_accuracy=0.9,
                label_consistent={"balanced_ceiling": 0.8}),
            row("CWRU 12k DE label-consistent", accuracy=0.995),
            row("CWRU 48k DE", false_alarm_rate=0.06, label_consistent={"balanced_ceiling": 0.9}),
            row("CWRU 12k FE", label_consistent={"balanced_ceiling": 0.8}),
            row("MFPT", accuracy=0.97, balanced_accuracy=1.0),
            row("HIT-SM MFS", accuracy=0.98, size_mae_mm=0.31, size_kendall_tau={"outer_race": 0.8, "inner_race": 0.1})]
    first, second = tmp_path / "dev_sets-a.json", tmp_path / "dev_sets-b.json"
    first.write_text(json.dumps({"rows": rows}))
    second.write_text(json.dumps({"rows": rows[:1]}))
    assert dev.main(["--targets", str(first), str(second)]) == 0
    out = capsys.readouterr().out.splitlines()
    lines = {line.split(" | ")[0].removeprefix("| "): line.split(" | ")[1:] for line in out}
    assert lines["CWRU 12k DE: false alarms <= 0.05"] == ["0.000 met", "0.000 met |"]
    assert lines["CWRU 48k DE: false alarms <= 0.05"] == ["0.060 short", "- |"]
    assert lines["CWRU 12k DE label-consistent: accuracy >= 0.99"] == ["0.995 met", "- |"]
    assert lines["MFPT: accuracy >= 0.97"][0] == "0.970 met"  # the bound itself is met
    assert lines["HIT-SM MFS: size tau, outer race >= 0.8"][0] == "0.800 met"
    assert lines["HIT-SM MFS: size tau, inner race >= 0.8"][0] == "0.100 short"
    assert lines["HIT-SM MFS: size MAE [mm] <= 0.3"][0] == "0.310 short"
    assert lines["the five sets: mean balanced accuracy >= 0.95"] == [f"{(0.9 + 0.5 + 0.5 + 1.0 + 0.5) / 5:.3f} short",
                                                                     "- |"]
    # met in the first column: DE false alarms and healthy recall, DE label-consistent, MFPT, HIT accuracy, tau OR
    assert lines[f"targets met (of {len(dev.TARGETS)})"] == ["6", "2 |"]
    # the labels' ceiling on that mean: the three CWRU sets' own, 1 for MFPT and HIT-SM (no subset); a summary
    # with a set missing has none
    ceiling = "the five sets: mean balanced accuracy's ceiling (labels their spectra contradict all missed)"
    assert lines[ceiling] == [f"{(0.8 + 0.9 + 0.8 + 1 + 1) / 5:.3f}", "- |"]
    # a summary that holds the counts: the false-alarm cell gives them and the exact interval
    rows[2] |= {"n_false_alarms": 2, "n_healthy_windows": 30, "false_alarm_interval": [0.008, 0.221]}
    first.write_text(json.dumps({"rows": rows}))
    assert dev.main(["--targets", str(first)]) == 0
    assert "| CWRU 48k DE: false alarms <= 0.05 | 0.060 short (2 of 30; 95 % 0.008-0.221) |" in capsys.readouterr().out
    rows[2]["label_consistent"] = {}  # a summary from before the figure: none either
    first.write_text(json.dumps({"rows": rows}))
    assert dev.main(["--targets", str(first)]) == 0
    assert f"| {ceiling} | - |" in capsys.readouterr().out
    with pytest.raises(SystemExit):
        dev.main(["--targets", str(tmp_path / "missing.json")])


def test_rescoring_under_another_decision_keeps_the_default_reports(load_script, tmp_path, monkeypatch):
    """--rescore --healthy-prior P (or --uncalibrated) writes its reports beside the run's default ones, named by the
    decision, so the default reports (and the figures read from them) stay as they were."""
    import training.benchmark

    dev = load_script("experiments/dev_sets")
    (tmp_path / "summary-run-x.json").write_text(json.dumps({"synthetic_test_accuracy": 0.9}))
    seen = []

    def fake_benchmark(model, spec, report, **kw):
        seen.append((report.name, kw["healthy_prior"], kw["calibrated"]))
        return {"accuracy": 0.5, "macro_f1": 0.5, "baseline_envelope_accuracy": 0.4, "n_windows": 10,
                "n_recordings": 2, "per_class_recall": {"outer_race": 0.5, "inner_race": 0.5}}

    monkeypatch.setattr(training.benchmark, "benchmark", fake_benchmark)
    spec = "manifest:datasets/real/mfpt_manifest.csv"
    s = dev.rescore(tmp_path, "run-x", [spec], 0.5)
    assert seen[-1] == ("report-1-mfpt_manifest-run-x", 0.5, True)
    assert s["rows"][0]["report"].endswith("report-1-mfpt_manifest-run-x") and s["synthetic_test_accuracy"] == 0.9
    dev.rescore(tmp_path, "run-x", [spec], 0.6, decision_tag="-prior-0.6")
    assert seen[-1] == ("report-1-mfpt_manifest-run-x-prior-0.6", 0.6, True)
    dev.rescore(tmp_path, "run-x", [spec], 0.5, calibrated=False, decision_tag="-uncalibrated")
    assert seen[-1] == ("report-1-mfpt_manifest-run-x-uncalibrated", 0.5, False)
