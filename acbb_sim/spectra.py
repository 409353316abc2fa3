"""Spectra and condition indicators for bearing vibration signals.

Pure functions on arrays. Every function works on the last axis, so a batch of signals of shape
``(..., n)`` is processed in one call; leading axes are carried through unchanged.

References
----------
.. [1] R. B. Randall, J. Antoni, "Rolling element bearing diagnostics - A tutorial",
   Mechanical Systems and Signal Processing 25 (2011) 485-520.
.. [2] G. Heinzel, A. Ruediger, R. Schilling, "Spectrum and spectral density estimation by the Discrete
   Fourier transform (DFT), including a comprehensive list of window functions and some new flat-top
   windows", Max-Planck-Institut fuer Gravitationsphysik, 2002 (linear-spectrum scaling by S1 = sum(w)).
.. [3] Y. Qin, X. Li, H. Cao, X. Chen, "A fault dynamic model of high-speed angular contact ball
   bearings", Mechanism and Machine Theory 143 (2020) 103627 (Tables 6-7: RMSE, MAE, SD).
.. [4] P. Borghesani, P. Pennacchi, R. B. Randall, N. Sawalhi, R. Ricci, "Application of cepstrum pre-whitening
   for the diagnosis of bearing faults under variable speed conditions", Mechanical Systems and Signal
   Processing 36 (2013) 370-384 (eq. 7: ``x_cpw = IFFT(X / |X|)``).
"""

from __future__ import annotations

import numpy as np
import scipy.fft
import scipy.signal
import scipy.stats

__all__ = [
    "amplitude_spectrum",
    "prewhiten",
    "squared_envelope_spectrum",
    "spectral_peak",
    "harmonic_energy",
    "comparison_metrics",
    "rms",
    "kurtosis",
    "crest_factor",
]


def _check_fs(fs: float) -> float:
    fs = float(fs)
    if not np.isfinite(fs) or fs <= 0:
        raise ValueError(f"fs: must be a finite sampling rate > 0 [Hz], got {fs}")
    return fs


def _as_signal(x, name: str = "x") -> np.ndarray:
    x = np.asarray(x, dtype=float)
    if x.ndim == 0 or x.shape[-1] == 0:
        raise ValueError(f"{name}: must have at least one sample on its last axis, got shape {x.shape}")
    return x


def _is_positive_int(value) -> bool:
    return isinstance(value, (int, np.integer)) and not isinstance(value, bool) and value >= 1


def amplitude_spectrum(x, fs: float, window="hann") -> tuple[np.ndarray, np.ndarray]:
    """Single-sided amplitude spectrum, corrected for the window's coherent gain.

    ``amp = c_k |rfft(w x)| / sum(w)`` with ``c_k = 2`` except at DC and (for even ``n``) Nyquist, where
    ``c_k = 1``. A sinusoid ``A sin(2 pi f t)`` with ``f`` on a bin therefore shows a peak of exactly ``A``;
    dividing by ``sum(w)`` (``n`` times the coherent gain) is the amplitude ("linear spectrum")
    normalisation of Heinzel et al. 2002 [2]_. Off-bin tones read low by the window's scalloping
    loss (up to 1.42 dB for Hann).

    Parameters
    ----------
    x : array_like, shape (..., n)
        Signal [any unit, e.g. m/s^2]. Transformed along the last axis.
    fs : float
        Sampling rate [Hz].
    window : str, tuple or None, optional
        Window passed to :func:`scipy.signal.get_window` (periodic/DFT-even form), e.g. ``"hann"``,
        ``("kaiser", 14)``, ``"flattop"``. ``None`` or ``"boxcar"`` means no window.

    Returns
    -------
    freqs : ndarray, shape (n // 2 + 1,)
        Bin frequencies [Hz].
    amp : ndarray, shape (..., n // 2 + 1)
        Peak amplitude per bin [unit of x].
    """
    x = _as_signal(x)
    fs = _check_fs(fs)
    n = x.shape[-1]
    w = np.ones(n) if window is None else scipy.signal.get_window(window, n, fftbins=True)
    spec = np.abs(scipy.fft.rfft(x * w, axis=-1)) / np.sum(w)
    # Single-sided: fold the negative frequencies onto the positive ones, except DC and Nyquist.
    if n % 2 == 0:
        spec[..., 1:-1] *= 2.0
    else:
        spec[..., 1:] *= 2.0
    return scipy.fft.rfftfreq(n, d=1.0 / fs), spec


