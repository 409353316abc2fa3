# The README's main job: a small four-class dataset worth training on, in about a minute on two cores.
#   generate-dataset --grid datasets/quick.yaml --out out/quick      (or --grid quick from an installed wheel)
#
# 2 speeds x 2 radial loads x (healthy + 3 faults x 2 defect lengths) = 28 conditions x 64 samples = 1792 samples
# of 0.1 s at 51.2 kHz (two channels). `realism: standard` gives every sample a noise floor relative to the
# machine's own fault level, shaft and mains modulation, a random 1-3 mode transfer path, speed jitter and slip,
# so a healthy row is a realistic floor, not silence, and no class stands out by its RMS level alone.
schema_version: 1
dataset_id: quick
seed: 12345
description: >-
  Quick demonstration dataset: the Qin et al. (2020) Table 1 bearing at 10 000 and 20 000 rpm, two radial
  loads, healthy and 0.3 / 0.5 mm outer-race, inner-race and ball defects, 64 samples of 0.1 s per condition.
  Realistic: the `standard` signal chain, with a white noise floor of 0.05-1 times a reference fault's RMS at
  each condition, 0-20 dB SNR, once-per-revolution shaft and 2x mains modulation, 1-3 random structural modes at
  6.4-23 kHz, slip, and ball defects that strike at 20-100 % of their contacts; so the healthy rows are a noise
  floor as loud as the weaker faults and the classes overlap in RMS level. Not realistic: one simulated bearing
  on a rigid housing (no real sensor, mounting or other machine), 0.1 s records (17-33 shaft revolutions), only
  two speeds (no speed jitter) and two loads, one random spline profile per defect, and levels that come from
  the model, not from a measured machine. It is a demonstration and a smoke test, not a benchmark: see the
  README's Results for models scored on real recordings.
bearing: qin2020
model: high_speed
realism: standard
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
  floor_rel: [0.05, 1.0]   # the profile's 0.006-0.25 left healthy rows 4x quieter than faults (RMS told healthy
                           # apart at 0.89 balanced accuracy); up to the reference fault's own level, they overlap
variation:
  speed_jitter_rpm: 0      # the profile's +-1000 rpm (half the gap to 20 000) needs a force table per sample: 4x the time
splits:
  fractions: {train: 0.6, validation: 0.2, test: 0.2}
