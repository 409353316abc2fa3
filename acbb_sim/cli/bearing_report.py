"""What ``acbb bearing`` reports: a bearing's Hertz constants, quasi-static state and characteristic frequencies at
one operating point, as a JSON object or a table."""

from __future__ import annotations


def bearing_report(bearing, speed_rpm: float, axial_load_n: float, radial_load_n: float,
                   race_control: str = "outer", gyro_sign: str = "harris") -> dict:
    """The JSON object of ``acbb bearing --json`` (units in the keys)."""
    import numpy as np

    from acbb_sim.physics.hertz import bearing_hertz_constants
    from acbb_sim.physics.kinematics import kinematic_frequencies
    from acbb_sim.physics.quasi_static import solve_quasi_static

    h = bearing_hertz_constants(bearing)
    s = solve_quasi_static(bearing, speed_rpm, axial_load_n, radial_load_n, race_control=race_control,
                           gyro_sign=gyro_sign)
    b = s.balls

    def lst(x, scale=1.0):
        return [float(v) * scale for v in np.asarray(x)]

    kin = kinematic_frequencies(bearing, speed_rpm)
    return {
        "bearing": bearing.name,
        "speed_rpm": speed_rpm,
        "axial_load_n": axial_load_n,
        "radial_load_n": radial_load_n,
        "race_control": race_control,
        "gyro_sign": gyro_sign,
        "hertz": {"k_inner_n_m15": h.k_inner, "k_outer_n_m15": h.k_outer, "k_total_n_m15": h.k_total},
        "ring": {"axial_displacement_m": s.axial_displacement, "radial_displacement_m": s.radial_displacement,
                 "reaction_moment_n_m": s.moment},
        "balls": {
            "azimuth_deg": lst(np.degrees(s.azimuth)),
            "contact_angle_inner_deg": lst(np.degrees(b.alpha_i)),
            "contact_angle_outer_deg": lst(np.degrees(b.alpha_o)),
            "load_inner_n": lst(b.Q_i),
            "load_outer_n": lst(b.Q_o),
            "centrifugal_force_n": lst(b.F_c),
            "gyroscopic_moment_n_m": lst(b.M_g),
            "orbit_speed_ratio": lst(b.orbit_ratio),
            "spin_speed_ratio": lst(b.spin_ratio),
            "race_control_ratio": [float(v) if np.isfinite(v) else None for v in s.race_control_ratio],
            "status": s.ball_status,
        },
        "cage_speed_ratio": s.cage_speed_ratio,
        "frequencies_hz": {k: s.frequencies_hz[k] for k in ("shaft", "ftf", "bpfo", "bpfi", "bsf")},
        "kinematic_frequencies_hz": {k: kin[k] for k in ("shaft", "ftf", "bpfo", "bpfi", "bsf")},
        "notes": list(bearing.notes) + list(s.notes),
    }


def print_bearing_table(rep: dict) -> None:
    """The table ``acbb bearing`` prints without ``--json``, from :func:`bearing_report`'s object."""
    h, r = rep["hertz"], rep["ring"]
    print(f"Bearing {rep['bearing']}  at {rep['speed_rpm']:g} rpm, Fa = {rep['axial_load_n']:g} N, "
          f"Fr = {rep['radial_load_n']:g} N  ({rep['race_control']} raceway control, M_g {rep['gyro_sign']})")
    print(f"Hertz constants [N/m^1.5]: K_i = {h['k_inner_n_m15']:.4e}  K_o = {h['k_outer_n_m15']:.4e}  "
          f"K = {h['k_total_n_m15']:.4e}")
    print(f"Ring: axial {r['axial_displacement_m'] * 1e6:.3f} um, radial {r['radial_displacement_m'] * 1e6:.3f} um")
    print(f"{'ball':>4} {'psi deg':>8} {'a_i deg':>8} {'a_o deg':>8} {'Q_i N':>8} {'Q_o N':>8} {'F_c N':>7} "
          f"{'M_g mNm':>8} {'status':>10}")
    b = rep["balls"]
    for k in range(len(b["azimuth_deg"])):
        print(f"{k:4d} {b['azimuth_deg'][k]:8.2f} {b['contact_angle_inner_deg'][k]:8.3f} "
              f"{b['contact_angle_outer_deg'][k]:8.3f} {b['load_inner_n'][k]:8.2f} {b['load_outer_n'][k]:8.2f} "
              f"{b['centrifugal_force_n'][k]:7.2f} {b['gyroscopic_moment_n_m'][k] * 1e3:8.3f} {b['status'][k]:>10}")
    print(f"Cage speed ratio {rep['cage_speed_ratio']:.5f}")
    print(f"{'':14}{'shaft':>10}{'FTF':>10}{'BPFO':>10}{'BPFI':>10}{'BSF':>10}  [Hz]")
    for label, key in (("quasi-static", "frequencies_hz"), ("kinematic", "kinematic_frequencies_hz")):
        f = rep[key]
        print(f"{label:14}" + "".join(f"{f[k]:10.2f}" for k in ("shaft", "ftf", "bpfo", "bpfi", "bsf")))
    for note in rep["notes"]:
        print("note:", note)
