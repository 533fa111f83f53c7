"""Dimensional scenario fields: a plain number in the documented unit, or a string with a unit.

``"0.12 mm"``, ``"1500 rpm"``, ``"95 degC"`` are converted once, here, with pint, to the SI unit
the field documents. A string of the wrong dimension is an error. pint treats radians as
dimensionless, so for angle-bearing units (rad, rad/s, N*m/rad, ...) we additionally require the
string to carry an angle unit: ``"10 Hz"`` for a rad/s field would otherwise silently lose 2*pi.
"""

from __future__ import annotations

import contextlib
import json
import math
import os
import re
from collections.abc import Iterator
from contextvars import ContextVar
from functools import lru_cache
from pathlib import Path
from typing import Annotated, Any

from pydantic import Field, GetCoreSchemaHandler
from pydantic_core import PydanticCustomError, core_schema

from drivenvh import __version__
from drivenvh import units as U
from drivenvh.scenario.safety import clip

_NUMBER_THEN_UNIT = re.compile(r"^\s*([-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?)\s*(.*?)\s*$")
# pint names of the units that carry an angle (radian is dimensionless in pint)
_ANGLE_UNITS = {"radian", "degree", "revolution", "turn", "revolutions_per_minute",
                "arcminute", "arcsecond", "cycle", "gradian", "milliradian"}
# what pint spells for the labels of drivenvh.units that it does not know as written
_PINT_SPELLING = {U.DIMENSIONLESS: "dimensionless", U.PER_CYCLE: "dimensionless"}


@lru_cache(maxsize=1)   # a constant built on first use (no arguments, one value), not a memo of results
def registry() -> Any:
    """The shared pint registry (built on first use: pint costs ~0.3 s to import and set up)."""
    import pint

    ureg: Any = pint.UnitRegistry(autoconvert_offset_to_baseunit=True, cache_folder=":auto:")
    ureg.define("cSt = 1e-6 m**2/s")   # centistokes, oil kinematic viscosity
    return ureg


MAX_CONVERSIONS = 1024
"""Most unit strings a :class:`UnitConversions` memo keeps (a scenario has a few dozen). [-]"""

class UnitConversions:
    """Memo of successful conversions ``(unit text, target) -> (factor, offset)``; the caller owns it.

    Importing pint costs ~0.3 s and a conversion ~0.3 ms, more than a whole rattle simulation or
    the validation of a sweep case; with a memo read from disk (:meth:`on_disk`), a CLI run whose
    unit strings were all seen before never imports pint. Conversions are affine
    (``si = factor*x + offset``; offset only for degC/degF), so one entry serves every magnitude.
    Failures are never kept. At most ``max_entries`` entries: when full, new ones are not kept.

    The scenario loader and the sweep planner create one per call and validate under
    ``with converting_with(memo):`` (defaults and nested models included); outside such a block
    every unit string goes through pint.

    Examples
    --------
    >>> memo = UnitConversions()
    >>> memo.put("mm", "m", 1e-3, 0.0)
    >>> memo.get("mm", "m"), memo.get("kg", "m"), len(memo)
    ([0.001, 0.0], None, 1)
    """

    def __init__(self, path: Path | None = None, max_entries: int = MAX_CONVERSIONS) -> None:
        self.path = path
        self.max_entries = max_entries
        self._entries: dict[str, list[float]] | None = None if path is not None else {}
        self._dirty = False

    @classmethod
    def on_disk(cls) -> UnitConversions:
        """A memo backed by the per-user file of :func:`default_path` (read at first use, see :meth:`save`)."""
        return cls(default_path())

    def _load(self) -> dict[str, list[float]]:
        if self._entries is None:
            try:
                loaded = json.loads(self.path.read_text()) if self.path is not None else {}
                self._entries = dict(list(loaded.items())[: self.max_entries]) if isinstance(loaded, dict) else {}
            except (OSError, ValueError):
                self._entries = {}
        return self._entries

    def get(self, unit_text: str, target: str) -> list[float] | None:
        """``[factor, offset]`` of a conversion seen before, else None."""
        return self._load().get(f"{unit_text}\x00{target}")

    def put(self, unit_text: str, target: str, factor: float, offset: float) -> None:
        """Keep a conversion (unless the memo is full)."""
        entries = self._load()
        if len(entries) < self.max_entries:
            entries[f"{unit_text}\x00{target}"] = [factor, offset]
            self._dirty = True

    def save(self) -> None:
        """Write the entries back to :attr:`path` if there are new ones (atomic; errors only cost speed)."""
        if self.path is None or not self._dirty:
            return
        try:
            self.path.parent.mkdir(parents=True, exist_ok=True)
            tmp = self.path.with_name(f"{self.path.name}.{os.getpid()}.tmp")
            tmp.write_text(json.dumps(self._load()))
            os.replace(tmp, self.path)  # atomic: parallel sweep workers may save at once
            self._dirty = False
        except OSError:
            pass                        # a read-only home only costs speed

    def __len__(self) -> int:
        return len(self._load())


