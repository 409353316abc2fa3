import json
import os
import re
import subprocess
import sys
from pathlib import Path

import pytest
import yaml

from acbb_sim.cli.acbb import main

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


# ----------------------------------------------------------------------------------------------
# acbb --version without the simulator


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
