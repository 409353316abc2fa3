"""The named realism profiles of a grid (the grid key ``realism``): a signal chain scaled to the grid.

:func:`realism_sections` gives a profile's sections (noise, interference, transfer path, variation and the
recommended training keys) for a sample rate, the grid's speeds and the mains frequency; the grid's own keys
override them one by one (:mod:`acbb_sim.dataset.grid`).
"""

from __future__ import annotations

import itertools

from acbb_sim.physics.spectra import DEMODULATION_BAND

from .validate import _describe, _fail, _list, _mapping, _real

__all__ = [
    "REALISM_PROFILES",
    "realism_sections",
]

REALISM_PROFILES = ("none", "standard")
"""Names accepted by the grid key ``realism`` (:func:`realism_sections`)."""
REALISM_SECTIONS = ("noise", "interference", "transfer_path", "variation", "training")


CLEAR_ORDERS = 0.25  # shaft orders: a line closer to a fault line is one resolution bin of a 4-turn window away


def profile_speed_jitter_rpm(speeds_rpm) -> float:
    """The ``standard`` profile's ``variation.speed_jitter_rpm`` [rpm] for a grid's speeds [rpm].

    Half the widest gap between neighbouring speeds, so that the samples of all conditions together cover the
    grid's speed range without holes; at least 0.45 % of the slowest speed (a lone speed, or speeds closer than
    that) and at most 10 % of it (a sparse grid keeps its holes). The CWRU speeds, 16-17 rpm apart, give 8.5 rpm;
    the template's 600-1200 rpm in steps of 100, 50 rpm.
    Why: a line of fixed frequency (the mains modulation at 2 x and 4 x ``line_hz``) sits at the order
    ``k line_hz / shaft rate``, so a grid of a few exact speeds shows a model a healthy machine's mains lines at a
    few orders only. On the 51.2 kHz template (600-1200 rpm in steps of 100) with +-2.7 rpm, the healthy test
    condition at 700 rpm, whose 100 Hz line sits at 8.57 orders, seen at no training speed, was right in 8 of its
    90 windows, 74 called ball (docs/experiments.md, "Speed jitter that fills the gaps between grid speeds",
    2026-12-22).
    """
    s = sorted({float(v) for v in speeds_rpm})
    gap = max((b - a for a, b in itertools.pairwise(s)), default=0.0)
    return max(0.0045 * s[0], min(0.5 * gap, 0.1 * s[0]))


def realism_sections(name: str, fs_hz: float, speeds_rpm, line_hz: float = 60.0) -> dict:
    """The grid sections a realism profile stands for, scaled to the machine.

    ``standard`` is the signal chain measured on the CWRU rig (docs/experiments.md), written relative to the
    machine so that one profile is right at 600 rpm / 51.2 kHz and at 1797 rpm / 12 kHz:

    - noise: 0-20 dB SNR and a white floor of 0.006-0.25 times the RMS of the grid's reference fault at each
      condition (``noise.floor_rel``; the CWRU grid's 0.5-20 m/s^2 against its 75-88 m/s^2 reference), so the
      floor buries the weaker faults as far at any speed and rate; it is what a healthy bearing's record is;
    - interference: a once-per-revolution raised-cosine shaft modulation (depth 0-1, power 0.5-8) of the bearing
      signal and a 2x / 4x ``line_hz`` modulation (depth 0-0.6) of the floor, left out of a sample where either
      line falls within ``CLEAR_ORDERS`` shaft orders of a fault line (``interference.clear_orders``: a healthy
      floor with a line at BPFI is an inner-race record to any envelope reading, so it would teach a model to
      call inner-race faults healthy; the MFPT rig's BPFI, 4.76 orders of 25 Hz, is 119 Hz);
    - transfer path: 1-3 damped modes at 0.125-0.458 fs (the CWRU housing modes, 1.5-5.5 kHz at 12 kHz);
    - variation: ball-pass jitter 0-2 %, a speed offset of half the widest gap between neighbouring grid speeds
      (``profile_speed_jitter_rpm``), ball faults that strike at 20-100 % of their contacts in runs of 0.5-4
      contacts;
    - training: the demodulation band [0.15, 0.45] fs, inside the path's modes.

    ``none`` adds nothing. Keys the grid gives itself override the profile's, key by key.

    Parameters
    ----------
    name : one of ``REALISM_PROFILES``
    fs_hz : float
        Output sample rate [Hz].
    speeds_rpm : sequence of float
        The grid's speeds [rev/min].
    line_hz : float
        Mains frequency [Hz].

    Returns
    -------
    dict
        Section name -> mapping of grid keys (``REALISM_SECTIONS``), in the grid file's form.
    """
    if name not in REALISM_PROFILES:
        _fail("realism", f"must be one of {', '.join(REALISM_PROFILES)}, got {_describe(name)}")
    if name == "none":
        return {}
    return {
        "noise": {"snr_db": [0.0, 20.0], "floor_rel": [0.006, 0.25], "color": "white"},
        "interference": {"shaft_am": [0.0, 1.0], "shaft_power": [0.5, 8.0], "line_hz": line_hz,
                         "line_am": [0.0, 0.6], "clear_orders": CLEAR_ORDERS},
        "transfer_path": {"enabled": True, "n_modes": [1, 3], "frequency_hz": [0.125 * fs_hz, 0.458 * fs_hz]},
        "variation": {"slip_std": [0.0, 0.02], "speed_jitter_rpm": profile_speed_jitter_rpm(speeds_rpm),
                      "ball_track_fraction": [0.2, 1.0], "ball_track_memory": [0.5, 4.0]},
        "training": {"envelope_band": list(DEMODULATION_BAND)},
    }


def _expand_realism(d: dict) -> dict:
    """The grid mapping with its ``realism`` profile's sections merged under the keys the grid gives itself."""
    name = d.get("realism")
    if name is None:
        return d
    signal, axes = _mapping(d.get("signal"), "signal"), _mapping(d.get("grid"), "grid")
    fs = _real(signal.get("fs_hz"), "signal.fs_hz", gt=0)
    speeds = _list(axes.get("speed_rpm"), "grid.speed_rpm", lambda x, k: _real(x, k, gt=0))
    line_hz = (d.get("interference") or {}).get("line_hz", 60.0)
    profile = realism_sections(name, fs, speeds, _real(line_hz, "interference.line_hz", gt=0))
    own_noise = _mapping(d.get("noise") or {}, "noise")
    if "noise" in profile and "rms_m_s2" in own_noise:  # an absolute floor of the grid's own replaces the relative
        profile["noise"].pop("floor_rel")
    if d.get("background") is not None:  # a measured background is the floor: the profile adds no noise
        profile.pop("noise", None)
    out = dict(d)
    for section, keys in profile.items():
        out[section] = {**keys, **_mapping(d.get(section) or {}, section)}
    return out
