"""The physics layer: the signal chain of one bearing, as pure functions on arrays.

Bearing geometry (:mod:`~acbb_sim.physics.bearing`), Hertz contact (:mod:`~acbb_sim.physics.hertz`), kinematic
frequencies (:mod:`~acbb_sim.physics.kinematics`), the high-speed quasi-static solution
(:mod:`~acbb_sim.physics.quasi_static`), defect profiles (:mod:`~acbb_sim.physics.defects`), the ring dynamics (the
compiled kernel :mod:`~acbb_sim.physics.dynamics`, its setup :mod:`~acbb_sim.physics.dynamics_setup` and the slow
references :mod:`~acbb_sim.physics.dynamics_reference`), the sensor and transfer path
(:mod:`~acbb_sim.physics.sensor`) and spectra (:mod:`~acbb_sim.physics.spectra`). A module here imports only from
this folder and the package top; no I/O, no grids, no rows.
"""
