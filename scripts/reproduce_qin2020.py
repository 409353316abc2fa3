"""Reproduce Section 3 (Figs. 6-9) and the Section 4.2 model comparison of Qin et al. 2020 with acbb-sim.

Qin, Li, Cao, Chen, "A fault dynamic model of high-speed angular contact ball bearings", Mechanism and
Machine Theory 143 (2020) 103627. Bearing: preset ``qin2020`` (Table 1). Defects (Table 2): outer race,
L = 0.1 / 0.3 / 0.5 mm (defects 1-3), B = H = 0.1 mm, centred in the load direction. Loads W_y = 500 N
radial, W_z = 500 N axial; 10 000 / 20 000 / 30 000 rpm. What each figure shows, and why it does or does
not match the paper, is in ``docs/reproducing-qin2020.md``.

Models. Every figure where the model matters is drawn three ways (four where the high-speed effect itself
is compared):

``qin2020_as_printed``
    the paper's Eqs. (17)-(19) literally (2 DOF, K_i on the total approach, F_c added to the ring force,
    no axial DOF): the paper's "optimized model" as printed;
``qin2020_as_printed_no_hs``
    the same equations without the high-speed terms (F_c = 0, static contact angles alpha_i(psi)): the
    paper's "original model" in its own equations. Built with the low-level API (``build_setup``, then
    ``F_c`` and the contact-angle table replaced); the cage speed stays the quasi-static one;
``original``
    our 3-DOF ring with the static series-Hertz law (no centrifugal/gyroscopic effect);
``high_speed``
    our corrected default: 3-DOF ring driven by the quasi-static ball equilibrium (docs/physics.md,
    "Dynamics").

Caps. ``cap="none"`` is the paper (the 0.1 mm depth applied as a displacement); ``cap="rolling"`` is our
rigid-ball geometric cap (at most 0.25 / 2.3 / 6.3 um for defects 1-3, reference §3.6).

Definitions (``summary.json``)
------------------------------
peak_m_s2, rms_m_s2, kurtosis, crest_factor
    of the y acceleration (mean removed, no transfer path, no noise) over the recorded signal.
impulse_duration_s
    the analytic-signal envelope |x + jH{x}| (signal band-limited-interpolated 4x first) is split into
    ball passes (period 1/BPFO of the model's cage speed); around the maximum of each pass the envelope
    is followed left and right, within +-half a period, until it falls below ``IMPULSE_FRACTION`` (30 %)
    of that maximum (crossings interpolated linearly); the width is averaged over the passes.
impulse_peak_cv, impulse_energy_cv
    std/mean over the passes of the per-pass envelope maximum and of the per-pass signal energy
    sum(x^2) dt: 0 when successive impulses are identical.
defect_transit_s
    L / (omega_c R_o): time the ball centre needs to cross the defect (R_o the outer contact-track
    radius, omega_c the model's cage speed). The paper's explanation of the duration trend.
envelope_line_hz, envelope_dominant_hz
    the largest line of the squared envelope spectrum (full band) within BPFO +- 30 %, and within
    [0.3 BPFO, 4.5 BPFO].
bpfo_model_hz, bpfo_quasi_static_hz, bpfo_kinematic_hz
    BPFO of the cage speed the model uses, of the quasi-static solution, and the textbook value at 15 deg.

Fig. 6 analogue (contact force of one ball over a cage revolution). The simulator does not return
per-ball forces; they are reconstructed from the ring trajectory, recorded every ``fig6_dt_s``:
ball 0 at psi_0(t) = interp(t, cage_t, cage_psi), defect drop h(t) from the setup's excitation table,
A1 = A10 + z, A2 = A20 + x cos psi_0 + y sin psi_0, A' = A (|A| - h)/|A| (the kernel's drop along the line
of centres). ``original``: Q = K max(|A'| - BD, 0)^1.5; ``high_speed``: Q_o and Q_i of
``quasi_static.ball_equilibrium`` at A' (the outer contact is the one on the defect);
``qin2020_as_printed``: Q = K_i max(d, 0)^1.5, d = (x cos psi + y sin psi - h - c_r) cos alpha_i(psi)
(Eq. (20) without the sin psi projection), plus the F_c the paper adds to every loaded ball.

Run from the repository root::

    python scripts/reproduce_qin2020.py --out out/qin2020            # full run (a few minutes, 2 cores)
    python scripts/reproduce_qin2020.py --out /tmp/q --quick         # reduced setting (the test)
"""

from __future__ import annotations

import argparse
import dataclasses
import functools
import json
import math
import time
from pathlib import Path

import numpy as np
import scipy.signal

from acbb_sim.dataset.simulate import SimulationConfig, oversample_factor, simulate_batch
from acbb_sim.physics.bearing import get_preset
from acbb_sim.physics.dynamics import STATUS_NAMES, integrate_batch
from acbb_sim.physics.dynamics_setup import build_setup
from acbb_sim.physics.hertz import bearing_hertz_constants
from acbb_sim.physics.kinematics import kinematic_frequencies
from acbb_sim.physics.quasi_static import ball_equilibrium, solve_quasi_static
from acbb_sim.physics.sensor import resample
from acbb_sim.physics.spectra import (
    amplitude_spectrum,
    crest_factor,
    kurtosis,
    rms,
    spectral_peak,
    squared_envelope_spectrum,
)

