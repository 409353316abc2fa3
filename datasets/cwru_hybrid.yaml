# A hybrid dataset of the CWRU rig: datasets/cwru.yaml (the machine, the standard realism profile) with every
# sample laid on a segment of the measured healthy drive-end recording of the same rig (acbb_sim.dataset.background).
#
# Protocol: the only healthy CWRU file, normal/normal_0_97.mat (0 hp, 1796 rpm, 5.08 s
# at 48 kHz), is split in time. Its first half (0-2.541 s, real/cwru12k_de_background.csv) is the background;
# only its second half is scored (real/cwru12k_de_heldout_manifest.csv: the 36 fault files and 2.541 s-end of
# the healthy file). `acbb benchmark` refuses a test recording that overlaps the background.
#
# With a background the profile adds no noise floor (the recording is the floor); transfer path, shaft and mains
# modulation, speed jitter and ball-track wander still apply to the simulated bearing. Each segment is warped
# to the sample's speed (1730-1797 rpm from the recording's 1796 rpm), and its RMS is 0.006-0.25 times the
# reference fault's (background.floor_rel, the default: the same law as the profile's noise floor).
schema_version: 1
dataset_id: cwru_hybrid
seed: 6205
description: >-
  SKF 6205 (CWRU drive end) at 1730-1797 rpm, 200 and 600 N radial load, 12 kHz, healthy and
  0.178 / 0.356 / 0.533 mm outer-race, inner-race and ball defects (the CWRU EDM sizes), standard realism profile,
  laid on the first half of the CWRU healthy drive-end recording (hybrid).
bearing: skf6205
model: high_speed
realism: standard
signal:
  fs_hz: 12000
  duration_s: 1.0            # 12 000 samples; 29-30 revolutions (five or six 5-revolution windows)
  channels: [accel_y_m_s2]   # one channel: the background is one measured sensor
grid:
  speed_rpm: [1730, 1747, 1764, 1780, 1797]   # the CWRU speed range 1730-1797 rpm (motor loads 3-0 hp)
  radial_load_n: [200, 600]
  axial_load_n: [0]
  fault: [healthy, outer_race, inner_race, ball]
  defect_length_mm: [0.178, 0.356, 0.533]
samples_per_condition: 60
shard_size: 500
defect:
  width_mm: 0.178
  depth_mm: 0.279
  excitation: rectangular
  angle_deg: 90              # outer-race defect at 6 o'clock in the load zone (the CWRU "centred" position)
background:
  manifest: real/cwru12k_de_background.csv
  units: g                   # CWRU signals are in g
splits:
  fractions: {train: 0.5, validation: 0.25, test: 0.25}
