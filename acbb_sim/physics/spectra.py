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
.. [5] J. Antoni, "Fast computation of the kurtogram for the detection of transient faults", Mechanical
   Systems and Signal Processing 21 (2007) 108-124 (the 1/3-binary band tree; SK of a complex envelope
   ``<|c|^4> / <|c|^2>^2 - 2``).
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np
import scipy.fft
import scipy.signal
import scipy.stats

__all__ = [
    "DEMODULATION_BAND",
    "amplitude_spectrum",
    "prewhiten",
    "squared_envelope_spectrum",
    "spectral_peak",
    "harmonic_energy",
    "comparison_metrics",
    "rms",
    "kurtosis",
    "crest_factor",
    "kurtogram",
    "kurtogram_band",
]


# The default demodulation band [lo, hi] in fractions of fs, fixed a priori (never tuned on a real recording):
# above the shaft and mains harmonics, below the anti-alias roll-off; the realism profile's transfer-path modes sit
# in [0.125, 0.458] fs. The one default of the trainer (``TrainConfig.envelope_band``), the grids' standard profile
# (``training: envelope_band``) and the envelope baseline (``training.baseline.default_band``).
DEMODULATION_BAND = (0.15, 0.45)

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
    x, fs: float, band: tuple[float, float] | None = None, filter_order: int = 4, window=None
) -> tuple[np.ndarray, np.ndarray]:
    """Squared envelope spectrum (SES), optionally of a band-passed signal.

    The "benchmark" envelope analysis of Randall & Antoni 2011 [1]_:

    1. optional zero-phase Butterworth band-pass ``band = (f_lo, f_hi)`` (forward-backward, so the
       effective order is ``2 * filter_order`` and the phase is zero);
    2. analytic signal ``x_a = x + j H{x}`` (:func:`scipy.signal.hilbert`);
    3. squared envelope ``e = |x_a|^2``, with its mean removed so the DC bin does not dominate;
    4. ``ses = |rfft(w e)| / sum(w)``, ``w`` the window (none by default: ``|rfft(e)| / n``).

    Note the normalisation: for ``x = (1 + m cos(2 pi f_m t)) cos(2 pi f_c t)`` the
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
    window : str, tuple or None, optional
        Window on the squared envelope before its transform (:func:`scipy.signal.get_window`, periodic form, as
        :func:`amplitude_spectrum`), e.g. ``"hann"`` where a line between two bins should keep its height. ``None``
        (default): none.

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
        x = scipy.signal.sosfiltfilt(butter_bandpass(int(filter_order), f_lo, f_hi, fs), x, axis=-1)
    # Randall & Antoni 2011: squared magnitude of the analytic signal (squared envelope).
    env2 = np.abs(scipy.signal.hilbert(x, axis=-1)) ** 2
    env2 -= np.mean(env2, axis=-1, keepdims=True)
    if window is None:
        ses = np.abs(scipy.fft.rfft(env2, axis=-1)) / n
    else:
        w = scipy.signal.get_window(window, n, fftbins=True)
        ses = np.abs(scipy.fft.rfft(env2 * w, axis=-1)) / np.sum(w)
    return scipy.fft.rfftfreq(n, d=1.0 / fs), ses


def butter_bandpass(order: int, f_lo: float, f_hi: float, fs: float) -> np.ndarray:
    """Butterworth band-pass ``(f_lo, f_hi)`` [Hz] at ``fs`` [Hz] as second-order sections, shape
    ``(order, 6)`` (:func:`scipy.signal.butter`, ``output="sos"``), designed once per distinct argument: a training
    set asks for the same band thousands of times, and the design costs more than the filtering. A fresh copy."""
    return _butter_design(order, f_lo, f_hi, fs).copy()


@lru_cache(maxsize=256)
def _butter_design(order: int, f_lo: float, f_hi: float, fs: float) -> np.ndarray:
    return scipy.signal.butter(order, (f_lo, f_hi), btype="bandpass", output="sos", fs=fs)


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


_SK_TIE = 1e-9  # [-] spectral-kurtosis values closer than this to the best one count as tied


def _kurtogram_tree(max_level: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The 1/3-binary band tree of Antoni 2007 [5]_, as fractions of the Nyquist band.

    Returns ``(level, i, n_b)``, each shape (n_bands,): band ``i`` of the ``n_b`` equal bands of its level spans
    ``[i, i + 1] * (fs / 2) / n_b``; ``level = log2(n_b)``. Ordered by increasing level, then frequency.
    """
    n_per_level = [1]
    for k in range(1, max_level + 1):
        if k >= 2:
            n_per_level.append(3 * 2 ** (k - 2))  # 1/3 level k - 1 + log2(3) between levels k - 1 and k
        n_per_level.append(2**k)
    n_b = np.repeat(n_per_level, n_per_level)
    i = np.concatenate([np.arange(m) for m in n_per_level])
    return np.log2(n_b), i, n_b


