# Template: a grid for your own machine. Copy it and change the machine: the bearing (a preset or a bearing
# YAML file, see docs/grid.md "Bearing files"), the shaft speeds your machine runs at, the accelerometer's sample rate,
# the loads, and the defect sizes you want to recognise. The signal chain (noise floor relative to the simulated
# fault level, shaft and mains modulation, a random transfer path at fractions of fs, speed and ball-track
# variation, and the recommended demodulation band) comes from the `standard` realism profile, scaled to the
# fs and speeds below; any key you write under noise / interference / transfer_path / variation / training
# overrides the profile's one by one.
#
# As shipped: an SKF 6205 deep-groove bearing at 600-1200 rpm on a rig sampled at 51.2 kHz. Windows are cut in
# shaft revolutions by `acbb train` (5 by default), so 1.5 s holds 15-30 turns: three to six windows a sample.
# Give it many speeds: the splits hold whole conditions out, so the model meets the test split's healthy machine
# at speeds it has not seen, with the mains lines at other shaft orders. The profile draws each sample's speed
# within half the gap to the neighbouring grid speeds (here +-50 rpm), so the training rows cover 550-1250 rpm
# without holes. With 3 speeds x 1 load (3 healthy conditions) the synthetic test split scored 0.75-0.76 (the
# held-out healthy speed read as inner race); with 7 x 2 and 30 samples per condition it scores 0.952 and 0.949
# (acbb train defaults with the pair pooled, seeds 0 and 1, data format 7; classical-feature baseline 0.943 /
# 0.940). With 10 samples per condition: 0.941 (seed 0, the pair's probabilities averaged).
#
#   generate-dataset --grid datasets/my_machine.yaml --out out/my_machine
#   acbb train --data out/my_machine --out runs/my_machine
#   acbb benchmark --model runs/my_machine --real manifest:my_recordings.csv --out report
#
# 7 speeds x 2 loads x (healthy + 3 faults x 2 sizes) = 98 conditions x 30 samples = 2940 samples of 1.5 s
# (4 minutes on two cores; training the default pair of networks about 9 minutes).
schema_version: 1
dataset_id: my_machine
seed: 1
description: >-
  SKF 6205 at 600-1200 rpm, 200 and 600 N radial load, 51.2 kHz, healthy and 0.2 / 0.5 mm outer-race,
  inner-race and ball defects, standard realism profile (template grid for a new machine).
bearing: skf6205
model: high_speed
realism: standard
signal:
  fs_hz: 51200
  duration_s: 1.5
  channels: [accel_y_m_s2]   # the one radial channel a real accelerometer gives and the trainer reads; x is not simulated
grid:
  speed_rpm: [600, 700, 800, 900, 1000, 1100, 1200]
  radial_load_n: [200, 600]
  axial_load_n: [0]
  fault: [healthy, outer_race, inner_race, ball]
  defect_length_mm: [0.2, 0.5]
samples_per_condition: 30
shard_size: 100
defect:
  width_mm: 0.2
  depth_mm: 0.2
  excitation: rectangular
interference:
  line_hz: 50                # mains frequency where the machine runs (50 or 60 Hz)
# Have recordings of this machine running healthy? Lay the simulated bearing on them (a hybrid dataset,
# docs/hybrid.md): list them in a manifest (datasets/real/README.md; every label healthy, start_s / end_s to keep
# part of each file out for scoring) and uncomment. The recordings become the noise floor and the healthy class,
# so the model learns the machine from the measurement and the faults from the physics. Score only what the
# background leaves out (acbb benchmark refuses an overlap). Measured on the HIT-SM MFS rig:
# datasets/hitsm_mfs_hybrid.yaml.
# background:
#   manifest: my_healthy.csv     # relative to this file
#   speed_tolerance: 0.3         # recordings within 30 % of a sample's speed serve, warped to it
#   order_resample: true
splits:
  fractions: {train: 0.5, validation: 0.25, test: 0.25}
