"""``acbb_sim.cli.train``: the ``acbb train`` and ``acbb evaluate`` commands: their flags and ``--set``, the
help's key list, the 'train' extra, and their errors."""

import dataclasses
import json
import subprocess
import sys

import pytest
import torch
from conftest import one_error_line

from acbb_sim.cli.acbb import build_parser, main


def test_cli_train_evaluate_and_errors(fixture_dataset, tiny_run, tmp_path, capsys):
    from acbb_sim.cli.acbb import main

    run = tmp_path / "cli"
    argv = ["train", "--data", str(fixture_dataset), "--out", str(run), "--epochs", "1", "--seed", "0",
            "--set", "window_length=512", "--set", "train_hop=256", "--set", "batch_size=16", "--set", "baseline=false",
            "--set", "representation=raw", "--set", "window_revolutions=null", "--set", "envelope_log=false",
            "--set", "envelope_band=null"]
    assert main(argv) == 0
    assert "test accuracy" in capsys.readouterr().out
    assert json.loads((run / "metrics.json").read_text())["confusion_matrix"] == tiny_run[1]["confusion_matrix"]
    assert main(["evaluate", "--model", str(run / "model.pt"), "--data", str(fixture_dataset), "--no-baseline"]) == 0
    assert (run / "evaluate" / "metrics.json").is_file()
    ev = json.loads((run / "evaluate" / "metrics.json").read_text())
    assert 0.0 <= ev["test_ece"] <= 1.0 and sum(b[2] for b in ev["test_reliability"]) == ev["test_n_windows"]
    assert (run / "evaluate" / "reliability.png").is_file()
    capsys.readouterr()
    assert main(["train", "--data", str(tmp_path / "nope"), "--out", str(run)]) == 2
    err = capsys.readouterr().err
    assert err.startswith("acbb: error:") and "not a dataset folder" in err and err.count("\n") == 1
    assert main(["train", "--data", str(fixture_dataset), "--out", str(run), "--input", "fft"]) == 2
    assert "invalid choice" in capsys.readouterr().err


def test_invalid_set_yaml_and_absent_cuda(tmp_path, capsys):
    assert main(["train", "--data", str(tmp_path), "--out", str(tmp_path / "run"), "--set", "lr=[1"]) == 2
    one_error_line(capsys, "not valid YAML")
    if torch.cuda.is_available():
        pytest.skip("this machine has CUDA")
    assert main(["train", "--data", str(tmp_path), "--out", str(tmp_path / "run"), "--device", "cuda"]) == 2
    one_error_line(capsys, "no CUDA device")
    assert not (tmp_path / "run").exists()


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


def _subparsers(parser):
    import argparse

    action = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    return action.choices


def test_set_help_lists_every_config_key():
    from acbb_sim.cli.train import config_keys

    train = pytest.importorskip("training.train")
    names = [f.name for f in dataclasses.fields(train.TrainConfig)]
    assert config_keys() == names
    help_text = " ".join(_subparsers(build_parser())["train"].format_help().split())
    assert ", ".join(names) in help_text.replace("- ", "-")


def test_set_wins_over_a_flag_of_the_same_key(tmp_path, monkeypatch):
    """The help's order (defaults <- dataset <- --config <- the flags <- --set): `--epochs 3 --set epochs=5` trains 5
    epochs; a flag alone still counts."""
    import training.train

    seen = []

    def capture(path=None, overrides=None):
        seen.append(dict(overrides))
        raise ValueError("captured")

    monkeypatch.setattr(training.train, "load_config", capture)
    base = ["train", "--data", str(tmp_path), "--out", str(tmp_path / "run")]
    assert main([*base, "--epochs", "3", "--set", "epochs=5"]) == 2
    assert main([*base, "--epochs", "3", "--set", "lr=0.01"]) == 2
    assert seen[0]["epochs"] == 5 and (seen[1]["epochs"], seen[1]["lr"]) == (3, 0.01)
