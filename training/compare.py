"""Simulated versus measured signals: the paper's Table 6-7 metrics plus measures fit for unsynchronised signals.

Qin et al. 2020 (Tables 6-7) compare a simulated and a measured signal sample by sample (RMSE, MAE, SD of the
error). Two vibration records are never synchronised, so those numbers mostly measure amplitude; we report them,
after resampling both to a common rate and z-scoring, next to what is meaningful: the distance between the
normalised squared envelope spectra on a shaft-order axis (speed-independent), the error of the dominant fault
line, and kurtosis and crest factor side by side.
"""

from __future__ import annotations

import numpy as np

from acbb_sim.physics.sensor import resample
from acbb_sim.physics.spectra import (
    comparison_metrics,
    crest_factor,
    kurtosis,
    rms,
    spectral_peak,
    squared_envelope_spectrum,
)

from .features import envelope_order

__all__ = ["ENVELOPE_ORDERS", "compare_signals", "simulated_counterpart"]

ENVELOPE_ORDERS = np.linspace(0.0, 20.0, 1024)  # the envelope distance's order axis [-]: the DC region to 20 orders


def compare_signals(real, fs_real: float, sim, fs_sim: float, shaft_hz: float, fault_hz: float | None,
                    band=None) -> dict:
    """All comparison metrics between a measured and a simulated signal (module docstring).

    Parameters
    ----------
    real, sim : 1-D signals [m/s^2];  fs_real, fs_sim : [Hz];  shaft_hz : [Hz] (of the real recording)
    fault_hz : expected fault line [Hz] (BPFO, BPFI or 2xBSF), or None
    band : (lo, hi) demodulation band [Hz], or None (the whole band)

    Returns
    -------
    dict with ``table67`` (rmse, mae, sd of the z-scored error), ``envelope_distance`` (total-variation distance
    between the order-axis envelope spectra, 0 equal .. 1 disjoint), ``fault_line_hz`` (measured, simulated,
    expected) and ``fault_line_error_hz``, and ``kurtosis`` / ``crest_factor`` / ``rms`` side by side.
    """
    real = np.asarray(real, float)
    sim = np.asarray(sim, float)
    if fs_sim != fs_real:
        sim = resample(sim, fs_sim, fs_real)
    n = min(len(real), len(sim))
    a = (real[:n] - real[:n].mean()) / (real[:n].std() + 1e-300)
    b = (sim[:n] - sim[:n].mean()) / (sim[:n].std() + 1e-300)
    out = {"n_samples": int(n), "fs_hz": float(fs_real), "table67": comparison_metrics(b, a)}
    # the one envelope-order spectrum (training.features.envelope_order), as a distribution over ENVELOPE_ORDERS
    rel = None if band is None else (band[0] / fs_real, band[1] / fs_real)
    er, es = (envelope_order(x[:n] - np.mean(x[:n]), fs_real, 60.0 * shaft_hz, orders=ENVELOPE_ORDERS, band=rel,
                             normalise="unit_sum")[0] for x in (real, sim))
    out["envelope_distance"] = float(0.5 * np.abs(er - es).sum())
    if fault_hz:
        fr, sr = squared_envelope_spectrum(real[:n] - real[:n].mean(), fs_real, band=band)
        fs_, ss = squared_envelope_spectrum(sim[:n] - sim[:n].mean(), fs_real, band=band)
        lo, hi = 0.8 * fault_hz, 1.2 * fault_hz
        pr, ps = spectral_peak(fr, sr, lo, hi), spectral_peak(fs_, ss, lo, hi)
        out["fault_line_hz"] = {"measured": float(pr), "simulated": float(ps), "expected": float(fault_hz)}
        out["fault_line_error_hz"] = {"measured_vs_simulated": float(ps - pr),
                                      "measured_vs_expected": float(pr - fault_hz)}
    out["kurtosis"] = {"measured": float(kurtosis(real[:n])), "simulated": float(kurtosis(sim[:n]))}
    out["crest_factor"] = {"measured": float(crest_factor(real[:n])), "simulated": float(crest_factor(sim[:n]))}
    out["rms_m_s2"] = {"measured": float(rms(real[:n] - real[:n].mean())),
                       "simulated": float(rms(sim[:n] - sim[:n].mean()))}
    return out


def simulated_counterpart(rec, *, radial_load_n: float = 300.0, axial_load_n: float = 0.0,
                          defect_length_mm: float = 0.356, noise_rms_m_s2: float = 0.05, slip_std: float = 0.01,
                          max_duration_s: float = 1.0, seed: int = 1) -> np.ndarray:
    """A simulation of a measured recording's bearing, speed, rate and class, to set beside it in a figure.

    What ``acbb benchmark`` draws per class (``envelope_<label>.png``): the measured squared envelope spectrum over
    this one's, so a reader sees whether the fault lines the model was trained on are those of the recording. Only
    the recording's bearing, speed, sample rate, label and (where known) defect size come from the recording; the
    rest are the arguments, whose defaults stand for a CWRU drive-end test (no transfer path, a light noise floor).

    Parameters
    ----------
    rec : acbb_sim.dataset.recordings.Recording
        The measured recording (its ``bearing``, ``speed_rpm`` [rev/min], ``fs_hz`` [Hz], ``label``,
        ``defect_size_mm`` [mm] or None, ``signal`` for the duration).
    radial_load_n, axial_load_n : float
        Loads [N] (CWRU's are not published; 300 N radial is a light motor-weight load).
    defect_length_mm : float
        Defect length [mm] where the recording has none (healthy recordings get 0): 0.356 mm = 0.014 in, CWRU's
        middle size.
    noise_rms_m_s2 : float
        Sensor noise [m/s^2].
    slip_std : float
        Ball-pass jitter [-] (relative standard deviation of the cage speed).
    max_duration_s : float
        Longest simulation [s]; shorter when the recording is.
    seed : int
        The simulation's seed.

    Returns
    -------
    ndarray, shape (n,)
        ``accel_y_m_s2`` [m/s^2] at ``rec.fs_hz``.
    """
    from acbb_sim.dataset.simulate import SimulationConfig, simulate

    size = rec.defect_size_mm or defect_length_mm
    cfg = SimulationConfig(bearing=rec.bearing, speed_rpm=rec.speed_rpm, radial_load_n=radial_load_n,
                           axial_load_n=axial_load_n, fault=rec.label,
                           defect_length_mm=0.0 if rec.label == "healthy" else size,
                           duration_s=min(max_duration_s, len(rec.signal) / rec.fs_hz), fs_hz=rec.fs_hz,
                           noise_rms_m_s2=noise_rms_m_s2, transfer_modes=None, slip_std=slip_std, seed=seed)
    return np.asarray(simulate(cfg)["accel_y_m_s2"], float)
