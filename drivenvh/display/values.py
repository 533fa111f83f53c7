"""Display units and number formatting for tables, CSV files and plot axes.

Inside drivenvh every quantity is SI, and so are the HDF5 files. What a person reads is not:
an NVH engineer thinks of shaft speed in rpm, oil temperature in °C, backlash in µm and arc-spring
stiffness in N·m/deg. This module is the one place that says, per quantity kind, which unit is
shown (:data:`DISPLAY_UNITS`), converts SI values to it, and formats the numbers with a sensible
number of significant digits (``6e-05 m`` is shown as ``60`` in a ``[µm]`` column; a mean torque
of ``3.9e-17 N*m`` next to ``250 N*m`` is shown as ``0``).

The quantity kind is identified by the SI unit label of :mod:`drivenvh.units` that a column or
metric carries, never by its name. Two kinds have more than one display unit and choose by the
magnitude of the whole column, so one column never mixes units: lengths are shown in mm, or µm
when every value is below 1 mm; times in s, ms or µs.

``system="si"`` (the CLI's ``--units si``) shows the SI labels unchanged. Labels that already are
display units (``rpm``, ``degC``) are converted back to SI in that mode.

Nothing here imports numpy: it runs in ``drivenvh show`` and ``validate`` too.
"""

from __future__ import annotations

import math
import re
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from typing import Any

from drivenvh import units as U
from drivenvh.display import SYSTEMS

SIGNIFICANT_DIGITS = 5        # digits of a table cell
CSV_SIGNIFICANT_DIGITS = 12   # digits of a CSV cell: removes float noise, keeps every meaningful digit
ZERO_RELATIVE = 1e-9          # a value this small relative to the largest of its unit in a table shows as 0
PLAIN_ABOVE = 1e5             # from here up, table cells are rounded to integers instead of 1.2346e+05
EXPONENT_BELOW = 1e-4         # below this, table cells use exponent notation (like the "g" format)


@dataclass(frozen=True)
class DisplayUnit:
    """A unit for reading: ``shown = si * scale + offset``.

    ``label`` is ASCII and parsed by pint (it goes into CSV headers and is valid in a scenario
    string); ``pretty`` is the label printed in a terminal table (``µm``, ``°C``, ``N·m``).
    ``si`` is the SI label the value is converted from.
    """

    label: str
    pretty: str
    scale: float = 1.0
    offset: float = 0.0
    si: str = ""

    def from_si(self, value: float) -> float:
        """SI value -> display value."""
        return value * self.scale + self.offset

    def to_si(self, value: float) -> float:
        """Display value -> SI value."""
        return (value - self.offset) / self.scale


_DEG_PER_RAD = 180.0 / math.pi
_RPM_PER_RAD_S = 1.0 / U.RPM_TO_RAD_PER_S

# Pretty forms of the SI labels themselves (used when the display unit is the SI unit).
PRETTY_SI = {
    U.NEWTON_METRE: "N·m", U.KG_M2: "kg·m²", U.M_PER_S2: "m/s²", U.M_PER_S3: "m/s³", U.RAD_PER_S2: "rad/s²",
    U.NMS_PER_RAD: "N·m·s/rad", U.NS_PER_M: "N·s/m", U.M3: "m³", U.M2_PER_S: "m²/s", U.PA_S: "Pa·s",
    U.DENSITY: "kg/m³", U.ACCEL_PER_TORQUE: "m/s²/(N·m)", U.NM_PER_RAD: "N·m/rad", "degC": "°C", "K": "K",
}

# unit labels written in ASCII inside a sentence (a table title): replaced whole, never inside a word
_PRETTY_IN_TEXT = re.compile("(?<![\\w*^/])(" + "|".join(
    re.escape(k) for k in sorted((k for k in PRETTY_SI if any(c in k for c in "*^") or k == "degC"),
                                 key=len, reverse=True)) + ")(?![\\w*^/])")


def pretty_units(text: str) -> str:
    """A sentence with its unit labels printed (``+80 N*m, 2 m/s^2, 90 degC`` -> ``N·m, m/s², °C``)."""
    return _PRETTY_IN_TEXT.sub(lambda m: PRETTY_SI[m.group(1)], text)


