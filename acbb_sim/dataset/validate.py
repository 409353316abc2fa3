"""The checks a grid file is validated with: :class:`GridError` and one helper per kind of value.

Each helper takes the value and its dotted key and returns the typed value, or raises a :class:`GridError` whose
message starts with the key and says what was allowed and what was given (``grid.speed_rpm[2]: must be > 0, got
-100``). :mod:`acbb_sim.dataset.grid` builds the grid's sections from them.
"""

from __future__ import annotations

import math

from .options import Range

__all__ = [
    "GridError",
]


class GridError(ValueError):
    """An invalid grid; the message starts with the dotted key."""


# ----------------------------------------------------------------------------------------------
# Validation helpers: each takes the value and its dotted key, returns the typed value or raises.


def _fail(key: str, message: str):
    raise GridError(f"{key}: {message}")


def _join(parent: str, child: str) -> str:
    return f"{parent}.{child}" if parent else child


def _describe(v) -> str:
    if isinstance(v, str):
        hint = ""
        try:
            float(v)
            hint = " (YAML read it as text; write e.g. 10000 or 1.0e4, with a decimal point before the 'e')"
        except ValueError:
            pass
        return f"{v!r} (a string){hint}"
    if v is None:
        return "null"
    if isinstance(v, bool):
        return f"{str(v).lower()} (a boolean)"
    if isinstance(v, dict):
        return "a mapping"
    if isinstance(v, list):
        return "a list"
    return repr(v)


def _mapping(v, key: str) -> dict:
    if not isinstance(v, dict):
        _fail(key or "grid file", f"must be a mapping of keys to values, got {_describe(v)}")
    return v


def _check_keys(d: dict, key: str, required: tuple[str, ...], optional: tuple[str, ...]) -> None:
    allowed = (*required, *optional)
    for k in d:
        if not isinstance(k, str):
            _fail(_join(key, str(k)), "keys must be strings")
        if k not in allowed:
            close = [a for a in allowed if a.replace("_", "") == k.replace("_", "").replace("-", "")]
            extra = f" (did you mean {close[0]!r}?)" if close else ""
            _fail(_join(key, k), f"unknown key{extra}; allowed keys{' of ' + key if key else ''}: "
                                 f"{', '.join(allowed)}")
    for k in required:
        if k not in d:
            _fail(_join(key, k), "required key is missing")


def _real(v, key: str, *, gt: float | None = None, ge: float | None = None, lt: float | None = None,
          le: float | None = None) -> float:
    if isinstance(v, bool) or not isinstance(v, int | float):
        _fail(key, f"must be a number, got {_describe(v)}")
    if not math.isfinite(v):
        _fail(key, f"must be a finite number, got {v}")
    if gt is not None and not v > gt:
        _fail(key, f"must be > {gt:g}, got {v:g}")
    if ge is not None and not v >= ge:
        _fail(key, f"must be >= {ge:g}, got {v:g}")
    if lt is not None and not v < lt:
        _fail(key, f"must be < {lt:g}, got {v:g}")
    if le is not None and not v <= le:
        _fail(key, f"must be <= {le:g}, got {v:g}")
    return float(v)


def _int(v, key: str, *, ge: int | None = None) -> int:
    if isinstance(v, bool) or not isinstance(v, int):
        if isinstance(v, float) and v.is_integer():
            _fail(key, f"must be an integer, got {v!r} (write it without a decimal point)")
        _fail(key, f"must be an integer, got {_describe(v)}")
    if ge is not None and v < ge:
        _fail(key, f"must be >= {ge}, got {v}")
    return int(v)


def _bool(v, key: str) -> bool:
    if not isinstance(v, bool):
        _fail(key, f"must be true or false, got {_describe(v)}")
    return v


def _choice(v, key: str, choices) -> str:
    if not isinstance(v, str) or v not in choices:
        _fail(key, f"must be one of {', '.join(choices)}, got {_describe(v)}")
    return v


def _list(v, key: str, item, *, unique: bool = True) -> tuple:
    if not isinstance(v, list):
        _fail(key, f"must be a non-empty list, got {_describe(v)}")
    if not v:
        _fail(key, "must be a non-empty list, got []")
    out = tuple(item(x, f"{key}[{i}]") for i, x in enumerate(v))
    if unique:
        seen = {}
        for i, x in enumerate(out):
            if x in seen:
                _fail(f"{key}[{i}]", f"duplicate of {key}[{seen[x]}] ({v[i]!r}); each value may appear once")
            seen[x] = i
    return out


def _range(v, key: str, *, gt: float | None = None, ge: float | None = None, lt: float | None = None,
           le: float | None = None) -> Range:
    """A fixed number or a ``[low, high]`` pair with ``low <= high``."""
    if isinstance(v, list):
        if len(v) != 2:
            _fail(key, f"must be a number or a pair [low, high], got a list of {len(v)}")
        lo = _real(v[0], f"{key}[0]", gt=gt, ge=ge, lt=lt, le=le)
        hi = _real(v[1], f"{key}[1]", gt=gt, ge=ge, lt=lt, le=le)
        if lo > hi:
            _fail(key, f"must satisfy low <= high, got [{lo:g}, {hi:g}]")
        return Range(lo, hi)
    if isinstance(v, bool) or not isinstance(v, int | float):
        _fail(key, f"must be a number or a pair [low, high], got {_describe(v)}")
    x = _real(v, key, gt=gt, ge=ge, lt=lt, le=le)
    return Range(x, x)


def _pair(v, key: str, **bounds) -> Range:
    if not isinstance(v, list):
        _fail(key, f"must be a pair [low, high], got {_describe(v)}")
    return _range(v, key, **bounds)
