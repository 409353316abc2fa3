"""``acbb_sim.cli.acbb``: the ``acbb`` command line. ``acbb bearing``, the help texts and what they promise, the
version and the imports of the command line, ``acbb grids``, ``acbb simulate``, and the errors: one line ``acbb:
error: ...`` (exit 2) whatever the input, a library's error on a damaged file naming the file."""

import json
import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq
import pytest
import yaml
from conftest import one_error_line

from acbb_sim import __version__
from acbb_sim.cli.acbb import build_parser, generate_main, main
from acbb_sim.dataset.grid import load_grid
from acbb_sim.dataset.recordings import read_manifest

ROOT = Path(__file__).resolve().parents[1]


def test_bearing_json_schema(capsys):
    assert main(["bearing", "--preset", "qin2020", "--speed-rpm", "10000", "--json"]) == 0
    rep = json.loads(capsys.readouterr().out)
    assert rep["bearing"] == "qin2020"
    assert set(rep["hertz"]) >= {"k_inner_n_m15", "k_outer_n_m15", "k_total_n_m15"}
    assert set(rep["ring"]) >= {"axial_displacement_m", "radial_displacement_m"}
    for key in ("azimuth_deg", "contact_angle_inner_deg", "contact_angle_outer_deg", "load_inner_n", "load_outer_n"):
        assert len(rep["balls"][key]) == 19
    for key in ("frequencies_hz", "kinematic_frequencies_hz"):
        assert set(rep[key]) >= {"shaft", "ftf", "bpfo", "bpfi", "bsf"}
    # Qin 2020 Table 1 bearing, Fa = Fr = 500 N, 10 000 rpm: BPFO 1363.5 Hz from the Jones-Harris quasi-static cage
    # speed (outer raceway control, signed M_g; independent solve) vs 1360.8 Hz kinematic.
    assert rep["frequencies_hz"]["bpfo"] == pytest.approx(1363.5, abs=0.5)
    assert rep["kinematic_frequencies_hz"]["bpfo"] == pytest.approx(1360.8, abs=0.1)
    assert rep["cage_speed_ratio"] == pytest.approx(0.43058, abs=1e-4)


def test_bearing_table_and_yaml(tmp_path, capsys, skf):
    path = tmp_path / "my.yaml"
    path.write_text(yaml.safe_dump(skf.to_dict()))
    assert main(["bearing", "--bearing", str(path), "--speed-rpm", "1797", "--axial-load-n", "0",
                 "--radial-load-n", "1000"]) == 0
    out = capsys.readouterr().out
    assert "BPFO" in out and "skf6205" in out


@pytest.mark.parametrize("argv", [
    ["bearing"],
    ["bearing", "--preset", "nope"],
    ["bearing", "--preset", "qin2020", "--speed-rpm", "-3"],
    ["bearing", "--preset", "qin2020", "--speed-rpm", "fast"],
    ["bearing", "--bearing", "missing.yaml"],
    ["bearing", "--preset", "qin2020", "--race-control", "inner"],
    ["frobnicate"],
])
def test_bad_arguments_one_line(argv, capsys):
    assert main(argv) != 0
    err = capsys.readouterr().err.strip()
    assert err.startswith("acbb: error:")
    assert len(err.splitlines()) == 1
    assert "Traceback" not in err


def test_console_script_runs():
    r = subprocess.run([sys.executable, "-m", "acbb_sim.cli", "bearing", "--preset", "nope"],
                       capture_output=True, text=True)
    assert r.returncode == 2 and "Traceback" not in r.stderr and "valid presets" in r.stderr


# ----------------------------------------------------------------------------------------------
# What a user of the wheel reads: documents it has, help texts that say what a flag takes