# Quantity kind (its SI label) -> display unit(s). Where several are listed, a column takes the first
# in which its largest magnitude is at least 1 (mm before µm, s before ms before µs).
DISPLAY_UNITS: dict[str, tuple[DisplayUnit, ...]] = {
    U.RAD_PER_S: (DisplayUnit("rpm", "rpm", _RPM_PER_RAD_S),),                      # shaft speed
    U.KELVIN: (DisplayUnit("degC", "°C", 1.0, -273.15),),                            # oil temperature
    U.METRE: (DisplayUnit("mm", "mm", 1e3), DisplayUnit("um", "µm", 1e6)),          # geometry / gaps
    U.SECOND: (DisplayUnit("s", "s"), DisplayUnit("ms", "ms", 1e3), DisplayUnit("us", "µs", 1e6)),
    U.RADIAN: (DisplayUnit("deg", "deg", _DEG_PER_RAD),),                           # crank angle, phase
    U.NM_PER_RAD: (DisplayUnit("N*m/deg", "N·m/deg", 1.0 / _DEG_PER_RAD),),          # arc-spring rate
    U.PASCAL: (DisplayUnit("bar", "bar", 1e-5),),                                    # IMEP, cylinder pressure
    U.M2_PER_S: (DisplayUnit("cSt", "cSt", 1e6),),                                   # oil kinematic viscosity
    U.PA_S: (DisplayUnit("mPa*s", "mPa·s", 1e3),),                                   # oil dynamic viscosity
    U.N_PER_M: (DisplayUnit("N/um", "N/µm", 1e-6),),                                 # mesh stiffness
    U.M3: (DisplayUnit("cm^3", "cm³", 1e6),),                                        # displacement
}

# Labels that already are display units: their SI form (so that --units si can undo them).
NON_SI: dict[str, DisplayUnit] = {
    U.RPM: DisplayUnit("rpm", "rpm", _RPM_PER_RAD_S, 0.0, U.RAD_PER_S),
    "degC": DisplayUnit("degC", "°C", 1.0, -273.15, U.KELVIN),
}


def _identity(label: str) -> DisplayUnit:
    return DisplayUnit(label, PRETTY_SI.get(label, label), 1.0, 0.0, label)


def _finite_magnitudes(values: Iterable[Any]) -> list[float]:
    out = []
    for v in values:
        if isinstance(v, bool) or not isinstance(v, int | float):
            continue
        if math.isfinite(v) and v != 0:
            out.append(abs(float(v)))
    return out


def display_unit(unit: str, values: Iterable[Any] = (), system: str = "display") -> DisplayUnit:
    """The unit a column (or one value) of SI ``unit`` is shown in.

    Parameters
    ----------
    unit : str
        Label of :mod:`drivenvh.units` the values carry (``"m"``, ``"rad/s"``, ``"rpm"`` ...). [-]
    values : iterable of float
        The column, in ``unit``; picks mm or µm, s, ms or µs by its largest magnitude. [unit]
    system : {"display", "si"}
        ``"si"`` keeps SI labels (converting ``rpm``/``degC`` columns back to SI). [-]

    Returns
    -------
    DisplayUnit
        ``si`` is the label the values must be in before ``from_si`` (``unit`` itself, or the SI
        form of a non-SI ``unit``).
    """
    if system not in SYSTEMS:
        raise ValueError(f"units system must be one of {', '.join(SYSTEMS)}, got {system!r}")
    if unit in NON_SI:
        non_si = NON_SI[unit]
        if system == "si":
            return DisplayUnit(non_si.si, non_si.si, 1.0 / non_si.scale, -non_si.offset / non_si.scale, unit)
        return DisplayUnit(non_si.label, non_si.pretty, 1.0, 0.0, unit)
    choices = DISPLAY_UNITS.get(unit)
    if system == "si" or not choices:
        return _identity(unit)
    if len(choices) > 1:
        magnitudes = _finite_magnitudes(values)
        largest = max(magnitudes, default=0.0)
        if largest > 0:
            for choice in choices:
                if largest * choice.scale >= 1.0 - 1e-12:
                    return DisplayUnit(choice.label, choice.pretty, choice.scale, choice.offset, unit)
            last = choices[-1]
            return DisplayUnit(last.label, last.pretty, last.scale, last.offset, unit)
    first = choices[0]
    return DisplayUnit(first.label, first.pretty, first.scale, first.offset, unit)


def convert(value: Any, unit: DisplayUnit) -> Any:
    """One cell: numbers converted with ``unit``, anything else (text, bool, None) unchanged."""
    if isinstance(value, bool) or not isinstance(value, int | float):
        return value
    if unit.scale == 1.0 and unit.offset == 0.0:
        return value
    return unit.from_si(float(value))


