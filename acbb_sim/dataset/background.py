"""Measured healthy background for hybrid datasets: simulated faults laid on the user's own healthy recordings.

A grid's ``background:`` section names a manifest of healthy recordings
(:func:`acbb_sim.dataset.recordings.load_manifest`,
optionally cropped in time by ``start_s`` / ``end_s``). Every sample of such a grid draws, from its own random
stream (:func:`draw`), one recording whose speed is within ``speed_tolerance`` of the sample's, a segment start and
a background level; the generator then adds the simulated bearing vibration (impacts through the
simulated transfer path), scaled to that level, to the segment (:func:`mix`). A healthy sample is the segment alone
(or, with ``healthy_bearing``, the segment plus the simulated healthy bearing at the same gain).

Speeds: with ``order_resample`` (the default) the segment is warped in time (polyphase resampling,
:func:`scipy.signal.resample_poly`) by the ratio of the sample's speed to the recording's, so that the machine's
shaft-order lines in the background land at the same orders as the simulated bearing's: computed order tracking
(Fyfe & Munck, "Analysis of computed order tracking", MSSP 11 (1997) 187). Without it, the segment is used as
recorded and only recordings within the tolerance serve.

Level: the background plays the noise floor, and its level follows the same law as ``noise.floor_rel``: the
simulated signal is multiplied by ``gain = rms(segment) / (floor_rel * reference)``, where ``reference`` is the RMS
of the grid's reference fault at the sample's condition (:func:`acbb_sim.dataset.sampling.reference_level_m_s2`) and
``floor_rel`` is drawn per sample (default 0.006-0.25, the standard profile's floor). The background then stands at
``floor_rel`` times the reference fault, and every other fault keeps its simulated level relative to it (larger
defects, louder samples).

Recordings are identified by the SHA-256 of their file; a trained model carries the list (name, checksum, time
range), and ``acbb benchmark`` refuses to score a recording range that overlaps one of them.
"""

from __future__ import annotations

import math
import threading
from dataclasses import dataclass
from fractions import Fraction

import numpy as np
import scipy.signal

from acbb_sim.physics.sensor import resample

__all__ = ["BackgroundRecording", "Draw", "MARGIN_SAMPLES", "WARP_MAX_DENOMINATOR", "draw", "segment", "mix",
           "overlaps"]

MARGIN_SAMPLES = 64  # extra samples each side of a warped segment, cut after resampling (filter edge effects)
WARP_MAX_DENOMINATOR = 400  # speed ratio as up/down with down <= this: speed error below 1e-5 relative


@dataclass(frozen=True)
class BackgroundRecording:
    """One healthy recording of a grid's background manifest.

    Attributes
    ----------
    name : str
        ``<file stem>:<signal_key>`` (one file may serve several channels).
    path : str
        Absolute path of the signal file.
    signal_key : str or None
        Variable in the file (see the manifest format).
    fs_hz : float
        Its sample rate [Hz].
    speed_rpm : float
        Its shaft speed [rev/min].
    start_s, end_s : float
        The time range of the file that may be used [s], ``0 <= start_s < end_s``.
    sha256 : str
        Checksum of the file.
    """

    name: str
    path: str
    signal_key: str | None
    fs_hz: float
    speed_rpm: float
    start_s: float
    end_s: float
    sha256: str

    def to_dict(self) -> dict:
        return {"name": self.name, "path": self.path, "signal_key": self.signal_key, "fs_hz": self.fs_hz,
                "speed_rpm": self.speed_rpm, "start_s": self.start_s, "end_s": self.end_s, "sha256": self.sha256}


@dataclass(frozen=True)
class Draw:
    """What one sample drew: the recording (index into the grid's list), the segment start in the file's time
    [s], the speed ratio applied (sample speed / recording speed; 1 without order resampling) and the background's
    RMS as a share of the reference fault's [-]."""

    index: int
    start_s: float
    ratio: float
    floor_rel: float


def span_s(duration_s: float, fs_hz: float, ratio: float) -> float:
    """Recording time [s] one sample of ``duration_s`` reads at speed ratio ``ratio``: the warped segment and its
    margins (``segment``), with two samples to spare for the rational approximation of the ratio."""
    if ratio == 1.0:
        return duration_s
    return ratio * (duration_s + 2 * MARGIN_SAMPLES / fs_hz) + 4 / fs_hz


def candidates(recordings, speed_rpm: float, tolerance: float) -> list[int]:
    """Indices of the recordings within ``tolerance`` (relative) of ``speed_rpm``."""
    return [i for i, r in enumerate(recordings) if abs(r.speed_rpm - speed_rpm) <= tolerance * speed_rpm]


