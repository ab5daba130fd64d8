"""The grids of a robustness map: ``start:stop:step`` or a comma list, checked."""

from __future__ import annotations

import math
import re

from seatbase.errors import InputError

MAX_GRID_POINTS = 10_000
_NUMBER = re.compile(r"^[+-]?(\d+(\.\d*)?|\.\d+)([eE][+-]?\d+)?$")


def _grid_number(text: str, option: str) -> float:
    item = text.strip()
    if not _NUMBER.match(item):
        raise InputError(f"{option}: {item!r} is not a number")
    return float(item)


def parse_grid(text: str, option: str = "grid") -> tuple[float, ...]:
    """The values of a grid: ``start:stop:step`` (stop included when on the grid) or a comma
    list (``-90,0,90``), in the option's unit (dB or deg).

    Raises
    ------
    InputError (one line, naming ``option``) for an empty grid, a step of 0 or of the wrong
    sign, non-numbers, repeated values or more than ``MAX_GRID_POINTS`` values.
    """
    text = str(text).strip()
    if not text:
        raise InputError(f"{option}: the grid is empty")
    if ":" in text:
        parts = text.split(":")
        if len(parts) != 3:
            raise InputError(f"{option}: {text!r}: expected start:stop:step")
        start, stop, step = (_grid_number(p, option) for p in parts)
        if step == 0:
            raise InputError(f"{option}: {text!r}: the step is 0")
        if (stop - start) * step < 0:
            raise InputError(f"{option}: {text!r}: the step goes away from stop "
                             "(wrong sign), the grid has no points")
        count = math.floor((stop - start) / step + 1e-9) + 1
        if count > MAX_GRID_POINTS:
            raise InputError(f"{option}: {text!r}: {count} points (at most {MAX_GRID_POINTS})")
        values = tuple(round(start + i * step, 9) for i in range(count))
    else:
        values = tuple(_grid_number(p, option) for p in text.split(","))
        if len(set(values)) != len(values):
            raise InputError(f"{option}: {text!r}: a value is repeated")
        if len(values) > MAX_GRID_POINTS:
            raise InputError(f"{option}: {len(values)} points (at most {MAX_GRID_POINTS})")
    return values


def _check_grid(values, option: str) -> tuple[float, ...]:
    out = tuple(float(v) for v in values)
    if not out:
        raise InputError(f"{option}: the grid is empty")
    if not all(math.isfinite(v) for v in out):
        raise InputError(f"{option}: values must be finite")
    if len(set(out)) != len(out):
        raise InputError(f"{option}: a value is repeated")
    return tuple(sorted(out))


# ------------------------------------------------------------------------------ results