@pytest.mark.parametrize("argv", [
    ["--preset", "qin2020", "--speed-rpm", "10000"],
    ["--preset", "skf6205", "--speed-rpm", "1797", "--axial-load-n", "0", "--radial-load-n", "1000"],
    ["--preset", "qin2020", "--speed-rpm", "10000", "--json"],
])
def test_bearing_cites_only_what_ships(argv, capsys):
    """The notes cite docs/physics.md or the paper, not the development notes outside the package."""
    assert main(["bearing", *argv]) == 0
    out = capsys.readouterr().out
    assert "shared" not in out.lower() and "REFERENCE" not in out and "§" not in out
    assert "note" in out and ("docs/physics.md" in out or "skf6205" in out)


def _subcommands() -> dict:
    import argparse

    from acbb_sim.cli.acbb import build_parser

    return next(a for a in build_parser()._actions if isinstance(a, argparse._SubParsersAction)).choices


def _option_help(parser, flag: str) -> str:
    action = next(a for a in parser._actions if flag in a.option_strings)
    return " ".join(parser._get_formatter()._format_action(action).split())


def test_tones_help_gives_the_form_the_flag_takes():
    from acbb_sim.cli.acbb import build_parser

    text = _option_help(_subcommands()["simulate"], "--tones")
    assert "FREQUENCY_HZ:DEPTH" in text and "JSON" not in text
    example = re.search(r"e\.g\. (\S+)", text).group(1)
    args = build_parser().parse_args(["simulate", "--tones", example, "--out", "x.parquet"])
    assert args.tones == ((45.0, 0.1), (120.0, 0.05))  # the help's example, read as the help says


def test_help_shows_no_untypable_default_and_each_default_once():
    parsers = _subcommands()
    for name, p in parsers.items():
        for a in p._actions:
            if not a.option_strings:
                continue
            text = _option_help(p, a.option_strings[0])
            where = f"acbb {name} {a.option_strings[0]}: {text}"
            assert not re.search(r"\b(null|None)\b", text), where
            assert text.count("[default") <= 1, where
            assert "[default" not in text or f"[{a.default}]" not in text, where
    simulate = parsers["simulate"]
    assert "[default: no noise]" in _option_help(simulate, "--snr-db")
    assert "[default: none]" in _option_help(simulate, "--noise-rms")


UNITS = {"_rpm": "[rpm]", "_hz": "[Hz]", "_s": "[s]", "_mm": "[mm]", "_n": "[N]", "_deg": "[deg]", "_db": "[dB]"}


def _subparsers(parser):
    import argparse

    action = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    return action.choices


def test_every_command_has_a_description_and_units_in_its_help(capsys):
    parsers = dict(_subparsers(build_parser()))
    assert {"generate", "simulate", "bearing", "compare", "train", "evaluate", "benchmark", "sim2real", "grids",
            "plot"} <= set(parsers)
    checked = 0
    for name, p in parsers.items():
        assert p.description, name
        text = p.format_help()
        for a in p._actions:
            for suffix, unit in UNITS.items():
                if a.dest.endswith(suffix):
                    assert unit in (a.help or ""), f"acbb {name} {a.option_strings}: no {unit}"
                    checked += 1
            if a.option_strings and a.default not in (None, False, [], "==SUPPRESS==") and not a.required:
                assert "[default:" in p._get_formatter()._format_action(a), f"acbb {name} {a.option_strings}"
        assert "[rpm]" in text or name not in ("simulate", "bearing")
    assert checked >= 10
    assert "[Hz]" in parsers["simulate"].format_help() and "[s]" in parsers["simulate"].format_help()
    assert "[default: 500.0]" in parsers["bearing"].format_help()


def test_generate_dataset_help_names_itself(capsys):
    with pytest.raises(SystemExit) as exc:
        generate_main(["--help"])
    assert exc.value.code == 0
    out = capsys.readouterr().out
    assert out.startswith("usage: generate-dataset") and "acbb generate" not in out and "[default: auto]" in out


# ----------------------------------------------------------------------------------------------
# acbb --version without the simulator, and the imports of the command line


def test_cli_module_imports_neither_torch_nor_numba():
    code = "import sys, acbb_sim.cli; print('torch' in sys.modules, 'numba' in sys.modules)"
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    assert r.stdout.split() == ["False", "False"]