def draw(rng: np.random.Generator, recordings, speed_rpm: float, duration_s: float, fs_hz: float,
         tolerance: float, order_resample: bool, floor_rel) -> Draw:
    """Draw one sample's background: a recording within the speed tolerance, a segment start, a level.

    Parameters
    ----------
    rng : numpy Generator
        The sample's own background stream.
    recordings : sequence of BackgroundRecording
    speed_rpm : float
        The sample's shaft speed [rev/min].
    duration_s, fs_hz : float
        The sample's length [s] and output rate [Hz].
    tolerance : float
        Largest relative speed difference of a usable recording.
    order_resample : bool
        Warp the segment to the sample's speed.
    floor_rel : Range
        The background's RMS as a share of the reference fault's [-] (``Range.draw``)

    Raises
    ------
    ValueError
        If no recording is within the tolerance (the grid validation checks every grid speed beforehand).
    """
    idx = candidates(recordings, speed_rpm, tolerance)
    if not idx:
        raise ValueError(f"no background recording within {tolerance:.3g} of {speed_rpm:.4g} rpm")
    i = idx[int(rng.integers(len(idx)))]
    rec = recordings[i]
    ratio = speed_rpm / rec.speed_rpm if order_resample else 1.0
    room = (rec.end_s - rec.start_s) - span_s(duration_s, fs_hz, ratio)
    start = rec.start_s + max(room, 0.0) * float(rng.random())
    return Draw(i, float(start), float(ratio), float(floor_rel.draw(float(rng.random()))))


_CACHE: dict = {}
_LOCK = threading.Lock()


def _at_rate(rec: BackgroundRecording, fs_hz: float) -> np.ndarray:
    """The recording's usable range at ``fs_hz`` [its unit]; read and resampled once per process."""
    key = (rec.sha256, rec.signal_key, rec.start_s, rec.end_s, float(fs_hz))
    with _LOCK:
        if key not in _CACHE:
            from .recordings import read_signal

            x = read_signal(rec.path, rec.signal_key, rec.name)
            x = x[int(round(rec.start_s * rec.fs_hz)):int(round(rec.end_s * rec.fs_hz))]
            _CACHE[key] = resample(x, rec.fs_hz, fs_hz)
        return _CACHE[key]


def segment(rec: BackgroundRecording, d: Draw, n_samples: int, fs_hz: float) -> np.ndarray:
    """The background of one sample: ``n_samples`` at ``fs_hz`` [the recording's unit], shape (n_samples,).

    The segment starts at ``d.start_s`` of the file. With ``d.ratio != 1`` it spans ``d.ratio * n_samples``
    samples of the recording (at ``fs_hz``) and is resampled to ``n_samples`` (up/down polyphase, the ratio as a
    fraction with denominator <= ``WARP_MAX_DENOMINATOR``), so a machine running ``d.ratio`` times slower than the
    sample appears at the sample's speed; ``MARGIN_SAMPLES`` either side absorb the filter's edge effects.
    """
    x = _at_rate(rec, fs_hz)
    i0 = int(round((d.start_s - rec.start_s) * fs_hz))
    if d.ratio == 1.0:
        out = x[i0:i0 + n_samples]
    else:
        frac = Fraction(1.0 / d.ratio).limit_denominator(WARP_MAX_DENOMINATOR)  # output / input samples
        up, down = frac.numerator, frac.denominator
        n_in = math.ceil((n_samples + 2 * MARGIN_SAMPLES) * down / up) + 2
        y = scipy.signal.resample_poly(x[i0:i0 + n_in], up, down)
        out = y[MARGIN_SAMPLES:MARGIN_SAMPLES + n_samples]
    if len(out) != n_samples:  # the grid validation makes every range long enough; a backstop
        raise ValueError(f"background {rec.name}: segment at {d.start_s:.4g} s is {len(out)} samples, "
                         f"not {n_samples}")
    return np.asarray(out, dtype=np.float64)


def mix(simulated: np.ndarray, background: np.ndarray, floor_rel: float, reference_rms: float,
        add_simulated: bool = True) -> np.ndarray:
    """Simulated bearing vibration laid on a measured background, shape (n,) [m/s^2].

    ``background + gain * simulated`` with ``gain = rms(background) / (floor_rel * reference_rms)``: the
    background stands at ``floor_rel`` times the reference fault (RMS ``reference_rms`` at this condition).
    ``add_simulated`` False gives the background alone (a healthy sample without the simulated bearing).
    """
    background = np.asarray(background, dtype=np.float64)
    if not add_simulated:
        return background.copy()
    rms = float(np.sqrt(np.mean((background - background.mean()) ** 2)))
    gain = rms / (floor_rel * reference_rms)
    return background + gain * np.asarray(simulated, dtype=np.float64)


def overlaps(a: tuple[float, float], b: tuple[float, float]) -> bool:
    """Whether two time ranges [s] share more than an instant (``end`` may be ``inf``)."""
    return max(a[0], b[0]) < min(a[1], b[1])
