"""Does each real recording show its labelled fault line? A training-free check of a test set.

For every window of every recording, the envelope diagnosis (``training.baseline.envelope_diagnosis``: energy at
three harmonics of BPFO, BPFI and 2xBSF over a flat floor at the median squared-envelope level) is computed in
several demodulation bands, on the window as recorded and after cepstrum pre-whitening
(``acbb_sim.physics.spectra.prewhiten``). A window *shows* its label in a band when the labelled fault has the largest
score and that score clears the band's noise threshold: twice the 99.9th percentile of the largest score of
white-noise windows in the same band and processing (a narrow band leaves the squared envelope of noise a
triangle that ends at the bandwidth, so the score's floor, the median over all bins, differs from band to band;
one fixed threshold would call noise a fault there). Thresholds come from noise only, never from a recording.
Per recording the script prints the share of windows that show their label
in the best band and in the default band (0.15-0.45 fs), and, per class, how many windows show their label in no
band at all: there a diagnosis that reads fault lines alone, whatever its band, is right only by chance (a
trained model may still use other cues, such as sidebands or the shape of the low-order spectrum).

Labels are used only to report; nothing is fitted or chosen here (the real data stays a test set).

    python scripts/experiments/fault_line_visibility.py [cwru:../shared/realdata/cwru | manifest:FILE.csv]
        [--fs-hz 12000] [--real-dir ../shared/realdata]

A manifest's recordings relative to the real-data root (the shipped ones, ``docs/real-data.md``) are read under
``--real-dir``: by default the repository's ``../shared/realdata`` where it exists, else ``ACBB_REAL_DATA``.
"""

from __future__ import annotations

import argparse
from collections import defaultdict
from pathlib import Path

import numpy as np

from acbb_sim.dataset.recordings import RealDataError, parse_real_spec
from acbb_sim.physics.spectra import prewhiten
from training.baseline import envelope_diagnosis
from training.windows import cut_windows

BANDS = ((0.01, 0.10), (0.10, 0.20), (0.20, 0.30), (0.30, 0.40), (0.40, 0.49), (0.15, 0.45))  # x fs
VARIANTS = tuple((lo, hi, white) for white in (False, True) for lo, hi in BANDS)

# the development checkout's real-data root, beside the repository (a development script: not shipped)
REAL_DIR = Path(__file__).resolve().parents[3] / "shared" / "realdata"


def _scores(windows: np.ndarray, fs_hz: float, freqs: dict) -> dict:
    """variant -> the per-window fault scores; the windows are pre-whitened once for all bands."""
    views = {False: windows, True: prewhiten(windows)}
    return {(lo, hi, white): [envelope_diagnosis(w, fs_hz, freqs, band=(lo * fs_hz, hi * fs_hz))[1]
                              for w in views[white]] for lo, hi, white in VARIANTS}


def noise_thresholds(fs_hz: float, freqs: dict, length: int, n_windows: int = 1000, seed: int = 0) -> dict:
    """variant -> twice the 99.9th percentile of the largest fault score of white-noise windows."""
    x = np.random.default_rng(seed).standard_normal((n_windows, length))
    return {v: 2.0 * float(np.quantile([max(s.values()) for s in scores], 0.999))
            for v, scores in _scores(x, fs_hz, freqs).items()}


def shows_label(windows: np.ndarray, fs_hz: float, freqs: dict, label: str, thresholds: dict) -> dict:
    """variant (lo, hi, whitened) -> boolean (n_windows,): ``label`` scores highest and clears the threshold."""
    return {v: np.array([max(s, key=s.get) == label and s[label] >= thresholds[v] for s in scores])
            for v, scores in _scores(windows, fs_hz, freqs).items()}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("real", nargs="?", default="cwru:../shared/realdata/cwru")
    ap.add_argument("--real-dir", default=str(REAL_DIR) if REAL_DIR.is_dir() else None,
                    help="real-data root of a manifest relative to it [default: ../shared/realdata beside the "
                         "repository where it exists, else ACBB_REAL_DATA]")
    ap.add_argument("--fs-hz", type=float, default=12000.0, help="resample every recording to this rate first")
    ap.add_argument("--window", type=int, default=2048)
    args = ap.parse_args(argv)
    try:
        recs = parse_real_spec(args.real, fs_hz=args.fs_hz, real_dir=args.real_dir)
    except RealDataError as e:
        ap.error(str(e))  # one line and exit status 2, not a traceback
    # One set of thresholds, at the median speed (the fault frequencies move by a few percent over a set).
    ref = sorted(recs, key=lambda r: r.speed_rpm)[len(recs) // 2]
    thresholds = noise_thresholds(ref.fs_hz, ref.frequencies_hz, args.window)
    print("noise thresholds: " + ", ".join(f"{lo:.2f}-{hi:.2f}{' cpw' if w else ''} {t:.1f}"
                                          for (lo, hi, w), t in thresholds.items()))
    per_class = defaultdict(lambda: [0, 0])  # label -> [windows, windows showing the label in no band]
    print(f"{'recording':38s} {'label':10s} {'windows':>7s} {'best band':>16s} {'shown':>6s} {'default':>8s}")
    for rec in recs:
        w = cut_windows(rec.signal, args.window)
        if not len(w):
            continue
        per_class[rec.label][0] += len(w)
        if rec.label == "healthy":  # healthy "shows" when no fault clears the threshold in the default band
            calls = [envelope_diagnosis(x, rec.fs_hz, rec.frequencies_hz)[0] for x in w]
            share = float(np.mean([c == "healthy" for c in calls]))
            per_class[rec.label][1] += int(round((1 - share) * len(w)))
            print(f"{rec.name[:38]:38s} {rec.label:10s} {len(w):7d} {'default':>16s} {share:6.2f} {share:8.2f}")
            continue
        shown = shows_label(w, rec.fs_hz, rec.frequencies_hz, rec.label, thresholds)
        (lo, hi, white), best = max(shown.items(), key=lambda kv: kv[1].mean())
        any_band = np.any(np.stack(list(shown.values())), axis=0)
        per_class[rec.label][1] += int(np.sum(~any_band))
        tag = f"{lo:.2f}-{hi:.2f}{' cpw' if white else ''}"
        print(f"{rec.name[:38]:38s} {rec.label:10s} {len(w):7d} {tag:>16s} {best.mean():6.2f} "
              f"{shown[(0.15, 0.45, False)].mean():8.2f}")
    total = sum(n for n, _ in per_class.values())
    dark = sum(d for _, d in per_class.values())
    print("\nwindows that show their label in no band (healthy: a fault line clears the threshold):")
    for label, (n, d) in per_class.items():
        print(f"  {label:10s} {d:5d} of {n:5d} ({d / n:.1%})")
    print(f"  all        {dark:5d} of {total:5d} ({dark / total:.1%}): there a diagnosis that reads fault lines "
          f"alone, in any of these bands, is right only by chance (a model may still use other cues)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