def kurtogram(x, fs_hz: float, max_level: int = 4) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Spectral kurtosis of the complex envelope in every band of Antoni's fast-kurtogram tree.

    The band tree is that of Antoni 2007 [5]_ ("1/3-binary" tree): level 0 is ``[0, fs/2]``; level ``k``
    splits it into ``2^k`` equal bands; between levels ``k - 1`` and ``k`` (``k >= 2``) sits the 1/3 level
    ``k - 1 + log2(3)`` of ``3 * 2^(k - 2)`` equal bands (width ``fs / (3 * 2^(k - 1))``), up to level
    ``max_level``: ``2^(L+1) - 1 + 3 (2^(L-1) - 1)`` bands for ``L = max_level >= 1`` (52 for ``L = 4``).
    The level of a band is ``log2`` of the number of bands at its level (1.585, 2.585, ... for the 1/3 levels),
    as in Antoni's figures.

    For each band the complex envelope ``c`` is the analytic signal restricted to the band: the mean is
    removed (DC bin zeroed), the positive-frequency rfft bins ``f_lo <= f < f_hi`` (the top band also takes
    Nyquist) are kept with the analytic-signal weights (2, and 1 at Nyquist) and inverse transformed. Its
    spectral kurtosis is ``SK = <|c|^4> / <|c|^2>^2 - 2`` (Antoni 2007 [5]_), zero for a stationary Gaussian
    signal, ``-1`` for a pure tone, large for repeated transients.

    Departure from the paper: Antoni computes ``c`` with a decimated quasi-analytic FIR filter bank; here it
    is an ideal (rectangular) FFT band-pass, so the bands do not overlap and do not leak. The inverse FFT of a
    band of ``m`` bins is taken on ``L >= 2 m - 1`` points only (the band shifted to baseband, i.e. the
    decimated envelope): ``|c|^2`` then holds its ``2 m - 1`` frequencies without aliasing, so ``<|c|^2>``
    and ``<|c|^4>`` equal those of the full-length ``n``-point envelope exactly (Parseval), at a fraction of
    the cost.

    The FFT treats the window as one period: a strong tone off the bin grid leaks into the neighbouring bands,
    where the jump at the window's wrap-around reads as a transient (high SK). Keep shaft harmonics out with
    ``min_hz`` in :func:`kurtogram_band`, or pre-whiten (:func:`prewhiten`) first.

    Parameters
    ----------
    x : array_like, shape (..., n)
        Signals [any unit], one window per leading index. Processed along the last axis.
    fs_hz : float
        Sampling rate [Hz].
    max_level : int, optional
        Finest dyadic level, ``0 <= max_level`` and ``2^(max_level + 1) <= n`` (so every band holds at least
        one bin). Default 4.

    Returns
    -------
    level : ndarray, shape (n_bands,)
        Level of each band [-] (``log2`` of the number of bands at that level), non-decreasing.
    f_lo_hz, f_hi_hz : ndarray, shape (n_bands,)
        Band edges [Hz]; within a level the bands tile ``[0, fs/2]`` in increasing frequency.
    sk : ndarray, shape (..., n_bands)
        Spectral kurtosis [-]. NaN where the band holds no energy (an all-zero or constant window, or a band
        whose power per bin is under ``eps`` (2.2e-16, -156 dB) times the window's mean power per bin: there
        ``c`` is round-off and its SK meaningless). A window holding NaN or inf gets NaN in every band.

    Raises
    ------
    ValueError
        If ``fs_hz`` is not a positive rate or ``max_level`` is not an integer in the range above.
    """
    x = _as_signal(x)
    fs = _check_fs(fs_hz)
    n = x.shape[-1]
    if not (isinstance(max_level, (int, np.integer)) and not isinstance(max_level, bool) and max_level >= 0):
        raise ValueError(f"max_level: must be an integer >= 0, got {max_level!r}")
    if 2 ** (int(max_level) + 1) > n:
        raise ValueError(
            f"max_level: must satisfy 2^(max_level + 1) <= n = {n} so that every band holds a bin, "
            f"got {max_level}"
        )
    level, i, n_b = _kurtogram_tree(int(max_level))
    f_lo = 0.5 * fs * i / n_b
    f_hi = 0.5 * fs * (i + 1) / n_b

    lead = x.shape[:-1]
    spec = scipy.fft.rfft(x.reshape(-1, n), axis=-1)  # (B, n // 2 + 1)
    # Analytic signal, positive frequencies: weight 2, DC removed, Nyquist (even n) weight 1.
    spec *= 2.0
    spec[:, 0] = 0.0
    if n % 2 == 0:
        spec[:, -1] *= 0.5
    # Bin k (at k fs / n) belongs to band [i, i + 1) (fs / 2) / n_b if ceil(n i / (2 n_b)) <= k < ceil(...).
    k_lo = -(-n * i // (2 * n_b))
    k_hi = np.where(i + 1 == n_b, n // 2 + 1, -(-n * (i + 1) // (2 * n_b)))
    energy_total = np.sum(spec.real**2 + spec.imag**2, axis=-1)

    sk = np.full((spec.shape[0], level.size), np.nan)
    for b, (k0, k1) in enumerate(zip(k_lo, k_hi, strict=True)):
        m = k1 - k0
        L = scipy.fft.next_fast_len(2 * m - 1)
        c = scipy.fft.ifft(spec[:, k0:k1], n=L, axis=-1)  # (B, L): the band shifted to baseband, |c| unchanged
        p = c.real**2 + c.imag**2  # squared envelope |c|^2
        m2 = np.mean(p, axis=-1)
        m4 = np.einsum("bt,bt->b", p, p) / L
        # A band whose power per bin lies below eps times the window's mean power per bin (-156 dB) holds only
        # round-off (e.g. the phase error of a synthetic tone) or nothing: its SK is left undefined.
        energy_band = m2 * L**2  # Parseval: sum over the band's bins of |X_a|^2
        full = energy_band / m > np.finfo(float).eps * energy_total / (n // 2)
        np.divide(m4, m2 * m2, out=sk[:, b], where=full)
        sk[full, b] -= 2.0
    return level, f_lo, f_hi, sk.reshape(lead + (level.size,))


def kurtogram_band(
    x, fs_hz: float, max_level: int = 4, min_hz: float | None = None
) -> tuple[np.ndarray, np.ndarray]:
    """Demodulation band of largest spectral kurtosis, per window (Antoni's fast kurtogram).

    The band of :func:`kurtogram` with the largest ``SK = <|c|^4> / <|c|^2>^2 - 2`` (Antoni 2007 [5]_): where
    repeated transients (a localised bearing fault ringing a structural resonance) stand out of the noise, the
    band to demodulate for the squared envelope spectrum (Randall & Antoni 2011 [1]_).
    Ties (SK values within 1e-9 of the maximum, so that round-off does not decide) resolve to the first band in
    :func:`kurtogram` order, i.e. the coarsest level, then the lowest frequency. A window where no admissible
    band has a defined SK (all zero, constant) gets the whole band ``[0, fs/2]``.

    The whole batch shares one rfft and one inverse FFT per band (52 bands at ``max_level = 4``); see
    :func:`kurtogram` for the band tree, the envelope and how it departs from Antoni's filter bank.

    Parameters
    ----------
    x : array_like, shape (..., n)
        Signals [any unit], one window per leading index, e.g. (B, n).
    fs_hz : float
        Sampling rate [Hz].
    max_level : int, optional
        Finest dyadic level of the band tree; see :func:`kurtogram`. Default 4.
    min_hz : float or None, optional
        Lowest admissible lower band edge [Hz]: bands with ``f_lo < min_hz`` are excluded, e.g. to keep the
        shaft harmonics out. ``None`` (default): every band is admissible.

    Returns
    -------
    f_lo_hz, f_hi_hz : ndarray, shape (...)
        Edges of the chosen band [Hz], ``0 <= f_lo < f_hi <= fs/2``. Either may lie on 0 or ``fs/2``: clip them
        before passing them to a band-pass that needs ``0 < f_lo < f_hi < fs/2``.

    Raises
    ------
    ValueError
        As :func:`kurtogram`, or if ``min_hz`` is negative, not finite or excludes every band.
    """
    level, f_lo, f_hi, sk = kurtogram(x, fs_hz, max_level)
    if min_hz is not None:
        min_hz = float(min_hz)
        if not (np.isfinite(min_hz) and min_hz >= 0):
            raise ValueError(f"min_hz: must be a finite frequency >= 0 [Hz] or None, got {min_hz}")
        admissible = f_lo >= min_hz
        if not admissible.any():
            raise ValueError(
                f"min_hz: excludes every band (highest lower edge {f_lo.max():g} Hz), got {min_hz:g} Hz"
            )
        sk = np.where(admissible, sk, np.nan)
    score = np.where(np.isnan(sk), -np.inf, sk)
    # First band within _SK_TIE of the maximum: ties (and round-off) go to the coarsest level, lowest frequency.
    top = np.max(score, axis=-1, keepdims=True)
    best = np.argmax(score >= top - _SK_TIE, axis=-1)
    defined = np.isfinite(np.take_along_axis(score, best[..., None], axis=-1)[..., 0])
    lo = np.where(defined, f_lo[best], 0.0)
    hi = np.where(defined, f_hi[best], f_hi[0])
    return lo, hi
