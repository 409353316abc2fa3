"""The Python API: the command line's five steps as functions, for a notebook or a script.

    import acbb_sim

    row = acbb_sim.simulate_signal(fault="outer_race", defect_length_mm=0.3, speed_rpm=10000)   # one signal
    info = acbb_sim.generate_dataset("quick", "out/quick")          # a grid (file, shipped name) -> dataset folder
    df = acbb_sim.load_dataset("out/quick", split="train")          # its rows as a pandas DataFrame
    run = acbb_sim.train_model("out/quick", "runs/quick", epochs=2) # acbb train, config keys as keywords
    m = acbb_sim.benchmark_model("runs/quick", "manifest:rec.csv", "reports/quick")   # acbb benchmark

Each function is the command of the same step (``acbb simulate``, ``generate-dataset``, ``acbb train``,
``acbb benchmark``) with the same defaults, checks and files; errors are the same exceptions the commands turn into
one-line messages (``ValueError`` and its subclasses, ``FileNotFoundError``). ``train_model`` and
``benchmark_model`` need the ``train`` extra (torch, scikit-learn). They are re-exported at the package top
(``acbb_sim.simulate_signal`` ...) and imported on first use, so ``import acbb_sim`` stays light.
"""

from __future__ import annotations

from pathlib import Path

__all__ = ["simulate_signal", "generate_dataset", "load_dataset", "train_model", "benchmark_model",
           "diagnose_recordings"]


def simulate_signal(*, bearing="skf6205", speed_rpm: float = 1797.0, radial_load_n: float = 300.0,
                    axial_load_n: float = 0.0, fault: str = "healthy", defect_length_mm: float = 0.0,
                    model: str = "high_speed", duration_s: float = 0.1, fs_hz: float = 51200.0, seed: int = 0,
                    **options) -> dict:
    """Simulate one vibration signal: ``acbb simulate`` as a function.

    Parameters
    ----------
    bearing : str or acbb_sim.physics.bearing.Bearing
        A preset name (``skf6205``, ``qin2020``, ...; ``acbb bearing --list``) or a ``Bearing``.
    speed_rpm, radial_load_n, axial_load_n : float
        Shaft speed [rev/min] and bearing loads [N].
    fault : {"healthy", "outer_race", "inner_race", "ball"}
    defect_length_mm : float
        Defect length along the rolling direction [mm]; > 0 for a fault.
    model : {"high_speed", "original"}
        The paper's high-speed model (quasi-static contact angles) or its constant-angle original.
    duration_s, fs_hz : float
        Recorded length [s] and output sample rate [Hz].
    seed : int
        The sample's seed (every random stream of the simulation derives from it).
    **options
        Any per-sample option of :data:`acbb_sim.dataset.options.OPTIONS` by its ``SimulationConfig`` field name, e.g.
        ``snr_db=10``, ``noise_rms_m_s2=1.0``, ``defect_width_mm=0.2``.

    Returns
    -------
    dict
        The row: ``accel_y_m_s2`` / ``accel_x_m_s2`` (float32 arrays, shape (round(duration_s * fs_hz),) [m/s^2]),
        the labels, the option values, the characteristic frequencies ``bpfo_hz`` ... ``shaft_hz`` [Hz] and
        ``status``, the columns of a dataset row (``acbb_sim.dataset.simulate.ROW_COLUMNS``).
    """
    from acbb_sim.dataset.simulate import SimulationConfig, simulate
    from acbb_sim.physics.bearing import Bearing, get_preset

    b = bearing if isinstance(bearing, Bearing) else get_preset(str(bearing))
    cfg = SimulationConfig(bearing=b, speed_rpm=speed_rpm, radial_load_n=radial_load_n, axial_load_n=axial_load_n,
                           fault=fault, defect_length_mm=defect_length_mm, model=model, duration_s=duration_s,
                           fs_hz=fs_hz, seed=seed, **options)
    return simulate(cfg)


