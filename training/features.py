"""Window -> model input, and window -> classical features for the baseline.

Pure functions on arrays, batched over leading axes ``(..., n)``. The two input representations:

``raw``
    The z-scored time window, unchanged: ``(..., n)``.
``envelope_order``
    The squared-envelope spectrum (Randall & Antoni 2011) of the z-scored window, resampled from its
    frequency axis [Hz] onto a fixed shaft-order axis ``order = f / f_shaft`` with ``f_shaft = speed_rpm / 60``,
    then z-scored: ``(..., n_orders)``. Fault frequencies are (nearly) fixed multiples of the shaft speed, so one
    model sees BPFO/BPFI/2xBSF at the same positions whatever the speed and sample rate.

``envelope_order`` is the project's one envelope-order spectrum: the simulated-vs-measured comparison
(``training.compare``) calls it too, on its own order axis and normalised to unit sum (``normalise="unit_sum"``)
instead of z-scored.
"""

from __future__ import annotations

import numpy as np

from acbb_sim.physics.spectra import crest_factor, harmonic_energy, kurtosis, prewhiten, rms, squared_envelope_spectrum

__all__ = ["REPRESENTATIONS", "WHITEN_MODES", "NORMALISATIONS", "zscore", "order_axis", "envelope_order", "represent",
           "FEATURE_NAMES", "classical_features"]

REPRESENTATIONS = ("raw", "envelope_order")
WHITEN_MODES = ("none", "whitened", "both")  # not on/off: YAML reads those as booleans
NORMALISATIONS = ("zscore", "unit_sum")  # envelope_order: the model input; the comparison's distribution


def zscore(x: np.ndarray) -> np.ndarray:
    """Zero mean, unit standard deviation over the last axis, so absolute amplitude cannot leak labels.

    Scale-free down to any amplitude (a healthy simulated bearing under axial preload vibrates at ~1e-11 m/s^2,
    far below any absolute epsilon); a constant window becomes zeros.
    """
    x = np.asarray(x, dtype=np.float64)
    mu = x.mean(axis=-1, keepdims=True)
    sd = x.std(axis=-1, keepdims=True)
    return np.divide(x - mu, sd, out=np.zeros_like(x), where=sd > 0)


def order_axis(max_order: float, n_orders: int) -> np.ndarray:
    """Bin centres of the shaft-order axis [-]: ``n_orders`` points from ``max_order / n_orders`` to ``max_order``."""
    return np.linspace(max_order / n_orders, max_order, n_orders)


