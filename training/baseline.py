"""The training-free envelope baseline: band-pass demodulation, squared envelope spectrum, energy at the fault
lines (Randall & Antoni, MSSP 25 (2011) 485), scored beside every model on real recordings (``training.benchmark``).

Fixed a priori from synthetic noise, never tuned on a real recording.
"""

from __future__ import annotations

import numpy as np

from acbb_sim.physics.spectra import DEMODULATION_BAND, harmonic_energy, squared_envelope_spectrum

__all__ = ["default_band", "envelope_diagnosis"]


def default_band(fs_hz: float) -> tuple[float, float]:
    """The demodulation band [Hz] at ``fs_hz`` [Hz]: ``acbb_sim.physics.spectra.DEMODULATION_BAND`` (0.15 fs, 0.45 fs),
    above the shaft harmonics, below the anti-alias roll-off. Fixed a priori (not tuned on any real recording)."""
    lo, hi = DEMODULATION_BAND
    return lo * fs_hz, hi * fs_hz


def envelope_diagnosis(x, fs_hz: float, frequencies_hz: dict, n_harmonics: int = 3, threshold: float = 15.0,
                       band: tuple[float, float] | None | str = "default") -> tuple[str, dict]:
    """Training-free envelope-analysis diagnosis of one window.

    The squared envelope spectrum (Randall & Antoni, MSSP 25 (2011) 485) is searched at the first
    ``n_harmonics`` harmonics of BPFO, BPFI and 2xBSF after band-pass demodulation (``default_band``), 2 bins
    tolerance; each fault's energy is divided by the
    energy a flat spectrum at the median SES level (above f_r/2) would put in the same bins. The fault with the
    largest ratio
    wins, unless that ratio is below ``threshold``: then the window is called healthy. The default threshold, 15,
    is twice the 99.9th percentile of the score of 2048-sample white-noise windows at 12 kHz (7.4): fixed from
    synthetic noise, never tuned on a real recording.

    Returns
    -------
    label : one of ``acbb_sim.dataset.recordings.LABELS``;  scores : dict fault -> ratio
    """
    x = np.asarray(x, dtype=float)
    band = default_band(fs_hz) if band == "default" else band
    f, ses = squared_envelope_spectrum(x - x.mean(), fs_hz, band=band)
    keep = f > 0.5 * frequencies_hz["shaft"]
    floor = float(np.median(ses[keep])) + 1e-300
    df = f[1] - f[0]
    scores = {}
    for fault, f0 in (("outer_race", frequencies_hz["bpfo"]), ("inner_race", frequencies_hz["bpfi"]),
                      ("ball", 2 * frequencies_hz["bsf"])):
        energy = harmonic_energy(f, ses, f0, n_harmonics=n_harmonics)
        n_bins = sum(int(np.sum(np.abs(f - k * f0) <= 2 * df)) for k in range(1, n_harmonics + 1))
        scores[fault] = float(energy / (max(n_bins, 1) * floor))
    best = max(scores, key=scores.get)
    return (best if scores[best] >= threshold else "healthy"), scores
