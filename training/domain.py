"""Is a recording inside what a model was trained on? The machine a checkpoint was trained for, and the warnings
``acbb benchmark`` and ``acbb diagnose`` give for a recording outside it.

A model trained on simulated rows of one bearing reads the envelope spectrum on a shaft-order axis: it looks for
that bearing's fault lines (BPFO, BPFI, 2 x BSF at their orders, Harris & Kotzalas, "Rolling Bearing Analysis",
5th ed., 2007, Vol. 1, Sec. 1.4: the orders depend on the geometry only, not on the speed). A recording of another
bearing puts its lines elsewhere, and the model's calls are then of nothing it learnt: a fault read as another, or
a healthy machine's lines read as a fault. The windows are cut in revolutions, so another speed keeps the lines at
their orders, but the defect's impact levels, the load zone and the transfer path's place in the band are those of
the speeds simulated. Neither is an error (a user may know better), so both are warnings, printed and recorded
beside the recording's figures.
"""

from __future__ import annotations

__all__ = ["ORDER_TOLERANCE", "SPEED_MARGIN", "trained_machine", "recording_warnings"]

ORDER_TOLERANCE = 0.02  # relative: a fault line this far off the trained one is another bearing's (a slip is 1-2 %)
SPEED_MARGIN = 0.05  # relative: a recording's speed this far outside the simulated range is another operating point
FAULT_ORDERS = ("bpfo", "bpfi", "two_bsf")  # the lines the classes are told apart by


def _orders(bearing) -> dict:
    """The fault lines' orders of a bearing [-] (kinematic, at the free contact angle): {bpfo, bpfi, two_bsf}, the
    first harmonics of ``acbb_sim.dataset.sampling.fault_line_orders`` (the lines the floor's interference clears)."""
    from acbb_sim.dataset.sampling import fault_line_orders

    first = fault_line_orders(bearing, 1000.0, n_harmonics=1)  # any speed: the orders are the geometry's
    return {k: float(v) for k, v in zip(FAULT_ORDERS, first, strict=True)}


def trained_machine(info: dict) -> dict | None:
    """The machine a dataset simulates, from its ``dataset_info.json`` (``info``): ``{"bearing": name,
    "fault_orders": {bpfo, bpfi, two_bsf} [-], "speed_rpm": [low, high]}``, the speed range the grid's speeds
    and their offsets (``variation.speed_jitter_rpm``) cover [rpm]. None where the dataset does not say (a dataset
    of an older format without its resolved grid)."""
    from acbb_sim.physics.bearing import bearing_from_dict

    grid = info.get("grid") or {}
    if not isinstance(grid.get("bearing"), dict) or not (grid.get("grid") or {}).get("speed_rpm"):
        return None
    bearing = bearing_from_dict(grid["bearing"])
    speeds = [float(v) for v in grid["grid"]["speed_rpm"]]
    jitter = float((grid.get("variation") or {}).get("speed_jitter_rpm") or 0.0)
    return {"bearing": bearing.name, "fault_orders": _orders(bearing),
            "speed_rpm": [min(speeds) - jitter, max(speeds) + jitter]}


def recording_warnings(bearing, speed_rpm: float, machine: dict | None) -> list[str]:
    """What puts a recording of ``bearing`` at ``speed_rpm`` [rpm] outside ``machine`` (``trained_machine``, a
    checkpoint's ``train_machine``; None: nothing is known, no warning): a fault line more than ``ORDER_TOLERANCE``
    off the trained one, a speed more than ``SPEED_MARGIN`` outside the trained range. Returns the sentences."""
    if not machine:
        return []
    out = []
    mine, theirs = _orders(bearing), machine["fault_orders"]
    if any(abs(mine[k] - theirs[k]) > ORDER_TOLERANCE * theirs[k] for k in FAULT_ORDERS):
        def lines(o):
            return " / ".join(f"{o[k]:.3f}" for k in FAULT_ORDERS)
        out.append(f"bearing {bearing.name} has its BPFO / BPFI / 2xBSF at {lines(mine)} shaft orders, the model was "
                   f"trained on {machine['bearing']} ({lines(theirs)}): it looks for the lines of that bearing, so "
                   f"its calls here are not of what it learnt (train on a grid of this bearing)")
    low, high = machine["speed_rpm"]
    if not low * (1.0 - SPEED_MARGIN) <= speed_rpm <= high * (1.0 + SPEED_MARGIN):
        out.append(f"{speed_rpm:g} rpm is outside the {low:.0f}-{high:.0f} rpm the model was trained on (add the "
                   f"machine's speeds to the grid)")
    return out
