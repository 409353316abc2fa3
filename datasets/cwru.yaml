# The SKF 6205 drive-end bearing at the Case Western Reserve University (CWRU) Bearing Data Center conditions:
# motor speeds 1730-1797 rpm (motor loads 3-0 hp), 12 kHz drive-end accelerometer, single-point EDM defects of
# 0.007 / 0.014 / 0.021 in diameter (0.178 / 0.356 / 0.533 mm) and 0.011 in (0.279 mm) depth, on the outer race,
# the inner race and a ball, and the healthy bearing.
#
# The grid states the machine only; the signal chain (noise floor, shaft and mains modulation, transfer path,
# ball-track wander, speed jitter) is the `standard` realism profile (acbb_sim.dataset.realism.realism_sections), scaled to
# this fs and these speeds. Modelling choices the profile does not make (CWRU does not publish the bearing load):
# - radial load 200 or 600 N around the ~300 N weight of the rotor share carried by the drive-end bearing plus the
#   coupling misalignment force: the load sets how many balls carry load and so how deeply the load zone modulates
#   inner-race and ball impacts. Axial load 0 (a deep-groove bearing on a motor shaft, no preload).
# - a flat-bottomed (rectangular) depth profile for the EDM pits; width = the smallest diameter.
#
# 5 speeds x 2 radial loads x (healthy + 3 faults x 3 sizes) = 100 conditions x 60 samples = 6000 samples of 1 s
# (about 16 minutes on two cores).
schema_version: 1
dataset_id: cwru
seed: 6205
description: >-
  SKF 6205 (CWRU drive end) at 1730-1797 rpm, 200 and 600 N radial load, 12 kHz, healthy and
  0.178 / 0.356 / 0.533 mm outer-race, inner-race and ball defects (the CWRU EDM sizes), standard realism profile.
bearing: skf6205
model: high_speed
realism: standard
signal:
  fs_hz: 12000
  duration_s: 1.0            # 12 000 samples; 29-30 revolutions (five or six 5-revolution windows)
  channels: [accel_y_m_s2]   # the one radial channel a real accelerometer gives and the trainer reads; x is not simulated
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
splits:
  fractions: {train: 0.5, validation: 0.25, test: 0.25}