def generate_dataset(grid, out, *, n_jobs: int | None = None, overwrite: bool = False,
                     progress: bool = True, real_dir=None) -> dict:
    """Simulate a grid into a dataset folder: ``generate-dataset --grid GRID --out OUT`` as a function.

    Parameters
    ----------
    grid : str, Path or acbb_sim.dataset.grid.GridConfig
        A grid YAML file, the name of a shipped grid (``acbb grids``: ``quick``, ``cwru``, ``my_machine`` ...), or
        a loaded grid.
    out : str or Path
        The dataset folder; a partial one of the same grid is resumed, a complete one left as it is.
    n_jobs : int, optional
        Workers (default: all usable cores); the data do not depend on it.
    overwrite : bool
        Replace a dataset of another grid in ``out`` (otherwise refused).
    progress : bool
        The progress bar.
    real_dir : str or Path, optional
        The real-data root (``--real-dir``) of a hybrid grid's background manifest relative to it (``# root: data``,
        ``docs/real-data.md``); None: the environment variable ``ACBB_REAL_DATA``.

    Returns
    -------
    dict
        The content of ``out/dataset_info.json``.
    """
    from acbb_sim.dataset.generate import generate
    from acbb_sim.dataset.grid import GridConfig, load_grid
    from acbb_sim.dataset.shipped import resolve_grid

    g = grid if isinstance(grid, GridConfig) else load_grid(resolve_grid(str(grid)), real_dir=real_dir)
    return generate(g, out, n_jobs=n_jobs, overwrite=overwrite, progress=progress)


def load_dataset(folder, split: str | None = None, columns: list[str] | None = None):
    """A dataset folder's rows as a pandas DataFrame, one row per sample.

    Parameters
    ----------
    folder : str or Path
        A dataset folder written by ``generate_dataset`` (``dataset_info.json``, ``data/*.parquet``).
    split : {"train", "validation", "test"}, optional
        One split (default: all, in split then shard order; every row has its ``split`` column).
    columns : list of str, optional
        The columns to read (default: all; the signals ``accel_*`` are the large ones).

    Returns
    -------
    pandas.DataFrame
        Signals as arrays of float32 [m/s^2] per cell; the labels ``fault`` and ``defect_length_mm`` [mm] and every
        column of ``acbb_sim.dataset.simulate.ROW_COLUMNS``.
    """
    import json

    import pandas as pd
    import pyarrow.parquet as pq

    folder = Path(folder)
    info_path = folder / "dataset_info.json"
    if not info_path.is_file():
        raise FileNotFoundError(f"{folder}: not a dataset folder (no dataset_info.json); write one with "
                                f"generate_dataset(grid, {str(folder)!r})")
    info = json.loads(info_path.read_text())
    if info.get("state", "complete") != "complete":
        raise ValueError(f"{folder}: the dataset is not complete (state {info.get('state')!r}); run "
                         f"generate_dataset on it again to finish it")
    splits = [split] if split is not None else [s for s in ("train", "validation", "test")
                                                if list((folder / "data").glob(f"{s}-*.parquet"))]
    if split is not None and split not in ("train", "validation", "test"):
        raise ValueError(f"split: must be train, validation or test, got {split!r}")
    frames = []
    for s in splits:
        files = sorted((folder / "data").glob(f"{s}-*.parquet"))
        if not files:
            raise ValueError(f"{folder}: split {s!r} has no shards")
        frames.append(pd.concat([pq.read_table(f, columns=columns).to_pandas() for f in files], ignore_index=True))
    return pd.concat(frames, ignore_index=True)


