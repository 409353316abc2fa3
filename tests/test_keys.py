"""The ``acbb train`` key table (training.keys): one declaration per key, from which the config, its checks, the
--set parser, default.yaml and the docs table come."""

import dataclasses
import json
import subprocess
import sys
from pathlib import Path

import pytest
import yaml

from training.keys import TRAIN_KEYS, TrainConfig, check_value, resolve, train_key
from training.train import load_config

ROOT = Path(__file__).resolve().parents[1]

# The resolved default config as the trainer stored it in every checkpoint (``asdict(cfg)``) before the key table,
# in its order: a model trained then loads and scores the same only while these keys, values and types stay.
DEFAULTS = {
    "data": "", "out": "", "representation": "envelope_order", "window_revolutions": 5.0, "train_overlap": 0.5,
    "samples_per_revolution": 512, "window_length": 2048, "train_hop": 1024, "channels": ("accel_y_m_s2",),
    "max_order": 32.0, "n_orders": 512, "envelope_band": (0.15, 0.45), "amplitude_input": False,
    "envelope_log": True, "envelope_whiten": ("none", "whitened"), "epochs": 12, "batch_size": 64, "lr": 0.003,
    "weight_decay": 0.01, "warmup_steps": 50, "patience": 6, "select_on": "total", "balance_classes": True,
    "size_loss_weight": 1.0, "noise_std": 0.0, "gain": 0.0, "max_shift": 0, "speed_error": 0.0, "order_masks": 0,
    "order_mask_width": 1.0, "label_smoothing": 0.0, "mixup": 0.0, "average_from": 3, "train_splits": ("train",),
    "shuffle_buffer": 4096, "cache_mb": 1024, "num_workers": 0, "threads": 2, "device": "auto", "seed": 0,
    "baseline": True, "model": {},
}


def _typed_items(d: dict) -> list:
    return [(k, type(v).__name__, v) for k, v in d.items()]


def test_the_dataclass_is_the_table():
    """One key per TrainConfig field, in field order, each with its help; the config is frozen; the defaults (and
    the checkpoint's config of a default run) are the ones trained before the table, value, type and order."""
    fields = dataclasses.fields(TrainConfig)
    assert [k.name for k in TRAIN_KEYS] == [f.name for f in fields]
    assert all(k.help and k.annotation == f.type for k, f in zip(TRAIN_KEYS, fields, strict=True))
    cfg = TrainConfig()
    with pytest.raises(dataclasses.FrozenInstanceError):
        cfg.epochs = 3
    for stored in (dataclasses.asdict(cfg), dataclasses.asdict(load_config(None))):
        # keys added since come after (or between) them, each with a default that changes nothing
        assert _typed_items({k: v for k, v in stored.items() if k in DEFAULTS}) == _typed_items(DEFAULTS)
    for k in TRAIN_KEYS:  # every default passes its own declaration unchanged
        assert check_value(k.name, k.default) == k.default, k.name


def test_values_are_typed_as_declared():
    cfg = load_config(None, {"max_order": 16, "lr": 1, "window_revolutions": 3, "channels": ["accel_x_m_s2"],
                             "envelope_band": [0.1, 0.4], "train_splits": ["validation", "train"],
                             "envelope_whiten": ["whitened"]})
    assert cfg.max_order == 16.0 and isinstance(cfg.max_order, float) and cfg.lr == 1.0 and isinstance(cfg.lr, float)
    assert cfg.window_revolutions == 3.0 and isinstance(cfg.window_revolutions, float)
    assert cfg.channels == ("accel_x_m_s2",) and cfg.envelope_band == (0.1, 0.4)
    assert cfg.train_splits == ("validation", "train") and cfg.envelope_whiten == "whitened"
    assert load_config(None, {"envelope_whiten": ["both", "none"]}).envelope_whiten == ("both", "none")
    assert load_config(None, {"envelope_band": None}).envelope_band is None
    assert load_config(None, {"envelope_band": "kurtogram"}).envelope_band == "kurtogram"
    assert load_config(None, {"window_revolutions": None}).window_revolutions is None
    assert resolve({"epochs": 4}) == dataclasses.replace(TrainConfig(), epochs=4)


