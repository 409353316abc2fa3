"""``training.model``: the 1D-CNN's output shapes and its normalisation."""

import dataclasses

import pytest
import torch

from training.model import MODEL_PRESETS, WDCNN

torch.set_num_threads(2)


@pytest.mark.parametrize(("rep", "length"), [("raw", 2048), ("envelope_order", 512), ("raw", 512)])
def test_model_shapes(rep, length):
    model = WDCNN(MODEL_PRESETS[rep]).eval()
    logits, size = model(torch.zeros(5, 1, length))
    assert logits.shape == (5, 4) and size.shape == (5,)


def test_group_norm_normalises_each_window_by_itself():
    """model.norm: group: no batch norm left, and a window's output (even in training mode) does not depend on the
    other windows of its batch, as it does under batch norm; an unknown norm is a clear error."""
    import torch

    from training.model import MODEL_PRESETS, WDCNN
    from training.train import load_config

    torch.manual_seed(0)
    x = torch.randn(6, 1, 512)
    out = {}
    for norm in ("batch", "group"):
        model = WDCNN(dataclasses.replace(MODEL_PRESETS["envelope_order"], norm=norm, dropout=0.0)).train()
        has_bn = any(isinstance(m, torch.nn.modules.batchnorm._BatchNorm) for m in model.modules())
        assert has_bn == (norm == "batch")
        with torch.no_grad():
            alone = model(x[:2])[0]
            shared = model(torch.cat([x[:2], 5 * x[2:] + 3]))[0][:2]
        out[norm] = float((alone - shared).abs().max())
    assert out["group"] < 1e-5 < out["batch"]
    with pytest.raises(ValueError, match="config.model.norm: must be one of batch, group"):
        load_config(None, {"data": "x", "out": "y", "model": {"norm": "layer"}})
