"""Field paths of a scenario and the schema behind them: the one walker of the pydantic models.

A path is text like ``transmission.pairs[0].backlash`` or a tuple ``Loc`` of names and indices.
This module parses and formats paths, finds the model a path leads to (through unions of
type-tagged variants), the SI unit a field documents, and flattens a validated scenario with units.
"""

from __future__ import annotations

import difflib
import re
import types
import typing
from collections.abc import Iterator
from typing import Any

from pydantic import BaseModel
from pydantic.fields import FieldInfo

from drivenvh.errors import ScenarioError
from drivenvh.scenario.quantity import units_of

SET_SOURCE = "--set"

Loc = tuple[str | int, ...]


# a name: letters, digits, '_' and '-' (network body and element names such as `1st` may start
# with a digit: a bare token is always a name, list indices are written in brackets)
_PATH_TOKEN = re.compile(r"([A-Za-z0-9_][A-Za-z0-9_-]*)|\[(\d+)\]")


def parse_field_path(text: str) -> Loc:
    """``"transmission.pairs[1].backlash"`` -> ``("transmission", "pairs", 1, "backlash")``.

    Names may start with a digit (``network.elements.1st.backlash``); indices are in brackets.
    """
    parts: list[str | int] = []
    pos = 0
    text = text.strip()
    while pos < len(text):
        if text[pos] == "." and parts:
            pos += 1
        match = _PATH_TOKEN.match(text, pos)
        if not match:
            raise ScenarioError(f"{SET_SOURCE} {text}: bad field path at '{text[pos:]}', expected e.g. "
                                "transmission.pairs[0].backlash")
        parts.append(match.group(1) if match.group(1) is not None else int(match.group(2)))
        pos = match.end()
    if not parts or not isinstance(parts[0], str):
        raise ScenarioError(f"{SET_SOURCE} {text}: empty field path")
    return tuple(parts)


def format_loc(loc: Loc) -> str:
    out = ""
    for part in loc:
        out += f"[{part}]" if isinstance(part, int) else (f".{part}" if out else str(part))
    return out


# --------------------------------------------------------------------------------------------
# Validation with readable errors
# --------------------------------------------------------------------------------------------
def _unwrap(annotation: Any) -> Any:
    while typing.get_origin(annotation) is typing.Annotated:
        annotation = typing.get_args(annotation)[0]
    return annotation


def _union_members(annotation: Any) -> list[Any]:
    annotation = _unwrap(annotation)
    if typing.get_origin(annotation) in (typing.Union, types.UnionType):
        return [_unwrap(a) for a in typing.get_args(annotation)]
    return [annotation]


def _tag_of(model: Any) -> str | None:
    if isinstance(model, type) and issubclass(model, BaseModel) and "type" in model.model_fields:
        default = model.model_fields["type"].default
        return default if isinstance(default, str) else None
    return None


def _walk(model: Any, loc: Loc) -> tuple[Loc, Any]:
    """Follow a pydantic error location through the model classes.

    Returns the location in *data* terms (discriminator tags removed) and the model class reached
    at its end (or None).
    """
    data_loc: list[str | int] = []
    current: Any = model
    for part in loc:
        members = _union_members(current)
        tagged = {_tag_of(m): m for m in members if _tag_of(m) is not None}
        if isinstance(part, str) and part in tagged and len(members) > 1:
            current = tagged[part]          # discriminator tag: not a data key
            continue
        if len(members) == 1 and typing.get_origin(members[0]) is dict and isinstance(part, str):
            args = typing.get_args(members[0])
            current = args[1] if args else None     # a dict section (network bodies, elements): by key
            data_loc.append(part)
            continue
        if len(members) == 1 and typing.get_origin(members[0]) is not None and isinstance(part, int):
            args = typing.get_args(members[0])
            current = args[0] if args else None
            data_loc.append(part)
            continue
        models = [m for m in members if isinstance(m, type) and issubclass(m, BaseModel)]
        if isinstance(part, str) and models and part in models[0].model_fields:
            current = models[0].model_fields[part].annotation
        else:
            current = None
        data_loc.append(part)
    members = [m for m in _union_members(current) if isinstance(m, type) and issubclass(m, BaseModel)]
    return tuple(data_loc), (members[0] if len(members) == 1 else None)


def _raw_value(data: Any, loc: Loc) -> tuple[bool, Any]:
    node = data
    for part in loc:
        if isinstance(node, dict) and part in node:
            node = node[part]
        elif isinstance(node, list) and isinstance(part, int) and -len(node) <= part < len(node):
            node = node[part]
        else:
            return False, None
    return True, node


def _unit_at(model_cls: type[BaseModel], loc: tuple[Any, ...]) -> str:
    """The documented unit of the field at a pydantic error location ('' if none)."""
    if not loc or not isinstance(loc[-1], str):
        return ""
    _, parent = _walk(model_cls, loc[:-1])
    if parent is None or loc[-1] not in parent.model_fields:
        return ""
    return field_unit(parent, loc[-1])


# --------------------------------------------------------------------------------------------
# units of a field, from the schema
# --------------------------------------------------------------------------------------------
# --------------------------------------------------------------------------------------------
# units of a scenario field, found from the schema
# --------------------------------------------------------------------------------------------
def _members(annotation: Any) -> list[Any]:
    """Union members of an annotation, Annotated wrappers removed."""
    while typing.get_origin(annotation) is typing.Annotated:
        annotation = typing.get_args(annotation)[0]
    if typing.get_origin(annotation) in (typing.Union, types.UnionType):
        out = []
        for arg in typing.get_args(annotation):
            out.extend(_members(arg))
        return out
    return [annotation]


