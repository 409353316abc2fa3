"""Give checkpoints trained before calibration their temperature: what ``acbb train`` now stores.

    python scripts/experiments/calibrate_runs.py RUN [RUN ...] [--data DIR] [--refit]

For every member of each run folder (a ``model.pt``, or the members of an ensemble folder) without a
``temperature``, the temperature is fitted on the validation split of the dataset the member was trained on
(``config.data`` in its checkpoint, or ``--data``) by ``training.evaluate.fit_temperature``, the function the trainer
calls after training, and written into the checkpoint (a temporary file, then a rename). The weights are not
touched, so the checkpoint is then what training the same run today would have written. ``--refit`` fits again a
temperature already there. Prints one line per member: temperature and the class-balanced validation NLL before
and after.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]


def calibrate_checkpoint(path: Path, data_dir=None, refit: bool = False, batch_size: int = 256) -> dict | None:
    """Fit and store the temperature of one checkpoint; returns ``{temperature, nll_before, nll_after}``, or None
    where it has one already and ``refit`` is off."""
    import torch
    from torch.utils.data import DataLoader

    from training.data import Augment, ShardWindows, scan_split
    from training.evaluate import calibrated_nll, fit_temperature, load_checkpoint, predict, window_spec

    model, ckpt = load_checkpoint(path)
    if ckpt.get("temperature") is not None and not refit:
        return None
    data_dir = data_dir or ckpt["config"]["data"]
    spec, labels, norm = window_spec(ckpt), list(ckpt["labels"]), ckpt["normalisation"]
    ds = ShardWindows(scan_split(data_dir, "validation", spec, labels).files, spec, labels, augment=Augment())
    pred = predict(model, DataLoader(ds, batch_size=batch_size), norm["size_mean_mm"], norm["size_std_mm"])
    t = fit_temperature(pred["logits"], pred["y_true"], len(labels))
    raw = torch.load(path, weights_only=True)
    raw["temperature"] = t
    tmp = path.with_name(path.name + ".tmp")
    torch.save(raw, tmp)
    tmp.replace(path)
    return {"temperature": t, "nll_before": calibrated_nll(pred["logits"], pred["y_true"], 1.0, len(labels)),
            "nll_after": calibrated_nll(pred["logits"], pred["y_true"], t, len(labels))}


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("runs", nargs="+", help="run folders or checkpoints")
    p.add_argument("--data", default=None, help="dataset folder [default: the one each checkpoint names]")
    p.add_argument("--refit", action="store_true", help="fit again where a temperature is already stored")
    args = p.parse_args(argv)

    import torch

    from training.evaluate import ensemble_checkpoints

    torch.set_num_threads(2)
    for run in args.runs:
        run = Path(run)
        if not run.exists():
            print(f"calibrate_runs: {run}: no such run folder or checkpoint", file=sys.stderr)
            return 2
        for ckpt in ensemble_checkpoints(run) if run.is_dir() else [run]:
            r = calibrate_checkpoint(Path(ckpt), args.data, args.refit)
            if r is None:
                print(f"{ckpt}: temperature already stored; left as it is (--refit to fit again)")
            else:
                print(f"{ckpt}: temperature {r['temperature']:.3f}, validation NLL (class-balanced) "
                      f"{r['nll_before']:.4f} -> {r['nll_after']:.4f}")
    return 0


if __name__ == "__main__":
    sys.path.insert(0, str(ROOT))
    raise SystemExit(main())
