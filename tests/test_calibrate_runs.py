"""``scripts/experiments/calibrate_runs.py``: the temperature it stores is the one training stores."""

import pytest


def test_calibrate_runs_writes_what_training_writes(tiny_model, tmp_path, load_script, capsys):
    import torch

    cal = load_script("experiments/calibrate_runs")
    ckpt = torch.load(tiny_model, weights_only=True)
    old = tmp_path / "old" / "model.pt"
    old.parent.mkdir()
    torch.save({k: v for k, v in ckpt.items() if k != "temperature"}, old)  # as written before calibration
    assert cal.main([str(old.parent)]) == 0
    assert torch.load(old, weights_only=True)["temperature"] == pytest.approx(ckpt["temperature"], rel=1e-6)
    assert "temperature" in capsys.readouterr().out
    assert cal.main([str(old.parent)]) == 0  # stored already: left alone
    assert "left as it is" in capsys.readouterr().out
    assert not list(old.parent.glob("*.tmp"))
    assert cal.main([str(tmp_path / "nowhere")]) == 2
