"""How deep is a healthy machine's shaft-order comb? Measured healthy recordings against a dataset's healthy rows.

A measured healthy envelope carries lines at the whole shaft orders (unbalance, misalignment, looseness, the coupling:
Randall, "Vibration-based Condition Monitoring", 2011, sec. 2.2.1 and 5.5), and the ``standard`` profile puts a comb of
them on every sample's floor (``interference.shaft_harmonics``, depth ``interference.shaft_harmonic_am`` each). This
script asks whether the simulated lines stand as high as the measured ones, and which depth would make them:

1. For each healthy row of a dataset split, and for each healthy recording cut into pieces of the dataset's row
   duration (so both have the same resolution and the same noise per bin), the height of the lines at 1x-6x: the
   largest bin of the squared envelope spectrum (0.15-0.45 fs band, Hann window; Randall & Antoni, MSSP 25 (2011) 485)
   within 0.07 orders of the harmonic over the median bin 0.15-0.4 orders from it [dB].
2. From the rows alone, the height a depth ``d`` gives: each row's ``tones`` column holds the depth of each of its
   comb lines, and on a Gaussian floor modulated by ``1 + d cos`` the line's power over the floor grows as ``d^2``, so
   ``height ~ a + 20 log10(d)``; ``a`` is the median of ``height - 20 log10(d)`` over the lines of depth > 0.02 (below
   it the line sinks into the floor's own scatter).
3. Each measured line's depth equivalent, ``10^((height - a) / 20)``, and its percentiles.

Lines at the mains modulation (2x and 4x ``line_hz``, within 0.07 orders) are left out on both sides. Labels are used
only to pick the healthy rows and recordings; nothing is fitted to a score (the real data stays a test set).

    python scripts/experiments/shaft_comb_depth.py --data out/devsh/hitsm/dataset
        --real manifest:datasets/real/hitsm_mfs_manifest.csv

With ``--mains K`` (default 12) it prints the heights at 1-K x the grid's mains frequency ``line_hz`` as well: a drive's
electrical lines, of which the profile simulates the mains modulation at 2x and 4x only.

The recordings of a manifest relative to the real-data root (the shipped ones) are read under ``--real-dir``: by
default the repository's ``../shared/realdata`` where it exists, else ``ACBB_REAL_DATA`` (``docs/real-data.md``).
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

HARMONICS = (1, 2, 3, 4, 5, 6)
BAND = (0.15, 0.45)  # the trainer's default demodulation band [x fs]
LINE_HALF_WIDTH = 0.07  # shaft orders around a harmonic searched for its line
FLOOR_RING = (0.15, 0.4)  # shaft orders from the harmonic over which the floor's median is taken
MIN_FIT_DEPTH = 0.02
# the development checkout's real-data root, beside the repository (a development script: not shipped)
REAL_DIR = Path(__file__).resolve().parents[3] / "shared" / "realdata"


def envelope_heights(x: np.ndarray, fs_hz: float, speed_rpm: float, freqs_hz) -> np.ndarray:
    """Heights of the envelope lines at ``freqs_hz`` over their local floor [dB], shape (k,).

    The squared envelope spectrum of ``x`` band-passed to ``BAND`` (Randall & Antoni, MSSP 25 (2011) 485; Hann window,
    ``acbb_sim.physics.spectra.squared_envelope_spectrum``), as power; at each
    frequency the largest bin within ``LINE_HALF_WIDTH`` shaft orders over the median bin ``FLOOR_RING`` orders away.

    Parameters
    ----------
    x : (n,) float, the signal [any unit];  fs_hz : float [Hz];  speed_rpm : float [rev/min];  freqs_hz : (k,) [Hz]
    """
    from acbb_sim.physics.spectra import squared_envelope_spectrum

    fr = speed_rpm / 60.0
    freqs, s = squared_envelope_spectrum(np.asarray(x, float), fs_hz, (BAND[0] * fs_hz, BAND[1] * fs_hz),
                                         window="hann")
    s = s**2  # power
    orders = freqs / fr
    out = np.empty(len(freqs_hz))
    for k, f in enumerate(freqs_hz):
        dist = np.abs(orders - f / fr)
        ring = (dist >= FLOOR_RING[0]) & (dist < FLOOR_RING[1])
        out[k] = 10 * np.log10(s[dist < LINE_HALF_WIDTH].max() / np.median(s[ring]))
    return out


def line_heights(x: np.ndarray, fs_hz: float, speed_rpm: float, line_hz: float | None) -> np.ndarray:
    """Heights of the envelope lines at ``HARMONICS`` x the shaft rate over their local floor [dB], shape (6,)
    (``envelope_heights``); ``line_hz``: the mains frequency [Hz], whose modulation's lines (2x and 4x it) make the
    harmonics within ``LINE_HALF_WIDTH`` orders of them NaN, or None."""
    fr = speed_rpm / 60.0
    mains = [] if line_hz is None else [2 * line_hz / fr, 4 * line_hz / fr]
    out = envelope_heights(x, fs_hz, speed_rpm, [h * fr for h in HARMONICS])
    out[[any(abs(h - m) < LINE_HALF_WIDTH for m in mains) for h in HARMONICS]] = np.nan
    return out


def synthetic_rows(data_dir, split: str = "test", mains_hz=()) -> tuple[np.ndarray, np.ndarray, float, np.ndarray]:
    """The healthy rows of a dataset split: heights (N, 6) [dB], their comb depths (N, 6) [-] (NaN: no such line),
    the row duration [s], and the heights at ``mains_hz`` (N, k) [dB]."""
    import pyarrow.parquet as pq

    from training.data import split_files

    heights, depths, mains, duration = [], [], [], None
    cols = ["fault", "fs_hz", "speed_rpm", "duration_s", "line_hz", "tones", "accel_y_m_s2"]
    for path in split_files(data_dir, split):
        for row in pq.read_table(path, columns=cols).to_pylist():
            if row["fault"] != "healthy":
                continue
            fr = row["speed_rpm"] / 60.0
            d = np.full(len(HARMONICS), np.nan)
            for f, depth in json.loads(row["tones"]):
                h = f / fr
                if abs(h - round(h)) < 1e-9 and round(h) in HARMONICS:
                    d[HARMONICS.index(round(h))] = depth
            heights.append(line_heights(row["accel_y_m_s2"], row["fs_hz"], row["speed_rpm"], row["line_hz"]))
            mains.append(envelope_heights(row["accel_y_m_s2"], row["fs_hz"], row["speed_rpm"], mains_hz))
            depths.append(d)
            duration = row["duration_s"]
    if not heights:
        raise ValueError(f"{data_dir}: no healthy row in the {split} split")
    return np.array(heights), np.array(depths), float(duration), np.array(mains).reshape(len(heights), len(mains_hz))


def depth_offset(heights: np.ndarray, depths: np.ndarray) -> float:
    """``a`` of ``height ~ a + 20 log10(d)`` [dB]: the median over the lines deeper than ``MIN_FIT_DEPTH``."""
    ok = np.isfinite(heights) & np.isfinite(depths) & (depths > MIN_FIT_DEPTH)
    return float(np.median(heights[ok] - 20 * np.log10(depths[ok])))


def real_pieces(spec: str, duration_s: float, line_hz: float | None, real_dir=None,
                mains_hz=()) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """Heights (p, 6) [dB] of each healthy recording's ``p`` pieces of ``duration_s``, and at ``mains_hz`` (p, k), by
    recording name."""
    from acbb_sim.dataset.recordings import parse_real_spec

    out = {}
    for r in parse_real_spec(spec, fs_hz=None, real_dir=real_dir):
        if r.label != "healthy":
            continue
        n = int(round(duration_s * r.fs_hz))
        x = np.asarray(r.signal, float)
        pieces = [x[i * n:(i + 1) * n] for i in range(len(x) // n)]
        out[r.name] = (np.array([line_heights(y, r.fs_hz, r.speed_rpm, line_hz) for y in pieces]),
                       np.array([envelope_heights(y, r.fs_hz, r.speed_rpm, mains_hz) for y in pieces])
                       .reshape(len(pieces), len(mains_hz)))
    if not out:
        raise ValueError(f"{spec}: no healthy recording")
    return out


def _row(name: str, values: np.ndarray) -> str:
    cells = []
    for k in range(values.shape[1]):
        v = values[:, k][np.isfinite(values[:, k])]
        q = np.percentile(v, [10, 50, 90]) if len(v) else None
        cells.append(f"{'-':^17s}" if q is None else f"{q[0]:5.1f} {q[1]:5.1f} {q[2]:5.1f}")
    return f"{name:34s} {len(values):5d}  " + "  ".join(cells)


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--data", required=True, help="a generated dataset folder (its healthy rows)")
    p.add_argument("--real", action="append", default=[], help="cwru:DIR or manifest:FILE.csv (its healthy recordings)")
    p.add_argument("--split", default="test", help="the dataset split read [test]")
    p.add_argument("--mains", type=int, default=12, metavar="K",
                   help="also the lines at 1-K x the grid's line_hz (the drive's electrical lines) [12]; 0: none")
    p.add_argument("--real-dir", default=str(REAL_DIR) if REAL_DIR.is_dir() else None,
                   help="real-data root of the manifests relative to it [default: ../shared/realdata beside the "
                        "repository where it exists, else ACBB_REAL_DATA]")
    args = p.parse_args(argv)
    from training.data import read_dataset_info

    line_hz = read_dataset_info(args.data)["grid"].get("interference", {}).get("line_hz", 60.0)
    mains_hz = [k * line_hz for k in range(1, args.mains + 1)]
    heights, depths, duration, mains = synthetic_rows(args.data, args.split, mains_hz)
    a = depth_offset(heights, depths)
    print(f"line heights over the local floor [dB], p10 / p50 / p90; pieces of {duration:g} s; mains {line_hz:g} Hz")
    print(f"{'':34s} {'n':>5s}  " + "  ".join(f"{f'{h}x':^17s}" for h in HARMONICS))
    print(_row(f"synthetic healthy {Path(args.data).parent.name}", heights))
    print(_row("  their comb depths [x 100]", 100 * depths))
    measured, measured_mains = [], {}
    for spec in args.real:
        for name, (hts, mh) in real_pieces(spec, duration, line_hz, args.real_dir, mains_hz).items():
            if len(args.real) > 1:  # the same recording may be in several sets (another channel, another rate)
                name = f"{name} ({Path(spec.partition(':')[2]).stem})"
            print(_row(f"real {name}", hts))
            measured.append(hts)
            measured_mains[name] = mh
    print(f"height of a depth d: {a:.1f} + 20 log10(d) dB (median over {int((depths > MIN_FIT_DEPTH).sum())} "
          f"synthetic lines of depth > {MIN_FIT_DEPTH})")
    if measured:
        eq = 10 ** ((np.concatenate(measured) - a) / 20)
        v = eq[np.isfinite(eq)]
        q = np.percentile(v, [10, 25, 50, 75, 90])
        print(f"measured lines as depths: p10 {q[0]:.3f}  p25 {q[1]:.3f}  median {q[2]:.3f}  p75 {q[3]:.3f}  "
              f"p90 {q[4]:.3f}  ({len(v)} lines); share deeper than the synthetic rows' largest "
              f"({np.nanmax(depths):.3f}): {(v > np.nanmax(depths)).mean():.2f}")
    if mains_hz:
        print("\nline heights at the mains multiples [dB]: the synthetic rows' p50 / p90, each recording's median")
        print(f"{'':34s} " + " ".join(f"{f:6.0f}" for f in mains_hz))
        for name, q in (("synthetic healthy, p50", 50), ("synthetic healthy, p90", 90)):
            print(f"{name:34s} " + " ".join(f"{v:6.1f}" for v in np.percentile(mains, q, axis=0)))
        for name, mh in measured_mains.items():
            print(f"{'real ' + name:34s} " + " ".join(f"{v:6.1f}" for v in np.median(mh, axis=0)))
    return 0


if __name__ == "__main__":
    sys.exit(main())
