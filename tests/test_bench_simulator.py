"""``scripts/bench_simulator.py``: its flags, and the step-rule table on the CWRU case for a few milliseconds of
signal (each rule's error against the fine-step reference)."""

import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(autouse=True)
def _scripts_on_the_path(monkeypatch):
    """The script imports ``_yardstick`` from its own folder, first on ``sys.path`` when it is run."""
    monkeypatch.syspath_prepend(str(ROOT / "scripts"))


def test_help_names_the_durations():
    r = subprocess.run([sys.executable, str(ROOT / "scripts" / "bench_simulator.py"), "--help"], capture_output=True,
                       text=True, cwd=ROOT)
    assert r.returncode == 0, r.stderr
    assert "--t-fast" in r.stdout and "--t-ivp" in r.stdout and "--quick" in r.stdout and "--table-only" in r.stdout
    assert "--process" in r.stdout


def test_rule_table_on_the_cwru_case(load_script):
    from acbb_sim.physics.bearing import get_preset

    bench = load_script("bench_simulator")
    rows = bench.rule_table(get_preset("skf6205"), bench.CWRU, t_fast=0.005, t_err=0.002, ivp_sps=None, n_rep=1)
    assert [r[0] for r in rows] == list(bench.RULES)
    for name, sps, speed_up, ratio, err, steps in rows:
        assert sps > 0 and speed_up > 0 and ratio is None and steps > 0, name
        assert 0 <= err < 0.01, (name, err)  # every rule within 1 % of the fine-step reference (2e-4 here)
    assert rows[0][2] == 1.0  # the speed-up is against the fixed rule itself


def test_process_figure_times_acbb_simulate_against_the_plain_peer(load_script, capsys):
    """One round on a tiny signal: both s/s are positive and the ratio printed is their quotient."""
    import re

    bench = load_script("bench_simulator")
    bench._print_process(t_ivp=0.0005, duration=0.05, n_rep=1)
    out = capsys.readouterr().out
    m = re.search(r"round 1: acbb simulate ([\d.]+) s/s, plain peer ([\d.]+) s/s, ratio (\d+)", out)
    assert m, out
    proc, peer, ratio = float(m.group(1)), float(m.group(2)), int(m.group(3))
    assert proc > 0 and peer > 0
    assert abs(ratio - peer / proc) <= 0.5 + 0.01 * ratio
