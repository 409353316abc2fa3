"""Which fault's lines does each whole real recording carry? A training-free, high-resolution check of labels.

``scripts/experiments/fault_line_visibility.py`` asks the question of every 2048-sample window, at 5.9 Hz resolution
(0.2 shaft orders at 1797 rpm): too coarse to tell BPFI (5.42 orders) from a 1x sideband of 2xBSF (4.71 + 1) or BPFO
from its neighbours. Here each recording is averaged whole: the squared envelope spectrum (Randall & Antoni, MSSP 25
(2011) 485) of ``--segment``-sample segments (default 16384: 0.73 Hz, 0.024 orders at 12 kHz and 1797 rpm),
50 % overlap, band-passed to 0.15-0.45 fs (``training.baseline.default_band``), mean over segments.

For each fault family (BPFO, BPFI, 2xBSF), harmonic ``h``'s *prominence* is the largest SES bin within
``+-(1 % + 1.5 bins)`` of ``h f0`` (1 %: the slip of a ball bearing's kinematic frequencies, Randall & Antoni 2011)
over the median SES in the +-0.5-order neighbourhood outside that, in dB. The family's score is the mean over
harmonics 1 and 2 (the third harmonic of BPFO, 10.75 orders, lies within 1 % of the second of BPFI, 10.83).
A recording *shows* a family when the prominences of its harmonics 1 and 2 both clear the recording's own null
(``null_threshold``: the 95th percentile of the score of random combs placed away from every kinematic line, so
mains, electrical lines and noise set the bar, not white noise alone); of several, the highest score wins.
Each recording's strongest envelope lines below 12 orders are listed with the nearest kinematic identity
(``h x FAMILY +- m x 1x`` within 1 %), so a reader sees what the lines are.

The summary counts 2048-sample windows: of recordings that show their label, show no fault (healthy: the label),
or show *another* fault. A classifier that reads fault lines cannot be right on the last group except by other
cues (a trained model may use others: the shape of the low-order spectrum, cage lines); its share bounds the
accuracy a classifier that reads fault lines alone can reach on the set. Labels are used only to report;
nothing is fitted or chosen (the real data stays a test set).

Where sizes are known, a last table asks whether a recording's level follows its defect size (``size_trends``): per
fault label and size, the mean RMS, kurtosis and own-family score of the recordings, and Kendall's tau of each
against the size. A size regressor that reads levels can carry to a set only where they rise with size.

    python scripts/experiments/record_fault_lines.py [cwru:../shared/realdata/cwru | manifest:FILE.csv] [--fs-hz 12000]
        [--real-dir ../shared/realdata]

A manifest's recordings relative to the real-data root (the shipped ones, ``docs/real-data.md``) are read under
``--real-dir``: by default the repository's ``../shared/realdata`` where it exists, else ``ACBB_REAL_DATA``.
"""

from __future__ import annotations

import argparse
from collections import defaultdict
from pathlib import Path

import numpy as np
import scipy.signal
import scipy.stats

from acbb_sim.dataset.recordings import RealDataError, parse_real_spec
from acbb_sim.physics.spectra import squared_envelope_spectrum
from training.baseline import default_band

FAMILIES = ("outer_race", "inner_race", "ball")
SLIP = 0.01  # relative tolerance of a kinematic line (ball-bearing slip, Randall & Antoni 2011: 1-2 %)

# the development checkout's real-data root, beside the repository (a development script: not shipped)
REAL_DIR = Path(__file__).resolve().parents[3] / "shared" / "realdata"


def family_orders(freqs_hz: dict) -> dict:
    """Fault family -> its fundamental in shaft orders [-] (BPFO, BPFI, 2xBSF), plus ``ftf`` (the cage)."""
    fr = freqs_hz["shaft"]
    return {"outer_race": freqs_hz["bpfo"] / fr, "inner_race": freqs_hz["bpfi"] / fr,
            "ball": 2 * freqs_hz["bsf"] / fr, "ftf": freqs_hz["ftf"] / fr}


