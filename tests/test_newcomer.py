"""What a newcomer meets first: the dataset card, the shipped grids and the wheel, the help texts, ``acbb plot``,
the documentation's generated tables."""

import dataclasses
import json
import re
import subprocess
import sys
import zipfile
from pathlib import Path

import numpy as np
import pyarrow.parquet as pq
import pytest
import yaml

from acbb_sim import __version__
from acbb_sim.cli.acbb import build_parser, generate_main, main
from acbb_sim.dataset.generate import FAULTS, generate
from acbb_sim.dataset.grid import grid_from_dict, load_grid

ROOT = Path(__file__).resolve().parents[1]

SMALL = {
    "schema_version": 1, "dataset_id": "newcomer", "seed": 7, "bearing": "skf6205", "model": "high_speed",
    "signal": {"fs_hz": 12000, "duration_s": 0.02},
    "grid": {"speed_rpm": [1797], "radial_load_n": [300], "axial_load_n": [0], "fault": ["healthy", "outer_race"],
             "defect_length_mm": [0.178]},
    "samples_per_condition": 2, "shard_size": 2, "noise": {"snr_db": [0, 20], "rms_m_s2": 0.05},
    "transfer_path": {"enabled": True},
    "splits": {"fractions": {"train": 0.5, "test": 0.5}},
}


@pytest.fixture(scope="module")
def small(tmp_path_factory):
    out = tmp_path_factory.mktemp("newcomer") / "ds"
    info = generate(grid_from_dict(SMALL), out, n_jobs=1, progress=False)
    return out, info


def _front_matter(card: str) -> dict:
    assert card.startswith("---\n")
    return yaml.safe_load(card.split("---\n")[1])


def _cells(line: str) -> int:
    """Cells of a Markdown table row: the ``|`` that are not escaped, minus one."""
    return len(re.findall(r"(?<!\\)\|", line)) - 1


def _tables(text: str) -> list[list[str]]:
    tables, cur = [], []
    for line in text.splitlines():
        if line.startswith("|"):
            cur.append(line)
        elif cur:
            tables.append(cur)
            cur = []
    return tables + ([cur] if cur else [])


# ----------------------------------------------------------------------------------------------
# The dataset card


def test_card_front_matter_and_tables_parse(small):
    out, info = small
    card = (out / "README.md").read_text()
    front = _front_matter(card)
    assert front["license"] == "mit"
    assert front["task_categories"] and all(isinstance(t, str) for t in front["task_categories"])
    names = [f["name"] for f in front["dataset_info"]["features"]]
    assert names == pq.read_schema(next((out / "data").glob("*.parquet"))).names  # every column, in order
    tables = _tables(card)
    assert len(tables) >= 2
    for table in tables:  # a stray "|" (the transfer_path row did) breaks a row out of its table
        assert len({_cells(line) for line in table}) == 1, table
    assert "## Uses and limitations" in card and "## License" in card
    assert "Mechanism and Machine Theory" in card and "103627" in card and "@software{acbb_sim" in card


def test_card_types_are_those_of_the_parquet_files(small):
    out, info = small
    schema = pq.read_schema(next((out / "data").glob("*.parquet")))
    rows = {}
    for line in (out / "README.md").read_text().splitlines():
        m = re.match(r"^\| `(\w+)` \| (.*?) \| ", line)
        if m:
            rows[m.group(1)] = m.group(2)
    assert rows == {f.name: str(f.type) for f in schema}
    assert rows["accel_y_m_s2"] == "list<element: float>"
    assert {c["name"]: c["type"] for c in info["schema"]} == rows


def test_card_features_declare_fault_a_class_label(small):
    datasets = pytest.importorskip("datasets")
    out, _ = small
    front = _front_matter((out / "README.md").read_text())
    features = datasets.Features._from_yaml_list(front["dataset_info"]["features"])
    assert isinstance(features["fault"], datasets.ClassLabel)
    assert features["fault"].names == list(FAULTS) == ["healthy", "outer_race", "inner_race", "ball"]
    ds = datasets.load_dataset(str(out))  # the folder as a dataset: the card's features are applied
    assert ds["train"].features["fault"].names == list(FAULTS)
    stored = pq.read_table(out / "data", columns=["sample_id", "fault"]).to_pylist()
    by_id = {r["sample_id"]: FAULTS.index(r["fault"]) for r in stored}
    for split in ds.values():
        for r in split.select_columns(["sample_id", "fault"]):
            assert r["fault"] == by_id[r["sample_id"]]


