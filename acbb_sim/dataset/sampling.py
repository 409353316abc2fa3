"""One sample of a plan: its seed, its drawn options and its simulation config (:func:`sample_config`).

The sample's simulator seed comes from the root seed and the sample's id; each randomised option draws from its
own stream (``SeedSequence(seed, spawn_key=(sample_id, 0, k))``, ``k`` the option's fixed key in
:data:`acbb_sim.dataset.options.OPTIONS`). A hybrid grid's sample also draws its measured background here.
"""

from __future__ import annotations

import math

import numpy as np

from acbb_sim.physics.sensor import random_modes

from .grid import GridConfig
from .options import Range, column_options, option, option_rng
from .plan import Condition
from .simulate import SimulationConfig

__all__ = [
    "sample_seed",
    "sample_config",
    "reference_length_mm",
]


# ----------------------------------------------------------------------------------------------
# One sample


def sample_seed(root_seed: int, sample_id: int) -> int:
    """The simulator seed of a sample: 63 bits of ``SeedSequence(root_seed, spawn_key=(sample_id,))``."""
    state = np.random.SeedSequence(root_seed, spawn_key=(sample_id,)).generate_state(1, np.uint64)[0]
    return int(state >> np.uint64(1))


_REFERENCE_LEVELS: dict = {}


def reference_level_m_s2(grid: GridConfig, speed_rpm: float, radial_load_n: float, axial_load_n: float,
                         defect_length_mm: float | None = None) -> float:
    """RMS [m/s^2] of the grid's reference fault at one condition: the level ``noise.floor_rel`` is relative to.

    The reference is a noiseless outer-race defect of ``defect_length_mm`` [mm] (None: the geometric mean of the
    grid's defect lengths; see :func:`reference_length_mm`) with the grid's width, depth, excitation, cap and angle,
    8 shaft revolutions (at least 0.05 s) at the grid's ``fs_hz``,
    seen through one mode at the geometric centre of the transfer-path frequency range (damping at its middle;
    no path when the grid has none), seed 0. It follows the machine: at 51.2 kHz the simulated OR level of a
    6205 grows 5.5x from 600 to 1797 rpm, at 12 kHz 2.2x (``scripts/experiments/realism_levels.py``), so a floor fixed
    in m/s^2 buries faults at one speed and not at another. Deterministic; cached per process.
    """
    from acbb_sim.physics.sensor import Mode

    from .simulate import simulate

    if defect_length_mm is None:
        lengths = [v for v in grid.grid.defect_length_mm if v > 0] or [0.3]
        defect_length_mm = float(np.exp(np.mean(np.log(lengths))))
    key = (grid.fingerprint(), float(speed_rpm), float(radial_load_n), float(axial_load_n), float(defect_length_mm))
    if key not in _REFERENCE_LEVELS:
        tp, d = grid.transfer_path, grid.defect
        modes = (Mode(math.sqrt(tp.frequency_hz.low * tp.frequency_hz.high),
                      0.5 * (tp.damping_ratio.low + tp.damping_ratio.high)),) if tp.enabled else ()
        cfg = SimulationConfig(
            bearing=grid.bearing, speed_rpm=float(speed_rpm), radial_load_n=float(radial_load_n),
            axial_load_n=float(axial_load_n), fault="outer_race",
            defect_length_mm=float(defect_length_mm), defect_width_mm=d.width_mm,
            defect_depth_mm=d.depth_mm, excitation=d.excitation, cap=d.cap, coupling=d.coupling,
            defect_angle_deg=0.5 * (d.angle_deg.low + d.angle_deg.high), model=grid.model,
            duration_s=max(0.05, 8 * 60.0 / speed_rpm), fs_hz=grid.signal.fs_hz, transfer_modes=modes, seed=0,
            race_control=grid.solver.race_control, gyro_sign=grid.solver.gyro_sign,
            steps_per_transit=grid.solver.steps_per_transit, settle_s=grid.solver.settle_s,
            channels=("accel_y_m_s2",))
        x = np.asarray(simulate(cfg)["accel_y_m_s2"], dtype=np.float64)
        _REFERENCE_LEVELS[key] = float(x.std())
    return _REFERENCE_LEVELS[key]


