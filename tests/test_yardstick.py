"""``scripts/_yardstick.py``: the machine yardstick every benchmark script prints beside its figures."""


def test_machine_speed_is_seconds_of_a_fixed_python_loop(load_script):
    s = load_script("_yardstick").machine_speed_s()
    # about 1.9 s on a quiet development machine; a loaded or a much faster one stays within this range
    assert isinstance(s, float) and 0.05 < s < 60.0