def test_version_imports_no_simulator():
    from acbb_sim import __version__

    code = ("import sys; from acbb_sim.cli import main; rc = main(['--version']); "
            "print(rc, [m for m in ('numpy', 'scipy', 'numba', 'torch') if m in sys.modules])")
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    assert r.stdout.splitlines() == [f"acbb-sim {__version__}", "0 []"]
    script = Path(sys.executable).with_name("acbb")  # the console script, where pip put it
    cmd = [str(script)] if script.is_file() else [sys.executable, "-m", "acbb_sim.cli"]
    r = subprocess.run([*cmd, "--version"], capture_output=True, text=True)
    assert r.returncode == 0 and r.stdout.strip() == f"acbb-sim {__version__}"


def test_version():
    r = subprocess.run([sys.executable, "-m", "acbb_sim.cli", "--version"], capture_output=True, text=True)
    assert r.returncode == 0 and r.stdout.strip() == f"acbb-sim {__version__}"


def test_generation_imports_no_training_or_plotting_stack():
    code = ("import sys; import acbb_sim.cli.acbb as c, acbb_sim.dataset.generate, acbb_sim.cli.plotting; "
            "c.build_parser(); "
            "print([m for m in ('torch', 'matplotlib', 'dask', 'distributed', 'sklearn', 'pandas') "
            "if m in sys.modules])")
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    assert r.stdout.strip() == "[]"


def test_the_light_commands_import_neither_the_simulator_nor_the_trainer():
    heavy = ("numba", "scipy.signal", "training", "torch", "acbb_sim.dataset.simulate", "acbb_sim.physics.dynamics")
    for argv in (["grids"], ["--help"], []):
        code = (f"import sys; from acbb_sim.cli.acbb import main\ntry: main({argv!r})\nexcept SystemExit: pass\n"
                f"print(sorted(m for m in {heavy!r} if m in sys.modules))")
        r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
        assert r.returncode == 0, r.stderr
        assert r.stdout.strip().splitlines()[-1] == "[]", (argv, r.stdout[-300:])


def test_the_command_list_is_the_same_whichever_command_is_parsed():
    from acbb_sim.cli.commands import COMMANDS

    full = build_parser()
    assert build_parser(["--help"]).format_help() == full.format_help()
    assert build_parser(["grids"]).format_help() == full.format_help()
    assert list(_subparsers(full)) == list(COMMANDS)
    # the one command parsed has all its options; the others are names only
    assert _subparsers(build_parser(["simulate", "--out", "x"]))["simulate"].format_help() \
        == _subparsers(full)["simulate"].format_help()


# ----------------------------------------------------------------------------------------------
# acbb grids


def _listed(out: str) -> dict[str, str]:
    """``acbb grids``' listing -> {grid name: the text shown for it, its wrapped lines joined}."""
    entries, name = {}, None
    for line in out.splitlines():
        if line.startswith("  ") and not line.startswith("   "):
            name, _, text = line.strip().partition(" ")
            entries[name] = text.strip()
        elif line.startswith("   ") and name is not None:
            entries[name] += " " + line.strip()
        else:
            name = None
    return entries


def test_grids_lists_each_grid_by_its_own_line(capsys):
    from acbb_sim.dataset.shipped import grid_names, grid_path

    assert main(["grids"]) == 0
    shown = _listed(capsys.readouterr().out)
    assert sorted(shown) == grid_names()
    assert len(set(shown.values())) == len(shown), shown  # no two grids look alike
    for name, text in shown.items():
        description = " ".join(str(yaml.safe_load(grid_path(name).read_text()).get("description") or "").split())
        assert text.endswith((".", ":")), name  # a whole sentence, not cut short
        assert description.startswith(text) if description else text != "(no description)", name