def _annotation_units(obj: Any) -> str | None:
    """The ``units`` schema label attached to a field annotation, searched through Annotated/Optional."""
    if isinstance(obj, FieldInfo):
        found = units_of(obj.json_schema_extra)
        if found is not None:
            return found
        for meta in obj.metadata:
            found = _annotation_units(meta)
            if found is not None:
                return found
        return _annotation_units(obj.annotation)
    origin = typing.get_origin(obj)
    if origin is typing.Annotated:
        args = typing.get_args(obj)
        for meta in args[1:]:
            found = _annotation_units(meta)
            if found is not None:
                return found
        return _annotation_units(args[0])
    if origin in (typing.Union, types.UnionType):
        for arg in typing.get_args(obj):
            found = _annotation_units(arg)
            if found is not None:
                return found
    return None


def field_unit_at(loc: Loc, where: str, model: type[BaseModel] | None = None, data: Any = None) -> str:
    """SI unit label of the scenario field at ``loc`` (``""`` if it has none).

    ``data`` (the base scenario) picks the variant of a ``type``-tagged union (a network element's
    ``stiffness`` is N*m/rad on a spring, N/m on a tyre) and walks ``dict`` sections by key.
    Raises ScenarioError (one line, naming ``where``) if the schema has no such field.
    """
    if model is None:
        from drivenvh.scenario.model import Scenario

        model = Scenario
    current: Any = model
    info: FieldInfo | None = None
    path = format_loc(loc)
    node = data
    for depth, part in enumerate(loc):
        members = _members(current)
        here = format_loc(loc[:depth]) or "(top level)"
        if isinstance(part, int):
            lists = [m for m in members if typing.get_origin(m) is list]
            if not lists:
                raise ScenarioError(f"{where}: {path}: {here} is not a list")
            current = typing.get_args(lists[0])[0]
            info = None
            node = node[part] if isinstance(node, list) and -len(node) <= part < len(node) else None
            continue
        models = [m for m in members if isinstance(m, type) and issubclass(m, BaseModel)]
        dicts = [m for m in members if typing.get_origin(m) is dict]
        if not models and dicts:
            current = typing.get_args(dicts[0])[1]
            info = None
            node = node.get(part) if isinstance(node, dict) else None
            continue
        if not models:
            raise ScenarioError(f"{where}: {path}: {here} has no sub-fields")
        if isinstance(node, dict) and len(models) > 1 and "type" in node:
            tagged = [m for m in models if _tag_of(m) == node["type"]]
            models = tagged or models
        owners = [m for m in models if part in m.model_fields]
        if not owners:
            known = sorted({name for m in models for name in m.model_fields})
            close = difflib.get_close_matches(part, known, n=1, cutoff=0.6)
            hint = f"; did you mean '{close[0]}'?" if close else f"; expected one of: {', '.join(known)}"
            raise ScenarioError(f"{where}: {path}: unknown field '{part}' in {here}{hint}")
        info = owners[0].model_fields[part]
        current = info.annotation
        node = node.get(part) if isinstance(node, dict) else None
    if info is None:
        return _annotation_units(current) or ""
    return _annotation_units(info) or ""


def field_unit(model: BaseModel | type[BaseModel], name: str) -> str:
    """The ``units`` label a field documents (``""`` for non-dimensional fields).

    Looks in the field's own schema metadata, then inside ``Optional[...]``/``list[...]`` members
    (``Q(...) | None`` keeps its unit on the union member).
    """
    cls = model if isinstance(model, type) else type(model)
    info = cls.model_fields[name]
    found = _units_in(info.json_schema_extra, info.metadata)
    if found:
        return found
    stack = [info.annotation]
    while stack:
        annotation = stack.pop()
        if typing.get_origin(annotation) is typing.Annotated:
            found = _units_in(None, typing.get_args(annotation)[1:])
            if found:
                return found
        stack.extend(typing.get_args(annotation))
    return ""


def _units_in(extra: Any, metadata: Any) -> str:
    for candidate in [extra, *[getattr(m, "json_schema_extra", None) for m in metadata]]:
        found = units_of(candidate)
        if found:
            return found
    return ""


def _given(raw: Any, loc: tuple[str | int, ...]) -> Any:
    node = raw
    for part in loc:
        if isinstance(node, dict) and part in node:
            node = node[part]
        elif isinstance(node, list) and isinstance(part, int) and part < len(node):
            node = node[part]
        else:
            return "(default)"
    return node


OMITTED_MEANS = {"simulation.step": "the method's own step"}
"""Field path -> what leaving that optional field out (null) means, in words, for ``drivenvh show``."""


def flatten_with_units(model: BaseModel, raw: Any, loc: tuple[str | int, ...] = ()) -> Iterator[
        tuple[str, Any, str, Any]]:
    """Yield ``(field path, SI value, unit, value as given or '(default)')`` for every leaf field."""
    for name in type(model).model_fields:
        value = getattr(model, name)
        here = (*loc, name)
        if isinstance(value, BaseModel):
            yield from flatten_with_units(value, raw, here)
        elif isinstance(value, list) and value and all(isinstance(v, BaseModel) for v in value):
            for i, item in enumerate(value):
                yield from flatten_with_units(item, raw, (*here, i))
        elif isinstance(value, dict) and value and all(isinstance(v, BaseModel) for v in value.values()):
            for key, item in value.items():      # network bodies and elements, by name
                yield from flatten_with_units(item, raw, (*here, key))
        else:
            yield format_loc(here), value, field_unit(model, name), _given(raw, here)
