# The HIT-SM MFS grid (datasets/hitsm_mfs.yaml) made hybrid: the simulated bearing laid on the first half of each
# of the rig's three healthy recordings (600 / 900 / 1200 rpm, 0-2.56 s; datasets/real/hitsm_mfs_background.csv),
# each segment warped to the sample's speed. Score only the rest: the second halves and the fault recordings,
# datasets/real/hitsm_mfs_heldout_manifest.csv (acbb benchmark refuses a recording that overlaps the background).
# The grid's speeds lie up to 25 % (with the speed offset) from the nearest recorded one: speed_tolerance 0.3.
#
#   acbb sim2real --grid datasets/hitsm_mfs_hybrid.yaml --real manifest:datasets/real/hitsm_mfs_heldout_manifest.csv --out out/hh
schema_version: 1
dataset_id: hitsm_mfs_hybrid
seed: 51200
description: >-
  SKF 6205 at 600-1200 rpm, 200 and 600 N radial load, 51.2 kHz, 50 Hz mains, healthy and 0.5 / 1.5 / 3.3 mm
  outer-race, inner-race and ball defects, standard realism profile (the SpectraQuest MFS rig of the HIT-SM set), laid on the first half of its
  healthy recordings (hybrid).
bearing: skf6205
model: high_speed
realism: standard
signal:
  fs_hz: 51200
  duration_s: 1.5
  channels: [accel_y_m_s2]
grid:
  speed_rpm: [600, 700, 800, 900, 1000, 1100, 1200]
  radial_load_n: [200, 600]
  axial_load_n: [0]
  fault: [healthy, outer_race, inner_race, ball]
  defect_length_mm: [0.5, 1.5, 3.3]
samples_per_condition: 20
shard_size: 100
defect:
  width_mm: 0.2
  depth_mm: 0.2
  excitation: rectangular
interference:
  line_hz: 50
background:
  manifest: real/hitsm_mfs_background.csv
  speed_tolerance: 0.3
  order_resample: true
splits:
  fractions: {train: 0.5, validation: 0.25, test: 0.25}
