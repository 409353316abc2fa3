"""``scripts/experiments/realism_levels.py``: the RMS of noiseless faults grows with speed and sample rate (what
``acbb_sim.dataset.sampling.reference_level_m_s2`` says), here on 0.1 s instead of 0.5 s of signal."""

import dataclasses
import re


def test_fault_levels_grow_with_speed_and_rate(load_script, capsys, monkeypatch):
    levels = load_script("experiments/realism_levels")
    real = levels.SimulationConfig
    monkeypatch.setattr(levels, "SimulationConfig", lambda **kw: dataclasses.replace(real(**kw), duration_s=0.1))
    levels.main()
    lines = capsys.readouterr().out.splitlines()
    rms = {}
    for line in lines:
        m = re.fullmatch(r"fs (\d+) Hz, (\d+) rpm: outer_race ([\d.e+]+), inner_race ([\d.e+]+), ball ([\d.e+]+) "
                         r"m/s\^2 rms", line)
        assert m, line
        rms[int(m.group(1)), int(m.group(2))] = [float(v) for v in m.group(3, 4, 5)]
    assert sorted(rms) == [(12000, 600), (12000, 1200), (12000, 1797), (51200, 600), (51200, 1200), (51200, 1797)]
    for fs in (12000, 51200):  # the outer-race level rises with speed (2026-12-16: 2.2x at 12 kHz, 5.5x at 51.2 kHz)
        assert rms[fs, 600][0] < rms[fs, 1200][0] < rms[fs, 1797][0]
    assert rms[51200, 1797][0] > rms[12000, 1797][0]  # more of the impacts' band at the higher rate
    # and it grows faster there (6x against 2.4x on 0.1 s): no floor fixed in m/s^2 suits both machines
    growth = {fs: rms[fs, 1797][0] / rms[fs, 600][0] for fs in (12000, 51200)}
    assert growth[51200] > 1.5 * growth[12000] > 1.5 * 1.5
