"""``scripts/experiments/low_order_cue.py``: how well the input's lowest orders tell ball from healthy, per
``slow_am`` bound."""

import numpy as np


def test_low_order_cue_per_class_and_bound(fixture_dataset, capsys, load_script):
    """One line per bound with every class's median and the ball-against-healthy AUC; bound 0 leaves the rows as
    generated; a strong modulation of every row raises the healthy rows' low-order level (its cue grows)."""
    cue = load_script("experiments/low_order_cue")
    assert cue.main(["--data", str(fixture_dataset), "--slow-am", "0", "1.0", "--rows", "4"]) == 0
    out = capsys.readouterr().out.splitlines()
    assert [ln.split(":")[0] for ln in out] == ["slow_am 0", "slow_am 1"]
    for ln in out:
        assert all(f"{c} " in ln for c in ("healthy", "outer_race", "inner_race", "ball"))
        auc = float(ln.split("AUC ")[1].split(" ")[0])
        assert 0.0 <= auc <= 1.0
    import pandas as pd

    rows = pd.concat([pd.read_parquet(f, columns=cue.COLUMNS) for f in (fixture_dataset / "data").glob("train-*")])
    from training.data import WindowSpec
    from training.train import load_config, window_options

    spec = WindowSpec(**window_options(load_config(None)))  # the trainer's default input
    plain, strong = cue.cue_by_class(rows, spec, 0.0, 0), cue.cue_by_class(rows, spec, 1.0, 0)
    assert all(len(plain[c]) == len(strong[c]) > 0 for c in plain)
    assert np.median(strong["healthy"]) > np.median(plain["healthy"]) + 1.0