def record_ses(x: np.ndarray, fs_hz: float, speed_rpm: float, segment: int = 16384) -> tuple[np.ndarray, np.ndarray]:
    """Segment-averaged squared envelope spectrum of one recording on a shaft-order axis.

    Parameters
    ----------
    x : ndarray, shape (n,)  acceleration [any unit];  fs_hz [Hz];  speed_rpm [rev/min]
    segment : int  samples per segment (50 % overlap); a recording shorter than one segment is one segment

    Returns
    -------
    orders : ndarray, shape (segment // 2 + 1,)  [-];  ses : ndarray, same shape  [unit^2]
    """
    x = np.asarray(x, dtype=float)
    segment = min(segment, len(x))
    hop = segment // 2
    segs = np.stack([x[i:i + segment] for i in range(0, len(x) - segment + 1, hop)])
    freqs, ses = squared_envelope_spectrum(segs, fs_hz, band=default_band(fs_hz))  # the band-pass removes DC
    return freqs / (speed_rpm / 60.0), ses.mean(axis=0)


def prominence_db(orders: np.ndarray, ses: np.ndarray, centre: float) -> float:
    """Largest SES bin within ``+-(SLIP centre + 1.5 bins)`` of ``centre`` [orders] over the median of the
    +-0.5-order neighbourhood outside it [dB]."""
    d_o = orders[1] - orders[0]
    tol = SLIP * centre + 1.5 * d_o
    near = np.abs(orders - centre) <= tol
    ring = (np.abs(orders - centre) < 0.5) & (np.abs(orders - centre) > tol + 2 * d_o)
    if not near.any() or not ring.any():
        return 0.0
    return float(10 * np.log10(ses[near].max() / max(float(np.median(ses[ring])), 1e-300)))


def family_scores(orders: np.ndarray, ses: np.ndarray, fund: dict) -> dict:
    """Fault family -> (score [dB], prominences of harmonics 1, 2, 3 [dB]); score = mean of harmonics 1-2."""
    out = {}
    for fam in FAMILIES:
        p = [prominence_db(orders, ses, h * fund[fam]) for h in (1, 2, 3)]
        out[fam] = (float(np.mean(p[:2])), p)
    return out


def identify(order: float, fund: dict) -> str:
    """Nearest kinematic identity of a line at ``order``: ``n x 1x``, ``h x FTF``, ``h x FAMILY +- m x 1x``
    (h 1-3, m 0-3) within SLIP plus 0.03 orders, simplest first; ``?`` when none fits."""
    tags = {"outer_race": "BPFO", "inner_race": "BPFI", "ball": "2BSF"}
    cands = [(abs(n), f"{n}x") for n in range(1, 13) if abs(order - n) <= SLIP * n + 0.03]
    cands += [(h, f"{h}FTF") for h in range(1, 4) if abs(order - h * fund["ftf"]) <= SLIP * h * fund["ftf"] + 0.03]
    for fam, tag in tags.items():
        for h in (1, 2, 3):
            for m in range(-3, 4):
                c = h * fund[fam] + m
                if c > 0 and abs(order - c) <= SLIP * h * fund[fam] + 0.03:
                    cands.append((h + 2 * abs(m) + 0.5, f"{h if h > 1 else ''}{tag}{'' if m == 0 else f'{m:+d}x'}"))
    return min(cands)[1] if cands else "?"


def strongest_lines(orders: np.ndarray, ses: np.ndarray, n: int = 8, max_order: float = 12.0) -> list:
    """The ``n`` largest local maxima of the SES in (0.2, max_order) orders: [(order, dB over the median)]."""
    keep = (orders > 0.2) & (orders < max_order)
    med = float(np.median(ses[keep]))
    peaks, _ = scipy.signal.find_peaks(np.where(keep, ses, 0.0), distance=max(1, int(0.1 / (orders[1] - orders[0]))))
    peaks = peaks[np.argsort(ses[peaks])[::-1][:n]]
    return [(float(orders[i]), float(10 * np.log10(ses[i] / med))) for i in sorted(peaks)]