def test_card_metadata_gives_the_split_sizes_datasets_measures(small, tmp_path):
    """A complete dataset's card lists each split's rows and bytes (``dataset_info.splits``): the rows the shards
    hold, and the bytes Hugging Face ``datasets`` records when it loads them (with its split checks on). A dataset
    still being written gives no sizes."""
    datasets = pytest.importorskip("datasets")
    out, info = small
    splits = _front_matter((out / "README.md").read_text())["dataset_info"]["splits"]
    assert [s["name"] for s in splits] == list(info["splits"])
    rows = {s: pq.read_table(sorted((out / "data").glob(f"{s}-*.parquet"))).num_rows for s in info["splits"]}
    assert {s["name"]: s["num_examples"] for s in splits} == rows
    ds = datasets.load_dataset(str(out), verification_mode="all_checks", cache_dir=str(tmp_path / "hf"))
    for s in splits:  # the loaded info holds what datasets measured, whatever the card said
        assert ds[s["name"]].info.splits[s["name"]].num_bytes == s["num_bytes"] > 0
        assert ds[s["name"]].num_rows == s["num_examples"]
    from acbb_sim.dataset.card import _card
    from acbb_sim.dataset.plan import make_plan

    running = _front_matter(_card(make_plan(grid_from_dict(SMALL)), dict(info, state="running")))
    assert "splits" not in running["dataset_info"] and "features" in running["dataset_info"]


def test_shard_metadata_describes_the_dataset_not_the_shard(small):
    out, info = small
    metas = [pq.read_schema(p).metadata for p in sorted((out / "data").glob("*.parquet"))]
    assert len(metas) >= 2
    dataset = [json.loads(m[b"acbb_dataset"]) for m in metas]
    assert all(d == dataset[0] for d in dataset)  # the same in every shard
    d = dataset[0]
    assert d["dataset_id"] == "newcomer" and d["grid_sha256"] == info["grid_sha256"] and d["license"] == "mit"
    assert d["samples_planned"] == info["progress"]["samples_planned"] and "sample_ids" not in d
    shards = [json.loads(m[b"acbb_shard"]) for m in metas]
    assert sorted(s["file"] for s in shards) == sorted(p.name for p in (out / "data").glob("*.parquet"))


# ----------------------------------------------------------------------------------------------
# Shipped grids and the wheel


def test_shipped_grid_by_name(tmp_path, capsys):
    from acbb_sim.dataset.shipped import grid_names, resolve_grid

    assert {"quick", "cwru", "mfpt", "my_machine"} <= set(grid_names())
    assert resolve_grid("quick") == ROOT / "datasets" / "quick.yaml"
    assert main(["generate", "--grid", "quick", "--out", str(tmp_path / "q"), "--dry-run"]) == 0
    assert "1792 samples" in capsys.readouterr().out
    assert main(["generate", "--grid", "nope", "--out", str(tmp_path / "q"), "--dry-run"]) == 2
    assert "shipped: " in capsys.readouterr().err


def test_grids_lists_and_copies(tmp_path, capsys):
    assert main(["grids"]) == 0
    text = capsys.readouterr().out
    assert "quick" in text and "mfpt_manifest.csv" in text and "default.yaml" in text
    assert main(["grids", "--copy", "mfpt", str(tmp_path)]) == 0  # with the bearing file it names
    assert (tmp_path / "real" / "mfpt_nice.yaml").is_file()
    assert load_grid(tmp_path / "mfpt.yaml").dataset_id == load_grid(ROOT / "datasets" / "mfpt.yaml").dataset_id
    assert main(["grids", "--copy", "mfpt", str(tmp_path)]) == 2  # never replaces a file
    assert "exists" in capsys.readouterr().err


def test_wheel_ships_grids_manifests_and_training_config(tmp_path):
    # ~10 s on two cores (an isolated build environment from the package index)
    r = subprocess.run([sys.executable, "-m", "pip", "wheel", "--no-deps", "-q", str(ROOT), "-w", str(tmp_path)],
                       capture_output=True, text=True, cwd=tmp_path)
    assert r.returncode == 0, r.stderr[-2000:]
    (wheel,) = tmp_path.glob("acbb_sim-*.whl")
    names = set(zipfile.ZipFile(wheel).namelist())
    for grid in (ROOT / "datasets").glob("*.yaml"):
        assert f"acbb_sim/_datasets/{grid.name}" in names
    for f in (ROOT / "datasets" / "real").iterdir():
        assert f"acbb_sim/_datasets/real/{f.name}" in names
    assert "training/configs/default.yaml" in names
    assert any(n.endswith(".dist-info/licenses/LICENSE") for n in names)
    meta = zipfile.ZipFile(wheel).read(next(n for n in names if n.endswith(".dist-info/METADATA"))).decode()
    assert "License-Expression: MIT" in meta
    requires = [line for line in meta.splitlines() if line.startswith("Requires-Dist:")]
    core = [line for line in requires if "extra ==" not in line]
    assert not any(k in line for line in core for k in ("torch", "matplotlib", "dask", "pandas", "scikit-learn"))
    assert any("torch" in line and "extra == \"train\"" in line for line in requires)


