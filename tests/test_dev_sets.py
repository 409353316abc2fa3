"""``scripts/experiments/dev_sets.py``: the summary over the development sets and its means."""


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
