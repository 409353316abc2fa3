# The SKF 6205 drive-end bearing at the Case Western Reserve University (CWRU) Bearing Data Center conditions:
# motor speeds 1730-1797 rpm (motor loads 3-0 hp), 12 kHz drive-end accelerometer, single-point EDM defects of
# 0.007 / 0.014 / 0.021 in diameter (0.178 / 0.356 / 0.533 mm) and 0.011 in (0.279 mm) depth, on the outer race,
# the inner race and a ball, and the healthy bearing.
#
# Modelling choices (CWRU does not publish the bearing load):
# - radial load 200 or 600 N around the ~300 N weight of the rotor share carried by the drive-end bearing plus the
#   coupling misalignment force, which nobody measured: the load sets how many balls carry load and so how deeply
#   the load zone modulates inner-race and ball impacts. The motor load (0-3 hp torque) does not load the bearing
#   radially; it enters only through the speed. Axial load 0 (a deep-groove bearing on a motor shaft, no preload).
#   Against a fixed 300 N (same sample count): ensemble of three seeds 72.0 % -> 74.1 % accuracy, macro-F1
#   0.545 -> 0.662 (seed means 70.5 % / 69.6 %: within the seed spread).
# - a flat-bottomed (rectangular) depth profile for the EDM pits; width = the smallest diameter.
# - noise at 0-20 dB SNR (the measured fault-to-background power ratios of the CWRU files are about 8-19 dB), plus
#   an absolute floor of 0.5-20 m/s^2 (the healthy CWRU record is 0.69 m/s^2 rms; our simulated faults are
#   9-200 m/s^2): the floor drowns a healthy bearing's tiny varying-compliance vibration, which alone, scaled to
#   an SNR, would look like an outer-race fault, and at its upper end it buries the weaker simulated faults as far
#   as the weak CWRU recordings are buried (a floor of at most 5 m/s^2 gave 44 % sim-to-real accuracy, up to 20: 66 %).
# - interference in every class: amplitude modulation of the bearing signal once per revolution (a rotating load:
#   unbalance, misalignment) and of the floor at 2x and 4x the 60 Hz mains (the healthy CWRU record has lines at 120
#   and 240 Hz, which a model trained without them took for an outer-race fault). The shaft modulation is a
#   raised-cosine pulse of power 0.5-8 and depth 0-1 (shaft_power): the CWRU OR021@6 and B021 records carry 1x
#   harmonics and 1x sidebands as strong as their fault lines, which the 1x/2x cosine law of depth <= 0.6 never
#   made, so a model read them as inner-race faults. Over three training seeds each: 58.8 % mean sim-to-real
#   accuracy with the cosine law, 70.5 % with the pulse (ensemble of the three: 72.0 %).
# - a random structural path of 1-3 modes at 1.5-5.5 kHz (the CWRU housing resonances sit near 2.5-4 kHz).
# - ball faults strike the races at only 20-100 % of their contacts, in runs (variation.ball_track_fraction,
#   ball_track_memory 0.5-4 contacts): the defect drifts on and off the rolling track as the spin axis wanders
#   (reference §5 item 3). Without it every contact struck and the simulated ball fault was a clean 2xBSF comb that
#   the CWRU ball records (weak lines, a broad low-order hump) do not show. Over ten training seeds each (plain
#   envelope spectrum): mean sim-to-real accuracy 70.0 % -> 71.3 %, ensemble of the ten 75.4 % / macro-F1 0.691 ->
#   75.6 % / 0.801.
# - 1 s per sample (five 2048-sample windows) and a speed jitter of +-8 rpm around each grid speed.
# - not used, each measured and not kept (README, "Known limitations"): noise.structural (background through the
#   structural path), interference.tone_count (random floor tones), interference.line_harmonics (1x, 3x, 6x mains),
#   a slow random AM of the bearing signal, and 4096- or 8192-sample training windows.
#
# 5 speeds x 2 radial loads x (healthy + 3 faults x 3 sizes) = 100 conditions x 60 samples = 6000 samples of 1 s
# (about 20 minutes on two cores). Four times the 15 samples per condition of earlier versions: with 15 the
# validation loss was lowest after 1-2 epochs and the sim-to-real number of a training seed ranged over 62-76 %.
schema_version: 1
dataset_id: cwru
seed: 6205
description: >-
  SKF 6205 (CWRU drive end) at 1730-1797 rpm, 200 and 600 N radial load, 12 kHz, healthy and
  0.178 / 0.356 / 0.533 mm outer-race, inner-race and ball defects (the CWRU EDM sizes), with noise and a
  random transfer path.
bearing: skf6205
model: high_speed
signal:
  fs_hz: 12000
  duration_s: 1.0            # 12 000 samples; 29-30 revolutions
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
noise:
  snr_db: [0, 20]
  rms_m_s2: [0.5, 20.0]
  color: white
interference:
  shaft_am: [0.0, 1.0]
  shaft_power: [0.5, 8.0]
  line_hz: 60
  line_am: [0.0, 0.6]
transfer_path:
  enabled: true
  n_modes: [1, 3]
  frequency_hz: [1500, 5500]
variation:
  slip_std: [0.0, 0.02]
  speed_jitter_rpm: 8
  ball_track_fraction: [0.2, 1.0]
  ball_track_memory: [0.5, 4.0]
splits:
  fractions: {train: 0.5, validation: 0.25, test: 0.25}