def prewhiten(x, window="hann") -> np.ndarray:
    """Cepstrum pre-whitening: every Fourier coefficient set to unit magnitude, its phase kept.

    ``x_cpw = irfft(X / |X|)`` with ``X = rfft(w x)`` (Borghesani et al. 2013 [4]_, eq. 7: the real cepstrum set
    to zero at all quefrencies but zero). It removes at once the discrete lines (shaft harmonics, mains) and the
    spectral colour (transfer-path resonances, coloured noise), and keeps the timing of the impulses in the
    phase, so the squared envelope of the result shows the bearing-fault periodicity whatever the structure it
    passed through. Zero bins stay zero.

    The taper ``w`` matters on short windows: the leakage skirt of a strong line that falls between bins
    decays only as 1/(bin distance) without one, and whitening raises every bin of that skirt to unit
    magnitude, so a single off-bin tone turns into an edge transient that swamps the impulses.

    Parameters
    ----------
    x : array_like, shape (..., n)
        Signal [any unit]. Processed along the last axis.
    window : str, tuple or None, optional
        Taper passed to :func:`scipy.signal.get_window` (periodic form) before the transform; ``None``: none.
        Default ``"hann"``.

    Returns
    -------
    ndarray, shape (..., n)
        The whitened signal [dimensionless]: a flat amplitude spectrum of unit magnitude per bin.
    """
    x = _as_signal(x)
    n = x.shape[-1]
    if window is not None:
        x = x * scipy.signal.get_window(window, n, fftbins=True)
    spec = scipy.fft.rfft(x, axis=-1)
    mag = np.abs(spec)
    unit = np.divide(spec, mag, out=np.zeros_like(spec), where=mag > 0)
    return scipy.fft.irfft(unit, n=n, axis=-1)


def squared_envelope_spectrum(
    x, fs: float, band: tuple[float, float] | None = None, filter_order: int = 4
) -> tuple[np.ndarray, np.ndarray]:
    """Squared envelope spectrum (SES), optionally of a band-passed signal.

    The "benchmark" envelope analysis of Randall & Antoni 2011 [1]_:

    1. optional zero-phase Butterworth band-pass ``band = (f_lo, f_hi)`` (forward-backward, so the
       effective order is ``2 * filter_order`` and the phase is zero);
    2. analytic signal ``x_a = x + j H{x}`` (:func:`scipy.signal.hilbert`);
    3. squared envelope ``e = |x_a|^2``, with its mean removed so the DC bin does not dominate;
    4. ``ses = |rfft(e)| / n``.

    No window is applied. Note the normalisation: for ``x = (1 + m cos(2 pi f_m t)) cos(2 pi f_c t)`` the
    squared envelope contains ``2 m cos(2 pi f_m t)``, which shows as ``m`` at ``f_m`` (half the cosine
    amplitude, since the spectrum is not doubled).

    Parameters
    ----------
    x : array_like, shape (..., n)
        Signal [unit U, e.g. m/s^2]. Processed along the last axis.
    fs : float
        Sampling rate [Hz].
    band : tuple of float or None, optional
        Pass band ``(f_lo, f_hi)`` [Hz], with ``0 < f_lo < f_hi < fs / 2``. ``None`` (default) uses the
        full-band signal.
    filter_order : int, optional
        Order of the Butterworth band-pass prototype (:func:`scipy.signal.butter`, ``output="sos"``),
        applied with :func:`scipy.signal.sosfiltfilt`. Default 4.

    Returns
    -------
    freqs : ndarray, shape (n // 2 + 1,)
        Bin frequencies [Hz].
    ses : ndarray, shape (..., n // 2 + 1)
        Magnitude of the squared-envelope spectrum [U^2].

    Raises
    ------
    ValueError
        If ``band`` is not ``0 < f_lo < f_hi < fs / 2`` or ``filter_order`` is not a positive integer.
    """
    x = _as_signal(x)
    fs = _check_fs(fs)
    n = x.shape[-1]
    if band is not None:
        try:
            f_lo, f_hi = (float(f) for f in band)
        except (TypeError, ValueError):
            raise ValueError(f"band: must be a pair (f_lo, f_hi) in Hz, got {band!r}") from None
        if not (0.0 < f_lo < f_hi < fs / 2):
            raise ValueError(
                f"band: must satisfy 0 < f_lo < f_hi < fs/2 = {fs / 2:g} Hz, got ({f_lo:g}, {f_hi:g})"
            )
        if not _is_positive_int(filter_order):
            raise ValueError(f"filter_order: must be a positive integer, got {filter_order!r}")
        sos = scipy.signal.butter(int(filter_order), (f_lo, f_hi), btype="bandpass", output="sos", fs=fs)
        x = scipy.signal.sosfiltfilt(sos, x, axis=-1)
    # Randall & Antoni 2011: squared magnitude of the analytic signal (squared envelope).
    env2 = np.abs(scipy.signal.hilbert(x, axis=-1)) ** 2
    env2 -= np.mean(env2, axis=-1, keepdims=True)
    ses = np.abs(scipy.fft.rfft(env2, axis=-1)) / n
    return scipy.fft.rfftfreq(n, d=1.0 / fs), ses