def test_grids_lists_and_copies(tmp_path, capsys):
    assert main(["grids"]) == 0
    text = capsys.readouterr().out
    assert "quick" in text and "mfpt_manifest.csv" in text and "default.yaml" in text
    assert main(["grids", "--copy", "mfpt", str(tmp_path)]) == 0  # with the bearing file it names
    assert (tmp_path / "real" / "mfpt_nice.yaml").is_file()
    assert load_grid(tmp_path / "mfpt.yaml").dataset_id == load_grid(ROOT / "datasets" / "mfpt.yaml").dataset_id
    assert main(["grids", "--copy", "mfpt", str(tmp_path)]) == 2  # never replaces a file
    assert "exists" in capsys.readouterr().err


def test_grids_copy_into_a_new_folder(tmp_path, capsys):
    from acbb_sim.dataset.grid import load_grid

    dest = tmp_path / "mine" / "grids"
    assert main(["grids", "--copy", "mfpt", f"{dest}{os.sep}"]) == 0  # a trailing separator: a folder, made
    assert (dest / "mfpt.yaml").is_file() and (dest / "real" / "mfpt_nice.yaml").is_file()
    assert str(dest / "mfpt.yaml") in capsys.readouterr().out
    assert load_grid(dest / "mfpt.yaml").bearing.name == load_grid(ROOT / "datasets" / "mfpt.yaml").bearing.name


def test_grids_copy_to_a_missing_folder_names_it_and_writes_nothing(tmp_path, capsys):
    missing = tmp_path / "no" / "such"
    assert main(["grids", "--copy", "quick", str(missing / "quick.yaml")]) == 2
    err = capsys.readouterr().err
    assert err.startswith("acbb: error: --copy:") and err.count("\n") == 1
    assert f"{missing} does not exist" in err
    assert list(tmp_path.iterdir()) == []


def test_grids_copy_carries_the_background_manifest(tmp_path, capsys, monkeypatch):
    from acbb_sim.dataset.grid import load_grid
    from acbb_sim.dataset.recordings import read_manifest
    from acbb_sim.dataset.validate import GridError

    src = ROOT / "datasets" / "cwru_hybrid.yaml"
    assert main(["grids", "--copy", "cwru_hybrid", str(tmp_path)]) == 0
    copy = tmp_path / "cwru_hybrid.yaml"
    assert copy.read_text() == src.read_text()  # comments kept; its manifest: points to the copy beside it
    manifest = yaml.safe_load(src.read_text())["background"]["manifest"]
    out = capsys.readouterr().out
    assert str(tmp_path / manifest) in out
    copied, shipped = read_manifest(tmp_path / manifest), read_manifest(src.parent / manifest)
    # the same rows, still relative to the real-data root (no machine path), and the bearing file beside the copy
    assert copied.root == shipped.root == "data" and copied.comments == shipped.comments
    assert copied.rows == shipped.rows and not any(Path(r["path"]).is_absolute() for r in copied.rows)
    for r in copied.rows:
        bearing = (tmp_path / manifest).parent / r["bearing"]
        assert bearing.is_file() and bearing.read_text() == ((src.parent / manifest).parent / r["bearing"]).read_text()
        assert str(bearing) in out
    try:
        shipped_grid = load_grid(src)
    except GridError as exc:  # the recordings (the real-data root, ACBB_REAL_DATA) are not on this machine
        pytest.skip(str(exc))
    copied_grid = load_grid(copy)
    assert copied_grid.background.manifest == str((tmp_path / manifest).resolve())
    assert [r.sha256 for r in copied_grid.background.recordings] == \
        [r.sha256 for r in shipped_grid.background.recordings]
    # and through --real-dir alone, as a user of the copy runs it
    root = os.environ["ACBB_REAL_DATA"]
    monkeypatch.delenv("ACBB_REAL_DATA")
    assert main(["generate", "--grid", str(copy), "--out", str(tmp_path / "ds"), "--dry-run"]) == 2
    assert "--real-dir" in capsys.readouterr().err
    assert main(["generate", "--grid", str(copy), "--out", str(tmp_path / "ds"), "--dry-run", "--real-dir",
                 root]) == 0


