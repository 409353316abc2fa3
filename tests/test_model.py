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


@pytest.mark.parametrize("length", [1, 2, 7, 129, 512])
def test_pair_max_pool_is_torch_max_pooling_bit_for_bit(length):
    """PairMaxPool against nn.MaxPool1d(2, ceil_mode=True): the same values and the same input gradient, exactly,
    with ties (the gradient goes to the first of equal values), an odd last sample and NaN."""
    from torch import nn

    from training.model import PairMaxPool

    g = torch.Generator().manual_seed(length)
    x = torch.randn(3, 4, length, generator=g).round(decimals=1)  # rounded: many equal neighbours
    if length > 3:
        x[0, 0, 3] = float("nan")
    weights = torch.randn(3, 4, (length + 1) // 2, generator=g)
    grads = []
    for pool in (nn.MaxPool1d(2, ceil_mode=True), PairMaxPool()):
        xi = x.clone().requires_grad_()
        y = pool(xi)
        y.nan_to_num(0.0).mul(weights).sum().backward()
        grads.append((y.detach(), xi.grad))
    (y0, g0), (y1, g1) = grads
    assert y0.shape == y1.shape == (3, 4, (length + 1) // 2)
    assert torch.equal(y0.nan_to_num(-7.0), y1.nan_to_num(-7.0)) and torch.equal(g0, g1)


def test_a_training_step_is_unchanged_by_the_pair_pool():
    """The whole network: parameters after a few AdamW steps are equal, bit for bit, to those of the network with
    torch's max pooling (so every trained figure stands as it was)."""
    from torch import nn

    from training.model import PairMaxPool

    states = []
    for torch_pool in (True, False):
        torch.manual_seed(0)
        model = WDCNN(MODEL_PRESETS["envelope_order"])
        assert sum(isinstance(m, PairMaxPool) for m in model.modules()) == 5
        if torch_pool:
            for block in model.backbone:
                if isinstance(block, nn.Sequential):
                    block[3] = nn.MaxPool1d(2, ceil_mode=True)
        opt = torch.optim.AdamW(model.parameters(), 3e-3)
        g = torch.Generator().manual_seed(1)
        for _ in range(3):
            x, y = torch.randn(16, 1, 512, generator=g), torch.randint(0, 4, (16,), generator=g)
            logits, size = model(x)
            loss = torch.nn.functional.cross_entropy(logits, y) + size.square().mean()
            opt.zero_grad()
            loss.backward()
            opt.step()
        states.append(model.state_dict())
    assert states[0].keys() == states[1].keys()
    assert all(torch.equal(states[0][k], states[1][k]) for k in states[0])
