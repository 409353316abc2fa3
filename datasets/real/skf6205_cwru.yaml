# CWRU Bearing Data Center drive-end bearing: SKF 6205-2RS JEM deep-groove ball bearing.
#
# Geometry from the CWRU bearing page, as quoted in shared/realdata/README.md: 9 balls, ball diameter
# 0.3126 in (7.940 mm), pitch diameter 1.537 in (39.04 mm), contact angle 0 deg. The page lists the defect
# frequencies as multiples of shaft speed: BPFI 5.4152, BPFO 3.5848, FTF 0.39828, 2 x BSF 4.7135
# (tests/test_bearing.py checks these ratios against acbb_sim.physics.kinematics).
#
# CWRU does not publish the rest; these fields are the acbb_sim `skf6205` preset's (acbb_sim/physics/bearing.py):
# groove curvature ratios f_i = f_o = 0.52 (typical deep-groove value, Harris & Kotzalas 2007 Vol. 1 ch. 2),
# all-steel AISI 52100, zero clearance, ring mass 0.1011 kg and damping 2495 N s/m (modelling assumptions).
name: skf6205_cwru
n_balls: 9
ball_diameter_mm: 7.940
pitch_diameter_mm: 39.04
contact_angle_deg: 0.0
inner_groove_ratio: 0.52
outer_groove_ratio: 0.52
radial_clearance_mm: 0.0
ball_material: steel
race_material: steel
ring_mass_kg: 0.1011
damping_n_s_m: 2495.0
source: "CWRU Bearing Data Center, SKF 6205-2RS JEM (z, D, dm, alpha0); f = 0.52, steel, ring mass, damping from the skf6205 preset"
