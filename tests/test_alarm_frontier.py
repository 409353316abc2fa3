"""``scripts/experiments/alarm_frontier.py``: recipes' five-set mean against their false alarms, and the rule's
verdict seed by seed, on hand-made summaries."""

import json

import pytest

SETS = ("CWRU 12k DE", "CWRU 48k DE", "CWRU 12k FE", "MFPT", "HIT-SM MFS")
HEALTHY = {"CWRU 12k DE": 30, "CWRU 48k DE": 30, "CWRU 12k FE": 30, "HIT-SM MFS": 45}


def summary(seed, balanced, alarms, ball=(0.5, 0.6, 0.1), counted=True):
    """A dev_sets summary: ``balanced`` per set (SETS order), ``alarms`` per healthy set (HEALTHY order)."""
    rows, k = [], iter(alarms)
    balls = iter(ball)
    for name, b in zip(SETS, balanced, strict=True):
        row = {"set": name, "balanced_accuracy": b, "accuracy": b}
        if name in HEALTHY:
            n_fa = next(k)
            row["false_alarm_rate"] = n_fa / HEALTHY[name]
            if counted:
                row |= {"n_false_alarms": n_fa, "n_healthy_windows": HEALTHY[name]}
        if name.startswith("CWRU"):
            row["per_class_recall"] = {"healthy": 1.0, "ball": next(balls)}
        rows.append(row)
    return {"set": [f"seed={seed}"] if seed else [], "rows": rows}


def test_points_and_the_rule_seed_by_seed(load_script):
    fr = load_script("experiments/alarm_frontier")
    ref = [fr.summary_point(summary(0, (0.8, 0.9, 0.7, 1.0, 0.95), (1, 1, 0, 2)), {}),
           fr.summary_point(summary(1, (0.8, 0.9, 0.7, 1.0, 0.9), (0, 0, 0, 3)), {})]
    assert ref[0]["mean"] == pytest.approx((0.8 + 0.9 + 0.7 + 1.0 + 0.95) / 5)
    assert ref[0]["alarms_total"] == 4 and ref[1]["alarms"]["HIT-SM MFS"] == 3 and ref[1]["seed"] == 1
    assert ref[0]["ball"] == pytest.approx(0.4)
    # fewer false alarms everywhere and a higher mean on both seeds: kept
    better = [fr.summary_point(summary(0, (0.82, 0.9, 0.7, 1.0, 0.95), (0, 1, 0, 1)), {}),
              fr.summary_point(summary(1, (0.8, 0.92, 0.7, 1.0, 0.9), (0, 0, 0, 2)), {})]
    v = fr.verdict(better, ref)
    assert v["seeds"] == [0, 1] and v["mean_change"] == pytest.approx(0.004) and v["raised"] == [] and v["kept"]
    # a higher mean, but one set's false alarms rise on seed 1 (0 -> 1 at the fan end): not kept, and named
    raised = [fr.summary_point(summary(1, (0.9, 0.9, 0.7, 1.0, 0.9), (0, 0, 1, 0)), {})]
    v = fr.verdict(raised, ref)
    assert v["seeds"] == [1] and not v["kept"] and v["raised"] == ["CWRU 12k FE (seed 1: 0 -> 1)"]
    # no false alarm at all, a lower mean: not kept either
    quiet = [fr.summary_point(summary(0, (0.7, 0.8, 0.7, 1.0, 1.0), (0, 0, 0, 0)), {})]
    assert fr.verdict(quiet, ref)["kept"] is False
    # a seed the reference never ran is not compared
    assert fr.verdict([fr.summary_point(summary(7, (0.9,) * 5, (0, 0, 0, 0)), {})], ref)["kept"] is None
    lines = fr.frontier_table({"ref": ref, "better": better, "raised": raised})
    assert lines[2].startswith("| ref | 0, 1 |") and "(the reference)" in lines[2]
    assert lines[3].endswith("| yes |") and "| 2, 2 | 1, 2 |" in lines[3] and lines[4].endswith("| no |")


def test_counts_of_an_older_summary_come_from_its_rate(load_script):
    fr = load_script("experiments/alarm_frontier")
    old = summary(0, (0.8,) * 5, (1, 0, 2, 3), counted=False)
    assert fr.alarm_counts(old, HEALTHY) == {"CWRU 12k DE": 1, "CWRU 48k DE": 0, "CWRU 12k FE": 2, "HIT-SM MFS": 3}
    with pytest.raises(ValueError, match="CWRU 12k DE"):
        fr.alarm_counts(old, {})
    missing = {"set": [], "rows": [r for r in old["rows"] if r["set"] != "MFPT"]}
    with pytest.raises(ValueError, match="five development sets"):
        fr.summary_point(missing, HEALTHY)


def test_main_prints_the_table_and_draws_the_points(load_script, tmp_path, capsys):
    fr = load_script("experiments/alarm_frontier")
    paths = {}
    for name, s in {"a0": summary(0, (0.8,) * 5, (1, 1, 0, 2)), "a1": summary(1, (0.82,) * 5, (0, 0, 0, 3)),
                    "b0": summary(0, (0.78,) * 5, (0, 0, 0, 0), counted=False)}.items():
        paths[name] = tmp_path / f"dev_sets-{name}.json"
        paths[name].write_text(json.dumps(s))
    png = tmp_path / "frontier.png"
    assert fr.main(["--recipe", "defaults", str(paths["a0"]), str(paths["a1"]), "--recipe", "quiet",
                    str(paths["b0"]), "--plot", str(png)]) == 0
    out = capsys.readouterr().out
    assert "| quiet | 0 | 0.780 | 0 | 0 |" in out and "-0.020 over seeds 0; none raised | no |" in out
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    with pytest.raises(SystemExit):
        fr.main(["--recipe", "twice", str(paths["a0"]), str(paths["a0"])])
    assert "two summaries of one seed" in capsys.readouterr().err
    with pytest.raises(SystemExit):
        fr.main(["--recipe", "empty"])
    assert "no summary given" in capsys.readouterr().err
