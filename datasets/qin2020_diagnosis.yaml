# Diagnosis training grid around the paper's conditions: the Table 1 bearing at
# 10 000-30 000 rpm, three radial loads, defects 0.1-0.5 mm on the outer race, inner race and ball.
# Splits are by condition, so test conditions are never seen in training. A random structural path, slip and an
# absolute noise floor (so that a healthy bearing's tiny vibration drowns in it, as on a real sensor).
#   generate-dataset --grid datasets/qin2020_diagnosis.yaml --out out/qin2020_diagnosis
schema_version: 1
dataset_id: qin2020_diagnosis
seed: 7
description: >-
  Qin et al. (2020) Table 1 bearing at 10 000-30 000 rpm, three radial loads, healthy and 0.1-0.5 mm outer-race,
  inner-race and ball defects, with a random structural path, slip and an absolute noise floor; split by condition.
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
  angle_deg: [60, 120]       # outer-race defect position around the load direction
noise:
  rms_m_s2: [0.02, 0.1]      # absolute noise floor [m/s^2], uniform per sample (a narrow range keeps the
                             # impact-to-floor ratio, which carries the defect size after per-window z-scoring)
transfer_path:
  enabled: true
variation:
  slip_std: [0.0, 0.02]
splits:
  fractions: {train: 0.7, validation: 0.15, test: 0.15}
