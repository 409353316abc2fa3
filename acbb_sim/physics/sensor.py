"""From bearing-ring vibration to the measured signal: transfer path, noise and acquisition.

Pure functions on arrays of shape ``(..., n)`` (time on the last axis). Randomness comes only from an
``rng: np.random.Generator`` passed in.

References
----------
.. [1] N. Sawalhi, R. B. Randall, "Simulating gear and bearing interactions in the presence of faults:
   Part I. The combined gear bearing dynamic model and the simulation of localised bearing faults",
   Mechanical Systems and Signal Processing 22 (2008) 1924-1951 (housing and transfer path).
.. [2] D. J. Inman, "Engineering Vibration", 4th ed., Pearson, 2014, Sec. 2.4 (base excitation,
   transmissibility).
.. [3] A. V. Oppenheim, R. W. Schafer, "Discrete-Time Signal Processing", 3rd ed., Pearson, 2010
   (bilinear transformation with frequency prewarping).
.. [4] docs/physics.md, "Beyond the paper: the sensor path" (transfer path and
   noise).
.. [5] P. P. Vaidyanathan, "Multirate Systems and Filter Banks", Prentice Hall, 1993 (rational sampling
   rate conversion); J. F. Kaiser, "Nonrecursive digital filter design using the I0-sinh window
   function", Proc. IEEE ISCAS 1974, 20-23 (Kaiser window design formulas).
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass
from fractions import Fraction

import numpy as np
import scipy.fft
import scipy.signal

__all__ = [
    "noise_floor",
    "structural_floor",
    "Mode",
    "mode_sos",
    "transfer_path",
    "random_modes",
    "NOISE_COLORS",
    "add_noise",
    "RESAMPLE_ATTENUATION_DB",
    "RESAMPLE_TRANSITION",
    "resample",
]


@dataclass(frozen=True)
class Mode:
    """One structural mode of the bearing-to-sensor path (a single-degree-of-freedom housing resonance).

    Parameters
    ----------
    frequency_hz : float
        Undamped natural frequency ``f_n`` [Hz], > 0.
    damping_ratio : float
        Viscous damping ratio ``zeta`` [-], ``0 < zeta < 1``.
    weight : float, optional
        Relative participation [-], >= 0. Weights of a mode set are normalised to sum 1 by
        :func:`transfer_path`. Default 1.
    """

    frequency_hz: float
    damping_ratio: float
    weight: float = 1.0

    def __post_init__(self):
        f, z, w = self.frequency_hz, self.damping_ratio, self.weight
        if not (isinstance(f, (int, float, np.number)) and np.isfinite(f) and f > 0):
            raise ValueError(f"Mode.frequency_hz: must be a finite value > 0 [Hz], got {f!r}")
        if not (isinstance(z, (int, float, np.number)) and 0 < z < 1):
            raise ValueError(f"Mode.damping_ratio: must satisfy 0 < damping_ratio < 1, got {z!r}")
        if not (isinstance(w, (int, float, np.number)) and np.isfinite(w) and w >= 0):
            raise ValueError(f"Mode.weight: must be a finite value >= 0, got {w!r}")


def _check_fs(fs: float, name: str = "fs") -> float:
    fs = float(fs)
    if not np.isfinite(fs) or fs <= 0:
        raise ValueError(f"{name}: must be a finite sampling rate > 0 [Hz], got {fs}")
    return fs


def mode_sos(mode: Mode, fs: float) -> np.ndarray:
    """Second-order section of one mode's base-excitation transmissibility, discretised at ``fs``.

    The analogue transmissibility of a base-excited SDOF (absolute acceleration of the mass over the
    acceleration of the base; Inman [2]_, Sec. 2.4) is

    ``T(s) = (2 zeta w_n s + w_n^2) / (s^2 + 2 zeta w_n s + w_n^2)``,

    with ``T(0) = 1`` and ``|T(j w_n)| = sqrt(1 + 4 zeta^2) / (2 zeta)``. It is mapped to ``z`` by the
    bilinear transform prewarped at ``w_n`` (Oppenheim & Schafer [3]_):
    ``s = (w_n / tan(w_n / (2 fs))) (z - 1) / (z + 1)``, so the digital response equals ``T(j w)`` exactly
    at ``w = 0`` and ``w = w_n``, and the poles stay inside the unit circle for any ``f_n < fs / 2``.
    The bilinear map compresses frequencies towards ``fs / 2`` (a zero at Nyquist), so well away from
    ``f_n`` the response departs from the analogue one when ``f_n`` is a sizeable fraction of ``fs``.

    Parameters
    ----------
    mode : Mode
        Natural frequency [Hz] and damping ratio [-] (the weight is ignored here).
    fs : float
        Sampling rate [Hz].

    Returns
    -------
    ndarray, shape (1, 6)
        ``[b0, b1, b2, 1, a1, a2]`` for :func:`scipy.signal.sosfilt`.

    Raises
    ------
    ValueError
        If ``mode.frequency_hz >= fs / 2``.
    """
    fs = _check_fs(fs)
    if mode.frequency_hz >= fs / 2:
        raise ValueError(
            f"modes: frequency_hz={mode.frequency_hz:g} Hz must be below fs/2 = {fs / 2:g} Hz (Nyquist)"
        )
    wn = 2.0 * math.pi * mode.frequency_hz
    zeta = mode.damping_ratio
    # s = c (z - 1)/(z + 1) with c = wn / tan(wn / (2 fs)) (prewarped so that wn maps onto itself); multiplying
    # numerator and denominator of T by (z + 1)^2 gives the section in closed form.
    c = wn / math.tan(wn / (2.0 * fs))
    d = 2.0 * zeta * wn * c
    b = np.array([d + wn**2, 2.0 * wn**2, wn**2 - d])
    a = np.array([c**2 + d + wn**2, 2.0 * (wn**2 - c**2), c**2 - d + wn**2])
    return np.concatenate([b / a[0], a / a[0]])[None, :]


def transfer_path(accel, fs: float, modes) -> np.ndarray:
    """Filter ring acceleration through the structural path to the sensor.

    The path is a weighted sum of independent SDOF modes, each the base-excitation transmissibility
    ``T_i(s)`` of a housing mass on a spring-damper (Inman [2]_, Sec. 2.4; a housing DOF as in Sawalhi &
    Randall 2008 [1]_; 1-3 modes per REFERENCE Sec. 5 item 4 [4]_):

    ``H(s) = sum_i w_i T_i(s) / sum_i w_i``.

    Each mode is discretised by :func:`mode_sos` (prewarped bilinear transform) and applied causally with
    :func:`scipy.signal.sosfilt` from rest, so impulses ring forward in time only and the start of the
    record carries the filter's start-up transient. The DC gain is 1 (a rigid path at low frequency).
    Accurate and stable for ``fs`` from kHz to tens of MHz and ``f_n`` up to ``0.45 fs`` (computed in
    float64; the output is float64 whatever the input dtype).

    Parameters
    ----------
    accel : array_like, shape (..., n)
        Acceleration of the bearing outer ring [m/s^2]; time on the last axis.
    fs : float
        Sampling rate [Hz].
    modes : sequence of Mode
        Structural modes; their weights are normalised to sum 1. Empty: no path, the input is returned
        (as a float64 copy).

    Returns
    -------
    ndarray, shape (..., n)
        Acceleration at the sensor [m/s^2].

    Raises
    ------
    ValueError
        If a mode frequency is ``>= fs / 2`` or all weights are zero.
    TypeError
        If an element of ``modes`` is not a :class:`Mode`.
    """
    x = np.array(accel, dtype=float, copy=True)
    fs = _check_fs(fs)
    modes = tuple(modes)
    if not modes:
        return x
    for i, m in enumerate(modes):
        if not isinstance(m, Mode):
            raise TypeError(f"modes[{i}]: must be a Mode, got {type(m).__name__}")
    weights = np.array([m.weight for m in modes], dtype=float)
    total = weights.sum()
    if total <= 0:
        raise ValueError("modes: weights must not all be zero")
    sos_list = [mode_sos(m, fs) for m in modes]  # validates every frequency before filtering
    y = np.zeros_like(x)
    for w, sos in zip(weights / total, sos_list, strict=True):
        if w > 0:
            y += w * scipy.signal.sosfilt(sos, x, axis=-1)
    return y


def _check_range(value, name: str, lower_open: float = 0.0) -> tuple[float, float]:
    try:
        lo, hi = (float(v) for v in value)
    except (TypeError, ValueError):
        raise ValueError(f"{name}: must be a pair (low, high), got {value!r}") from None
    if not (np.isfinite(lo) and np.isfinite(hi) and lower_open < lo <= hi):
        raise ValueError(f"{name}: must satisfy {lower_open:g} < low <= high, got ({lo:g}, {hi:g})")
    return lo, hi


def random_modes(
    rng: np.random.Generator,
    n_modes: tuple[int, int] = (1, 3),
    frequency_hz: tuple[float, float] = (2e3, 15e3),
    damping_ratio: tuple[float, float] = (0.02, 0.08),
) -> tuple[Mode, ...]:
    """Draw a random structural transfer path for domain randomisation.

    Defaults follow REFERENCE Sec. 5 item 4 [4]_: 1-3 modes, ``f_n`` in 2-15 kHz, ``zeta`` 2-8 %.

    Draws, in this order (fixed, so a seed reproduces the path): the count, uniform over the integers
    ``n_modes[0]..n_modes[1]`` inclusive; then per mode (vectorised) the frequencies, log-uniform in
    ``frequency_hz``; the damping ratios, uniform in ``damping_ratio``; the weights, uniform in
    ``[0.2, 1)``. Modes are returned in draw order (not sorted).

    Parameters
    ----------
    rng : numpy.random.Generator
        Random stream.
    n_modes : tuple of int, optional
        Inclusive range of the mode count, ``0 <= low <= high``.
    frequency_hz : tuple of float, optional
        Range of natural frequencies [Hz], ``0 < low <= high``.
    damping_ratio : tuple of float, optional
        Range of damping ratios [-], ``0 < low <= high < 1``.

    Returns
    -------
    tuple of Mode
        The modes, length in ``n_modes``.
    """
    if not isinstance(rng, np.random.Generator):
        raise TypeError(f"rng: must be a numpy.random.Generator, got {type(rng).__name__}")
    try:
        n_lo, n_hi = (int(v) for v in n_modes)
    except (TypeError, ValueError):
        raise ValueError(f"n_modes: must be a pair of integers (low, high), got {n_modes!r}") from None
    if not 0 <= n_lo <= n_hi:
        raise ValueError(f"n_modes: must satisfy 0 <= low <= high, got ({n_lo}, {n_hi})")
    f_lo, f_hi = _check_range(frequency_hz, "frequency_hz")
    z_lo, z_hi = _check_range(damping_ratio, "damping_ratio")
    if z_hi >= 1:
        raise ValueError(f"damping_ratio: high must be < 1, got {z_hi:g}")
    n = int(rng.integers(n_lo, n_hi, endpoint=True))
    f = np.exp(rng.uniform(np.log(f_lo), np.log(f_hi), size=n))
    zeta = rng.uniform(z_lo, z_hi, size=n)
    w = rng.uniform(0.2, 1.0, size=n)
    return tuple(Mode(float(fi), float(zi), float(wi)) for fi, zi, wi in zip(f, zeta, w, strict=True))


NOISE_COLORS = ("white", "pink")
"""Valid ``color`` values of :func:`add_noise`."""


def add_noise(x, snr_db: float | None, rng: np.random.Generator, color: str = "white") -> np.ndarray:
    """Add Gaussian background noise at a given signal-to-noise ratio, per signal.

    ``P_noise = mean(x^2) / 10^(snr_db / 10)``, computed per signal (over the last axis), so each row of a
    batch gets the requested SNR (REFERENCE Sec. 5 item 5 [4]_: white at -10..+20 dB, plus coloured).

    - ``"white"``: i.i.d. standard normal samples.
    - ``"pink"``: white Gaussian noise shaped in the frequency domain by ``1/sqrt(f)`` in amplitude, i.e. a
      ``1/f`` power spectrum (-10 dB/decade); the DC bin is set to zero.

    Either way the realised noise is then rescaled so its mean square over the last axis equals
    ``P_noise`` exactly: the stored ``snr_db`` label is the realised SNR, not just its expectation. An
    all-zero signal therefore gets no noise.

    Parameters
    ----------
    x : array_like, shape (..., n)
        Clean signal [unit U, e.g. m/s^2].
    snr_db : float or None
        Signal-to-noise power ratio [dB]. ``None``: no noise, a float64 copy of ``x`` is returned.
    rng : numpy.random.Generator
        Random stream (draws ``x.size`` standard normals).
    color : {"white", "pink"}, optional
        Noise colour. Default ``"white"``.

    Returns
    -------
    ndarray, shape (..., n)
        Noisy signal [U], float64.

    Raises
    ------
    ValueError
        If ``color`` is unknown or ``snr_db`` is not finite.
    """
    x = np.array(x, dtype=float, copy=True)
    if color not in NOISE_COLORS:
        raise ValueError(f"color: must be one of {', '.join(NOISE_COLORS)}; got {color!r}")
    if snr_db is None:
        return x
    snr_db = float(snr_db)
    if not np.isfinite(snr_db):
        raise ValueError(f"snr_db: must be finite [dB] or None, got {snr_db}")
    if not isinstance(rng, np.random.Generator):
        raise TypeError(f"rng: must be a numpy.random.Generator, got {type(rng).__name__}")
    if x.ndim == 0 or x.shape[-1] == 0:
        raise ValueError(f"x: must have at least one sample on its last axis, got shape {x.shape}")
    n = x.shape[-1]
    target = np.mean(x**2, axis=-1, keepdims=True) / 10.0 ** (snr_db / 10.0)
    noise = rng.standard_normal(x.shape)
    if color == "pink":
        spec = scipy.fft.rfft(noise, axis=-1)
        f = scipy.fft.rfftfreq(n)  # cycles/sample; the shape is independent of fs
        shape = np.zeros_like(f)
        shape[1:] = 1.0 / np.sqrt(f[1:])  # amplitude ~ f^-1/2  =>  power ~ 1/f
        noise = scipy.fft.irfft(spec * shape, n=n, axis=-1)
    power = np.mean(noise**2, axis=-1, keepdims=True)
    scale = np.sqrt(np.divide(target, power, out=np.zeros_like(power), where=power > 0))
    return x + scale * noise


RESAMPLE_ATTENUATION_DB = 80.0
"""Stop-band attenuation of the anti-aliasing filter in :func:`resample` [dB]."""

RESAMPLE_TRANSITION = 0.2
"""Transition width of the anti-aliasing filter, as a fraction of the lower Nyquist frequency [-]."""


def resample(x, fs_in: float, fs_out: float) -> np.ndarray:
    """Anti-aliased rational resampling from ``fs_in`` to ``fs_out`` along the last axis.

    ``fs_out / fs_in`` is written as ``up / down`` with
    ``Fraction(fs_out / fs_in).limit_denominator(10000)``, and the signal is filtered by a polyphase
    linear-phase FIR (:func:`scipy.signal.resample_poly`, Vaidyanathan [5]_). Departing from the scipy
    default filter (Kaiser beta 5, about 55 dB), the low-pass is a Kaiser design (Kaiser [5]_, via
    :func:`scipy.signal.kaiserord`) for ``RESAMPLE_ATTENUATION_DB`` = 80 dB attenuation, with its cutoff
    (-6 dB) at ``f_N = min(fs_in, fs_out) / 2`` and a transition band ``f_N (1 +- RESAMPLE_TRANSITION / 2)``:
    the pass band is flat to 1e-4 up to ``0.9 f_N`` and everything above ``1.1 f_N`` is attenuated by at
    least 80 dB before it can alias. The filter delay is compensated (output sample 0 is at time 0).

    The output length is ``ceil(n * up / down)``. ``resample_poly`` pads with zeros, so the first and last
    few hundred output samples carry edge effects.

    Parameters
    ----------
    x : array_like, shape (..., n)
        Signal sampled at ``fs_in`` [unit U].
    fs_in : float
        Input sampling rate [Hz].
    fs_out : float
        Output sampling rate [Hz].

    Returns
    -------
    ndarray, shape (..., ceil(n * up / down))
        Resampled signal [U], float64. For ``fs_in == fs_out`` a copy of ``x``.

    Raises
    ------
    ValueError
        If ``fs_out / fs_in`` is not represented by a fraction with denominator <= 10000 to 1e-9 relative.
    """
    x = np.array(x, dtype=float, copy=True)
    fs_in = _check_fs(fs_in, "fs_in")
    fs_out = _check_fs(fs_out, "fs_out")
    if x.ndim == 0:
        raise ValueError("x: must have a time axis, got a scalar")
    ratio = fs_out / fs_in
    frac = Fraction(ratio).limit_denominator(10000)
    if abs(float(frac) - ratio) > 1e-9 * ratio:
        raise ValueError(
            f"fs_out / fs_in: {fs_out:g} / {fs_in:g} = {ratio!r} is not a ratio up/down with down <= 10000 "
            f"(best {frac}, relative error {abs(float(frac) - ratio) / ratio:.2e})"
        )
    up, down = frac.numerator, frac.denominator
    if up == down:
        return x
    return scipy.signal.resample_poly(x, up, down, axis=-1, window=_resample_taps(max(up, down)))


@functools.lru_cache(maxsize=32)
def _resample_taps(max_rate: int) -> np.ndarray:
    """Kaiser low-pass of :func:`resample` at the upsampled rate; frequencies relative to its Nyquist (1.0)."""
    numtaps, beta = scipy.signal.kaiserord(RESAMPLE_ATTENUATION_DB, RESAMPLE_TRANSITION / max_rate)
    numtaps += 1 - numtaps % 2  # odd length: symmetric type-I FIR with an integer delay
    h = scipy.signal.firwin(numtaps, 1.0 / max_rate, window=("kaiser", beta))
    h.setflags(write=False)
    return h


def noise_floor(n: int, rms_level: float, rng: np.random.Generator, color: str = "white") -> np.ndarray:
    """Gaussian noise of a given rms level (an absolute sensor/background floor), white or pink.

    Parameters
    ----------
    n : int  number of samples;  rms_level : float  [m/s^2];  rng : Generator;  color : one of NOISE_COLORS

    Returns
    -------
    (n,) float64 noise with rms exactly ``rms_level`` (pink: 1/f power, as in :func:`add_noise`).
    """
    if rms_level < 0 or not np.isfinite(rms_level):
        raise ValueError(f"rms_level: must be a finite number >= 0, got {rms_level!r}")
    shaped = add_noise(np.ones(n), 0.0, rng, color) - 1.0  # unit-power signal at 0 dB: unit-power noise
    return shaped / np.sqrt(np.mean(shaped**2)) * rms_level


def structural_floor(n: int, rms_level: float, share: float, modes, fs: float, rng: np.random.Generator,
                     color: str = "white") -> np.ndarray:
    """A noise floor of which a share of the power is background vibration that reaches the sensor through the
    structural path, shape (n,).

    ``floor = rms_level (sqrt(s) g_path + sqrt(1 - s) g_sensor) / rms(...)``, s = ``share``: ``g_sensor`` is the
    sensor's own noise (:func:`noise_floor`, white or pink, unit rms); ``g_path`` is white Gaussian machine
    background (motor, fan, coupling) filtered by the same modes as the bearing signal (:func:`transfer_path`),
    scaled to unit rms. Lightly damped modes turn white background into narrow-band noise around the resonances,
    and the squared envelope of narrow-band Gaussian noise has a spectrum that is the autocorrelation of its
    power spectrum (Randall, "Vibration-based Condition Monitoring", Wiley 2011, Sec. 3.6): a hump of half-width
    about ``2 zeta f_n`` at low frequency in every envelope spectrum, whatever the fault. The measured CWRU records
    carry it (the healthy one too), a white floor does not.

    Modes at or above ``fs / 2`` are left out (their resonance lies beyond the output band). The path starts
    from rest ``ceil(8 / (2 pi zeta_min f_min) fs)`` samples (eight time constants of the
    slowest mode) before the first kept sample, so the kept part is stationary.

    Parameters
    ----------
    n : int  samples;  rms_level : float  [m/s^2], the floor's exact rms;  share : float in [0, 1];
    modes : sequence of Mode (empty: the path part is white);  fs : float  [Hz];  rng : Generator;
    color : one of NOISE_COLORS (the sensor part)

    Returns
    -------
    (n,) float64 noise with rms exactly ``rms_level``.
    """
    if not (0.0 <= share <= 1.0):
        raise ValueError(f"share: must be in [0, 1], got {share!r}")
    sensor = noise_floor(n, 1.0, rng, color)
    # Modes at or above the output Nyquist frequency: the anti-aliasing filter has removed their band, and below
    # it their transmissibility is ~1 (the path part is white there).
    modes = tuple(m for m in modes if m.frequency_hz < fs / 2)
    pad = 0
    if modes:
        pad = math.ceil(8.0 / min(2.0 * math.pi * m.damping_ratio * m.frequency_hz for m in modes) * fs)
    path = transfer_path(rng.standard_normal(n + pad), fs, modes)[pad:]
    path = path / np.sqrt(np.mean(path**2))
    mixed = math.sqrt(share) * path + math.sqrt(1.0 - share) * sensor
    return mixed / np.sqrt(np.mean(mixed**2)) * rms_level
