#!/usr/bin/env bash
# Sim-to-real on CWRU in one command: generate datasets/cwru.yaml, train with the trainer's defaults on the
# synthetic data only, and benchmark on the CWRU 12 kHz drive-end set (all windows and the label-consistent
# subset), the CWRU 48 kHz drive-end set and the 12 kHz fan-end channel. A thin call of `acbb sim2real`; for every
# development set (MFPT too) and the mean a choice is judged by, run `python scripts/experiments/dev_sets.py`.
#
#   [SEEDS=1] bash scripts/sim_to_real_cwru.sh [REAL_DIR=../shared/realdata] [OUT=out/sim_to_real_cwru]
#
# REAL_DIR is the real-data root (--real-dir): the manifests' recordings are relative to it (docs/real-data.md).
set -euo pipefail
REAL=${1:-../shared/realdata}
OUT=${2:-out/sim_to_real_cwru}
SEEDS=${SEEDS:-1}
[ -d "$REAL/cwru" ] || { echo "real CWRU data not found at $REAL/cwru" >&2; exit 2; }
acbb sim2real --grid datasets/cwru.yaml --out "$OUT" --seeds "$SEEDS" --real-dir "$REAL" \
  --real "cwru:$REAL/cwru" \
  --real "manifest:datasets/real/cwru48k_manifest.csv" \
  --real "manifest:datasets/real/cwru12k_fe_manifest.csv"
cat "$OUT/summary.md"
