"""``scripts/experiments/occlusion.py``: the spans of the order axis a model's call rests on."""

import numpy as np
from conftest import noise_manifest


def test_occlusion_script_names_the_spans_a_call_rests_on(tiny_model, tmp_path, capsys, load_script):
    """``scripts/experiments/occlusion.py``: per recording of the label, the windows called the class, the low-order
    level, the spans whose occlusion lowers the class's probability most (largest first); per synthetic class its
    level."""
    occ = load_script("experiments/occlusion")
    orders = np.arange(512) / 16.0
    x = np.ones((2, 1, 512))
    x[:, 0, orders < occ.LOW_ORDERS] = 3.0  # the low band 2 over a flat floor (bin 0 left out)
    np.testing.assert_allclose(occ.low_order_level(x, orders), [2.0, 2.0])
    spec = noise_manifest(tmp_path)
    assert occ.main(["--model", str(tiny_model), "--real", spec, "--cls", "ball",
                     "--data", str(tiny_model.parent.parent / "ds")]) == 0
    out = capsys.readouterr().out.splitlines()
    assert out[0].startswith("r0: ") and "called ball, median p(ball) " in out[0] and "low-order level" in out[0]
    assert out[1].startswith("  spans whose occlusion lowers it most: ") and out[1].count(" orders ") == occ.TOP
    drops = [float(part.split(" orders ")[1]) for part in out[1].split(": ", 1)[1].split(", ")]
    assert drops == sorted(drops, reverse=True)
    assert [ln.split(":")[0] for ln in out[2:]] == [f"synthetic {c}" for c in
                                                     ("healthy", "outer_race", "inner_race", "ball")]


def test_occlusion_of_only_the_windows_called_the_class(tiny_model, tmp_path, capsys, load_script):
    """``--called``: the windows called the class are named with their probability and only they are occluded; a
    recording with none called it gets its summary line alone."""
    occ = load_script("experiments/occlusion")
    spec = noise_manifest(tmp_path)
    seen = 0
    for cls in ("healthy", "outer_race", "inner_race", "ball"):
        assert occ.main(["--model", str(tiny_model), "--real", spec, "--cls", cls, "--called"]) == 0
        out = capsys.readouterr().out.splitlines()
        called = int(out[0].split(" windows, ")[1].split(" called ")[0])
        if not called:
            assert len(out) == 1
            continue
        seen += 1
        assert out[1].startswith(f"  windows called {cls}: ") and out[1].count(" (p ") == called
        # each is its window's largest of four class probabilities, so at least a quarter
        assert all(float(w.split("(p ")[1].rstrip(")")) >= 0.25 for w in out[1].split(": ", 1)[1].split(", "))
        assert out[2].startswith("  spans whose occlusion lowers it most: ")
    assert seen >= 1  # the windows are called something
