"""Warnings for plain numbers that are far outside anything a driveline has.

A plain number in a scenario is read in the field's SI unit (``backlash: 100`` is 100 m). When
the value is implausible in that unit but ordinary in a unit people often write, the warning says
which unit was probably meant, e.g. ``transmission.oil.temperature: 60 (a plain number, read as
60 K = -213 degC) is implausible; did you mean "60 degC"?``. Strings with units are never
questioned: they say what they mean.

The limits are per quantity kind (SI unit), deliberately wide: they flag unit slips, not designs.
"""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass
from typing import Any

from drivenvh import units as U


@dataclass(frozen=True)
class Plausible:
    """Plain numbers outside ``[low, high]`` (magnitude) warn, suggesting ``meant`` units."""

    low: float
    high: float
    meant: tuple[str, ...]
    what: str


# SI unit -> the magnitudes a plain number can plausibly have in it, and the units probably meant
RULES: dict[str, Plausible] = {
    U.METRE: Plausible(0.0, 5.0, ("mm", "um"), "length"),                    # a driveline is < 5 m
    U.KELVIN: Plausible(200.0, 700.0, ("degC",), "temperature"),             # -73 .. 427 degC
    U.PASCAL: Plausible(1e3, 5e8, ("bar",), "pressure"),                     # 0.01 .. 5000 bar
    U.RAD_PER_S: Plausible(0.0, 1600.0, ("rpm",), "speed"),                  # 15 000 rpm
    U.M2_PER_S: Plausible(0.0, 1e-2, ("cSt",), "kinematic viscosity"),       # 10 000 cSt
    U.RADIAN: Plausible(0.0, 13.0, ("deg",), "angle"),                       # two turns (4-stroke cycle)
    U.SECOND: Plausible(0.0, 3600.0, ("ms",), "time"),
}


def _plain_numbers(raw: Any, loc: tuple[Any, ...] = ()) -> Iterator[tuple[tuple[Any, ...], float]]:
    if isinstance(raw, dict):
        for key, value in raw.items():
            yield from _plain_numbers(value, (*loc, key))
    elif isinstance(raw, list):
        for i, value in enumerate(raw):
            yield from _plain_numbers(value, (*loc, i))
    elif isinstance(raw, int | float) and not isinstance(raw, bool):
        yield loc, float(raw)


def implausible_numbers(spec: Any, raw: dict[str, Any]) -> list[str]:
    """One warning per plain number of ``raw`` (the file's data) outside its kind's plausible range.

    Parameters
    ----------
    spec : Scenario
        The validated scenario (its schema gives each field's unit). [-]
    raw : dict
        The scenario data as written (``extends`` merged), before conversion. [-]

    Returns
    -------
    list of str
        ``"PATH: VALUE (a plain number, read as VALUE UNIT) is implausible for a KIND; did you mean
        "VALUE mm" or "VALUE um"? Write the unit in the file."``
    """
    from drivenvh.scenario.paths import flatten_with_units

    units = {path: unit for path, _, unit, _ in flatten_with_units(spec, raw)}
    from drivenvh.scenario.paths import format_loc

    out = []
    for loc, value in _plain_numbers(raw):
        path = format_loc(loc)
        unit = units.get(path)
        if unit is None:                      # a list element: the unit of the list field
            unit = units.get(format_loc(loc[:-1])) if loc and isinstance(loc[-1], int) else None
        rule = RULES.get(unit or "")
        if rule is None or value == 0:
            continue
        magnitude = abs(value)
        if rule.low <= magnitude <= rule.high:
            continue
        number = f"{value:g}"
        meant = " or ".join(f'"{number} {m}"' for m in rule.meant)
        read_as = f"{number} {unit}"
        if unit == U.KELVIN:
            read_as += f" = {value - 273.15:g} degC"
        out.append(f"{path}: {number} (a plain number, read as {read_as}) is implausible for a "
                   f"{rule.what}; did you mean {meant}? Write the unit in the file.")
    return out
