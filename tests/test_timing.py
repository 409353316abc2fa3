"""``acbb_sim.dataset.timing``: the dry run's estimate from timed samples of the plan, its accounting checked against a
simulator whose cost is known (a fake clock), and its figures on a real tiny plan."""

import pytest

from acbb_sim.dataset import timing as timing_module
from acbb_sim.dataset.grid import load_grid
from acbb_sim.dataset.plan import make_plan
from acbb_sim.dataset.timing import timed_estimate

GRID = ("schema_version: 1\ndataset_id: tiny-timing\nseed: 3\nbearing: skf6205\nmodel: original\n"
        "signal: {fs_hz: 12000, duration_s: 0.1}\n"
        "grid: {speed_rpm: [1730, 1797], radial_load_n: [300], axial_load_n: [0],"
        " fault: [healthy, outer_race, inner_race, ball], defect_length_mm: [0.356]}\n"
        "samples_per_condition: 3\nnoise: {snr_db: 10, rms_m_s2: 1.0}\n"
        "splits: {fractions: {train: 0.34, validation: 0.33, test: 0.33}}\n")


@pytest.fixture
def plan(tmp_path):
    (tmp_path / "g.yaml").write_text(GRID)
    return make_plan(load_grid(tmp_path / "g.yaml"))


def test_the_estimate_adds_up_what_the_probes_took(plan, monkeypatch):
    """A fake simulator that takes 0.1 s per healthy sample, 0.2 s per faulty one and 0.5 s more on the first sample
    of a (speed, loads): the estimate is the plan's samples at their class's time plus the one-off cost per
    distinct (speed, loads), divided by the workers' speed-up, plus the writing of every row."""
    import acbb_sim.dataset.generate
    import acbb_sim.dataset.simulate

    now = [0.0]
    seen = set()

    def fake(configs, parallel=False):
        for c in configs:
            op = (c.speed_rpm, c.radial_load_n, c.axial_load_n)
            now[0] += (0.1 if c.fault == "healthy" else 0.2) + (0.5 if op not in seen else 0.0)
            seen.add(op)
        return [{} for _ in configs]

    monkeypatch.setattr(acbb_sim.dataset.simulate, "simulate_batch", fake)
    monkeypatch.setattr(acbb_sim.dataset.generate, "_integrator_cached", lambda: True)
    # the machine's speed-up of two workers and the Parquet writing per row, as if measured: 1.5x, 10 ms
    monkeypatch.setattr(timing_module, "_speedup_and_write", lambda grid, again, usable, clock: (1.5, 0.01))
    e = timed_estimate(plan, n_jobs=2, cores=2, clock=lambda: now[0])
    n = {f: sum(c.fault == f for c in plan.conditions) * 3 for f in ("healthy", "outer_race", "inner_race", "ball")}
    assert e["per_sample_s"] == pytest.approx({"healthy": 0.1, "outer_race": 0.2, "inner_race": 0.2, "ball": 0.2})
    # the probes of the first class met a new (speed, loads) once; the others found it seen: one-off 0.5 / 4 classes
    assert e["per_condition_s"] == pytest.approx(0.5 / 4)
    cpu = 0.1 * n["healthy"] + 0.2 * (n["outer_race"] + n["inner_race"] + n["ball"]) + 0.5 / 4 * 2  # 2 speeds
    assert e["cpu_s"] == pytest.approx(cpu)
    assert e["wall_s"] == pytest.approx(cpu / 1.5 + 0.01 * plan.n_samples)
    seen.clear()  # more workers than cores add nothing; loky workers each build their own tables
    from acbb_sim.dataset.generate import AUTO_THREADS_MAX

    many = timed_estimate(plan, n_jobs=AUTO_THREADS_MAX + 1, cores=2, clock=lambda: now[0])
    assert many["cpu_s"] == pytest.approx(cpu + 0.5 / 4 * 2 * AUTO_THREADS_MAX)
    assert many["wall_s"] == pytest.approx(many["cpu_s"] / 1.5 + 0.01 * plan.n_samples)


def test_real_probes_of_a_tiny_plan(plan):
    e = timed_estimate(plan, n_jobs=2, cores=2)
    assert 1.0 <= e["speedup"] <= 2.0 and 0 < e["write_s"] < 1.0  # two threads at most twice one; ms per row
    e = timed_estimate(plan, n_jobs=1)
    assert e["speedup"] == 1.0
    assert e["probes"] == 8 and set(e["per_sample_s"]) == {"healthy", "outer_race", "inner_race", "ball"}
    assert all(0 < t < 30 for t in e["per_sample_s"].values())
    assert e["wall_s"] >= sum(e["per_sample_s"].values())  # 24 samples cost more than one of each class