# ----------------------------------------------------------------------------------------------
# Imports and extras


def test_generation_imports_no_training_or_plotting_stack():
    code = ("import sys; import acbb_sim.cli.acbb as c, acbb_sim.dataset.generate, acbb_sim.cli.plotting; "
            "c.build_parser(); "
            "print([m for m in ('torch', 'matplotlib', 'dask', 'distributed', 'sklearn', 'pandas') "
            "if m in sys.modules])")
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    assert r.stdout.strip() == "[]"


def test_train_without_torch_names_the_extra(tmp_path):
    code = f"""
import sys
class NoTorch:
    def find_spec(self, name, path=None, target=None):
        if name == "torch" or name.startswith("torch."):
            raise ModuleNotFoundError(f"No module named {{name!r}}", name=name)
sys.meta_path.insert(0, NoTorch())
from acbb_sim.cli import main
sys.exit(main(["train", "--data", {str(tmp_path)!r}, "--out", {str(tmp_path / "run")!r}]))
"""
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert r.returncode == 2 and "Traceback" not in r.stderr
    assert "'train' extra" in r.stderr and "acbb-sim[train]" in r.stderr


# ----------------------------------------------------------------------------------------------
# Help texts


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


def test_version():
    r = subprocess.run([sys.executable, "-m", "acbb_sim.cli", "--version"], capture_output=True, text=True)
    assert r.returncode == 0 and r.stdout.strip() == f"acbb-sim {__version__}"


def test_set_help_lists_every_config_key():
    from acbb_sim.cli.train import config_keys

    train = pytest.importorskip("training.train")
    names = [f.name for f in dataclasses.fields(train.TrainConfig)]
    assert config_keys() == names
    help_text = " ".join(_subparsers(build_parser())["train"].format_help().split())
    assert ", ".join(names) in help_text.replace("- ", "-")


# ----------------------------------------------------------------------------------------------
# Plots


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


# ----------------------------------------------------------------------------------------------
# README


def test_docs_generated_tables_are_up_to_date(load_script):
    # the row schema, the grid keys and the acbb train keys are documented in docs/rows.md, docs/grid.md and
    # docs/cli.md (linked from the README); training/configs/default.yaml is written whole
    mod = load_script("readme_tables")
    assert set(mod.DOCS) == {ROOT / "docs" / "rows.md", ROOT / "docs" / "grid.md", ROOT / "docs" / "cli.md"}
    assert sorted(n for names in mod.DOCS.values() for n in names) == sorted(mod.BLOCKS)
    for path, names in mod.DOCS.items():
        text = path.read_text()
        assert mod.render(text, names, path.name) == text, (
            f"{path.name} is out of date: run python scripts/readme_tables.py")
    assert "| `accel_y_m_s2` |" in (ROOT / "docs" / "rows.md").read_text()
    grid = (ROOT / "docs" / "grid.md").read_text()
    assert "| `transfer_path` |" in grid and "| `noise.floor_rel` |" in grid
    cli = (ROOT / "docs" / "cli.md").read_text()
    assert "| `envelope_band` | [float, float] or str or null | `[0.15, 0.45]` |" in cli
    assert set(mod.FILES) == {ROOT / "training" / "configs" / "default.yaml"}
    for path in mod.FILES:
        assert mod.generated(path, path.read_text()) == path.read_text(), (
            f"{path.name} is out of date: run python scripts/readme_tables.py")
    readme = (ROOT / "README.md").read_text()
    assert "(docs/rows.md)" in readme and "(docs/grid.md)" in readme


def test_readme_keeps_the_ci_test_command():
    first = (ROOT / "README.md").read_text().split("---")[0]
    assert 'pip install torch==2.13.0 && pip install -e ".[dev]" && python -m pytest -q' in first
    ci = (ROOT / ".ci" / "run").read_text()
    assert 'pip install torch==2.13.0 && pip install -e ".[dev]" && python -m pytest -q' in ci
