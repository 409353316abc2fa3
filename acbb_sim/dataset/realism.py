"""The named realism profiles of a grid (the grid key ``realism``): a signal chain scaled to the grid.

:func:`realism_sections` gives a profile's sections (noise, interference, transfer path, variation and the
recommended training keys) for a sample rate and the grid's speeds, from the ``standard`` values of the option
table (:data:`acbb_sim.dataset.options.OPTIONS`); the grid's own keys override them one by one
(:mod:`acbb_sim.dataset.grid`).
"""

from __future__ import annotations

from acbb_sim.physics.spectra import DEMODULATION_BAND

from .options import CLEAR_ORDERS, REALISM_PROFILES, profile_speed_jitter_rpm, profile_values
from .validate import _describe, _fail, _list, _mapping, _real

__all__ = [
    "REALISM_PROFILES",
    "realism_sections",
    "CLEAR_ORDERS",  # the profile's rules, declared with the option table
    "profile_speed_jitter_rpm",
]

REALISM_SECTIONS = ("noise", "interference", "transfer_path", "variation", "training")
PROFILE_TRAINING = {"standard": {"envelope_band": list(DEMODULATION_BAND)}}
"""The ``acbb train`` keys a profile recommends (checked against the key table where training reads them)."""


def realism_sections(name: str, fs_hz: float, speeds_rpm) -> dict:
    """The grid sections a realism profile stands for, scaled to the machine.

    The profile's values are data: each option's ``standard`` entry in
    :data:`acbb_sim.dataset.options.OPTIONS` (:func:`acbb_sim.dataset.options.profile_values`), plus the training
    keys of ``PROFILE_TRAINING``. ``standard`` is the signal chain measured on the CWRU rig (docs/experiments.md),
    written relative to the machine so that one profile is right at 600 rpm / 51.2 kHz and at 1797 rpm / 12 kHz:

    - noise: 0-20 dB SNR and a white floor of 0.006-0.25 times the RMS of the grid's reference fault at each
      condition (``noise.floor_rel``; the CWRU grid's 0.5-20 m/s^2 against its 75-88 m/s^2 reference), so the
      floor buries the weaker faults as far at any speed and rate; it is what a healthy bearing's record is;
    - interference: a once-per-revolution raised-cosine shaft modulation (depth 0-1, power 0.5-8) of the bearing
      signal and a 2x / 4x ``line_hz`` modulation (depth 0-0.6) of the floor, left out of a sample where either
      line falls within ``CLEAR_ORDERS`` shaft orders of a fault line (``interference.clear_orders``: a healthy
      floor with a line at BPFI is an inner-race record to any envelope reading, so it would teach a model to
      call inner-race faults healthy; the MFPT rig's BPFI, 4.76 orders of 25 Hz, is 119 Hz); and a comb of floor
      lines at the whole shaft orders 1x-16x (``interference.shaft_harmonics``, depth 0-0.05 each, left out where
      they fall on a fault line likewise): the lines a measured healthy machine's envelope carries, in every class;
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

    Returns
    -------
    dict
        Section name -> mapping of grid keys (``REALISM_SECTIONS``), in the grid file's form.
    """
    if name not in REALISM_PROFILES:
        _fail("realism", f"must be one of {', '.join(REALISM_PROFILES)}, got {_describe(name)}")
    out = profile_values(name, fs_hz, speeds_rpm)
    if name in PROFILE_TRAINING:
        out["training"] = {k: list(v) if isinstance(v, list) else v for k, v in PROFILE_TRAINING[name].items()}
    return out


def _expand_realism(d: dict) -> dict:
    """The grid mapping with its ``realism`` profile's sections merged under the keys the grid gives itself."""
    name = d.get("realism")
    if name is None:
        return d
    signal, axes = _mapping(d.get("signal"), "signal"), _mapping(d.get("grid"), "grid")
    fs = _real(signal.get("fs_hz"), "signal.fs_hz", gt=0)
    speeds = _list(axes.get("speed_rpm"), "grid.speed_rpm", lambda x, k: _real(x, k, gt=0))
    profile = realism_sections(name, fs, speeds)
    own_noise = _mapping(d.get("noise") or {}, "noise")
    if "noise" in profile and "rms_m_s2" in own_noise:  # an absolute floor of the grid's own replaces the relative
        profile["noise"].pop("floor_rel")
    if d.get("background") is not None:  # a measured background is the floor: the profile adds no noise
        profile.pop("noise", None)
    out = dict(d)
    for section, keys in profile.items():
        out[section] = {**keys, **_mapping(d.get(section) or {}, section)}
    return out