@pytest.mark.parametrize(("given", "message"), [
    ({"epochz": 3}, "config.epochz: unknown key (valid: data, out, representation, "),
    ({"lr": "fast"}, "config.lr: expected float (a finite number > 0), got 'fast'"),
    ({"lr": 0.0}, "config.lr: must be a finite number > 0, got 0.0"),
    ({"weight_decay": float("nan")}, "config.weight_decay: must be a finite number >= 0, got nan"),
    ({"epochs": 0}, "config.epochs: must be an integer >= 1, got 0"),
    ({"epochs": 2.0}, "config.epochs: expected int (an integer >= 1), got 2.0"),
    ({"baseline": 0}, "config.baseline: expected bool, got 0"),
    ({"train_overlap": 1.0}, "config.train_overlap: must be in [0, 1), got 1.0"),
    ({"window_revolutions": -1}, "config.window_revolutions: must be a number > 0 or null, got -1"),
    ({"representation": "spec"}, "config.representation: must be one of raw, envelope_order, got 'spec'"),
    ({"device": "gpu"}, "config.device: must be one of auto, cpu, cuda, got 'gpu'"),
    ({"order_masks": -1}, "config.order_masks: must be an integer >= 0, got -1"),
    ({"order_mask_width": 0.0}, "config.order_mask_width: must be a number > 0, got 0.0"),
    ({"channels": "accel_x_m_s2"}, "config.channels: expected list of str, got 'accel_x_m_s2'"),
    ({"model": 3}, "config.model: expected mapping, got 3"),
    ({"envelope_band": [0.45, 0.15]}, 'config.envelope_band: must be [lo, hi] fractions of fs with 0 < lo < hi < '
                                      '0.5, null (the whole band) or "kurtogram", got [0.45, 0.15]'),
    ({"envelope_whiten": ["none", "none"]}, "config.envelope_whiten: must be one of none, whitened, both or a list "
                                            "of them (one network each, no repeats), got ['none', 'none']"),
    ({"average_from": -1}, "config.average_from: must be 0 (early stopping) or an epoch >= 1, got -1"),
    ({"mixup": -1.0}, "config.mixup: must be the Beta parameter > 0, or 0 (off), got -1.0"),
    ({"train_splits": ["train", "test"]}, "config.train_splits: must list train, and validation at most once besides "
                                          "(never test), got ['train', 'test']"),
    ({"order_masks": 2, "representation": "raw"}, "config.order_masks: masks shaft-order spans, so it needs "
                                                  "representation envelope_order"),
    ({"train_splits": ["train", "validation"], "average_from": 0}, "config.train_splits: early stopping "
                                                                   "(average_from 0) selects the epoch"),
    ({"model.depth": 3}, "config.model.depth: unknown key"),
    ({"model": {"norm": "layer"}}, "config.model.norm: must be one of batch, group, got 'layer'"),
])
def test_a_bad_value_names_the_key_and_the_value(given, message):
    with pytest.raises(ValueError) as exc:
        load_config(None, given)
    assert str(exc.value).startswith(message), str(exc.value)