def default_path() -> Path:
    """The per-user memo file: ``$XDG_CACHE_HOME/drivenvh/unit-conversions-<version>.json``."""
    root = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    return Path(root) / "drivenvh" / f"unit-conversions-{__version__}.json"


# the memo of the innermost `converting_with` block; a scoped reference to the caller's object, not a cache
_IN_USE: ContextVar[UnitConversions | None] = ContextVar("drivenvh_unit_conversions", default=None)


@contextlib.contextmanager
def converting_with(conversions: UnitConversions) -> Iterator[UnitConversions]:
    """Make every :func:`to_si` in the block (schema validation included) use ``conversions``."""
    token = _IN_USE.set(conversions)
    try:
        yield conversions
    finally:
        _IN_USE.reset(token)


def to_si(value: Any, unit: str, conversions: UnitConversions | None = None) -> float:
    """Convert a scenario value to the SI ``unit``.

    Parameters
    ----------
    value : float, int or str
        A number (already in ``unit``) or ``"<number> <unit>"``.
    unit : str
        Target label from :mod:`drivenvh.units`.
    conversions : UnitConversions, optional
        Memo of conversions seen before; default: the one of the enclosing :func:`converting_with`
        block, if any (else pint converts every unit string).

    Returns
    -------
    float
        The value in ``unit``. [unit]
    """
    if isinstance(value, bool):
        raise PydanticCustomError("number_type", "expected a number in {unit}, got a boolean", {"unit": unit})
    if isinstance(value, int | float):
        return float(value)
    if not isinstance(value, str):
        raise PydanticCustomError(
            "quantity_type", "expected a number in {unit} or a string like '1.5 {unit}'", {"unit": unit})
    shown = clip(value)
    match = _NUMBER_THEN_UNIT.match(value) if len(value) <= MAX_QUANTITY_CHARS else None
    if not match:
        raise PydanticCustomError(
            "quantity_parse", "expected '<number> <unit>' with a unit convertible to {unit}, got '{value}'",
            {"unit": unit, "value": shown})
    magnitude, unit_text = float(match.group(1)), match.group(2)
    if not math.isfinite(magnitude):
        raise PydanticCustomError("finite_number", "must be a finite number, got '{value}'", {"value": shown})
    if not unit_text:
        return magnitude
    if conversions is None:
        conversions = _IN_USE.get()
    cached = conversions.get(unit_text, unit) if conversions is not None else None
    if cached is not None:
        return _finite(cached[0] * magnitude + cached[1], shown, unit)
    _check_unit_text(unit_text, unit, shown)
    converted = _convert_with_pint(magnitude, unit_text, unit, shown)
    at_zero = _convert_with_pint(0.0, unit_text, unit, shown)
    at_one = _convert_with_pint(1.0, unit_text, unit, shown)
    factor = at_one - at_zero
    if not (math.isfinite(factor) and math.isfinite(at_zero)) or factor == 0.0:
        raise PydanticCustomError("quantity_unit", "unusable unit: cannot convert '{value}' to {unit}",
                                  {"value": shown, "unit": unit})
    if conversions is not None:
        conversions.put(unit_text, unit, factor, at_zero)
    return _finite(converted, shown, unit)


MAX_QUANTITY_CHARS = 100
"""Longest quantity string accepted (number and unit). [-]"""

MAX_EXPONENT = 12
"""Largest |power| of a unit in a unit string (``m^3``, ``s**-2``). [-]"""

# what a unit expression may contain: unit names, numbers, * / ^ ** ( ) and spaces
_UNIT_CHARS = re.compile(r"^[\w\s*/^().°µμΩ%'\"-]+$")
_POWER = re.compile(r"(\^|\*\*)\s*\(?\s*([-+]?[\d.]*(?:[eE][-+]?\d*)?)")
_NUMBER_IN_UNIT = re.compile(r"(?<![A-Za-z_])\d[\d.]*")


def _check_unit_text(unit_text: str, unit: str, shown: str) -> None:
    """Refuse unit strings pint would choke on (or spend seconds and gigabytes on) before pint sees them.

    Power towers (``m^9^9^9``), huge or non-integer-literal powers, unbalanced or deep parentheses
    and characters that are no part of a unit expression are refused with a one-line reason.
    """
    def fail(reason: str) -> None:
        raise PydanticCustomError("quantity_unit", "cannot convert '{value}' to {unit}: {reason}",
                                  {"value": shown, "unit": unit, "reason": reason})

    if not _UNIT_CHARS.match(unit_text):
        fail("unexpected character in the unit")
    depth = 0
    for char in unit_text:
        depth += {"(": 1, ")": -1}.get(char, 0)
        if depth < 0 or depth > 3:
            fail("unbalanced or too deeply nested parentheses")
    if depth:
        fail("unbalanced parentheses")
    powers = list(_POWER.finditer(unit_text))
    for found in powers:
        try:
            power = float(found.group(2))
        except ValueError:
            fail("a power must be a plain number, e.g. m^2 or s**-1")
        if not abs(power) <= MAX_EXPONENT:
            fail(f"a power beyond {MAX_EXPONENT}")
        rest = unit_text[found.end():].lstrip(" )")
        if rest.startswith(("^", "**")):
            fail("chained powers (a power of a power)")
    for number in _NUMBER_IN_UNIT.findall(unit_text):
        if len(number) > 8:
            fail("a number in the unit is too long")


