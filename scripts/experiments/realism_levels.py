"""How the simulated fault level follows the machine: why the realism profile's floor is relative, not in m/s^2.

    python scripts/experiments/realism_levels.py        # about 10 s

Prints the RMS [m/s^2] of noiseless outer-race, inner-race and ball faults (0.356 mm, rectangular, SKF 6205,
400 N radial) at 600, 1200 and 1797 rpm, at 12 kHz and at 51.2 kHz, each through three random transfer paths of
1-3 modes at 0.125-0.458 fs (the `standard` profile's range), mean of the three. Measured on 2026-12-16: OR
23 -> 51 m/s^2 from 600 to 1797 rpm at 12 kHz (2.2x), 24 -> 129 m/s^2 at 51.2 kHz (5.5x), so no floor fixed in
m/s^2 buries the weak faults equally on every machine (``noise.floor_rel``,
``acbb_sim.dataset.sampling.reference_level_m_s2``).
"""

import numpy as np

from acbb_sim.dataset.simulate import SimulationConfig, simulate
from acbb_sim.physics.bearing import load_bearing
from acbb_sim.physics.sensor import random_modes


def main() -> None:
    bearing = load_bearing("skf6205")
    for fs in (12000.0, 51200.0):
        for rpm in (600.0, 1200.0, 1797.0):
            out = []
            for fault in ("outer_race", "inner_race", "ball"):
                levels = []
                for seed in range(3):
                    modes = random_modes(np.random.default_rng(seed), (1, 3), (0.125 * fs, 0.458 * fs))
                    cfg = SimulationConfig(bearing=bearing, speed_rpm=rpm, radial_load_n=400.0, axial_load_n=0.0,
                                           fault=fault, defect_length_mm=0.356, defect_width_mm=0.178,
                                           defect_depth_mm=0.279, excitation="rectangular", duration_s=0.5,
                                           fs_hz=fs, transfer_modes=modes, seed=seed)
                    levels.append(np.asarray(simulate(cfg)["accel_y_m_s2"], float).std())
                out.append(f"{fault} {np.mean(levels):.3g}")
            print(f"fs {fs:g} Hz, {rpm:g} rpm: " + ", ".join(out) + " m/s^2 rms", flush=True)


if __name__ == "__main__":
    main()
