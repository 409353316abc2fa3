# MFPT (Society for Machinery Failure Prevention Technology) bearing fault data: the NICE test-rig bearing.
#
# Geometry as quoted in shared/realdata/README.md: 8 rolling elements, element diameter 0.235 in (5.969 mm),
# pitch diameter 1.245 in (31.623 mm), contact angle 0 deg. At 25 Hz shaft rate this gives BPFO 81.1 Hz,
# BPFI 118.9 Hz, BSF 63.9 Hz, FTF 10.1 Hz (tests/test_bearing.py checks them against acbb_sim.physics.kinematics; the
# files' own FTF variable, 14.84 Hz, is wrong).
#
# MFPT does not publish the rest; these are assumptions, as in skf6205_cwru.yaml: groove curvature ratios
# f_i = f_o = 0.52 (typical deep-groove value, Harris & Kotzalas 2007 Vol. 1 ch. 2), all-steel AISI 52100,
# zero clearance, and the acbb_sim default ring mass 0.1011 kg and damping 2495 N s/m.
name: mfpt_nice
n_balls: 8
ball_diameter_mm: 5.969
pitch_diameter_mm: 31.623
contact_angle_deg: 0.0
inner_groove_ratio: 0.52
outer_groove_ratio: 0.52
radial_clearance_mm: 0.0
ball_material: steel
race_material: steel
ring_mass_kg: 0.1011
damping_n_s_m: 2495.0
source: "MFPT bearing fault data, NICE bearing (z, D, dm, alpha0); f = 0.52, steel, ring mass, damping assumed"