def test_grids_copy_of_a_hybrid_grid_copies_its_manifest_and_the_copy_loads(shipped, tmp_path, capsys):
    dest = tmp_path / "mine"
    assert main(["grids", "--copy", "hy", f"{dest}/"]) == 0
    out = capsys.readouterr().out
    for f in ("hy.yaml", "real/bg.csv", "real/b.yaml"):
        assert (dest / f).is_file() and str(dest / f) in out, f
    assert (dest / "hy.yaml").read_text() == (shipped["data"] / "hy.yaml").read_text()
    copied = read_manifest(dest / "real" / "bg.csv")
    assert copied.root == "data" and copied.rows[0]["path"] == "machine/bg.npy"  # still under the root
    assert copied.comments == ["# shipped background", "# root: data"]
    g = load_grid(dest / "hy.yaml", real_dir=shipped["root"])
    assert g.background.manifest == str((dest / "real" / "bg.csv").resolve())
    assert g.fingerprint() == load_grid(shipped["data"] / "hy.yaml", real_dir=shipped["root"]).fingerprint()
    assert main(["generate", "--grid", str(dest / "hy.yaml"), "--out", str(tmp_path / "ds"), "--dry-run",
                 "--real-dir", str(shipped["root"])]) == 0
    # a manifest relative to itself: its rows become absolute paths of the same files, its bearing file is copied
    mine = tmp_path / "other"
    assert main(["grids", "--copy", "hy_local", f"{mine}/"]) == 0
    local = read_manifest(mine / "real" / "local.csv")
    assert local.rows[0]["path"] == str((shipped["data"] / "real" / "local.npy").resolve())
    assert local.rows[0]["bearing"] == "b.yaml" and (mine / "real" / "b.yaml").is_file()
    assert load_grid(mine / "hy_local.yaml").background.recordings[0].sha256 == \
        load_grid(shipped["data"] / "hy_local.yaml").background.recordings[0].sha256
    assert main(["grids", "--copy", "hy", str(dest)]) == 2  # never replaces a file
    assert "exists" in capsys.readouterr().err


# ----------------------------------------------------------------------------------------------
# acbb simulate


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


def test_simulate_from_row_of_a_hybrid_dataset_takes_real_dir(shipped, tmp_path, capsys):
    from acbb_sim.dataset.generate import generate

    generate(load_grid(shipped["data"] / "hy.yaml", real_dir=shipped["root"]), tmp_path / "ds", n_jobs=1,
             progress=False)
    sample = json.loads((tmp_path / "ds" / "dataset_info.json").read_text())["progress"]["samples_written"] - 1
    spec = f"{tmp_path / 'ds'}:{sample}"
    assert main(["simulate", "--from-row", spec, "--out", str(tmp_path / "one.parquet")]) == 2
    assert "--real-dir" in capsys.readouterr().err
    assert main(["simulate", "--from-row", spec, "--out", str(tmp_path / "one.parquet"),
                 "--real-dir", str(shipped["root"])]) == 0
    assert "identical to the stored row" in capsys.readouterr().out


# ----------------------------------------------------------------------------------------------
# Errors: one line naming the file (a library's error on a damaged file too), never a traceback


TRAIN = {"representation": "raw", "window_length": 256, "train_hop": 128, "epochs": 1, "batch_size": 8,
         "threads": 1, "baseline": False, "window_revolutions": None, "envelope_log": False, "envelope_band": None}
SETS = [f"--set={k}={'null' if v is None else str(v).lower() if isinstance(v, bool) else v}" for k, v in TRAIN.items()]


def _copy(src: Path, dst: Path) -> Path:
    shutil.copytree(src, dst)
    return dst


def _train_shard(folder: Path) -> Path:
    return sorted((folder / "data").glob("train-*.parquet"))[0]


