"""``scripts/bench_workflow.py``: the per-stage timer and its side-by-side table, on the cheapest command there is
(the stage runs themselves are minutes; the script is run by hand, its figures go to the README)."""

import json

import pytest


def test_run_stage_times_a_command_and_its_stage_lines(load_script, tmp_path):
    bench = load_script("bench_workflow")
    r = bench.run_stage(["grids"], bench.ROOT, tmp_path / "numba")
    assert r["wall_s"] > 0 and r["peak_bytes"] > 10 * 2**20  # a Python process with numpy: tens of MB at least
    assert r["stages"] == {}  # `acbb grids` prints no stage lines
    with pytest.raises(SystemExit, match="no-such-command"):
        bench.run_stage(["no-such-command"], bench.ROOT, tmp_path / "numba")


def test_members_sum_each_networks_seconds_by_stage(load_script, tmp_path):
    bench = load_script("bench_workflow")
    for name, t in (("seed-0-none", 1.0), ("seed-0-whitened", 2.5)):
        (tmp_path / name).mkdir()
        (tmp_path / name / "metrics.json").write_text(json.dumps({"seconds_by_stage": {"baseline": t, "test": 1}}))
    (tmp_path / "metrics.json").write_text(json.dumps({"n_members": 2}))  # the pooled one: no stages
    assert bench._members(tmp_path) == {"baseline": 3.5, "test": 2}


def test_unknown_stage_is_named(load_script, capsys):
    bench = load_script("bench_workflow")
    with pytest.raises(SystemExit):
        bench.main(["--stages", "quick,fast"])
    assert "unknown fast" in capsys.readouterr().err


def test_the_revisions_run_stage_by_stage_in_turn(load_script, tmp_path, monkeypatch, capsys):
    """``--against REV``: REV's cold quick run, this tree's, REV's warm run, this tree's, ... and one table row per
    stage with both. The stage runs are stand-ins (each is minutes); REV's worktree is real."""
    bench = load_script("bench_workflow")
    monkeypatch.setattr(bench, "machine_speed_s", lambda: 1.9)
    order = []

    def run_stage(args, code, numba_cache, stdout=False):
        order.append(("tree" if code == bench.ROOT else "rev", args[0], "--dry-run" in args))
        return {"wall_s": 2.0 if code == bench.ROOT else 3.0, "peak_bytes": 2**30, "stages": {}, "stdout": ""}

    monkeypatch.setattr(bench, "run_stage", run_stage)
    assert bench.main(["--against", "HEAD", "--stages", "quick,train_quick", "--work", str(tmp_path / "w")]) == 0
    cold, dry, warm, train = (("generate", False), ("generate", True), ("generate", False), ("train", False))
    assert order == [("rev", *cold), ("tree", *cold), ("rev", *dry), ("rev", *warm), ("tree", *dry), ("tree", *warm),
                     ("rev", *train), ("tree", *train)]
    out = capsys.readouterr().out
    for row in ("generate quick, cold", "generate quick, warm", "train quick (default pair)"):
        assert f"| {row} |     3.0 s  1.00 GiB |     2.0 s  1.00 GiB | 1.50x |" in out
