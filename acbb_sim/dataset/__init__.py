"""The dataset layer: one sample from its options, and many samples from a grid into Parquet shards.

The table of per-sample options (:mod:`~acbb_sim.dataset.options`) and one sample through the physics stages
(:mod:`~acbb_sim.dataset.simulate`); the grid file (:mod:`~acbb_sim.dataset.validate`,
:mod:`~acbb_sim.dataset.realism`, :mod:`~acbb_sim.dataset.grid`); generation along its stages (``plan`` ->
``sampling`` -> ``generate`` -> ``shards``, with ``card`` and ``folder`` describing the output, ``rebuild`` one row
again, ``timing`` the dry run's estimate); measured recordings and hybrid backgrounds
(:mod:`~acbb_sim.dataset.recordings`, :mod:`~acbb_sim.dataset.background`); input and run-folder checks
(:mod:`~acbb_sim.dataset.checks`) and the files that ship with the package (:mod:`~acbb_sim.dataset.shipped`). A
module here imports from this folder, :mod:`acbb_sim.physics` and the package top.
"""