def test_library_errors_name_the_file(tmp_path, capsys):
    import argparse

    import torch

    pq.write_table(pa.table({"x": np.arange(1000.0)}), tmp_path / "t.parquet")
    data = (tmp_path / "t.parquet").read_bytes()
    (tmp_path / "bad.parquet").write_bytes(data[: len(data) // 2])
    torch.save({"w": torch.zeros(1000)}, tmp_path / "m.pt")
    data = (tmp_path / "m.pt").read_bytes()
    (tmp_path / "bad.pt").write_bytes(data[: len(data) // 2])

    def parser(func):
        p = argparse.ArgumentParser(prog="acbb")
        p.set_defaults(func=func)
        return p

    # raised by the libraries themselves, no wrapper on the way: the CLI's own error path names the file
    assert main([], parser=parser(lambda a: pq.read_table(str(tmp_path / "bad.parquet")))) == 2  # ArrowInvalid
    one_error_line(capsys, f"acbb: error: {tmp_path / 'bad.parquet'}: ", "Parquet magic bytes not found")
    assert main([], parser=parser(lambda a: torch.load(tmp_path / "bad.pt", weights_only=True))) == 2  # RuntimeError
    one_error_line(capsys, f"acbb: error: {tmp_path / 'bad.pt'}: ", "PytorchStreamReader failed")
    with pytest.raises(ZeroDivisionError):  # an error that is no library's about a file: a bug, not hidden
        main([], parser=parser(lambda a: 1 / 0))

    # the commands: a damaged checkpoint, a damaged shard of a dataset without checksums (train, plot)
    assert main(["evaluate", "--model", str(tmp_path / "bad.pt"), "--data", str(tmp_path),
                 "--out", str(tmp_path / "ev")]) == 2
    one_error_line(capsys, str(tmp_path / "bad.pt"), "PytorchStreamReader failed")


def test_a_damaged_shard_of_an_old_dataset_is_one_line_naming_it(dataset, tmp_path, capsys):
    d = _copy(dataset, tmp_path / "ds")
    info = json.loads((d / "dataset_info.json").read_text())
    del info["shard_checksums"]
    (d / "dataset_info.json").write_text(json.dumps(info))
    shard = _train_shard(d)
    data = shard.read_bytes()
    shard.write_bytes(data[: len(data) // 2])
    assert main(["train", "--data", str(d), "--out", str(tmp_path / "run"), *SETS]) == 2
    one_error_line(capsys, f"acbb: error: {shard}: ", "rerun generate-dataset")
    assert not (tmp_path / "run").exists()
    pytest.importorskip("matplotlib")
    assert main(["plot", "--data", str(d), "--sample-id", "99", "--out", str(tmp_path / "p.png")]) == 2
    one_error_line(capsys, f"acbb: error: {d / 'data'}/", "Parquet")


SIM = ["simulate", "--preset", "qin2020", "--speed-rpm", "10000", "--radial-load-n", "500", "--axial-load-n", "500",
       "--fault", "healthy", "--duration-s", "0.005", "--fs-hz", "51200"]


def test_compare_on_a_parquet_file_that_is_not_a_simulation(tmp_path, capsys):
    np.save(tmp_path / "real.npy", np.random.default_rng(0).standard_normal(4096))
    pq.write_table(pa.table({"x": [1.0, 2.0]}), tmp_path / "other.parquet")
    assert main(["compare", "--real", str(tmp_path / "real.npy"), "--fs-hz", "12000", "--speed-rpm", "1797",
                 "--sim", str(tmp_path / "other.parquet")]) == 2
    one_error_line(capsys, "not a simulation")


def test_compare_warns_on_another_bearing_and_speed(tmp_path, capsys):
    np.save(tmp_path / "real.npy", np.random.default_rng(0).standard_normal(4096))
    assert main(SIM + ["--out", str(tmp_path / "s.parquet")]) == 0
    capsys.readouterr()
    assert main(["compare", "--real", str(tmp_path / "real.npy"), "--fs-hz", "12000", "--speed-rpm", "1797",
                 "--sim", str(tmp_path / "s.parquet")]) == 0
    err = capsys.readouterr().err
    assert "acbb: warning: --sim row is of bearing 'qin2020'" in err and "10000 rpm" in err


BAD = [
    ["simulate", "--preset", "qin2020"],
    SIM + ["--out", "{tmp}"],
    SIM + ["--out", "{tmp}/afile/x.parquet"],
    SIM + ["--out", "{tmp}/x.parquet", "--speed-rpm", "0"],
    SIM + ["--out", "{tmp}/x.parquet", "--radial-load-n", "0", "--axial-load-n", "0"],
    SIM + ["--out", "{tmp}/x.parquet", "--fault", "inner_race", "--defect-length-mm", "500"],
    ["bearing", "--preset", "skf6205", "--speed-rpm", "1e12"],
    ["bearing", "--preset", "skf6205", "--axial-load-n", "1e7", "--radial-load-n", "0"],
    ["compare", "--real", "{tmp}/nope.mat", "--sim", "{tmp}/nope.parquet"],
    ["compare", "--real", "{tmp}/afile", "--fs-hz", "1000", "--speed-rpm", "100", "--sim", "{tmp}/afile"],
    ["evaluate", "--model", "{tmp}/afile", "--data", "{tmp}"],
    ["evaluate", "--model", "{tmp}/nope.pt", "--data", "{tmp}"],
    ["benchmark", "--model", "{tmp}/afile", "--real", "cwru:{tmp}", "--out", "{tmp}/r"],
    ["benchmark", "--model", "{tmp}", "--real", "cwru:{tmp}", "--out", "{tmp}/r"],
    ["train", "--data", "{tmp}", "--out", "{tmp}/afile/run"],
    ["train", "--data", "{tmp}", "--out", "{tmp}/run", "--set", "model=: :"],
    ["train", "--data", "{tmp}", "--out", "{tmp}/run", "--set", "nokey"],
    ["generate", "--grid", "{tmp}/afile", "--out", "{tmp}/ds"],
    ["generate", "--grid", "{tmp}/nope.yaml", "--out", "{tmp}/ds"],
    ["sim2real", "--grid", "{tmp}/nope.yaml", "--real", "cwru:{tmp}", "--out", "{tmp}/w"],
]


@pytest.mark.parametrize("argv", BAD, ids=[" ".join(a[:1] + a[-2:]) for a in BAD])
def test_no_traceback_for_bad_input(tmp_path, capsys, argv):
    (tmp_path / "afile").write_text("x: [")
    assert main([a.replace("{tmp}", str(tmp_path)) for a in argv]) == 2
    one_error_line(capsys)
    assert not list(tmp_path.glob("**/.*tmp*"))


def _import_interrupted(tmp_path, monkeypatch, name: str) -> tuple[bool, str]:
    """Import a module that gets a Ctrl-C halfway through its own import, then wait up to 5 s: (whether the import
    finished, what ended the wait)."""
    import time

    (tmp_path / f"{name}.py").write_text("import signal, time\nsignal.raise_signal(signal.SIGINT)\n"
                                         "t = time.monotonic()\nwhile time.monotonic() - t < 0.2:\n    pass\n"
                                         "DONE = True\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    ended = "nothing"
    try:
        __import__(name)
        t = time.monotonic()
        while time.monotonic() - t < 5:
            time.sleep(0.01)
    except KeyboardInterrupt:
        ended = "KeyboardInterrupt"
    done = getattr(sys.modules.get(name), "DONE", False)
    sys.modules.pop(name, None)
    return done, ended


def test_a_ctrl_c_during_an_import_waits_for_the_import_then_interrupts(tmp_path, monkeypatch):
    """Python's own handler raises KeyboardInterrupt inside the import (a compiled extension's init turns it into an
    ImportError, which libraries probing optional modules catch: the Ctrl-C was lost); acbb's holds it until the
    import is done, then interrupts."""
    import signal

    from acbb_sim.cli import acbb

    previous = signal.signal(signal.SIGINT, signal.default_int_handler)
    try:
        assert _import_interrupted(tmp_path, monkeypatch, "probe_plain") == (False, "KeyboardInterrupt")
        restore = acbb._handle_termination()
        try:
            assert signal.getsignal(signal.SIGINT) is acbb._interrupt
            assert _import_interrupted(tmp_path, monkeypatch, "probe_held") == (True, "KeyboardInterrupt")
        finally:
            acbb._restore_handlers(restore)
            acbb._DEFERRED.cancel()
        assert signal.getsignal(signal.SIGINT) is signal.default_int_handler
    finally:
        signal.signal(signal.SIGINT, previous)


def _finaliser_interrupted(signum: int) -> str:
    """Send ``signum`` to this process while a ``__del__`` runs (0.2 s of busy work), then wait up to 5 s: what ended
    the wait ("nothing" where the finaliser swallowed the interrupt, as Python does: "Exception ignored in ...")."""
    import os
    import threading
    import time

    class Slow:
        def __del__(self):
            t = time.monotonic()
            while time.monotonic() - t < 0.2:
                pass

    threading.Timer(0.05, os.kill, (os.getpid(), signum)).start()
    try:
        obj = Slow()
        del obj  # the finaliser runs here, and the signal's handler inside it
        t = time.monotonic()
        while time.monotonic() - t < 5:
            time.sleep(0.01)
    except KeyboardInterrupt as exc:
        return type(exc).__name__
    return "nothing"


@pytest.mark.filterwarnings("ignore::pytest.PytestUnraisableExceptionWarning")  # Python's own, dropped: the case
def test_an_interrupt_a_finaliser_swallowed_is_sent_again():
    """A Ctrl-C or SIGTERM that lands while a finaliser runs: Python prints "Exception ignored" and drops it (the run
    went on to its end); under acbb's handlers the unraisable hook sends it again, and it interrupts after the
    finaliser, SIGTERM as Terminated (through its handler again). Other unraisable errors still reach the hook
    that was there before."""
    import signal

    from acbb_sim.cli import acbb

    previous = signal.signal(signal.SIGINT, signal.default_int_handler)
    try:
        assert _finaliser_interrupted(signal.SIGINT) == "nothing"  # Python's own: lost (pytest's hook saw it)
        restore = acbb._handle_termination()
        try:
            assert sys.unraisablehook is acbb._swallowed
            assert _finaliser_interrupted(signal.SIGINT) == "KeyboardInterrupt"
            assert _finaliser_interrupted(signal.SIGTERM) == "Terminated"
            # the hook put _terminate back, so the retry raised through it: it set the clean-up's "ignore" again
            assert signal.getsignal(signal.SIGTERM) is signal.SIG_IGN
            seen, hook = [], acbb._PREVIOUS_UNRAISABLEHOOK
            acbb._PREVIOUS_UNRAISABLEHOOK = seen.append
            try:
                acbb._swallowed(type("U", (), {"exc_value": ValueError("in a finaliser")})())
            finally:
                acbb._PREVIOUS_UNRAISABLEHOOK = hook
            assert len(seen) == 1 and acbb._DEFERRED.timer is None  # passed on, nothing sent
        finally:
            acbb._restore_handlers(restore)
            acbb._DEFERRED.cancel()
        assert sys.unraisablehook is not acbb._swallowed
        assert signal.getsignal(signal.SIGINT) is signal.default_int_handler
    finally:
        signal.signal(signal.SIGINT, previous)


def test_a_reader_that_goes_away_ends_the_command_quietly():
    """``acbb grids | head -1``: the pipe closed under a long listing is no error line and no traceback, and the
    exit status is a shell's for SIGPIPE (141)."""
    code = ("import sys; from acbb_sim.cli.acbb import main\n"
            "sys.stdout.close = lambda: None\n"
            "class Gone:\n"
            "    def write(self, s): raise BrokenPipeError(32, 'Broken pipe')\n"
            "    def flush(self): pass\n"
            "    def fileno(self): return sys.__stdout__.fileno()\n"
            "sys.stdout = Gone()\n"
            "sys.exit(main(['grids']))\n")
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert r.returncode == 141, r.stderr
    assert r.stderr == ""