def _band_mask(freqs: np.ndarray, spec: np.ndarray, f_lo: float, f_hi: float) -> np.ndarray:
    if freqs.ndim != 1 or spec.shape[-1] != freqs.shape[0]:
        raise ValueError(
            f"spec: last axis must match freqs, got freqs shape {freqs.shape} and spec shape {spec.shape}"
        )
    if not f_lo <= f_hi:
        raise ValueError(f"f_lo: must be <= f_hi, got f_lo={f_lo:g} Hz, f_hi={f_hi:g} Hz")
    return (freqs >= f_lo) & (freqs <= f_hi)


def spectral_peak(freqs, spec, f_lo: float, f_hi: float):
    """Frequency of the largest spectral value inside ``[f_lo, f_hi]``.

    Parameters
    ----------
    freqs : array_like, shape (m,)
        Bin frequencies [Hz].
    spec : array_like, shape (..., m)
        Spectrum (any non-negative measure: amplitude, SES, PSD).
    f_lo, f_hi : float
        Inclusive search band [Hz].

    Returns
    -------
    float or ndarray, shape (...)
        Frequency of the maximum [Hz]: a float for 1-D ``spec``, else one value per leading index.
        Ties resolve to the lowest frequency.

    Raises
    ------
    ValueError
        If no bin lies in ``[f_lo, f_hi]`` or the shapes disagree.
    """
    freqs = np.asarray(freqs, dtype=float)
    spec = np.asarray(spec, dtype=float)
    mask = _band_mask(freqs, spec, f_lo, f_hi)
    if not mask.any():
        raise ValueError(
            f"f_lo, f_hi: no bin in [{f_lo:g}, {f_hi:g}] Hz (freqs span {freqs[0]:g}..{freqs[-1]:g})"
        )
    peak = freqs[mask][np.argmax(spec[..., mask], axis=-1)]
    return float(peak) if spec.ndim == 1 else peak