def kinematic_orders(fund: dict, max_order: float = 16.0) -> np.ndarray:
    """Every line a kinematic cause could put below ``max_order`` [orders]: shaft harmonics ``n``, FTF harmonics
    1-3, and ``h x family +- m x 1x`` for the three fault families, h 1-3, m 0-3."""
    lines = [float(n) for n in range(1, int(max_order) + 1)] + [h * fund["ftf"] for h in (1, 2, 3)]
    lines += [h * fund[f] + m for f in FAMILIES for h in (1, 2, 3) for m in range(-3, 4) if h * fund[f] + m > 0]
    return np.array(lines)


def null_threshold(orders: np.ndarray, ses: np.ndarray, fund: dict, n_draws: int = 300, quantile: float = 0.95,
                   seed: int = 0) -> float:
    """The ``quantile`` [dB] of the score of random combs in the same recording: a permutation-style null.

    Fundamentals are drawn uniformly in 2-7 orders where neither the fundamental nor its second harmonic lies
    within 2 % of any kinematic line (``kinematic_orders``), and scored like a family (mean prominence of
    harmonics 1-2). The null so measures what lines of no known cause (mains, electrical, resonance AM) and the
    noise give a comb that is not there; a fault family must clear it in the recording's own background.
    """
    lines = kinematic_orders(fund)
    f0 = np.random.default_rng(seed).uniform(2.0, 7.0, 100 * n_draws)
    clear = np.all(np.abs(np.stack([f0, 2 * f0])[:, :, None] - lines) > 0.02 * lines, axis=(0, 2))
    scores = [np.mean([prominence_db(orders, ses, h * f) for h in (1, 2)]) for f in f0[clear][:n_draws]]
    return float(np.quantile(scores, quantile))


def shown_family(scores: dict, threshold: float) -> str:
    """The family, among those whose harmonics 1 and 2 both clear ``threshold`` [dB], with the highest score;
    ``healthy`` (no fault shown) when none does. Two harmonics, not one: a single line may have any cause."""
    passing = [f for f in scores if min(scores[f][1][:2]) >= threshold]
    return max(passing, key=lambda f: scores[f][0]) if passing else "healthy"