def reference_length_mm(grid: GridConfig, cond: Condition) -> float | None:
    """The defect length [mm] of a condition's reference fault (:func:`reference_level_m_s2`) under
    ``noise.floor_reference``: the condition's own for a fault under ``sample``; otherwise None (the geometric mean
    of the grid's lengths).

    Why ``sample`` exists: in the model a narrow pit's level grows steeply with its length (the rigid-ball cap:
    the drop into a pit of length L is about L^2 / (4 D)), 15x from 0.178 to 0.533 mm on the CWRU grid at 12 kHz,
    so under ``grid`` the small defects' lines sit deep in the floor and the large ones' high over it; on the real
    CWRU and HIT-SM MFS recordings neither the RMS nor the fault line's height follows the size
    (docs/experiments.md, "Why defect size does not carry", "Does a HIT-SM MFS recording's level follow its defect
    size?")."""
    if grid.noise.floor_reference == "sample" and cond.fault != "healthy" and cond.defect_length_mm > 0:
        return float(cond.defect_length_mm)
    return None


FAULT_LINE_HARMONICS = 3  # the harmonics of each fault frequency an envelope diagnosis reads (envelope_diagnosis)


def fault_line_orders(bearing, speed_rpm: float, n_harmonics: int = FAULT_LINE_HARMONICS) -> np.ndarray:
    """Orders of the fault lines of a bearing: 1..n_harmonics x BPFO, BPFI and 2xBSF over the shaft rate, shape
    (3 n_harmonics,) [-]. Textbook kinematics at the free contact angle (``kinematic_frequencies``; Harris & Kotzalas
    2007, Sec. 1.4): the lines the floor's interference keeps clear of (``interference.clear_orders``)."""
    from acbb_sim.physics.kinematics import kinematic_frequencies

    f = kinematic_frequencies(bearing, speed_rpm)
    base = np.array([f["bpfo"], f["bpfi"], f["two_bsf"]]) / f["shaft"]  # (3,)
    return (np.arange(1, n_harmonics + 1)[:, None] * base[None, :]).ravel()


def defect_length_span(lengths_mm, length_mm: float, fill: float) -> tuple[float, float]:
    """The range [mm] a sample of grid length ``length_mm`` draws its defect length from, log-uniformly
    (``variation.defect_length_fill``): ``fill`` of the way, on a log scale, to the geometric midpoint with each
    neighbouring length of the grid's ``lengths_mm``. The smallest and the largest length do not reach beyond
    themselves (the grid's lengths bound its size range), and a lone length keeps its value. With ``fill`` 1 the
    samples of all lengths together cover the range from the smallest to the largest length without holes or
    overlaps, as ``variation.speed_jitter_rpm`` fills the gaps between grid speeds.

    Why: real defects come in every size, and a regressor trained on three exact lengths learns three answers
    (the HIT-SM MFS rig's 0.54-3.28 mm arcs against the grid's 0.5 / 1.5 / 3.3 mm; docs/experiments.md, "Defect
    lengths that fill the gaps between grid lengths").

    Parameters
    ----------
    lengths_mm : sequence of float
        The grid's defect lengths [mm], > 0.
    length_mm : float
        One of them [mm].
    fill : float
        In [0, 1].

    Returns
    -------
    (low, high) : tuple of float
        [mm]; ``min(lengths_mm) <= low <= length_mm <= high <= max(lengths_mm)``.
    """
    logs = np.log(sorted({float(v) for v in lengths_mm}))
    x = math.log(length_mm)
    i = int(np.argmin(np.abs(logs - x)))
    below = (logs[i] - logs[i - 1]) / 2 if i > 0 else 0.0
    above = (logs[i + 1] - logs[i]) / 2 if i + 1 < len(logs) else 0.0
    if fill <= 0 or below == above == 0.0:
        return float(length_mm), float(length_mm)
    return float(math.exp(x - fill * below)), float(math.exp(x + fill * above))