def harmonic_energy(freqs, spec, f0: float, n_harmonics: int = 3, tol_hz: float | None = None):
    """Sum of the spectrum over narrow bands around the first harmonics of ``f0``.

    ``E = sum_b spec[b]`` over the bins ``b`` with ``|freqs[b] - k f0| <= tol_hz`` for some
    ``k = 1..n_harmonics``. A bin near two harmonics is counted once. Harmonics above the last bin add
    nothing. Use with an SES to score a fault frequency (BPFO, BPFI, 2 BSF), as in the envelope
    diagnostics of Randall & Antoni 2011 [1]_.

    Parameters
    ----------
    freqs : array_like, shape (m,)
        Bin frequencies [Hz], uniformly spaced.
    spec : array_like, shape (..., m)
        Spectrum [any unit]; typically 1-D.
    f0 : float
        Fundamental [Hz], > 0.
    n_harmonics : int, optional
        Number of harmonics ``k = 1..n_harmonics``. Default 3.
    tol_hz : float or None, optional
        Half-width of each band [Hz]. Default: two bins, ``2 * (freqs[1] - freqs[0])``.

    Returns
    -------
    float or ndarray, shape (...)
        Summed spectrum [unit of spec]: a float for 1-D ``spec``.
    """
    freqs = np.asarray(freqs, dtype=float)
    spec = np.asarray(spec, dtype=float)
    _band_mask(freqs, spec, 0.0, 0.0)  # shape check only
    if not (np.isfinite(f0) and f0 > 0):
        raise ValueError(f"f0: must be > 0 [Hz], got {f0}")
    if not _is_positive_int(n_harmonics):
        raise ValueError(f"n_harmonics: must be a positive integer, got {n_harmonics!r}")
    if tol_hz is None:
        if freqs.size < 2:
            raise ValueError(
                "tol_hz: cannot default to two bins with fewer than two frequencies; pass tol_hz"
            )
        tol_hz = 2.0 * (freqs[1] - freqs[0])
    if not tol_hz >= 0:
        raise ValueError(f"tol_hz: must be >= 0 [Hz], got {tol_hz}")
    k = np.arange(1, int(n_harmonics) + 1)
    mask = np.any(np.abs(freqs[None, :] - k[:, None] * f0) <= tol_hz, axis=0)
    energy = np.sum(spec[..., mask], axis=-1)
    return float(energy) if spec.ndim == 1 else energy


def comparison_metrics(a, b) -> dict[str, float]:
    """Error statistics between two signals, as used by Qin et al. 2020 [3]_, Tables 6-7.

    With ``e = a - b`` over all elements:
    ``rmse = sqrt(mean(e^2))``, ``mae = mean(|e|)``, ``sd = sqrt(mean((e - mean(e))^2))``
    (population standard deviation, ``ddof = 0``).

    Parameters
    ----------
    a, b : array_like, same shape
        Compared quantities [unit U], e.g. simulated and reference contact angles.

    Returns
    -------
    dict
        ``{"rmse": float, "mae": float, "sd": float}`` [U].

    Raises
    ------
    ValueError
        If ``a`` and ``b`` differ in shape or are empty.
    """
    a = np.asarray(a, dtype=float)
    b = np.asarray(b, dtype=float)
    if a.shape != b.shape:
        raise ValueError(f"a, b: must have equal shapes, got {a.shape} and {b.shape}")
    if a.size == 0:
        raise ValueError("a, b: must not be empty")
    e = a - b
    return {
        "rmse": float(np.sqrt(np.mean(e**2))),
        "mae": float(np.mean(np.abs(e))),
        "sd": float(np.std(e)),
    }


def rms(x) -> np.ndarray:
    """Root mean square over the last axis.

    Parameters
    ----------
    x : array_like, shape (..., n)
        Signal [unit U].

    Returns
    -------
    ndarray or float, shape (...)
        ``sqrt(mean(x^2))`` [U].
    """
    x = _as_signal(x)
    return np.sqrt(np.mean(x**2, axis=-1))


def kurtosis(x) -> np.ndarray:
    """Pearson kurtosis over the last axis (a Gaussian gives 3).

    ``K = mean((x - mu)^4) / mean((x - mu)^2)^2`` (:func:`scipy.stats.kurtosis` with ``fisher=False``,
    biased estimator). The classic impulsiveness indicator for bearing faults (Randall & Antoni
    2011 [1]_); a periodic impulse train with one impulse every ``N`` samples gives ``K ~ N``.

    Parameters
    ----------
    x : array_like, shape (..., n)
        Signal [any unit].

    Returns
    -------
    ndarray or float, shape (...)
        Kurtosis [-]. NaN for a constant signal.
    """
    x = _as_signal(x)
    return scipy.stats.kurtosis(x, axis=-1, fisher=False, bias=True)


def crest_factor(x) -> np.ndarray:
    """Crest factor ``max|x| / rms(x)`` over the last axis (a sine gives sqrt(2)).

    Parameters
    ----------
    x : array_like, shape (..., n)
        Signal [any unit].

    Returns
    -------
    ndarray or float, shape (...)
        Crest factor [-]. NaN (with a RuntimeWarning) for an all-zero signal.
    """
    x = _as_signal(x)
    return np.max(np.abs(x), axis=-1) / rms(x)
