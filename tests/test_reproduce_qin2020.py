"""The Qin et al. 2020 reproduction script on its reduced setting: its figures, summary.json and the paper's
qualitative findings that hold in our simulator (docs/reproducing-qin2020.md lists those that do not)."""

import json

import pytest

MODELS3 = ("qin2020_as_printed", "original", "high_speed")


@pytest.fixture(scope="module")
def summary(tmp_path_factory, load_script):
    mod = load_script("reproduce_qin2020")
    out = tmp_path_factory.mktemp("qin2020")
    mod.main(["--out", str(out), "--quick"])
    data = json.loads((out / "summary.json").read_text())
    data["_out"] = out
    return data


def test_writes_figures_and_summary(summary):
    names = {p.name for p in summary["_out"].glob("*.png")}
    assert {"fig6_contact_force.png", "fig7_excitation.png", "fig8_cap_none.png", "fig8_cap_rolling.png",
            "fig9_cap_none.png", "fig9_cap_rolling.png", "sec4_2_models_A1_A2.png"} <= names
    assert all(c["status"] == "ok" for c in summary["cases"])
    assert all(r["status"] == "ok" for r in summary["fig6"])
    for c in summary["cases"]:
        for key in ("peak_m_s2", "rms_m_s2", "kurtosis", "envelope_line_hz", "bpfo_quasi_static_hz",
                    "bpfo_kinematic_hz"):
            assert c[key] is not None and c[key] > 0, (c["id"], key)
        if c["defect"]:
            assert c["impulse_duration_s"] > 0 and c["n_impulses"] >= 10


def test_envelope_line_at_bpfo_of_the_model(summary):
    # The corrected models: the envelope line near BPFO lies within one bin of the BPFO of the cage speed used.
    bin_hz = 1.0 / summary["settings"]["duration_s"]
    for c in summary["cases"]:
        if c["defect"] and c["model"] in ("original", "high_speed"):
            assert abs(c["envelope_line_hz"] - c["bpfo_model_hz"]) <= bin_hz, c["id"]


def test_amplitude_grows_with_defect_size(summary):
    # Paper, Figs. 7-8 and conclusions: holds for every model, excitation and cap.
    cases = summary["findings"]["amplitude_grows_with_defect_size"]["cases"]
    assert len(cases) == 9
    for name, v in cases.items():
        assert v["holds"], (name, v)


def test_impulse_duration_trends_with_the_papers_uncapped_defect(summary):
    # Paper, Fig. 7: duration grows with L and falls with speed. Holds with the paper's H = 0.1 mm (cap none);
    # with the geometric cap it does not (recorded in the summary and the document, not asserted).
    f = summary["findings"]
    for model in MODELS3:
        for exc in ("spline", "rectangular"):
            key = f"{model}|{exc}|cap_none"
            assert f["impulse_duration_grows_with_defect_length"]["cases"][key]["holds"], key
            assert f["impulse_duration_falls_with_speed"]["cases"][key]["holds"], key


def test_successive_impulses(summary):
    f = summary["findings"]["successive_impulses_differ_with_spline_identical_with_traditional"]
    # One profile per defect: the spline gives the same pass-to-pass spread as the (continuous) half-sine, i.e.
    # the paper's "impulses differ with the spline" is not reproduced by our simulator.
    for name, row in f["cases"].items():
        assert abs(row["spline"]["impulse_energy_cv"] - row["half_sine"]["impulse_energy_cv"]) < 0.01, name
    emu = f["per_pass_profile_emulation"]
    # A new profile at every pass makes the impulses differ only when the profile varies on the scale of the
    # Hertz approach (H = 5 um); with H = 0.1 mm the ball simply lifts off, and under the cap the cap rules.
    assert emu["cap_none|H0.005mm"]["profile_per_pass_energy_cv"] > 5 * emu["cap_none|H0.005mm"][
        "one_profile_energy_cv"]
    assert emu["cap_rolling|H0.1mm"]["profile_per_pass_energy_cv"] == pytest.approx(
        emu["cap_rolling|H0.1mm"]["one_profile_energy_cv"], abs=1e-12)
    # Uncapped at H = 0.1 mm the profile only grazes the ball: a new profile per pass adds a few per cent of spread
    # at most, against 15-35 % at H = 5 um. (Measured on the quick setting, profile seeds from SEED, SEED + 100 and
    # SEED + 200 at data format 6: H = 0.1 mm adds 0.024, 0.004, 0.004 to the energy CV; H = 5 um adds 0.26, 0.14,
    # 0.33. Format 5's one draw had added under 0.01, the bound this test held before.)
    deep = emu["cap_none|H0.1mm"]["profile_per_pass_energy_cv"] - emu["cap_none|H0.1mm"]["one_profile_energy_cv"]
    shallow = (emu["cap_none|H0.005mm"]["profile_per_pass_energy_cv"]
               - emu["cap_none|H0.005mm"]["one_profile_energy_cv"])
    assert deep < 0.05 and deep < shallow / 5


def test_high_speed_effect_lowers_amplitude(summary):
    # Paper, Figs. 8-9: the optimized (high-speed) model has the smaller amplitude. Corrected models: true in
    # every case, and the reduction grows with speed.
    cases = summary["findings"]["high_speed_effect_changes_amplitude"]["cases"]
    for name, v in cases.items():
        assert v["corrected_rms_change"] < 0 and v["corrected_peak_change"] < 0, name
    for cap in ("none", "rolling"):
        assert cases[f"cap_{cap}|D1|30000rpm"]["corrected_rms_change"] < cases[f"cap_{cap}|D1|10000rpm"][
            "corrected_rms_change"]


def test_fig6_contact_force(summary):
    f6 = {(r["model"], r["defect"]): r for r in summary["fig6"]}
    for d in (0, 1, 3):
        # high-speed effect: the outer contact carries more (F_c), the inner contact less
        assert f6[("high_speed", d)]["Q_load_zone_n"] > f6[("original", d)]["Q_load_zone_n"]
        assert f6[("high_speed", d)]["Q_i_load_zone_n"] < f6[("original", d)]["Q_load_zone_n"]
    for model in MODELS3:
        # the force dip widens with the defect length
        assert f6[(model, 3)]["force_dip_duration_s"] > 2 * f6[(model, 1)]["force_dip_duration_s"] > 0


def test_table5_is_not_bpfo(summary):
    # The paper's Table 5 is (z/2) f_r (1 - 0.15 D/dm), a rule of thumb, not the BPFO of the Table 1 geometry.
    for r in summary["table5"]:
        assert r["paper_formula_hz"] == pytest.approx(r["paper_hz"], abs=0.2)
        assert r["paper_hz"] / r["bpfo_kinematic_hz"] > 1.1
        assert r["paper_hz"] / r["bpfo_quasi_static_hz"] > 1.1
