"""scripts/experiments/same_samples.py: two grids that simulate the same samples, and two that do not."""

GRID = ("schema_version: 1\ndataset_id: same\nseed: 3\nbearing: skf6205\nmodel: original\n"
        "description: {desc}\nsignal: {{fs_hz: 12000, duration_s: 0.1}}\n"
        "grid: {{speed_rpm: [1730, 1797], radial_load_n: [300], axial_load_n: [0],"
        " fault: [healthy, outer_race], defect_length_mm: [0.356]}}\n"
        "samples_per_condition: 3\nnoise: {{snr_db: {snr}}}\n"
        "splits: {{fractions: {{train: 0.5, validation: 0.25, test: 0.25}}}}\n")


def test_same_samples_tells_a_description_from_a_physics_change(load_script, tmp_path, capsys):
    same = load_script("experiments/same_samples")
    for name, desc, snr in (("a", "one", 10), ("b", "another text", 10), ("c", "one", "[5, 15]")):
        (tmp_path / f"{name}.yaml").write_text(GRID.format(desc=desc, snr=snr))
    n, differ, _ = same.compare(tmp_path / "a.yaml", tmp_path / "b.yaml")
    assert (n, differ) == (12, 0)  # 2 speeds x (healthy + outer race) x 3 samples; a description changes no sample
    assert same.main([str(tmp_path / "a.yaml"), str(tmp_path / "b.yaml")]) == 0
    n, differ, lines = same.compare(tmp_path / "a.yaml", tmp_path / "c.yaml")
    assert differ == n == 12 and "snr_db" in lines[0]  # a drawn SNR differs in every sample
    assert same.main([str(tmp_path / "a.yaml"), str(tmp_path / "c.yaml")]) == 1
    assert "12 samples, 12 simulated from other configs" in capsys.readouterr().out
