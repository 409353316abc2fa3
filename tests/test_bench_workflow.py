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