def envelope_order(x: np.ndarray, fs_hz: np.ndarray, speed_rpm: np.ndarray, max_order: float = 32.0,
                   n_orders: int = 512, band: tuple[float, float] | None = None, log: bool = False,
                   whiten: bool = False, *, orders: np.ndarray | None = None, normalise: str = "zscore",
                   min_order: float = 0.5, floor_below: float = 0.0, segments: int = 1) -> np.ndarray:
    """Squared-envelope spectrum on a shaft-order axis, z-scored (the model input) or normalised to unit sum.

    Parameters
    ----------
    x : ndarray, shape (B, n)
        Windows [any unit] (z-scored or not: the result is scale-free).
    fs_hz : ndarray, shape (B,)
        Sampling rate of each window [Hz].
    speed_rpm : ndarray, shape (B,)
        Shaft speed of each window [rpm]; the order axis is ``f / (speed_rpm / 60)``.
    max_order, n_orders : float, int
        Extent and number of bins of the order axis. Orders above a window's Nyquist order read 0.
    band : (lo, hi) fractions of fs, "kurtogram", optional
        Band-pass before demodulation (the resonance band where impacts live, Randall & Antoni 2011); None: none;
        ``"kurtogram"``: each window's own band of largest spectral kurtosis
        (``acbb_sim.physics.spectra.kurtogram_band``,
        Antoni 2007; bands at least ``max_order / 2`` shaft orders wide and starting that high, so the shaft
        harmonics stay out and three BPFI harmonics fit), applied as an ideal FFT band-pass.
    log : bool
        Compress each spectrum to ``log1p(SES / median(SES))`` before the z-score: lines count by how far they
        stand above the window's own floor, not by their share of the window's power (scale-free either way).
    whiten : bool
        Cepstrum pre-whitening (``acbb_sim.physics.spectra.prewhiten``, Borghesani et al. 2013) of each window before
        the band-pass: the envelope then sees impulse timing, not the transfer path's resonances or discrete lines.
    orders : ndarray, shape (L,), optional
        The order axis [-]; None: ``order_axis(max_order, n_orders)`` (the model input's).
    normalise : {"zscore", "unit_sum"}
        ``"zscore"``: each spectrum z-scored, float32 (the model input). ``"unit_sum"``: the orders below
        ``min_order`` (the DC region) set to 0, then each spectrum divided by its sum (left as is where that is 0),
        float64: a distribution over orders (``training.compare``'s envelope distance).
    min_order : float
        ``"unit_sum"`` only: the lowest order kept [-].
    floor_below : float
        The orders below it [-] set to the spectrum's median (its floor) before the log and the z-score, so that
        they carry nothing; 0: none (``WindowSpec.low_order_floor``).
    segments : int
        Welch's averaging (Welch, IEEE Trans. Audio Electroacoust. 15 (1967) 70): each window is cut into this many
        equal, contiguous segments (after the pre-whitening; the last ``n mod segments`` samples dropped), and its
        spectrum is the mean of theirs. The order resolution is one segment's (``segments`` x the bin spacing of the
        whole window), and the variance of the noise floor's bins falls by about that factor, so a steady line
        stands out from the floor's scatter where a single spectrum's chance peaks would match it. 1: one spectrum
        of the whole window (``WindowSpec.envelope_segments``).

    Returns
    -------
    ndarray, shape (B, n_orders) or (B, L)
        float32 (``"zscore"``) or float64 (``"unit_sum"``).
    """
    if normalise not in NORMALISATIONS:
        raise ValueError(f"normalise: must be one of {', '.join(NORMALISATIONS)}, got {normalise!r}")
    x = np.atleast_2d(np.asarray(x, dtype=np.float64))
    fs_hz = np.broadcast_to(np.asarray(fs_hz, dtype=np.float64), x.shape[:1])
    speed_rpm = np.broadcast_to(np.asarray(speed_rpm, dtype=np.float64), x.shape[:1])
    if whiten:
        x = prewhiten(x)
    if segments < 1 or x.shape[-1] // segments < 16:
        raise ValueError(f"segments: must be >= 1 and leave >= 16 samples a segment, got {segments} for windows "
                         f"of {x.shape[-1]}")
    orders = order_axis(max_order, n_orders) if orders is None else np.asarray(orders, dtype=np.float64)
    out = np.empty((x.shape[0], orders.size))
    for fs in np.unique(fs_hz):  # one SES call per sample rate, batched over its windows
        idx = np.flatnonzero(fs_hz == fs)
        if isinstance(band, str):
            freqs, ses = _kurtogram_ses(x[idx], fs, 0.5 * max_order * speed_rpm[idx].max() / 60.0)
        else:
            hz = None if band is None else (band[0] * fs, band[1] * fs)
            if segments == 1:
                freqs, ses = squared_envelope_spectrum(x[idx], fs, band=hz)  # (b, n // 2 + 1)
            else:  # Welch: the mean spectrum of the window's segments, (b, n // segments // 2 + 1)
                m = x.shape[-1] // segments
                freqs, ses = squared_envelope_spectrum(x[idx][:, :m * segments].reshape(-1, m), fs, band=hz)
                ses = ses.reshape(len(idx), segments, -1).mean(axis=1)
        for k, j in enumerate(idx):
            out[j] = np.interp(orders, freqs / (speed_rpm[j] / 60.0), ses[k], right=0.0)
    if floor_below > 0:
        low = orders < floor_below
        if low.any():
            out[:, low] = np.median(out, axis=-1, keepdims=True)
    if log:
        med = np.median(out, axis=-1, keepdims=True)
        out = np.log1p(np.divide(out, med, out=np.zeros_like(out), where=med > 0))
    if normalise == "unit_sum":
        out[:, orders < min_order] = 0.0
        total = out.sum(axis=-1, keepdims=True)
        return np.divide(out, total, out=out.copy(), where=total > 0)
    return zscore(out).astype(np.float32)


def _kurtogram_ses(x: np.ndarray, fs_hz: float, min_hz: float) -> tuple[np.ndarray, np.ndarray]:
    """Squared-envelope spectra ``(B, n // 2 + 1)`` of windows ``x (B, n)`` [any unit] at ``fs_hz`` [Hz], each
    demodulated in its own band of largest spectral kurtosis (``kurtogram_band``, Antoni 2007).

    ``min_hz`` [Hz] is both the lowest band edge allowed (the shaft and mains lines stay out) and the narrowest
    band: a band of width w only carries envelope lines below w, so the tree stops at the level whose bands are
    still ``min_hz`` wide (``envelope_order`` passes half its order axis, 16 orders: 3 x BPFI of a 9-ball bearing).
    Then an ideal FFT band-pass to the analytic band signal ``c``, squared envelope ``|c|^2`` less its mean,
    ``|rfft| / n`` (the normalisation of ``squared_envelope_spectrum``)."""
    from acbb_sim.physics.spectra import kurtogram_band

    n = x.shape[-1]
    max_level = int(np.clip(np.floor(np.log2(fs_hz / (2.0 * min_hz))), 1, 6))  # bands fs / 2^(k+1) >= min_hz
    ok = min_hz < 0.25 * fs_hz
    lo, hi = kurtogram_band(x, fs_hz, max_level=max_level, min_hz=min_hz if ok else None)  # (B,), (B,) [Hz]
    f = np.fft.fftfreq(n, 1.0 / fs_hz)  # (n,)
    keep = (f[None, :] >= lo[:, None]) & (f[None, :] <= hi[:, None]) & (f[None, :] > 0)  # (B, n)
    c = np.fft.ifft(2.0 * np.fft.fft(x, axis=-1) * keep, axis=-1)  # analytic band signal (B, n)
    e = np.abs(c) ** 2
    e -= e.mean(axis=-1, keepdims=True)
    return np.fft.rfftfreq(n, 1.0 / fs_hz), np.abs(np.fft.rfft(e, axis=-1)) / n


