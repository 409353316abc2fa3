"""``acbb_sim.cli.plotting``: ``acbb plot`` and the figure of ``acbb simulate --plot``."""

import numpy as np
import pyarrow.parquet as pq

from acbb_sim.cli.acbb import main


def test_acbb_plot_writes_a_png(small, tmp_path, capsys, monkeypatch):
    import matplotlib

    out, _ = small
    sid = pq.read_table(out / "data", columns=["sample_id"]).column("sample_id").to_pylist()[0]

    def no_switch(*args, **kwargs):  # plotting a file must not switch the caller's backend
        raise AssertionError("matplotlib.use called")

    monkeypatch.setattr(matplotlib, "use", no_switch)
    png = tmp_path / "row.png"
    assert main(["plot", "--data", str(out), "--sample-id", str(sid), "--out", str(png)]) == 0
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert f"sample {sid}" in capsys.readouterr().out
    assert main(["plot", "--data", str(out), "--sample-id", "99999", "--out", str(tmp_path / "x.png")]) == 2
    assert "no row with sample_id 99999" in capsys.readouterr().err


def test_healthy_spectrum_is_not_clipped_flat(monkeypatch, tmp_path, qin):
    from matplotlib.figure import Figure

    from acbb_sim.cli.plotting import plot_signal
    from acbb_sim.dataset.simulate import SimulationConfig, simulate

    # all balls loaded (axial preload): ~1e-11 m/s^2 of varying compliance (README, "Known limitations")
    row = simulate(SimulationConfig(bearing=qin, speed_rpm=10000, radial_load_n=500, axial_load_n=500,
                                    fault="healthy", duration_s=0.01, fs_hz=51200, seed=1))
    assert np.std(row["accel_y_m_s2"]) < 1e-6  # a noiseless healthy row: tiny lines, the case that was flat
    figures = []
    monkeypatch.setattr(Figure, "savefig", lambda self, *a, **k: figures.append(self))
    plot_signal(row, tmp_path / "h.png")
    (fig,) = figures
    y = fig.axes[1].lines[0].get_ydata()
    assert y.max() / y.min() > 1e3  # the spectrum keeps its shape down to its own floor
    legend = fig.axes[2].get_legend()
    assert legend is not None and legend.get_bbox_to_anchor().x0 >= fig.axes[2].bbox.x1 - 1  # beside the axes


def test_the_envelope_plot_marks_the_rows_own_line_and_its_sidebands():
    from acbb_sim.cli.plotting import envelope_marks

    row = {"fault": "inner_race", "bpfo_hz": 107.0, "bpfi_hz": 162.0, "bsf_hz": 70.0, "ftf_hz": 12.0,
           "shaft_hz": 30.0}
    marks = envelope_marks(row, fmax=400.0, n_harmonics=3)
    own = sorted(m["f"] for m in marks if m["kind"] == "own")
    side = sorted(m["f"] for m in marks if m["kind"] == "sideband")
    assert own == [162.0, 324.0]  # 486 Hz is beyond fmax
    assert side == [132.0, 192.0, 294.0, 354.0]  # BPFI harmonics +- the shaft rate
    assert {m["f"] for m in marks if m["kind"] == "other"} == {107.0, 214.0, 321.0, 140.0, 280.0}
    assert [m["label"] for m in marks if m["kind"] == "sideband" and m["label"]] == ["BPFI +- shaft"]
    ball = envelope_marks({**row, "fault": "ball"}, fmax=400.0)
    assert sorted(m["f"] for m in ball if m["kind"] == "sideband") == [128.0, 152.0, 268.0, 292.0]  # 2xBSF +- FTF
    outer = envelope_marks({**row, "fault": "outer_race"}, fmax=400.0)
    assert not [m for m in outer if m["kind"] == "sideband"]  # a still defect: no modulation sidebands
    healthy = envelope_marks({**row, "fault": "healthy"}, fmax=400.0)
    assert not [m for m in healthy if m["kind"] in ("own", "sideband")]
