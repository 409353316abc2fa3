import numpy as np
import pyarrow.parquet as pq
import pytest

from acbb_sim.cli.acbb import main


def test_simulate_writes_row_and_plot(tmp_path, capsys):
    out = tmp_path / "s.parquet"
    png = tmp_path / "s.png"
    rc = main(["simulate", "--preset", "qin2020", "--speed-rpm", "10000", "--radial-load-n", "500",
               "--axial-load-n", "500", "--fault", "outer_race", "--defect-length-mm", "0.3", "--duration-s", "0.02",
               "--fs-hz", "51200", "--snr-db", "20", "--seed", "4", "--out", str(out), "--plot", str(png)])
    assert rc == 0
    t = pq.read_table(out)
    assert t.num_rows == 1
    row = t.to_pylist()[0]
    for col in ("accel_y_m_s2", "accel_x_m_s2", "fs_hz", "fault", "defect_length_mm", "speed_rpm", "radial_load_n",
                "axial_load_n", "bearing", "seed", "bpfo_hz", "bpfi_hz", "bsf_hz", "ftf_hz", "shaft_hz"):
        assert col in row
    assert str(t.schema.field("accel_y_m_s2").type) == "list<element: float>"
    assert len(row["accel_y_m_s2"]) == 1024
    # Jones-Harris quasi-static cage speed, Table 1 at 10 000 rpm (independent solve)
    assert row["bpfo_hz"] == pytest.approx(1363.5, abs=0.5)
    assert png.stat().st_size > 10_000
    assert not list(tmp_path.glob(".*tmp*"))  # atomic write leaves no temporary file
    assert np.isfinite(row["accel_y_m_s2"]).all()


@pytest.mark.parametrize(("extra", "match"), [
    (["--fault", "cage"], "fault"),
    (["--fault", "outer_race"], "defect_length_mm"),
    (["--fault", "healthy", "--out", "x.csv"], "parquet"),
    (["--fault", "healthy", "--fs-hz", "-5"], "fs-hz"),
    (["--fault", "ball", "--defect-length-mm", "0.3", "--ball-track-fraction", "0"], "ball_track_fraction"),
    (["--fault", "ball", "--defect-length-mm", "0.3", "--ball-track-memory", "-1"], "ball_track_memory"),
    (["--fault", "healthy", "--noise-rms", "1", "--noise-structural", "2"], "noise_structural"),
])
def test_simulate_bad_input(tmp_path, capsys, extra, match):
    argv = ["simulate", "--preset", "qin2020", "--speed-rpm", "10000", "--radial-load-n", "500", "--axial-load-n",
            "500", "--duration-s", "0.01", "--fs-hz", "51200", "--out", str(tmp_path / "a.parquet")]
    # later flags override earlier ones in argparse
    assert main(argv + extra) != 0
    err = capsys.readouterr().err
    assert match in err and len(err.strip().splitlines()) == 1
    assert not (tmp_path / "a.parquet").exists()


def test_simulate_ball_track_fraction_reaches_the_row(tmp_path):
    out = tmp_path / "b.parquet"
    rc = main(["simulate", "--preset", "skf6205", "--speed-rpm", "1797", "--radial-load-n", "300", "--axial-load-n",
               "0", "--fault", "ball", "--defect-length-mm", "0.356", "--duration-s", "0.05", "--fs-hz", "12000",
               "--ball-track-fraction", "0.4", "--ball-track-memory", "3", "--out", str(out)])
    assert rc == 0
    assert pq.read_table(out).to_pylist()[0]["ball_track_fraction"] == pytest.approx(0.4)


def test_simulate_structural_floor_reaches_the_row(tmp_path):
    out = tmp_path / "s.parquet"
    rc = main(["simulate", "--preset", "skf6205", "--speed-rpm", "1797", "--radial-load-n", "300", "--axial-load-n",
               "0", "--fault", "healthy", "--duration-s", "0.05", "--fs-hz", "12000", "--random-transfer-path",
               "--noise-rms", "2", "--noise-structural", "0.6", "--out", str(out)])
    assert rc == 0
    row = pq.read_table(out).to_pylist()[0]
    assert row["noise_structural"] == pytest.approx(0.6) and row["noise_rms_m_s2"] == pytest.approx(2.0)
    assert np.std(row["accel_y_m_s2"]) == pytest.approx(2.0, rel=0.05)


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