def format_number(value: Any, digits: int = SIGNIFICANT_DIGITS, zero_below: float = 0.0) -> str:
    """A table cell: ``digits`` significant digits, ``-`` for NaN/None, ``0`` for |value| <= zero_below.

    Parameters
    ----------
    value : float, int, str, bool or None
        The cell (already in its display unit). [display unit]
    digits : int
        Significant digits of a float. [-]
    zero_below : float
        Magnitude at or below which a float shows as ``0`` (numerical noise of a zero). [display unit]

    Returns
    -------
    str
    """
    if value is None:
        return "-"
    if isinstance(value, bool):
        return "yes" if value else "no"
    if isinstance(value, int):
        return str(value)
    if not isinstance(value, float):
        return str(value)
    if value != value:
        return "-"
    if math.isinf(value):
        return "inf" if value > 0 else "-inf"
    if value == 0 or abs(value) <= zero_below:
        return "0"
    magnitude = abs(value)
    if magnitude >= PLAIN_ABOVE and magnitude < 1e15:
        return str(round(value))
    if magnitude < EXPONENT_BELOW:
        text = f"{value:.{max(digits - 2, 1)}e}"
        mantissa, exponent = text.split("e")
        mantissa = mantissa.rstrip("0").rstrip(".")
        return f"{mantissa}e{int(exponent)}"
    text = f"{value:.{digits}g}"
    if "e" in text:                      # 'g' chose an exponent for a value in the plain range
        decimals = max(digits - 1 - math.floor(math.log10(magnitude)), 0)
        text = f"{value:.{decimals}f}"
    return "0" if text in ("-0", "0") else text


def format_csv(value: Any) -> str:
    """A CSV cell: shortest text of ``value`` at 12 significant digits, empty for NaN/None."""
    if value is None:
        return ""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        if value != value:
            return ""
        if math.isinf(value):
            return "inf" if value > 0 else "-inf"
        text = f"{value:.{CSV_SIGNIFICANT_DIGITS}g}"
        return "0" if text == "-0" else text
    return str(value)


@dataclass(frozen=True)
class Column:
    """A column ready to print: header name, unit (``pretty``/``label`` or empty) and text cells."""

    name: str
    unit: str
    cells: list[str]
    numeric: bool


def _is_number(value: Any) -> bool:
    return isinstance(value, int | float) and not isinstance(value, bool)


def display_columns(columns: Sequence[tuple[str, str]], rows: Sequence[Sequence[Any]], system: str = "display",
                    pretty: bool = True, digits: int = SIGNIFICANT_DIGITS) -> list[Column]:
    """Convert and format a table given in (name, SI unit) columns and rows of SI values.

    Each column gets one display unit (:func:`display_unit`). A float whose magnitude is below
    ``ZERO_RELATIVE`` times the largest magnitude of any column of the same quantity kind in the
    table is shown as ``0``: numerical noise, not a value (a mean inertia torque of 3.9e-17 N*m).
    """
    n = len(columns)
    raw = [[row[k] if k < len(row) else None for row in rows] for k in range(n)]
    units = [display_unit(unit, raw[k], system) for k, (_, unit) in enumerate(columns)]
    shown = [[convert(v, units[k]) for v in raw[k]] for k in range(n)]
    largest: dict[str, float] = {}
    for k, (_, unit) in enumerate(columns):
        si = units[k].si or unit
        largest[si] = max(largest.get(si, 0.0), max(_finite_magnitudes(raw[k]), default=0.0))
    out = []
    for k, (name, unit) in enumerate(columns):
        si = units[k].si or unit
        zero = ZERO_RELATIVE * largest.get(si, 0.0) * units[k].scale if units[k].offset == 0.0 else 0.0
        numeric = any(_is_number(v) for v in raw[k]) and all(_is_number(v) or v is None for v in raw[k])
        cells = [format_number(v, digits, zero) for v in shown[k]]
        label = units[k].pretty if pretty else units[k].label
        out.append(Column(name, label if unit and label != U.DIMENSIONLESS else "", cells, numeric))
    return out


def display_value(value: Any, unit: str, system: str = "display", pretty: bool = True,
                  digits: int = SIGNIFICANT_DIGITS) -> tuple[str, str]:
    """One metric: ``(formatted value, unit label)`` in the display unit."""
    du = display_unit(unit, [value], system)
    text = format_number(convert(value, du), digits)
    label = du.pretty if pretty else du.label
    return text, (label if unit and label != U.DIMENSIONLESS else "")


def csv_columns(columns: Sequence[tuple[str, str]], rows: Sequence[Sequence[Any]],
                system: str = "display") -> tuple[list[str], list[list[str]]]:
    """Header ``name [unit]`` (ASCII, pint-parsable) and cells of a table for a CSV file."""
    n = len(columns)
    raw = [[row[k] if k < len(row) else None for row in rows] for k in range(n)]
    units = [display_unit(unit, raw[k], system) for k, (_, unit) in enumerate(columns)]
    header = [f"{name} [{units[k].label}]" if unit else name for k, (name, unit) in enumerate(columns)]
    body = [[format_csv(convert(raw[k][i], units[k])) for k in range(n)] for i in range(len(rows))]
    return header, body