BEARING = get_preset("qin2020")
DEFECTS_MM = {1: 0.1, 2: 0.3, 3: 0.5}  # Table 2, length L; B = H = 0.1 mm
WIDTH_MM = DEPTH_MM = 0.1
SPEEDS_RPM = (10000.0, 20000.0, 30000.0)
RADIAL_N, AXIAL_N = 500.0, 500.0  # Section 3: W_y = 500 N, W_z = 500 N
# Tables 3-5 (test conditions, Fr = 400 N, Fa = 500 N) and the paper's Table 5 "characteristic frequency".
TABLE5 = ((2, 10034.0, 1554.0), (2, 20087.0, 3111.0), (2, 29960.0, 4640.0),
          (3, 10073.0, 1560.0), (3, 20107.0, 3114.0), (3, 30128.0, 4666.0))
TEST_RADIAL_N = 400.0
IMPULSE_FRACTION = 0.3
SHALLOW_MM = 0.005  # a defect depth of the order of the Hertz approach, for the per-pass profile emulation
SEED = 2020
MODELS3 = ("qin2020_as_printed", "original", "high_speed")
NO_HS = "qin2020_as_printed_no_hs"
STYLE = {"qin2020_as_printed": ("tab:red", "-", "as printed (paper's optimized)"),
         NO_HS: ("tab:orange", "--", "as printed, no high-speed terms (paper's original)"),
         "original": ("tab:blue", "--", "original (static Hertz, 3 DOF)"),
         "high_speed": ("k", "-", "high_speed (corrected default)")}
EXC_STYLE = {"spline": ("k", "-"), "rectangular": ("tab:red", "--"), "half_sine": ("tab:blue", ":")}


@dataclasses.dataclass(frozen=True)
class Settings:
    duration_s: float
    fs_hz: float
    fig6_dt_s: float
    a_speeds: tuple  # indices into TABLE5 simulated for the Section 4.2 comparison
    n_profiles: int  # spline profiles of the per-pass emulation


FULL = Settings(duration_s=0.1, fs_hz=51200.0, fig6_dt_s=0.25e-6, a_speeds=(0, 1, 2, 3, 4, 5), n_profiles=8)
QUICK = Settings(duration_s=0.02, fs_hz=51200.0, fig6_dt_s=0.5e-6, a_speeds=(0, 5), n_profiles=4)


# ----------------------------------------------------------------------------------------------------------
# Simulation helpers

@functools.cache
def quasi_static(speed_rpm: float, radial_n: float, axial_n: float = AXIAL_N):
    return solve_quasi_static(BEARING, speed_rpm, axial_n, radial_n)


def config(model: str, length_mm: float | None, speed_rpm: float, settings: Settings, *, excitation="spline",
           cap="none", radial_n=RADIAL_N, depth_mm=DEPTH_MM) -> SimulationConfig:
    fault = "healthy" if not length_mm else "outer_race"
    return SimulationConfig(bearing=BEARING, speed_rpm=speed_rpm, radial_load_n=radial_n, axial_load_n=AXIAL_N,
                            fault=fault, defect_length_mm=length_mm or 0.0, defect_width_mm=WIDTH_MM,
                            defect_depth_mm=depth_mm, excitation=excitation, cap=cap, model=model,
                            duration_s=settings.duration_s, fs_hz=settings.fs_hz, seed=SEED)


def _static_alpha_table(radial_n: float) -> np.ndarray:
    """alpha_i(psi) of the static (0 rpm) solution on the 361-point grid ``build_setup`` uses."""
    qs0 = quasi_static(0.0, radial_n)
    psi = np.mod(qs0.azimuth, 2 * math.pi)
    order = np.argsort(psi)
    return np.interp(np.linspace(0, 2 * math.pi, 361), psi[order], qs0.balls.alpha_i[order], period=2 * math.pi)


def low_level_run(cfg: SimulationConfig, *, no_hs: bool = False, profile_seeds=(None,), cage_angle0: float = 0.3,
                  dt_coarse: float | None = None, duration: float | None = None):
    """Build and integrate setups with the low-level API; one per profile seed (same cage angle, same timing).

    Returns (setups, trajectories, signals, qs): ``signals`` the y acceleration resampled to cfg.fs_hz (mean
    removed), as ``simulate`` does without transfer path and noise.
    """
    qs = quasi_static(cfg.speed_rpm, cfg.radial_load_n, cfg.axial_load_n)
    dt = dt_coarse or 1.0 / (oversample_factor(cfg.fs_hz) * cfg.fs_hz)
    settle = math.ceil(cfg.settle_s * cfg.fs_hz) / cfg.fs_hz
    setups = []
    for s in profile_seeds:
        rng = np.random.default_rng(np.random.SeedSequence(cfg.seed if s is None else s))
        setup = build_setup(BEARING, qs, cfg.defect(), model=cfg.model, duration=duration or cfg.duration_s,
                            dt_coarse=dt, settle_time=settle, steps_per_transit=cfg.steps_per_transit,
                            cage_angle0=cage_angle0, rng=rng)
        if no_hs:  # the paper's equations without F_c and with static contact angles
            setup = dataclasses.replace(setup, params=dataclasses.replace(setup.params, centrifugal_force=0.0),
                                        alpha_table=_static_alpha_table(cfg.radial_load_n))
        setups.append(setup)
    trajs = integrate_batch(setups)
    n_out = int(round(cfg.duration_s * cfg.fs_hz))
    signals = []
    for tr in trajs:
        if tr.status != 0:
            signals.append(None)
            continue
        a = tr.accel[:, 1] - tr.accel[:, 1].mean()
        signals.append(resample(a, tr.fs, cfg.fs_hz)[:n_out] if dt_coarse is None else a)
    return setups, trajs, signals, qs


# ----------------------------------------------------------------------------------------------------------
# Signal metrics

