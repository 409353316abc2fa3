# The MFPT (Society for Machinery Failure Prevention Technology) bearing test rig: a NICE bearing of 8 rolling
# elements (element diameter 5.969 mm, pitch diameter 31.623 mm, contact angle 0; datasets/real/mfpt_nice.yaml)
# at a 25 Hz (1500 rpm) shaft, sampled at 48 828 Hz, radially loaded at 25-300 lbf (111-1334 N).
#
# The grid states the machine only: bearing, speed, fs, loads, faults and sizes; the signal chain is the
# `standard` realism profile (acbb_sim.dataset.realism.realism_sections) scaled to this fs and speed. MFPT does not publish
# its fault sizes: 0.2 / 0.4 / 0.6 mm spans small to large pits on a 6 mm ball. No recording of this rig is used
# for any choice (the MFPT files are a test set only).
#
# 1 speed x 3 radial loads x (healthy + 3 faults x 3 sizes) = 30 conditions x 40 samples = 1200 samples of 1 s
# (25 revolutions: five 5-revolution windows), about 13 minutes on two cores.
schema_version: 1
dataset_id: mfpt
seed: 1500
description: >-
  MFPT test-rig bearing (8 elements, 5.969 / 31.623 mm) at 1500 rpm, 111 / 445 / 1334 N radial load, 48 828 Hz,
  healthy and 0.2 / 0.4 / 0.6 mm outer-race, inner-race and ball defects, standard realism profile.
bearing: real/mfpt_nice.yaml
model: high_speed
realism: standard
signal:
  fs_hz: 48828
  duration_s: 1.0
  channels: [accel_y_m_s2]   # the one radial channel a real accelerometer gives and the trainer reads; x is not simulated
grid:
  speed_rpm: [1500]
  radial_load_n: [111, 445, 1334]
  axial_load_n: [0]
  fault: [healthy, outer_race, inner_race, ball]
  defect_length_mm: [0.2, 0.4, 0.6]
samples_per_condition: 40
shard_size: 200
defect:
  width_mm: 0.2
  depth_mm: 0.2
  excitation: rectangular
  angle_deg: 90
splits:
  fractions: {train: 0.5, validation: 0.25, test: 0.25}
