# The README's main job: a small, balanced-enough four-class dataset that finishes in about a minute on two
# cores.  generate-dataset --grid datasets/quick.yaml --out out/quick
#
# 2 speeds x 2 radial loads x (healthy + 3 faults x 2 defect lengths) = 28 conditions x 64 samples = 1792 samples
# of 0.1 s at 51.2 kHz (two channels), with per-sample noise, slip and a random structural transfer path.
schema_version: 1
dataset_id: quick
seed: 12345
description: >-
  Quick demonstration dataset: the Qin et al. (2020) Table 1 bearing at 10 000 and 20 000 rpm, two radial
  loads, healthy and 0.3 / 0.5 mm outer-race, inner-race and ball defects, white noise at 0-20 dB SNR and a
  random 1-3 mode transfer path per sample.
bearing: qin2020
model: high_speed
signal:
  fs_hz: 51200
  duration_s: 0.1
grid:
  speed_rpm: [10000, 20000]
  radial_load_n: [400, 600]
  axial_load_n: [500]
  fault: [healthy, outer_race, inner_race, ball]
  defect_length_mm: [0.3, 0.5]
samples_per_condition: 64
shard_size: 64
noise:
  snr_db: [0, 20]          # uniform per sample
  color: white
transfer_path:
  enabled: true            # 1-3 modes, 2-15 kHz, 2-8 % damping (the simulator's defaults)
variation:
  slip_std: [0.0, 0.02]    # ball-pass period jitter, uniform per sample
splits:
  fractions: {train: 0.6, validation: 0.2, test: 0.2}