def min_distance(orders: np.ndarray, lines: np.ndarray) -> float:
    """Smallest |order - line| over ``orders (k,)`` and ``lines (m,)`` [shaft orders]."""
    return float(np.min(np.abs(np.asarray(orders)[:, None] - np.asarray(lines)[None, :])))


def sample_config(grid: GridConfig, conditions: tuple[Condition, ...], sample_id: int) -> tuple[SimulationConfig, dict]:
    """The simulation of one sample and the label columns the generator adds to its row.

    Parameters
    ----------
    grid : GridConfig
    conditions : tuple of Condition
        ``Plan.conditions``.
    sample_id : int
        ``condition_id * samples_per_condition + k``.

    Returns
    -------
    config : SimulationConfig
    labels : dict
        ``sample_id``, ``condition_id``, ``split``, ``nominal_speed_rpm`` (and a hybrid grid's background columns).
    """
    cond = conditions[sample_id // grid.samples_per_condition]

    def rng(name: str) -> np.random.Generator:  # the option's own stream
        return option_rng(grid.seed, sample_id, option(name))

    values = {}  # the SimulationConfig fields of the option columns
    for o in column_options():
        v = getattr(getattr(grid, o.section), o.key)
        if o.draw == "fixed" and o.column_kind != "modes":
            values[o.attr] = v
        elif o.draw == "uniform":  # a Range, or None: the column's off value
            values[o.attr] = o.off if v is None else float(v.draw(rng(o.name).random()))
    jitter = grid.variation.speed_jitter_rpm
    speed = cond.speed_rpm + jitter * (2.0 * rng("variation.speed_jitter_rpm").random() - 1.0)
    length = cond.defect_length_mm
    if grid.variation.defect_length_fill > 0 and cond.fault != "healthy":
        low, high = defect_length_span(grid.grid.defect_length_mm, length, grid.variation.defect_length_fill)
        length = math.exp(Range(math.log(low), math.log(high)).draw(rng("variation.defect_length_fill").random()))
    if grid.noise.floor_rel is not None:  # the floor as a share of the reference fault at this condition
        values["noise_rms_m_s2"] = float(grid.noise.floor_rel.draw(rng("noise.floor_rel").random())) \
            * reference_level_m_s2(grid, cond.speed_rpm, cond.radial_load_n, cond.axial_load_n,
                                   reference_length_mm(grid, cond))
    tp = grid.transfer_path
    values["transfer_modes"] = random_modes(rng("transfer_path.enabled"), tp.n_modes, (tp.frequency_hz.low,
                                            tp.frequency_hz.high), (tp.damping_ratio.low, tp.damping_ratio.high)) \
        if tp.enabled else ()
    values["tones"] = _tones(grid, sample_id, speed)
    itf = grid.interference
    if itf.clear_orders > 0:  # after the draws: clearing changes values, never a stream
        lines = fault_line_orders(grid.bearing, speed)
        orders = np.array([2.0, 4.0]) * itf.line_hz / (speed / 60.0)
        if values["line_am"] and min_distance(orders, lines) < itf.clear_orders:
            values["line_am"] = 0.0
        values["tones"] = tuple(t for t in values["tones"]
                                if min_distance(np.array([t[0] / (speed / 60.0)]), lines) >= itf.clear_orders)
    config = SimulationConfig(
        bearing=grid.bearing, speed_rpm=float(speed), radial_load_n=cond.radial_load_n,
        axial_load_n=cond.axial_load_n, fault=cond.fault, defect_length_mm=length, model=grid.model,
        duration_s=grid.signal.duration_s, fs_hz=grid.signal.fs_hz, seed=sample_seed(grid.seed, sample_id),
        channels=grid.signal.channels, **values)
    labels = {"sample_id": sample_id, "condition_id": cond.condition_id, "split": cond.split,
              "nominal_speed_rpm": cond.speed_rpm}
    if grid.background is not None:
        labels |= _background_labels(grid, cond, sample_id, float(speed))
    return config, labels


def _tones(grid: GridConfig, sample_id: int, speed_rpm: float) -> tuple[tuple[float, float], ...]:
    """The floor's AM tones of a sample, ``((frequency_hz, depth), ...)``: the random tones (count, frequencies and
    depths, each from its option's stream), then the mains and the shaft harmonics (their depths likewise)."""
    itf = grid.interference

    def rng(key: str) -> np.random.Generator:
        return option_rng(grid.seed, sample_id, option(f"interference.{key}"))

    tones = ()
    if itf.tone_count is not None:
        k = int(rng("tone_count").integers(itf.tone_count[0], itf.tone_count[1], endpoint=True))
        f = np.exp(rng("tone_hz").uniform(math.log(itf.tone_hz.low), math.log(itf.tone_hz.high), size=k))
        depth = rng("tone_am").uniform(itf.tone_am.low, itf.tone_am.high, size=k)
        tones = tuple((float(a), float(b)) for a, b in zip(f, depth, strict=True))
    if itf.line_harmonics:
        depth = rng("line_harmonic_am").uniform(itf.line_harmonic_am.low, itf.line_harmonic_am.high,
                                                size=len(itf.line_harmonics))
        tones += tuple((float(h * itf.line_hz), float(b)) for h, b in zip(itf.line_harmonics, depth, strict=True))
    if itf.shaft_harmonics:
        depth = rng("shaft_harmonic_am").uniform(itf.shaft_harmonic_am.low, itf.shaft_harmonic_am.high,
                                                 size=len(itf.shaft_harmonics))
        tones += tuple((float(h * speed_rpm / 60.0), float(b)) for h, b in zip(itf.shaft_harmonics, depth,
                                                                              strict=True))
    return tones


def _background_labels(grid: GridConfig, cond: Condition, sample_id: int, speed_rpm: float) -> dict:
    """A hybrid sample's background draw, from its own stream ``SeedSequence(seed, spawn_key=(i, 1))`` (so the
    other draws of the sample are those of the same grid without a background): the provenance columns, and under
    ``_mix`` what the worker needs to lay the simulated signal on the segment (``_simulate_chunk``)."""
    from .background import draw

    bg = grid.background
    rng = np.random.default_rng(np.random.SeedSequence(grid.seed, spawn_key=(sample_id, 1)))
    d = draw(rng, bg.recordings, speed_rpm, grid.signal.duration_s, grid.signal.fs_hz, bg.speed_tolerance,
             bg.order_resample, bg.floor_rel)
    return _background_columns(grid, cond, d)


def _background_columns(grid: GridConfig, cond: Condition, d) -> dict:
    """The provenance columns and the ``_mix`` spec of a background draw ``d`` (``background.Draw``)."""
    bg = grid.background
    add = cond.fault != "healthy" or bg.healthy_bearing
    reference = reference_level_m_s2(grid, cond.speed_rpm, cond.radial_load_n, cond.axial_load_n,
                                     reference_length_mm(grid, cond)) if add else 1.0
    return {"background_recording": bg.recordings[d.index].name, "background_start_s": d.start_s,
            "background_speed_ratio": d.ratio, "background_floor_rel": d.floor_rel if add else None,
            "_mix": {"recording": bg.recordings[d.index], "draw": d, "n_samples": grid.signal.n_samples,
                     "fs_hz": grid.signal.fs_hz, "channel": grid.signal.channels[0], "reference_rms": reference,
                     "units_scale": bg.units_scale, "add_simulated": add}}