def impulse_stats(x: np.ndarray, fs: float, period_s: float, fraction: float = IMPULSE_FRACTION) -> dict:
    """Per-pass impulse statistics of x (see the module docstring): duration, peak and energy spread."""
    up = 4
    xi = scipy.signal.resample(x, up * len(x))
    fsi = up * fs
    env = np.abs(scipy.signal.hilbert(xi))
    n_per = period_s * fsi
    n_pass = int(len(env) // n_per)
    widths, peaks, energies = [], [], []
    # Start the passes at the global envelope maximum minus half a period so each pass holds one impulse.
    i_max = int(np.argmax(env[: int(n_per) + 1]))
    start0 = i_max - n_per / 2
    while start0 - n_per >= 0:
        start0 -= n_per
    half = int(n_per / 2)
    for j in range(n_pass + 1):
        a, b = int(round(start0 + j * n_per)), int(round(start0 + (j + 1) * n_per))
        if a < 0 or b > len(env):
            continue
        seg = env[a:b]
        k = int(np.argmax(seg)) + a
        thr = fraction * env[k]
        lo = k
        while lo > max(k - half, 0) and env[lo] > thr:
            lo -= 1
        hi = k
        while hi < min(k + half, len(env) - 1) and env[hi] > thr:
            hi += 1
        # linear interpolation of the crossings
        left = lo + (thr - env[lo]) / (env[lo + 1] - env[lo]) if env[lo + 1] != env[lo] else lo
        right = hi - 1 + (env[hi - 1] - thr) / (env[hi - 1] - env[hi]) if env[hi - 1] != env[hi] else hi
        widths.append((right - left) / fsi)
        peaks.append(env[k])
        energies.append(float(np.sum(xi[a:b] ** 2) / fsi))
    peaks, energies = np.array(peaks), np.array(energies)
    return {"impulse_duration_s": float(np.mean(widths)), "impulse_peak_cv": float(np.std(peaks) / np.mean(peaks)),
            "impulse_energy_cv": float(np.std(energies) / np.mean(energies)), "n_impulses": len(widths)}


def signal_metrics(x, fs: float, bpfo_model: float, speed_rpm: float, radial_n: float, length_mm: float,
                   cage_ratio: float) -> dict:
    qs = quasi_static(speed_rpm, radial_n)
    kin = kinematic_frequencies(BEARING, speed_rpm)
    out = {"bpfo_model_hz": bpfo_model, "bpfo_quasi_static_hz": float(qs.frequencies_hz["bpfo"]),
           "bpfo_kinematic_hz": float(kin["bpfo"])}
    D, dm = BEARING.ball_diameter, BEARING.pitch_diameter
    r_o = (dm + D * math.cos(float(np.mean(qs.balls.alpha_o)))) / 2
    out["defect_transit_s"] = length_mm * 1e-3 / (speed_rpm * 2 * math.pi / 60 * cage_ratio * r_o) if length_mm \
        else 0.0
    if x is None:
        return out
    x = np.asarray(x, float)
    out.update(peak_m_s2=float(np.max(np.abs(x))), rms_m_s2=float(rms(x)), kurtosis=float(kurtosis(x)),
               crest_factor=float(crest_factor(x)))
    fe, ses = squared_envelope_spectrum(x, fs)
    out["envelope_line_hz"] = float(spectral_peak(fe, ses, 0.7 * bpfo_model, 1.3 * bpfo_model))
    out["envelope_dominant_hz"] = float(spectral_peak(fe, ses, 0.3 * bpfo_model, 4.5 * bpfo_model))
    if length_mm:
        out.update(impulse_stats(x, fs, 1.0 / bpfo_model))
    return out


def _cage_ratio(model: str, qs) -> float:
    return 0.5 * (1 - BEARING.ball_diameter * math.cos(BEARING.contact_angle) / BEARING.pitch_diameter) \
        if model == "original" else qs.cage_speed_ratio


# ----------------------------------------------------------------------------------------------------------
# Cases

def run_cases(settings: Settings):
    """All signal cases (Figs. 7-9 and Section 4.2). Returns (cases, signals) keyed by case id."""
    specs = []  # (id, figure, model, excitation, cap, defect number, length, speed, radial)
    combos = [(d, SPEEDS_RPM[0]) for d in (1, 2, 3)] + [(1, SPEEDS_RPM[1]), (1, SPEEDS_RPM[2])]
    for model in MODELS3:
        for d, rpm in combos:
            for exc in ("spline", "rectangular", "half_sine"):
                specs.append(("fig7", model, exc, "none", d, DEFECTS_MM[d], rpm, RADIAL_N))
            specs.append(("fig8_9", model, "spline", "rolling", d, DEFECTS_MM[d], rpm, RADIAL_N))
        for rpm in SPEEDS_RPM:
            specs.append(("healthy", model, "spline", "none", 0, 0.0, rpm, RADIAL_N))
    for i in settings.a_speeds:  # Section 4.2: A1 (traditional, no HS), A2 (traditional, HS), optimized
        d, rpm, _ = TABLE5[i]
        for model in ("original", "high_speed", "qin2020_as_printed"):
            for cap in ("none", "rolling"):
                if model == "qin2020_as_printed" and cap == "rolling":
                    continue
                specs.append(("sec4_2", model, "rectangular", cap, d, DEFECTS_MM[d], rpm, TEST_RADIAL_N))
                if model != "original":
                    specs.append(("sec4_2", model, "spline", cap, d, DEFECTS_MM[d], rpm, TEST_RADIAL_N))
    # de-duplicate (Fig. 8/9 with cap none reuse the Fig. 7 spline runs)
    seen, unique = set(), []
    for s in specs:
        key = s[1:]
        if key not in seen:
            seen.add(key)
            unique.append(s)
    cfgs = [config(m, length, rpm, settings, excitation=exc, cap=cap, radial_n=fr)
            for _, m, exc, cap, _, length, rpm, fr in unique]
    rows = simulate_batch(cfgs)
    cases, signals = [], {}

    def add(fig, model, exc, cap, d, length, rpm, fr, x, status, bpfo_model, cage_ratio):
        cid = f"{model}|{exc}|cap_{cap}|D{d}|{rpm:g}rpm|Fr{fr:g}"
        case = {"id": cid, "figure": fig, "model": model, "excitation": exc, "cap": cap, "defect": d,
                "defect_length_mm": length, "speed_rpm": rpm, "radial_load_n": fr, "axial_load_n": AXIAL_N,
                "status": status}
        case.update(signal_metrics(x, settings.fs_hz, bpfo_model, rpm, fr, length, cage_ratio))
        cases.append(case)
        signals[cid] = x

    for (fig, m, exc, cap, d, length, rpm, fr), row in zip(unique, rows, strict=True):
        add(fig, m, exc, cap, d, length, rpm, fr, row["accel_y_m_s2"], row["status"], row["bpfo_hz"],
            _cage_ratio(m, quasi_static(rpm, fr)))
    # The paper's equations without the high-speed terms (low-level API).
    no_hs = [("fig8_9", exc, cap, d, rpm, RADIAL_N) for d, rpm in combos for exc, cap in
             (("spline", "none"), ("spline", "rolling"))]
    no_hs += [("sec4_2", "rectangular", "none", TABLE5[i][0], TABLE5[i][1], TEST_RADIAL_N) for i in settings.a_speeds]
    for fig, exc, cap, d, rpm, fr in no_hs:
        cfg = config("qin2020_as_printed", DEFECTS_MM[d], rpm, settings, excitation=exc, cap=cap, radial_n=fr)
        _, trajs, sig, qs = low_level_run(cfg, no_hs=True)
        add(fig, NO_HS, exc, cap, d, DEFECTS_MM[d], rpm, fr, sig[0], STATUS_NAMES[trajs[0].status],
            float(qs.frequencies_hz["bpfo"]), qs.cage_speed_ratio)
    return cases, signals


def per_pass_emulation(settings: Settings) -> dict:
    """What the paper's 'impulses of successive balls differ' needs: a new spline profile at every pass.

    The simulator draws one profile per defect, so every pass sees the same floor. Here ``n_profiles``
    simulations differ only in the profile (same cage angle, hence the same impact times); pass j of the
    composite signal is taken from simulation j mod n_profiles (cut at the midpoints between impacts; the ring
    response decays with 2m/c = 81 us, far below the 0.73 ms ball-pass period, so the cuts are seamless).
    Three defects of length L = 0.3 mm: the paper's H = 0.1 mm uncapped and capped, and a shallow H = 5 um
    uncapped, whose profile varies on the scale of the Hertz approach (~6 um).
    """
    out = {}
    for cap, depth in (("none", DEPTH_MM), ("rolling", DEPTH_MM), ("none", SHALLOW_MM)):
        cfg = config("high_speed", DEFECTS_MM[2], SPEEDS_RPM[0], settings, excitation="spline", cap=cap,
                     depth_mm=depth)
        seeds = [SEED + 1000 + i for i in range(settings.n_profiles)]
        _, _, sigs, qs = low_level_run(cfg, profile_seeds=seeds)
        bpfo = float(qs.frequencies_hz["bpfo"])
        x0 = sigs[0]
        stats0 = impulse_stats(x0, cfg.fs_hz, 1 / bpfo)
        # pass index of each sample: impacts at the envelope maxima of run 0
        env = np.abs(scipy.signal.hilbert(x0))
        n_per = cfg.fs_hz / bpfo
        t_first = int(np.argmax(env[: int(n_per) + 1]))
        idx = np.floor((np.arange(len(x0)) - t_first + n_per / 2) / n_per).astype(int)
        comp = np.choose(np.mod(idx, len(sigs)), np.stack(sigs))
        stats_c = impulse_stats(comp, cfg.fs_hz, 1 / bpfo)
        out[f"cap_{cap}|H{depth:g}mm"] = {"model": "high_speed", "defect": 2, "speed_rpm": SPEEDS_RPM[0],
                                          "defect_depth_mm": depth, "cap": cap,
                             "n_profiles": len(sigs), "one_profile": stats0, "profile_per_pass": stats_c,
                             "profile_rms_m_s2": [float(rms(s)) for s in sigs]}
    return out


# ----------------------------------------------------------------------------------------------------------
# Fig. 6: contact force of ball 0 over one cage revolution

def _ball0_drop(setup, t: np.ndarray) -> np.ndarray:
    p = setup.params
    psi = np.interp(t, setup.cage_t, setup.cage_psi)
    th = np.mod(psi + p.defect_phase_offset + p.defect_phase_rate * t, 2 * math.pi)
    h = np.zeros_like(t)
    inside = th < p.defect_arc
    if p.defect_arc > 0:
        tab = setup.defect_tables[0]
        h[inside] = np.interp(th[inside] / p.defect_arc, np.linspace(0, 1, len(tab)), tab)
    return h


def ball_force(setup, traj, model: str, qs) -> dict:
    """Contact force of ball 0 along the trajectory (module docstring, 'Fig. 6 analogue')."""
    p = setup.params
    t = setup.settle_time + (np.arange(len(traj.state)) - 0.5) * setup.dt_coarse  # boundary times
    x, y, zz = traj.state[:, 0], traj.state[:, 1], traj.state[:, 2]
    psi = np.interp(t, setup.cage_t, setup.cage_psi)
    h = _ball0_drop(setup, t)
    out = {"t": t - setup.settle_time, "psi": psi, "h": h}
    if model == "qin2020_as_printed":
        ang = np.mod(psi - math.pi / 2, 2 * math.pi)
        ca = np.cos(np.interp(ang, np.linspace(0, 2 * math.pi, len(setup.alpha_table)), setup.alpha_table))
        d = (x * np.cos(psi) + y * np.sin(psi) - h - p.radial_clearance) * ca
        q = p.contact_stiffness * np.clip(d, 0, None) ** 1.5
        out["Q"] = q
        out["Q_plus_Fc"] = np.where(d > 0, q + p.centrifugal_force, 0.0)
        return out
    A1 = p.groove_separation_axial + zz
    A2 = p.groove_separation_radial + x * np.cos(psi) + y * np.sin(psi)
    A = np.hypot(A1, A2)
    if model == "original":
        out["Q"] = p.contact_stiffness * np.clip(A - p.groove_centre_distance - h, 0, None) ** 1.5
        return out
    sc = (A - h) / A
    balls = ball_equilibrium(BEARING, A1 * sc, A2 * sc, qs.speed_rpm)
    out["Q"] = balls.Q_o  # outer contact: the one that runs over the outer-race defect
    out["Q_i"] = balls.Q_i
    return out


def fig6(settings: Settings, out_dir: Path) -> list[dict]:
    import matplotlib.pyplot as plt

    rpm = SPEEDS_RPM[1]
    results, curves = [], {}
    for d in (0, 1, 3):
        length = DEFECTS_MM.get(d, 0.0)
        for model in MODELS3:
            cfg = config(model, length, rpm, settings, excitation="spline", cap="none")
            qs = quasi_static(rpm, RADIAL_N)
            omega_c = rpm * 2 * math.pi / 60 * _cage_ratio(model, qs)
            rev = 2 * math.pi / omega_c
            settle = math.ceil(cfg.settle_s * cfg.fs_hz) / cfg.fs_hz
            # ball 0 at psi = 0 when the record starts: the defect (psi = 90 deg) a quarter revolution later
            setups, trajs, _, _ = low_level_run(cfg, cage_angle0=-omega_c * settle, dt_coarse=settings.fig6_dt_s,
                                                duration=rev)
            f = ball_force(setups[0], trajs[0], model, qs)
            curves[(d, model)] = f
            q = f["Q"]
            inside = f["h"] > 0
            far = (np.mod(np.degrees(f["psi"]), 360) > 80) & (np.mod(np.degrees(f["psi"]), 360) < 100) & ~inside
            q_zone = float(np.median(q[far]))
            low = q < 0.5 * q_zone
            dip = float(np.sum(low & (np.abs(np.mod(np.degrees(f["psi"]), 360) - 90) < 5)) * settings.fig6_dt_s)
            res = {"model": model, "defect": d, "defect_length_mm": length, "speed_rpm": rpm,
                   "status": STATUS_NAMES[trajs[0].status], "Q_max_n": float(q.max()),
                   "Q_load_zone_n": q_zone, "Q_min_in_defect_n": float(q[inside].min()) if inside.any() else None,
                   "force_dip_duration_s": dip, "defect_transit_s": float(inside.sum() * settings.fig6_dt_s)}
            if "Q_i" in f:
                res["Q_i_load_zone_n"] = float(np.median(f["Q_i"][far]))
            if "Q_plus_Fc" in f:
                res["Q_plus_Fc_load_zone_n"] = float(np.median(f["Q_plus_Fc"][far]))
            results.append(res)

    fig, ax = plt.subplots(2, 3, figsize=(12, 6.2))
    for j, d in enumerate((0, 1, 3)):
        for model in MODELS3:
            f = curves[(d, model)]
            c, ls, lab = STYLE[model]
            deg = np.degrees(f["psi"] - f["psi"][0])  # 0..360 over the record (ball 0 starts at psi = 0)
            ax[0, j].plot(deg, f["Q"], color=c, ls=ls, lw=1, label=lab)
            if model == "high_speed":
                ax[0, j].plot(deg, f["Q_i"], color="0.5", ls="-", lw=0.8, label="high_speed, inner contact Q_i")
            win = np.abs(deg - 90) < 1.5
            ax[1, j].plot((deg[win] - 90), f["Q"][win], color=c, ls=ls, lw=1)
        ax[0, j].set_title("healthy" if d == 0 else f"defect {d} (L = {DEFECTS_MM[d]} mm)", fontsize=10)
        ax[0, j].set_xlabel("ball azimuth psi [deg] (90 = load direction, defect)")
        ax[1, j].set_xlabel("psi - 90 [deg] (defect centre at 0)")
        ax[0, j].set_ylabel("contact force [N]")
        ax[1, j].set_ylabel("contact force [N]")
        ax[0, j].set_xlim(0, 360)
        if d:
            half = math.degrees(DEFECTS_MM[d] * 1e-3 / ((BEARING.pitch_diameter + BEARING.ball_diameter
                                                          * math.cos(BEARING.contact_angle)) / 2)) / 2
            for a in (ax[0, j], ax[1, j]):
                a.axvspan(90 - half if a is ax[0, j] else -half, 90 + half if a is ax[0, j] else half,
                          color="tab:purple", alpha=0.15, lw=0)
    ax[0, 0].legend(fontsize=7, loc="upper right")
    fig.suptitle(f"Fig. 6 analogue: contact force of one ball over a cage revolution, {rpm:g} rpm, "
                 "Fr = Fa = 500 N, cap none (shaded: defect)", fontsize=10)
    fig.tight_layout()
    fig.savefig(out_dir / "fig6_contact_force.png", dpi=75)
    plt.close(fig)
    return results


# ----------------------------------------------------------------------------------------------------------
# Figs. 7-9 and Section 4.2

def _case(cases, **kw):
    for c in cases:
        if all(c.get(k) == v for k, v in kw.items()):
            return c
    raise KeyError(kw)


def _first_impact(x, fs: float, period_s: float) -> int:
    """Sample index of the largest |x| within the first ball-pass period."""
    return int(np.argmax(np.abs(x[: int(period_s * fs) + 1])))


def _time_axis(x, fs):
    return np.arange(len(x)) / fs * 1e3


def fig7(cases, signals, settings: Settings, out_dir: Path):
    import matplotlib.pyplot as plt

    combos = [(d, SPEEDS_RPM[0]) for d in (1, 2, 3)] + [(1, SPEEDS_RPM[1]), (1, SPEEDS_RPM[2])]
    fig, ax = plt.subplots(3, 5, figsize=(14, 7), sharex="col")
    for i, model in enumerate(MODELS3):
        for j, (d, rpm) in enumerate(combos):
            a = ax[i, j]
            for exc in ("spline", "rectangular", "half_sine"):
                c = _case(cases, figure="fig7", model=model, excitation=exc, defect=d, speed_rpm=rpm)
                x = signals[c["id"]]
                if x is None:
                    continue
                period = 1.0 / c["bpfo_model_hz"]
                i0 = max(0, _first_impact(x, settings.fs_hz, period) - int(0.25 * period * settings.fs_hz))
                n = int(2.5 * period * settings.fs_hz)
                col, ls = EXC_STYLE[exc]
                a.plot(_time_axis(x[i0:i0 + n], settings.fs_hz), x[i0:i0 + n], color=col, ls=ls, lw=0.9,
                       label=f"{exc}: dur {c['impulse_duration_s'] * 1e6:.0f} us")
            for k in range(3):
                a.axvline((0.25 + k) * period * 1e3, color="0.8", lw=0.5, zorder=0)
            a.legend(fontsize=6, loc="upper right")
            a.set_title(f"{model}: D{d}, {rpm / 1000:g} krpm", fontsize=8)
            a.set_xlabel("time [ms] (grey lines 1/BPFO apart)", fontsize=8)
            a.set_ylabel("y accel. [m/s$^2$]", fontsize=8)
            a.tick_params(labelsize=7)
    fig.suptitle("Fig. 7 analogue: spline vs traditional excitation, cap none (the paper's H = 0.1 mm), "
                 "Fr = Fa = 500 N", fontsize=10)
    fig.tight_layout()
    fig.savefig(out_dir / "fig7_excitation.png", dpi=58)
    plt.close(fig)


def fig8_9(cases, signals, settings: Settings, out_dir: Path, which: str, cap: str):
    import matplotlib.pyplot as plt

    if which == "fig8":
        combos = [(d, SPEEDS_RPM[0]) for d in (1, 2, 3)]
        titles = [f"defect {d}, {SPEEDS_RPM[0] / 1000:g} krpm" for d, _ in combos]
    else:
        combos = [(1, rpm) for rpm in SPEEDS_RPM]
        titles = [f"defect 1, {rpm / 1000:g} krpm" for _, rpm in combos]
    models = ("qin2020_as_printed", NO_HS, "original", "high_speed")
    fig, ax = plt.subplots(3, 3, figsize=(13, 8.5))
    for j, (d, rpm) in enumerate(combos):
        for model in models:
            c = _case(cases, model=model, excitation="spline", cap=cap, defect=d, speed_rpm=rpm,
                      radial_load_n=RADIAL_N)
            x = signals[c["id"]]
            if x is None:
                continue
            col, ls, lab = STYLE[model]
            period = 1.0 / c["bpfo_model_hz"]
            i0 = max(0, _first_impact(x, settings.fs_hz, period) - int(0.25 * period * settings.fs_hz))
            n = int(3.2 * period * settings.fs_hz)
            ax[0, j].plot(_time_axis(x[i0:i0 + n], settings.fs_hz), x[i0:i0 + n], color=col, ls=ls, lw=0.8,
                          label=lab)
            f, amp = amplitude_spectrum(x, settings.fs_hz)
            ax[1, j].plot(f / 1e3, amp, color=col, ls=ls, lw=0.6)
            fe, ses = squared_envelope_spectrum(x, settings.fs_hz)
            m = fe <= 4.5 * c["bpfo_model_hz"]
            ax[2, j].plot(fe[m], ses[m], color=col, ls=ls, lw=0.8)
        c = _case(cases, model="high_speed", excitation="spline", cap=cap, defect=d, speed_rpm=rpm,
                  radial_load_n=RADIAL_N)
        for k in range(1, 5):
            ax[2, j].axvline(k * c["bpfo_quasi_static_hz"], color="tab:green", lw=0.7, ls=":",
                             label="k x BPFO (quasi-static)" if k == 1 else None)
            ax[2, j].axvline(k * c["bpfo_kinematic_hz"], color="tab:purple", lw=0.7, ls="-.",
                             label="k x BPFO (kinematic)" if k == 1 else None)
            ax[1, j].axvline(k * c["bpfo_quasi_static_hz"] / 1e3, color="tab:green", lw=0.5, ls=":")
        ax[0, j].set_title(titles[j], fontsize=9)
        ax[0, j].set_xlabel("time [ms]")
        ax[0, j].set_ylabel("y acceleration [m/s$^2$]")
        ax[1, j].set_xlabel("frequency [kHz] (green: k x BPFO)")
        ax[1, j].set_ylabel("amplitude [m/s$^2$]")
        ax[2, j].set_xlabel("frequency [Hz]")
        ax[2, j].set_ylabel("squared envelope [(m/s$^2$)$^2$]")
    ax[0, 0].legend(fontsize=6, loc="upper right")
    ax[2, 0].legend(fontsize=6, loc="upper right")
    capname = "cap none (paper, H = 0.1 mm)" if cap == "none" else "cap rolling (rigid-ball geometric cap)"
    num = "8" if which == "fig8" else "9"
    fig.suptitle(f"Fig. {num} analogue: high-speed effect on time signal, spectrum and envelope spectrum; spline, "
                 f"{capname}, Fr = Fa = 500 N", fontsize=10)
    fig.tight_layout()
    fig.savefig(out_dir / f"{which}_cap_{cap}.png", dpi=62)
    plt.close(fig)


A_LABELS = {("original", "rectangular"): "A1", ("high_speed", "rectangular"): "A2",
            ("high_speed", "spline"): "optimized", (NO_HS, "rectangular"): "A1",
            ("qin2020_as_printed", "rectangular"): "A2", ("qin2020_as_printed", "spline"): "optimized"}


def sec4_2(cases, settings: Settings, out_dir: Path) -> list[dict]:
    import matplotlib.pyplot as plt

    frameworks = (("paper equations (as printed), cap none", ((NO_HS, "rectangular"), ("qin2020_as_printed",
                   "rectangular"), ("qin2020_as_printed", "spline")), "none"),
                  ("corrected models, cap none", (("original", "rectangular"), ("high_speed", "rectangular"),
                                                  ("high_speed", "spline")), "none"),
                  ("corrected models, cap rolling", (("original", "rectangular"), ("high_speed", "rectangular"),
                                                     ("high_speed", "spline")), "rolling"))
    table = []
    fig, ax = plt.subplots(1, 3, figsize=(13, 3.8))
    conds = [TABLE5[i] for i in settings.a_speeds]
    for k, (name, members, cap) in enumerate(frameworks):
        xs = np.arange(len(conds))
        for m, (model, exc) in enumerate(members):
            vals = []
            for d, rpm, _ in conds:
                c = _case(cases, figure="sec4_2", model=model, excitation=exc, cap=cap, defect=d, speed_rpm=rpm)
                vals.append(c.get("rms_m_s2", np.nan))
                table.append({"framework": name, "label": A_LABELS[(model, exc)], "id": c["id"],
                              "rms_m_s2": c.get("rms_m_s2"), "peak_m_s2": c.get("peak_m_s2")})
            ax[k].bar(xs + (m - 1) * 0.27, vals, width=0.27, label=f"{A_LABELS[(model, exc)]}: {model}, {exc}")
        ax[k].set_xticks(xs, [f"D{d}\n{rpm:g} rpm" for d, rpm, _ in conds], fontsize=7)
        ax[k].set_ylabel("RMS y acceleration [m/s$^2$]")
        ax[k].set_title(name, fontsize=9)
        ax[k].legend(fontsize=6)
    fig.suptitle("Section 4.2: models A1 (traditional, no high-speed effect), A2 (traditional + high-speed effect) "
                 "and optimized (spline + high-speed effect); Table 3/4 conditions, Fr = 400 N, Fa = 500 N",
                 fontsize=9)
    fig.tight_layout()
    fig.savefig(out_dir / "sec4_2_models_A1_A2.png", dpi=75)
    plt.close(fig)
    return table


# ----------------------------------------------------------------------------------------------------------
# Findings

def _increasing(v) -> bool:
    return all(b > a for a, b in zip(v, v[1:], strict=False))


def _decreasing(v) -> bool:
    return all(b < a for a, b in zip(v, v[1:], strict=False))


def findings(cases, fig6_res, emulation) -> dict:
    out = {}
    groups = [(m, "spline", "none") for m in MODELS3] + [(m, "spline", "rolling") for m in MODELS3] \
        + [(m, "rectangular", "none") for m in MODELS3]

    def series(key, model, exc, cap, pairs):
        return [_case(cases, model=model, excitation=exc, cap=cap, defect=d, speed_rpm=rpm,
                      radial_load_n=RADIAL_N).get(key) for d, rpm in pairs]

    by_len = [(d, SPEEDS_RPM[0]) for d in (1, 2, 3)]
    by_speed = [(1, rpm) for rpm in SPEEDS_RPM]
    dur_len, dur_speed, amp_len = {}, {}, {}
    for m, e, c in groups:
        g = f"{m}|{e}|cap_{c}"
        v = series("impulse_duration_s", m, e, c, by_len)
        dur_len[g] = {"impulse_duration_us": [x * 1e6 for x in v], "holds": _increasing(v),
                      "defect_transit_us": [x * 1e6 for x in series("defect_transit_s", m, e, c, by_len)]}
        v = series("impulse_duration_s", m, e, c, by_speed)
        dur_speed[g] = {"impulse_duration_us": [x * 1e6 for x in v], "holds": _decreasing(v),
                        "defect_transit_us": [x * 1e6 for x in series("defect_transit_s", m, e, c, by_speed)]}
        pk, rm = series("peak_m_s2", m, e, c, by_len), series("rms_m_s2", m, e, c, by_len)
        amp_len[g] = {"peak_m_s2": pk, "rms_m_s2": rm, "holds": _increasing(pk) and _increasing(rm)}
    out["impulse_duration_grows_with_defect_length"] = {"paper": "Fig. 7(a)-(c)", "cases": dur_len,
                                                        "by": "defects 1-3 at 10000 rpm"}
    out["impulse_duration_falls_with_speed"] = {"paper": "Fig. 7(d),(e)", "cases": dur_speed,
                                                "by": "defect 1 at 10000/20000/30000 rpm"}
    out["amplitude_grows_with_defect_size"] = {"paper": "Figs. 7, 8, conclusions", "cases": amp_len,
                                               "by": "defects 1-3 at 10000 rpm"}
    # successive impulses
    succ = {}
    for m in MODELS3:
        for d, rpm in by_len + by_speed[1:]:
            row = {}
            for e in ("spline", "rectangular", "half_sine"):
                c = _case(cases, figure="fig7", model=m, excitation=e, defect=d, speed_rpm=rpm)
                row[e] = {"impulse_energy_cv": c.get("impulse_energy_cv"), "impulse_peak_cv": c.get("impulse_peak_cv")}
            succ[f"{m}|D{d}|{rpm:g}rpm"] = row
    max_cv = {e: max(r[e]["impulse_energy_cv"] for r in succ.values()) for e in ("spline", "rectangular",
                                                                                  "half_sine")}
    out["successive_impulses_differ_with_spline_identical_with_traditional"] = {
        "paper": "Fig. 7 text, Section 2.3, Section 4.2", "cases": succ, "max_energy_cv": max_cv,
        "per_pass_profile_emulation": {k: {"one_profile_energy_cv": v["one_profile"]["impulse_energy_cv"],
                                           "profile_per_pass_energy_cv": v["profile_per_pass"]["impulse_energy_cv"],
                                           "profile_per_pass_peak_cv": v["profile_per_pass"]["impulse_peak_cv"]}
                                       for k, v in emulation.items()}}
    # high-speed effect
    hs = {}
    for cap in ("none", "rolling"):
        for d, rpm in by_len + by_speed[1:]:
            kw = {"excitation": "spline", "cap": cap, "defect": d, "speed_rpm": rpm, "radial_load_n": RADIAL_N}
            a, b = _case(cases, model="high_speed", **kw), _case(cases, model="original", **kw)
            p, q = _case(cases, model="qin2020_as_printed", **kw), _case(cases, model=NO_HS, **kw)
            hs[f"cap_{cap}|D{d}|{rpm:g}rpm"] = {
                "corrected_rms_change": a["rms_m_s2"] / b["rms_m_s2"] - 1,
                "corrected_peak_change": a["peak_m_s2"] / b["peak_m_s2"] - 1,
                "as_printed_rms_change": p["rms_m_s2"] / q["rms_m_s2"] - 1,
                "as_printed_peak_change": p["peak_m_s2"] / q["peak_m_s2"] - 1}
    out["high_speed_effect_changes_amplitude"] = {
        "paper": "Figs. 8, 9: optimized model has smaller amplitude", "cases": hs,
        "note": "change = high-speed model / model without high-speed terms - 1"}
    f6 = {f"{r['model']}|D{r['defect']}": {k: r[k] for k in ("Q_load_zone_n", "force_dip_duration_s",
                                                             "Q_min_in_defect_n")} for r in fig6_res}
    out["fig6_contact_force"] = {"paper": "Fig. 6: larger force with high-speed effect; wider dip for longer "
                                          "defects", "cases": f6}
    return out


def table5() -> list[dict]:
    rows = []
    z, D, dm = BEARING.n_balls, BEARING.ball_diameter, BEARING.pitch_diameter
    for d, rpm, paper in TABLE5:
        fr = rpm / 60
        kin = kinematic_frequencies(BEARING, rpm)
        qs = quasi_static(rpm, TEST_RADIAL_N)
        rows.append({"defect": d, "speed_rpm": rpm, "paper_hz": paper,
                     "paper_formula_hz": z / 2 * fr * (1 - 0.15 * D / dm),  # reference §3.4: 0.15 for cos 15 deg
                     "bpfo_kinematic_hz": kin["bpfo"], "bpfo_quasi_static_hz": float(qs.frequencies_hz["bpfo"]),
                     "bpfi_kinematic_hz": kin["bpfi"], "paper_over_shaft": paper / fr})
    return rows


# ----------------------------------------------------------------------------------------------------------

def _jsonable(o):
    if isinstance(o, dict):
        return {k: _jsonable(v) for k, v in o.items()}
    if isinstance(o, list | tuple):
        return [_jsonable(v) for v in o]
    if isinstance(o, np.generic):
        return o.item()
    if isinstance(o, float) and not math.isfinite(o):
        return None
    return o


def main(argv=None) -> dict:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--out", required=True, type=Path, help="output folder for the PNGs and summary.json")
    ap.add_argument("--quick", action="store_true", help="reduced setting (shorter signals, fewer cases)")
    args = ap.parse_args(argv)
    import matplotlib

    matplotlib.use("Agg")
    settings = QUICK if args.quick else FULL
    out_dir = args.out
    out_dir.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    cases, signals = run_cases(settings)
    f6 = fig6(settings, out_dir)
    emu = per_pass_emulation(settings)
    fig7(cases, signals, settings, out_dir)
    for which in ("fig8", "fig9"):
        for cap in ("none", "rolling"):
            fig8_9(cases, signals, settings, out_dir, which, cap)
    a_table = sec4_2(cases, settings, out_dir)
    summary = {"paper": "Qin, Li, Cao, Chen, Mech. Mach. Theory 143 (2020) 103627", "bearing": BEARING.name,
               "settings": dataclasses.asdict(settings) | {"quick": args.quick, "seed": SEED,
                                                            "impulse_fraction": IMPULSE_FRACTION},
               "hertz_k_total_n_m1_5": bearing_hertz_constants(BEARING).k_total,
               "table5": table5(), "findings": findings(cases, f6, emu), "fig6": f6, "per_pass_emulation": emu,
               "sec4_2": a_table, "cases": cases}
    summary["wall_time_s"] = time.perf_counter() - t0
    (out_dir / "summary.json").write_text(json.dumps(_jsonable(summary), indent=1))
    print(f"wrote {out_dir}/summary.json and {len(list(out_dir.glob('*.png')))} figures "
          f"in {summary['wall_time_s']:.1f} s")
    return summary


if __name__ == "__main__":
    main()