def _finite(value: float, shown: str, unit: str) -> float:
    if not math.isfinite(value):
        raise PydanticCustomError("finite_number", "'{value}' is not a finite number in {unit}",
                                  {"value": shown, "unit": unit})
    return value


def _convert_with_pint(magnitude: float, unit_text: str, unit: str, value: str) -> float:
    import pint

    ureg = registry()
    target = _PINT_SPELLING.get(unit, unit)
    try:
        quantity = ureg.Quantity(magnitude, unit_text)
        converted = float(quantity.to(target).magnitude)
    except Exception as exc:        # noqa: BLE001 - pint raises many kinds (ZeroDivisionError, SyntaxError, ...)
        if isinstance(exc, pint.UndefinedUnitError):
            kind = "unknown unit"
        elif isinstance(exc, pint.DimensionalityError):
            kind = "wrong dimension"
        else:
            kind = "not a unit expression"
        raise PydanticCustomError(
            "quantity_unit", "{kind}: cannot convert '{value}' to {unit}",
            {"kind": kind, "value": value, "unit": unit}) from None
    target_has_angle = any(name in _ANGLE_UNITS for name, _ in ureg.Quantity(1, target).unit_items())
    if target_has_angle and not any(name in _ANGLE_UNITS for name, _ in quantity.unit_items()):
        raise PydanticCustomError(
            "quantity_angle", "wrong dimension: '{value}' has no angle unit, expected {unit} "
            "(write e.g. 'rpm', 'rad', 'deg')", {"value": value, "unit": unit})
    return converted


class _ToSI:
    """Annotation metadata of a float field stored in SI ``unit``: the input goes through
    :func:`to_si` before the float validation and its constraints.

    The core schema ``pydantic.BeforeValidator(lambda v: to_si(v, unit))`` builds, without the
    signature inspection pydantic makes of a validator function for every field (~140 fields, at
    every start of the program).
    """

    __slots__ = ("unit",)

    def __init__(self, unit: str):
        self.unit = unit

    def __call__(self, value: Any) -> float:
        return to_si(value, self.unit)

    def __get_pydantic_core_schema__(self, source_type: Any, handler: GetCoreSchemaHandler) -> core_schema.CoreSchema:
        return core_schema.no_info_before_validator_function(self, handler(source_type))


def quantity(unit: str) -> Any:
    """Pydantic annotation metadata for a float field stored in SI ``unit``."""
    return _ToSI(unit)


_JSON_BOUNDS = {"gt": "exclusiveMinimum", "ge": "minimum", "lt": "exclusiveMaximum", "le": "maximum"}
# a number followed by a unit: what editors can check without knowing pint's unit names
QUANTITY_PATTERN = r"^\s*[-+]?(\d+\.?\d*|\.\d+)([eE][-+]?\d+)?\s*\S.*$"


class QuantitySchema:
    """``json_schema_extra`` of a dimensional field: carries its unit and rewrites its JSON Schema
    to "a number (in ``unit``, with the bounds as minimum/exclusiveMinimum...) or a '<number> <unit>'
    string"."""

    def __init__(self, unit: str):
        self.units = unit

    def __call__(self, schema: dict[str, Any]) -> None:
        number: dict[str, Any] = {"type": "number"}
        for key, json_key in _JSON_BOUNDS.items():
            if key in schema:
                number[json_key] = schema.pop(key)
        schema.pop("type", None)
        schema["anyOf"] = [number, {"type": "string", "pattern": QUANTITY_PATTERN,
                                    "description": f"a number with a unit convertible to {self.units}"}]
        schema["units"] = self.units


def units_of(json_schema_extra: Any) -> str | None:
    """The unit label stored in a field's ``json_schema_extra`` (dict or QuantitySchema), else None."""
    if isinstance(json_schema_extra, dict) and "units" in json_schema_extra:
        return str(json_schema_extra["units"])
    if isinstance(json_schema_extra, QuantitySchema):
        return json_schema_extra.units
    return None


def Q(unit: str, description: str, **constraints: Any) -> Any:  # noqa: N802 - reads like a type
    """``Annotated[float, ...]`` for a dimensional field: unit conversion, constraint, doc and unit.

    Example: ``bore: Q(U.METRE, "Cylinder bore.", gt=0)``. In the JSON Schema the field is a
    number (with the bounds as ``minimum``/``exclusiveMinimum``...) or a string with a unit.
    """
    return Annotated[float, quantity(unit),
                     Field(description=f"{description} [{unit}]", json_schema_extra=QuantitySchema(unit),
                           **constraints)]