def log_rms(windows: np.ndarray) -> np.ndarray:
    """log10 of each window's RMS about its mean, in decades of the input unit (m/s^2): ``(B, C, n) -> (B, C)``."""
    sd = np.asarray(windows, dtype=np.float64).std(axis=-1)
    return np.log10(np.maximum(sd, 1e-12))


def represent(windows: np.ndarray, representation: str, fs_hz, speed_rpm, max_order: float = 32.0,
              n_orders: int = 512, envelope_band: tuple[float, float] | None = None,
              amplitude: bool = False, envelope_log: bool = False, envelope_whiten: str = "none",
              low_order_floor: float = 0.0, envelope_segments: int = 1) -> np.ndarray:
    """Windows ``(B, C, n)`` -> model input ``(B, C, L)`` (float32), each channel z-scored.

    ``envelope_whiten`` (``envelope_order`` only): ``"none"``, ``"whitened"`` (cepstrum pre-whitening before the
    envelope, ``envelope_order(whiten=True)``) or ``"both"``: the plain and the whitened spectrum of each signal
    channel, ``(B, 2C, L)``, plain first. ``low_order_floor`` (``envelope_order`` only): the orders below it read
    the spectrum's floor (``envelope_order(floor_below=...)``); ``envelope_segments``: the mean spectrum of that many
    segments of each window (``envelope_order(segments=...)``, Welch's averaging).

    With ``amplitude``, C more channels follow, each constant at ``log_rms`` of its signal channel: the absolute
    level, which z-scoring removes, for models that may use it (the defect size of a simulated dataset with a
    known sensor floor). Off by default: on real recordings of unknown gain the level is not a fault signature.
    """
    if representation not in REPRESENTATIONS:
        raise ValueError(f"representation: must be one of {', '.join(REPRESENTATIONS)}, got {representation!r}")
    if envelope_whiten not in WHITEN_MODES:
        raise ValueError(f"envelope_whiten: must be one of {', '.join(WHITEN_MODES)}, got {envelope_whiten!r}")
    w = zscore(windows)  # (B, C, n)
    B, C, n = w.shape
    if representation == "raw":
        x = w.astype(np.float32)
    else:
        fs = np.repeat(np.asarray(fs_hz, dtype=float), C)  # (B * C,)
        sp = np.repeat(np.asarray(speed_rpm, dtype=float), C)
        views = {"none": (False,), "whitened": (True,), "both": (False, True)}[envelope_whiten]
        x = np.concatenate([envelope_order(w.reshape(B * C, n), fs, sp, max_order, n_orders, envelope_band,
                                           envelope_log, wh, floor_below=low_order_floor,
                                           segments=envelope_segments).reshape(B, C, n_orders)
                            for wh in views], axis=1)
    if amplitude:
        level = np.broadcast_to(log_rms(windows)[:, :, None], (B, C, x.shape[-1])).astype(np.float32)
        x = np.concatenate([x, level], axis=1)  # (B, 2C or 3C, L)
    return x


FEATURE_NAMES = ("rms_m_s2", "kurtosis", "crest_factor", "ses_bpfo", "ses_bpfi", "ses_2bsf")


def classical_features(x: np.ndarray, fs_hz: float, bpfo_hz: float, bpfi_hz: float, bsf_hz: float,
                       n_harmonics: int = 3) -> np.ndarray:
    """Classical condition indicators of un-normalised windows of one recording (see ``FEATURE_NAMES``).

    RMS [m/s^2], kurtosis, crest factor, and the squared-envelope-spectrum energy at the first ``n_harmonics``
    harmonics of BPFO, BPFI and 2xBSF as a fraction of the total SES energy (scale-free; Randall & Antoni 2011).

    Parameters
    ----------
    x : ndarray, shape (n,) or (B, n)
        Acceleration window(s) [m/s^2], all at ``fs_hz`` from one shaft speed (the rows of a batch are computed
        alone: a window's features do not depend on the others).
    fs_hz, bpfo_hz, bpfi_hz, bsf_hz : float
        Sample rate and the row's characteristic frequencies [Hz].

    Returns
    -------
    ndarray, shape (6,) or (B, 6)
    """
    x = np.asarray(x, dtype=np.float64)
    freqs, ses = squared_envelope_spectrum(x, fs_hz)  # (..., n // 2 + 1)
    total = ses.sum(axis=-1) + 1e-30
    tol = 2.5 * (freqs[1] - freqs[0])
    bands = [harmonic_energy(freqs, ses, f0, n_harmonics, tol) / total for f0 in (bpfo_hz, bpfi_hz, 2 * bsf_hz)]
    return np.stack([rms(x), kurtosis(x), crest_factor(x), *bands], axis=-1).astype(np.float64)
