# Diagnosis grid for the trainer's size-regression check: the Table 1 bearing at
# 10 000-30 000 rpm, three radial loads, defects 0.1-0.5 mm on the outer race, inner race and ball, as in
# qin2020_diagnosis.yaml, but with the nuisances that hide the defect size from a z-scored window held fixed:
#
# After per-window z-scoring (the trainer's normalisation, so that absolute amplitude cannot leak labels) the size
# survives only as the ratio of the impacts to the background in the same window. The capped drop of a 0.1-0.5 mm
# defect gives impacts that grow roughly like L^2 to L^3; a background level drawn over a 5x range, a random
# structural path (resonance gains 6-25x) or a random defect position in the load zone change that ratio by as much
# as the whole size range does, and the size is then not identifiable (measured: MAE 0.09 mm on
# qin2020_diagnosis.yaml). Here the sensor floor is a fixed 0.05 m/s^2 (one accelerometer and data acquisition
# chain), there is no structural path (the paper has none) and the outer-race defect sits at the load direction.
#   generate-dataset --grid datasets/qin2020_size.yaml --out out/qin2020_size
schema_version: 1
dataset_id: qin2020_size
seed: 11
description: >-
  Qin et al. (2020) Table 1 bearing at 10 000-30 000 rpm, three radial loads, healthy and 0.1-0.5 mm outer-race,
  inner-race and ball defects, with the nuisances that hide the size from a z-scored window held fixed (one sensor
  floor, no structural path, the outer-race defect at the load direction): a size-regression check.
bearing: qin2020
model: high_speed
signal:
  fs_hz: 51200
  duration_s: 0.2
grid:
  speed_rpm: [10000, 15000, 20000, 25000, 30000]
  radial_load_n: [400, 500, 600]
  axial_load_n: [500]
  fault: [healthy, outer_race, inner_race, ball]
  defect_length_mm: [0.1, 0.15, 0.2, 0.25, 0.3, 0.35, 0.4, 0.45, 0.5]
samples_per_condition: 4
shard_size: 128
defect:
  angle_deg: 90
noise:
  rms_m_s2: 0.05
transfer_path:
  enabled: false
variation:
  slip_std: [0.0, 0.02]
splits:
  fractions: {train: 0.7, validation: 0.15, test: 0.15}