def train_model(data, out, *, seeds: int | None = None, overwrite: bool = False, **keys) -> dict:
    """Train the default model (the pair of views) on a dataset folder: ``acbb train --data DATA --out OUT``.

    Parameters
    ----------
    data, out : str or Path
        The dataset folder and the run folder.
    seeds : int, optional
        Train an ensemble of that many seeds per view (``--seeds``).
    overwrite : bool
        Replace the results already in ``out``.
    **keys
        ``TrainConfig`` keys over the defaults and the dataset's recommended keys (``--set``), e.g. ``epochs=4``,
        ``envelope_whiten="none"``; ``training/configs/default.yaml`` lists them.

    Returns
    -------
    dict
        ``n_members``, ``test_accuracy`` and ``test_macro_f1`` of the model as benchmarked (the pooled pair) on the
        synthetic test split, ``members``, and the ensemble's ``ensemble.json`` content (None for one network).
    """
    from training.train import load_config

    from .workflow import train_run

    cfg = load_config(None, {**keys, "data": str(data), "out": str(out)})
    return train_run(cfg, seeds, overwrite=overwrite)


def benchmark_model(model, real: str, out, *, healthy_prior: float | None = 0.5, overwrite: bool = False,
                    real_dir=None) -> dict:
    """Score a trained model on real recordings: ``acbb benchmark --model MODEL --real REAL --out OUT``.

    Parameters
    ----------
    model : str, Path or list of them
        A run folder (the pair, an ensemble) or checkpoints trained alike.
    real : str
        ``cwru:DIR`` or ``manifest:FILE.csv``.
    out : str or Path
        The report folder (``metrics.json``, ``windows.csv``, ``summary.md``, PNGs).
    healthy_prior : float or None
        The prior of a healthy bearing each window is called under (``training.evaluate.HEALTHY_PRIOR``, 0.5, as
        ``acbb benchmark``); None: the network's own (training) prior.
    overwrite : bool
        Replace a report already in ``out``.
    real_dir : str or Path, optional
        The real-data root (``--real-dir``) of a manifest relative to it (the shipped ones); None:
        ``ACBB_REAL_DATA``.

    Returns
    -------
    dict
        The content of ``out/metrics.json``: accuracy, balanced accuracy, healthy recall, false-alarm rate, per
        class, per recording, size.
    """
    from training.benchmark import benchmark

    return benchmark(model, real, out, overwrite=overwrite, healthy_prior=healthy_prior, real_dir=real_dir)


def diagnose_recordings(model, recordings, *, fs_hz: float | None = None, speed_rpm: float | None = None,
                        bearing="skf6205", signal_key: str | None = None, units: str = "m/s2",
                        healthy_prior: float | None = 0.5, out=None, overwrite: bool = False) -> list[dict]:
    """Call unlabelled recordings with a trained model: ``acbb diagnose --model MODEL --recording FILE ...``.

    Parameters
    ----------
    model : str, Path or list of them
        A run folder (the pair, an ensemble) or checkpoints trained alike.
    recordings : str, Path or list of them
        Signal files (``.mat``, ``.npy``, ``.csv``); a CWRU Bearing Data Center file needs nothing else.
    fs_hz, speed_rpm : float
        The recordings' sample rate [Hz] and shaft speed [rpm] (not needed for CWRU files).
    bearing : str or Path
        A preset name or a bearing YAML.
    signal_key : str, optional
        The variable of a ``.mat`` holding several, the column of a ``.csv``.
    units : str
        ``m/s2`` or ``g``: the unit the signals are stored in.
    healthy_prior : float or None
        The prior of a healthy bearing each window is called under (as ``acbb benchmark``); None: the training prior.
    out : str or Path, optional
        A folder for ``diagnosis.json``, ``windows.csv`` and the figures.
    overwrite : bool
        Replace an earlier diagnosis (or results) in ``out``; without it such a folder is refused.

    Returns
    -------
    list of dict
        One per recording (``training.diagnose.diagnose``): ``decision``, ``decision_share``, ``window_share``,
        ``mean_probability``, ``unsure_share``, ``size_mm_median``, ``envelope_baseline``, ``frequencies_hz``.
    """
    from training.diagnose import diagnose

    from .diagnose import load_recordings

    paths = [recordings] if isinstance(recordings, str | Path) else list(recordings)
    recs = load_recordings([str(p) for p in paths], fs_hz, speed_rpm, bearing, signal_key, units)
    return diagnose(model, recs, out, healthy_prior=healthy_prior, overwrite=overwrite)
