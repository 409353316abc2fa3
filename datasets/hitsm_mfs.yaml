# The SpectraQuest Machinery Fault Simulator rig of the HIT-SM set (datasets/real/README.md, docs/real-data.md): a
# 6205 deep-groove bearing at the non-drive end of a shaft on two 6205s, 600-1200 rpm, one vertical accelerometer
# on the housing, 51.2 kHz, 50 Hz mains. The my_machine template (datasets/my_machine.yaml) with the rig's defect
# sizes and nothing else: the machine is stated, the signal chain is the `standard` realism profile.
#
# The rig's defects are arcs of 2 / 5 / 8 degrees of the raceway: 0.54-2.17 mm on the inner race, 0.82-3.28 mm on
# the outer race; the grid's 0.5 / 1.5 / 3.3 mm span both (a ball defect of the same lengths stands for the class
# the rig does not hold). No recording of this rig is used for any choice: the set is a test set only, the one of
# the development sets with healthy recordings at every speed, so it measures false alarms.
#
# 7 speeds x 2 loads x (healthy + 3 faults x 3 sizes) = 140 conditions x 20 samples = 2800 samples of 1.5 s.
#
#   generate-dataset --grid datasets/hitsm_mfs.yaml --out out/hitsm_mfs
#   acbb train --data out/hitsm_mfs --out runs/hitsm_mfs
#   acbb benchmark --model runs/hitsm_mfs --real manifest:datasets/real/hitsm_mfs_manifest.csv --out report-hitsm
schema_version: 1
dataset_id: hitsm_mfs
seed: 51200
description: >-
  SKF 6205 at 600-1200 rpm, 200 and 600 N radial load, 51.2 kHz, 50 Hz mains, healthy and 0.5 / 1.5 / 3.3 mm
  outer-race, inner-race and ball defects, standard realism profile (the SpectraQuest MFS rig of the HIT-SM set).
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
splits:
  fractions: {train: 0.5, validation: 0.25, test: 0.25}