def test_recommended_keys_are_checked_where_training_reads_them(tmp_path):
    """A grid's `training:` section is the dataset layer's to copy, not to check (acbb_sim knows no training keys):
    acbb train checks it against the table when it reads dataset_info.json, acbb sim2real before it generates."""
    from acbb_sim.cli.workflow import sim2real
    from acbb_sim.dataset.grid import grid_from_dict
    from acbb_sim.dataset.validate import GridError

    grid = yaml.safe_load((ROOT / "datasets" / "quick.yaml").read_text())
    assert grid_from_dict(grid | {"training": {"epochz": 1}}).training["epochz"] == 1
    assert grid_from_dict(grid | {"training": {"model": {"dropout": 0.2}}}).training["model"] == {"dropout": 0.2}
    for bad in ([1], {1: 2}):
        with pytest.raises(GridError, match="training"):
            grid_from_dict(grid | {"training": bad})

    d = tmp_path / "ds"
    d.mkdir()
    (d / "dataset_info.json").write_text(json.dumps({"training": {"epochz": 1}}))
    with pytest.raises(ValueError, match=r"dataset_info.json: training.epochz: unknown key \(valid: data, out"):
        load_config(None, {"data": str(d)})
    (d / "dataset_info.json").write_text(json.dumps({"training": {"envelope_band": [0.3, 0.2]}}))
    with pytest.raises(ValueError, match=r"dataset_info.json: training.envelope_band: must be \[lo, hi\]"):
        load_config(None, {"data": str(d)})
    (d / "dataset_info.json").write_text(json.dumps({"training": {"model": {"norm": "batch"}, "n_orders": 256}}))
    assert load_config(None, {"data": str(d), "model.dropout": 0.2}).model == {"norm": "batch", "dropout": 0.2}

    (tmp_path / "g.yaml").write_text(yaml.safe_dump(grid | {"training": {"window_revolutions": 0}}))
    with pytest.raises(ValueError, match=r"g.yaml: training.window_revolutions: must be a number > 0"):
        sim2real(tmp_path / "g.yaml", [f"cwru:{tmp_path}"], tmp_path / "s2r", progress=False)
    assert not (tmp_path / "s2r").exists()  # nothing generated


def test_set_parser_checks_the_key_and_value_against_the_table():
    from acbb_sim.cli.train import key_value

    assert key_value("envelope_band=[0.1, 0.4]") == ("envelope_band", [0.1, 0.4])
    assert key_value("model.dropout=0.2") == ("model.dropout", 0.2)
    assert key_value(" epochs =4") == ("epochs", 4)
    with pytest.raises(ValueError, match=r"config.epochz: unknown key \(valid: data, out, "):
        key_value("epochz=1")
    with pytest.raises(ValueError, match="config.epochs: must be an integer >= 1, got 0"):
        key_value("epochs=0")
    with pytest.raises(ValueError, match="not valid YAML"):
        key_value("lr=[1")


def test_train_flags_take_their_choices_and_defaults_from_the_table():
    from acbb_sim.cli.acbb import build_parser

    sub = next(a for a in build_parser()._actions if a.__class__.__name__ == "_SubParsersAction").choices["train"]
    flags = {a.option_strings[0]: a for a in sub._actions if a.option_strings}
    assert flags["--input"].choices == list(train_key("representation").choices)
    assert flags["--device"].choices == list(train_key("device").choices)
    assert f"[default: {train_key('epochs').default}]" in flags["--epochs"].help
    assert {k.flag for k in TRAIN_KEYS if k.flag} <= set(flags)


def test_the_table_imports_no_torch():
    code = "import sys, training.keys, acbb_sim.cli.train; print('torch' in sys.modules)"
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    assert r.stdout.strip() == "False"


def test_shipped_default_config_is_the_dataclass_default():
    """training/configs/default.yaml documents the defaults: it is what the key table writes (regenerated by
    scripts/readme_tables.py), it lists every key but data and out, and loading it changes nothing."""
    from pathlib import Path

    from training.keys import TRAIN_KEYS, default_yaml

    path = Path(__file__).resolve().parents[1] / "training" / "configs" / "default.yaml"
    assert path.read_text() == default_yaml(), "run python scripts/readme_tables.py"
    assert list(yaml.safe_load(path.read_text())) == [k.name for k in TRAIN_KEYS if k.name not in ("data", "out")]
    assert load_config(path) == load_config(None)
