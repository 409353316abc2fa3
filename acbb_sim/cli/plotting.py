"""Figures: time signal, amplitude spectrum and squared envelope spectrum with fault lines marked.

Figures are drawn on a :class:`matplotlib.figure.Figure` of their own and written by ``savefig`` (the Agg canvas),
never through ``pyplot``: plotting a file leaves the caller's backend and open figures alone.
"""

from __future__ import annotations

import numpy as np

from acbb_sim.physics.spectra import amplitude_spectrum, squared_envelope_spectrum

__all__ = ["plot_signal", "envelope_marks", "SPECTRUM_RANGE"]

SPECTRUM_RANGE = 1e-7
"""Lowest amplitude shown on the log spectrum axis, relative to the spectrum's largest line [-]: a healthy row's
spectrum (1e-12 m/s^2 lines at most) keeps its shape instead of being clipped flat at an absolute floor."""

_LINES = (("bpfo_hz", "BPFO", "tab:red"), ("bpfi_hz", "BPFI", "tab:green"), ("bsf_hz", "2xBSF", "tab:purple"),
          ("shaft_hz", "shaft", "tab:gray"))
_OWN = {"outer_race": ("BPFO", None), "inner_race": ("BPFI", "shaft_hz"), "ball": ("2xBSF", "ftf_hz")}
"""A fault's own envelope line and the rate of its sidebands: an inner-race defect turns with the shaft through the
load zone (BPFI +- shaft rate), a ball's with the cage (2 x BSF +- FTF); an outer-race defect sits still
(Randall & Antoni, MSSP 25 (2011) 485, Sec. 2.2)."""


def envelope_marks(row: dict, fmax: float, n_harmonics: int = 3) -> list[dict]:
    """The lines to mark on a row's squared envelope spectrum, up to ``fmax`` [Hz].

    Each is ``{"f": Hz, "label": str or None, "color", "kind"}`` with ``kind`` ``"own"`` (the row's fault line and
    its ``n_harmonics`` harmonics), ``"sideband"`` (those harmonics +- the sideband rate of ``_OWN``), ``"other"``
    (the other fault lines: where this row's are not) or ``"shaft"``; a healthy row has no own line.
    """
    own, side = _OWN.get(row.get("fault"), (None, None))
    marks = []
    for key, label, color in _LINES:
        f0 = row.get(key)
        if not f0:
            continue
        f0 = 2 * f0 if label == "2xBSF" else f0
        kind = "own" if label == own else "shaft" if label == "shaft" else "other"
        for k in range(1, n_harmonics + 1):
            if k * f0 <= fmax:
                marks.append({"f": k * f0, "label": label if k == 1 else None, "color": color, "kind": kind})
            if kind == "own" and side and row.get(side):
                for sign in (-1, 1):
                    fs_ = k * f0 + sign * row[side]
                    if 0 < fs_ <= fmax:
                        marks.append({"f": fs_, "label": f"{label} +- {'shaft' if side == 'shaft_hz' else 'FTF'}"
                                      if k == 1 and sign == 1 else None, "color": color, "kind": "sideband"})
    return marks


_STYLE = {"own": {"ls": "-", "lw": 1.4, "alpha": 0.9}, "sideband": {"ls": ":", "lw": 1.1, "alpha": 0.9},
          "other": {"ls": "--", "lw": 0.6, "alpha": 0.35}, "shaft": {"ls": "--", "lw": 0.6, "alpha": 0.5}}


def plot_signal(row: dict, path, channel: str = "accel_y_m_s2", band=None, n_harmonics: int = 3) -> None:
    """Three panels for one row: time signal [m/s^2], amplitude spectrum, squared envelope spectrum with the lines of
    ``envelope_marks``: the row's own fault line and ``n_harmonics`` harmonics solid, their sidebands dotted, the other
    fault lines (``bpfo_hz``, ``bpfi_hz``, 2 x ``bsf_hz``) and ``shaft_hz`` faint."""
    from matplotlib.figure import Figure

    x = np.asarray(row[channel], dtype=float)
    fs = row["fs_hz"]
    t = np.arange(len(x)) / fs
    fig = Figure(figsize=(10, 9))
    ax = fig.subplots(3, 1)
    ax[0].plot(t * 1e3, x, lw=0.6)
    ax[0].set_xlabel("time [ms]")
    ax[0].set_ylabel(f"{channel.split('_')[1]} acceleration [m/s$^2$]")
    title = (f"{row['bearing']} {row['model']}: {row['fault']} {row['defect_length_mm']:g} mm, "
             f"{row['speed_rpm']:g} rpm, Fr {row['radial_load_n']:g} N, Fa {row['axial_load_n']:g} N")
    ax[0].set_title(title)
    f, a = amplitude_spectrum(x - x.mean(), fs)
    top = float(a.max()) if a.size and a.max() > 0 else 1.0
    ax[1].semilogy(f / 1e3, np.maximum(a, SPECTRUM_RANGE * top), lw=0.6)
    ax[1].set_xlabel("frequency [kHz]")
    ax[1].set_ylabel("amplitude [m/s$^2$]")
    fe, se = squared_envelope_spectrum(x, fs, band=band)
    fmax = min(fs / 2, 4.5 * max(row.get("bpfi_hz", 0), 2 * row.get("bsf_hz", 0), row.get("bpfo_hz", 0)))
    m = fe <= fmax
    ax[2].plot(fe[m], se[m], lw=0.7, color="k")
    for mark in envelope_marks(row, fmax, n_harmonics):  # the row's own line solid, its sidebands dotted
        ax[2].axvline(mark["f"], color=mark["color"], label=mark["label"], **_STYLE[mark["kind"]])
    ax[2].set_xlabel("frequency [Hz]")
    ax[2].set_ylabel("squared envelope [(m/s$^2$)$^2$]")
    if ax[2].get_legend_handles_labels()[0]:  # beside the axes, never over the lines
        ax[2].legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), borderaxespad=0.0, fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