def size_trends(rows) -> dict:
    """Does a recording's level follow its defect size? Per fault label with two or more known sizes.

    Parameters
    ----------
    rows : iterable of (label, size_mm, rms_m_s2, kurtosis, own_score_db)
        One per recording: its label, defect size [mm] (None: unknown), RMS [m/s^2], excess kurtosis [-] and the
        score of its own label's family [dB] (``family_scores``).

    Returns
    -------
    dict
        label -> ``{"sizes_mm": (k,), "rms_m_s2" | "kurtosis" | "own_db": {"mean": (k,) per size, "tau": Kendall's
        tau of the quantity against the size over the recordings}}`` (tau +1: it rises with size; Kendall 1938).
    """
    by_label = defaultdict(list)
    for label, size, *values in rows:
        if size is not None and label in FAMILIES:
            by_label[label].append((float(size), *values))
    out = {}
    for label, recs in by_label.items():
        a = np.array(recs)  # (n, 4): size, rms, kurtosis, own score
        sizes = np.unique(a[:, 0])
        if sizes.size < 2:
            continue
        out[label] = {"sizes_mm": sizes} | {
            name: {"mean": np.array([a[a[:, 0] == s, j].mean() for s in sizes]),
                   "tau": float(scipy.stats.kendalltau(a[:, 0], a[:, j]).statistic)}
            for j, name in ((1, "rms_m_s2"), (2, "kurtosis"), (3, "own_db"))}
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("real", nargs="?", default="cwru:../shared/realdata/cwru")
    ap.add_argument("--real-dir", default=str(REAL_DIR) if REAL_DIR.is_dir() else None,
                    help="real-data root of a manifest relative to it [default: ../shared/realdata beside the "
                         "repository where it exists, else ACBB_REAL_DATA]")
    ap.add_argument("--fs-hz", type=float, default=12000.0, help="resample every recording to this rate first")
    ap.add_argument("--segment", type=int, default=16384, help="samples per averaged segment")
    ap.add_argument("--window", type=int, default=2048, help="window length of the counts in the summary")
    args = ap.parse_args(argv)
    if args.segment < 256 or args.window < 2:
        ap.error("--segment must be >= 256 and --window >= 2")
    try:
        recs = parse_real_spec(args.real, fs_hz=args.fs_hz, real_dir=args.real_dir)
    except RealDataError as e:
        ap.error(str(e))  # one line and exit status 2, not a traceback
    counts = defaultdict(lambda: defaultdict(int))  # label -> agreement -> windows
    levels = []  # (label, size_mm, rms, kurtosis, own score) per recording: size_trends
    print(f"{'recording':34s} {'label':10s} {'shows':10s} null  BPFO h1/h2/h3   BPFI h1/h2/h3   2BSF h1/h2/h3 [dB]   "
          f"strongest lines (order:dB identity)")
    for rec in recs:
        n = len(rec.signal)
        fund = family_orders(rec.frequencies_hz)
        orders, ses = record_ses(rec.signal, rec.fs_hz, rec.speed_rpm, args.segment)
        scores = family_scores(orders, ses, fund)
        null = null_threshold(orders, ses, fund)
        shows = shown_family(scores, null)
        agree = "label" if shows == rec.label else ("no fault" if shows == "healthy" else "another fault")
        counts[rec.label][agree] += n // args.window
        if rec.label in FAMILIES:
            levels.append((rec.label, rec.defect_size_mm, float(np.std(rec.signal)),
                           float(scipy.stats.kurtosis(rec.signal)), scores[rec.label][0]))
        cols = "   ".join("/".join(f"{p:4.1f}" for p in scores[f][1]) for f in FAMILIES)
        lines = " ".join(f"{o:.2f}:{db:.0f}{identify(o, fund)}" for o, db in strongest_lines(orders, ses))
        print(f"{rec.name[:34]:34s} {rec.label:10s} {shows:10s} {null:4.1f}  {cols}   {lines}")
    total = sum(sum(c.values()) for c in counts.values())
    other = sum(c["another fault"] for c in counts.values())
    print(f"\n{args.window}-sample windows by what their recording shows:")
    for label, c in counts.items():
        print(f"  {label:10s} " + ", ".join(f"{k} {c[k]}" for k in ("label", "no fault", "another fault")))
    print(f"  all: {other} of {total} windows ({other / total:.1%}) belong to recordings that show another fault's "
          f"lines; a classifier that reads fault lines reaches at most {1 - other / total:.1%} accuracy here")
    trends = size_trends(levels)
    if trends:
        print("\nDoes a recording's level follow its defect size? Per label, the mean over its recordings at each "
              "size, and Kendall's tau over the recordings (+1: rises with size):")
    for label, t in trends.items():
        sizes = " / ".join(f"{s:.3f}" for s in t["sizes_mm"])
        cols = "; ".join(f"{name} " + " / ".join(f"{v:.{digits}f}" for v in t[key]["mean"])
                         + f" (tau {t[key]['tau']:+.2f})"
                         for key, name, digits in (("rms_m_s2", "RMS [m/s^2]", 2), ("kurtosis", "kurtosis", 1),
                                                   ("own_db", "own line [dB]", 1)))
        print(f"  {label:10s} sizes {sizes} mm: {cols}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
