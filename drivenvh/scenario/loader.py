"""Scenario files: safe YAML with line numbers, ``extends:`` deep merge, ``--set`` overrides, and
validation errors reported as ``file:line: field.path: what was expected (got value)``.

Nothing here imports numpy: ``drivenvh validate`` stays light.
"""

from __future__ import annotations

import copy
import difflib
import functools
import os
import re
import typing
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml
from pydantic import BaseModel, ValidationError

from drivenvh.errors import ScenarioError
from drivenvh.scenario.paths import (
    SET_SOURCE,
    Loc,
    _raw_value,
    _tag_of,
    _union_members,
    _unit_at,
    _walk,
    format_loc,
    parse_field_path,
)
from drivenvh.scenario.quantity import UnitConversions, converting_with
from drivenvh.scenario.safety import clip, read_bounded, resolve_reference


@dataclass
class ScenarioSource:
    """Raw scenario data as merged from a file chain, with where each value came from.

    ``lines`` maps a data path (``("transmission", "pairs", 1, "backlash")``) to ``(file label, line)``.
    """

    path: Path | None
    data: dict[str, Any]
    lines: dict[Loc, tuple[str, int]] = field(default_factory=dict)
    inputs: tuple[Path, ...] = ()
    """Every file read: the scenario and its ``extends`` chain (outputs must not overwrite them)."""

    @property
    def label(self) -> str:
        return _label(self.path) if self.path is not None else "<data>"

    @property
    def base_dir(self) -> Path:
        return self.path.parent if self.path is not None else Path.cwd()


def _label(path: Path) -> str:
    """Path as the user would recognise it: relative to the working directory when inside it."""
    try:
        return os.path.relpath(path)
    except ValueError:
        return str(path)


# --------------------------------------------------------------------------------------------
# YAML with line numbers and duplicate-key detection
# --------------------------------------------------------------------------------------------
MAX_DEPTH = 64
"""Deepest nesting of mappings and lists a scenario or sweep file may have. [-]"""

MAX_NODES = 100_000
"""Most values a file may expand to, aliases counted at every use (stops alias-expansion bombs). [-]"""

MAX_INT_DIGITS = 30
"""Longest integer literal accepted; longer ones are no meaningful input (and slow to convert). [-]"""


class _LineLoader(yaml.SafeLoader):
    """SafeLoader (no Python object tags) that keeps node line numbers and refuses deep nesting."""

    def __init__(self, stream: str, label: str):
        super().__init__(stream)
        self.depth = 0
        self.label = label

    def compose_node(self, parent: Any, index: Any) -> Any:
        self.depth += 1
        if self.depth > MAX_DEPTH:
            mark = self.peek_event().start_mark
            raise ScenarioError(f"{self.label}:{mark.line + 1}: nested deeper than {MAX_DEPTH} levels")
        try:
            return super().compose_node(parent, index)
        finally:
            self.depth -= 1


C_COMPOSE_MAX_MARKS = 4000
"""Most characters that can open a collection (``[{-:?``) a text may hold for libyaml's composer:
its recursion is C code without Python's depth guard, so a text it composes must be shallow. [-]"""

C_UNSAFE = "[^\n\x20-\x7e\xa0-\u2027\u202a-\ud7ff\ue000-\ufefe\uff00-\ufffd]"
"""Characters for which libyaml's reader or scanner may judge text differently from PyYAML's
(control characters, tabs, carriage returns, NEL and the Unicode line separators, a byte-order
mark, characters outside the Basic Multilingual Plane), as a regular expression."""

_C_UNSAFE_ASCII = re.compile("[^\n\x20-\x7e]")
"""The characters of :data:`C_UNSAFE` below U+0080: for ASCII text the same judgement, from a
pattern that compiles ~50 times faster than the whole class (~4 ms at every start)."""


@functools.lru_cache(maxsize=1)   # a constant compiled on first use (no arguments, one value), not a memo of results
def _c_unsafe_pattern() -> re.Pattern[str]:
    """:data:`C_UNSAFE` compiled (only a text with non-ASCII characters needs it)."""
    return re.compile(C_UNSAFE)


def c_unsafe(text: str) -> bool:
    """Whether ``text`` holds a character of :data:`C_UNSAFE`.

    Parameters
    ----------
    text : str
        The scenario text. [-]
    """
    if text.isascii():
        return _C_UNSAFE_ASCII.search(text) is not None
    return _c_unsafe_pattern().search(text) is not None


def _compose_c(text: str) -> tuple[yaml.Node | None, Any] | None:
    """The node tree by libyaml's composer (~50 times faster than PyYAML's), or None where
    PyYAML's must compose the text: libyaml missing, characters or nesting outside what both
    judge alike, any error (PyYAML's composer then words the message), nesting beyond
    :data:`MAX_DEPTH`. Node types, tags, values and line marks are PyYAML's classes and meaning."""
    loader_class = getattr(yaml, "CSafeLoader", None)
    if loader_class is None or c_unsafe(text) \
            or sum(text.count(c) for c in "[{-:?") > C_COMPOSE_MAX_MARKS:
        return None
    try:
        loader = loader_class(text)
        node = loader.get_single_node()
    except Exception:                     # noqa: BLE001 - any doubt: PyYAML's composer decides and words it
        return None
    if node is not None and _depth(node) > MAX_DEPTH:
        return None
    return node, loader


def _depth(root: yaml.Node) -> int:
    """Deepest node below ``root`` (itself at depth 1) as PyYAML's composer counts it: in document
    order, an anchored node's subtree where it is defined, an alias where it stands."""
    deepest, seen, stack = 0, set(), [(root, 1)]
    while stack:
        node, depth = stack.pop()
        deepest = max(deepest, depth)
        if id(node) in seen or depth > MAX_DEPTH:
            continue
        seen.add(id(node))
        if isinstance(node, yaml.SequenceNode):
            stack.extend((item, depth + 1) for item in reversed(node.value))
        elif isinstance(node, yaml.MappingNode):
            for key, value in reversed(node.value):
                stack.append((value, depth + 1))
                stack.append((key, depth + 1))
    return deepest


def _compose(text: str, label: str) -> tuple[yaml.Node | None, Any]:
    fast = _compose_c(text)
    if fast is not None:
        return fast
    try:
        loader = _LineLoader(text, label)      # the reader checks the characters here already
        return loader.get_single_node(), loader
    except yaml.MarkedYAMLError as exc:
        mark = exc.problem_mark or exc.context_mark
        line = mark.line + 1 if mark is not None else 1
        problem = clip(exc.problem or exc.context or "syntax error", 120)
        raise ScenarioError(f"{label}:{line}: not valid YAML: {problem}") from None
    except yaml.reader.ReaderError as exc:
        line = text.count("\n", 0, max(exc.position, 0)) + 1
        raise ScenarioError(f"{label}:{line}: not valid YAML: control character #x{exc.character:04x} "
                            "(only printable text, tabs and newlines are allowed)") from None
    except yaml.YAMLError as exc:
        raise ScenarioError(f"{label}:1: not valid YAML: {clip(exc, 120)}") from None
    except RecursionError:
        raise ScenarioError(f"{label}:1: nested too deeply") from None


_PLAIN_COLLECTION_TAGS = ("tag:yaml.org,2002:map", "tag:yaml.org,2002:seq")


class _Budget:
    """Counts the values built from one file and the collections being built (alias cycles)."""

    def __init__(self) -> None:
        self.nodes = 0
        self.active: set[int] = set()


def _construct(node: yaml.Node, loader: _LineLoader, label: str, loc: Loc,
               lines: dict[Loc, tuple[str, int]], budget: _Budget | None = None) -> Any:
    budget = budget if budget is not None else _Budget()
    budget.nodes += 1
    line = node.start_mark.line + 1
    if budget.nodes > MAX_NODES:
        raise ScenarioError(f"{label}:{line}: the file expands to more than {MAX_NODES} values "
                            "(aliases counted at every use)")
    if len(loc) > MAX_DEPTH:
        raise ScenarioError(f"{label}:{line}: nested deeper than {MAX_DEPTH} levels (through aliases)")
    lines[loc] = (label, line)
    if isinstance(node, yaml.MappingNode | yaml.SequenceNode):
        if node.tag not in _PLAIN_COLLECTION_TAGS:
            raise ScenarioError(f"{label}:{line}: unsupported YAML tag {clip(node.tag)!r}; "
                                "scenario files are plain data")
        if id(node) in budget.active:
            raise ScenarioError(f"{label}:{line}: recursive alias: a value contains itself")
        budget.active.add(id(node))
        try:
            return _construct_collection(node, loader, label, loc, lines, budget)
        finally:
            budget.active.discard(id(node))
    if node.tag == "tag:yaml.org,2002:int" and len(node.value.lstrip("+-").replace("_", "")) > MAX_INT_DIGITS:
        raise ScenarioError(f"{label}:{line}: {format_loc(loc) or '(top level)'}: an integer of "
                            f"{len(node.value)} digits is out of range")
    try:
        return loader.construct_object(node, deep=True)
    except yaml.constructor.ConstructorError:
        raise ScenarioError(f"{label}:{line}: unsupported YAML tag {clip(node.tag)!r}; "
                            "scenario files are plain data") from None
    except (ValueError, OverflowError) as exc:       # e.g. a malformed !!float or !!timestamp
        raise ScenarioError(f"{label}:{line}: {format_loc(loc) or '(top level)'}: cannot read "
                            f"{clip(node.value)!r} as {node.tag.rsplit(':', 1)[-1]} ({clip(exc)})") from None


def _construct_collection(node: yaml.MappingNode | yaml.SequenceNode, loader: _LineLoader, label: str, loc: Loc,
                          lines: dict[Loc, tuple[str, int]], budget: _Budget) -> Any:
    if isinstance(node, yaml.SequenceNode):
        return [_construct(item, loader, label, (*loc, i), lines, budget) for i, item in enumerate(node.value)]
    out: dict[Any, Any] = {}
    first_line: dict[Any, int] = {}
    for key_node, value_node in node.value:
        line = key_node.start_mark.line + 1
        if key_node.tag == "tag:yaml.org,2002:merge":
            raise ScenarioError(f"{label}:{line}: YAML merge keys '<<' are not supported; use `extends:`")
        key = _construct(key_node, loader, label, loc, {}, budget)
        if key is None or isinstance(key, dict | list):
            raise ScenarioError(f"{label}:{line}: mapping keys must be plain scalars, got {clip(repr(key))}")
        key = str(key)
        if key in out:
            where = format_loc((*loc, key))
            raise ScenarioError(f"{label}:{line}: {clip(where)}: duplicate key '{clip(key)}' "
                                f"(first given at line {first_line[key]})")
        first_line[key] = line
        out[key] = _construct(value_node, loader, label, (*loc, key), lines, budget)
        lines[(*loc, key)] = (label, line)
    return out


def parse_yaml_text(text: str, label: str) -> tuple[Any, dict[Loc, tuple[str, int]]]:
    """Parse YAML text into plain data and a path -> (label, line) map."""
    node, loader = _compose(text, label)
    lines: dict[Loc, tuple[str, int]] = {}
    if node is None:
        return None, lines
    return _construct(node, loader, label, (), lines), lines


# --------------------------------------------------------------------------------------------
# Files, extends, overrides
# --------------------------------------------------------------------------------------------
def read_yaml_file(path: Path, kind: str, missing_prefix: str = "") -> tuple[Any, dict[Loc, tuple[str, int]], str]:
    """Read and parse one YAML file: (data, path -> (label, line), label).

    File-level problems (missing, a directory, unreadable, not YAML) raise ScenarioError; ``kind``
    ("scenario", "sweep") names what was expected. The caller checks the shape of the data.
    """
    label = _label(path)
    if not path.exists():
        raise ScenarioError(f"{missing_prefix}{label}: file not found")
    text = read_bounded(path, f"{kind} YAML file")
    data, lines = parse_yaml_text(typing.cast(str, text), label)
    return data, lines, label


def _read_mapping(path: Path, chain: tuple[Path, ...]) -> ScenarioSource:
    prefix = f"{_label(chain[-1])}: extends: " if chain else ""
    data, lines, label = read_yaml_file(path, "scenario", prefix)
    if data is None:
        raise ScenarioError(f"{label}:1: empty file, expected a scenario mapping starting with "
                            "'schema_version: 1'")
    if not isinstance(data, dict):
        kind = "a list" if isinstance(data, list) else f"a {type(data).__name__} value"
        raise ScenarioError(f"{label}:1: expected a mapping of sections (schema_version, name, engine, ...) "
                            f"at top level, got {kind}")
    return ScenarioSource(path=path, data=data, lines=lines, inputs=(path,))


def _rebase_files(data: Any, parent_dir: Path, child_dir: Path) -> Any:
    """Rewrite relative ``file:`` values of a parent scenario so they stay valid from the child's folder."""
    if isinstance(data, dict):
        out = {}
        for key, value in data.items():
            if key == "file" and isinstance(value, str) and not os.path.isabs(value):
                out[key] = os.path.relpath(parent_dir / value, child_dir)
            else:
                out[key] = _rebase_files(value, parent_dir, child_dir)
        return out
    if isinstance(data, list):
        return [_rebase_files(v, parent_dir, child_dir) for v in data]
    return data


def deep_merge(base: Any, override: Any) -> Any:
    """Mappings merge key by key (recursively); any other value of ``override`` replaces ``base``."""
    if isinstance(base, dict) and isinstance(override, dict):
        out = dict(base)
        for key, value in override.items():
            out[key] = deep_merge(base[key], value) if key in base else value
        return out
    return copy.deepcopy(override)


def load_yaml_document(path: str | os.PathLike[str], _chain: tuple[Path, ...] = ()) -> ScenarioSource:
    """Read a scenario file and resolve its ``extends:`` chain (paths relative to each file)."""
    path = Path(path).absolute()
    if path.resolve() in [p.resolve() for p in _chain]:
        cycle = " -> ".join(_label(p) for p in (*_chain, path))
        raise ScenarioError(f"{_label(_chain[-1])}: extends: cycle {cycle}")
    source = _read_mapping(path, _chain)
    parent_ref = source.data.pop("extends", None)
    if parent_ref is None:
        return source
    line = source.lines.get(("extends",), (source.label, 1))[1]
    if not isinstance(parent_ref, str) or not parent_ref.strip():
        raise ScenarioError(f"{source.label}:{line}: extends: expected a path to another scenario file, "
                            f"got {clip(repr(parent_ref))}")
    root = (_chain[0] if _chain else path).parent
    try:
        parent_path = resolve_reference(parent_ref, path.parent, root, "extends").absolute()
    except ScenarioError as exc:
        raise ScenarioError(f"{source.label}:{line}: {exc.lines[0]}") from None
    if not parent_path.exists():
        raise ScenarioError(f"{source.label}:{line}: extends: {clip(parent_ref)}: file not found "
                            f"(looked for {clip(_label(parent_path), 200)})")
    parent = load_yaml_document(parent_path, (*_chain, path))
    parent_data = _rebase_files(parent.data, parent_path.parent, path.parent)
    merged_lines = dict(parent.lines)
    merged_lines.update({loc: where for loc, where in source.lines.items() if loc != ("extends",)})
    return ScenarioSource(path=path, data=deep_merge(parent_data, source.data), lines=merged_lines,
                          inputs=(path, *parent.inputs))


def set_value(data: dict[str, Any], loc: Loc, value: Any, label: str = SET_SOURCE) -> dict[str, Any]:
    """Return a copy of ``data`` with the value at ``loc`` replaced (missing mappings are created)."""
    data = copy.deepcopy(data)
    node: Any = data
    for depth, part in enumerate(loc[:-1]):
        nxt = loc[depth + 1]
        if isinstance(part, int):
            if not isinstance(node, list) or not -len(node) <= part < len(node):
                size = len(node) if isinstance(node, list) else 0
                raise ScenarioError(f"{label} {format_loc(loc)}: {format_loc(loc[:depth + 1])} does not exist "
                                    f"(the list has {size} entries)")
            node = node[part]
        else:
            if not isinstance(node, dict):
                raise ScenarioError(f"{label} {format_loc(loc)}: {format_loc(loc[:depth])} is not a mapping")
            if part not in node or node[part] is None:
                if isinstance(nxt, int):
                    raise ScenarioError(f"{label} {format_loc(loc)}: {format_loc(loc[:depth + 1])} is not a "
                                        "list in this scenario")
                node[part] = {}
            node = node[part]
    last = loc[-1]
    if isinstance(last, int):
        if not isinstance(node, list) or not -len(node) <= last < len(node):
            raise ScenarioError(f"{label} {format_loc(loc)}: index {last} does not exist")
    elif not isinstance(node, dict):
        raise ScenarioError(f"{label} {format_loc(loc)}: {format_loc(loc[:-1])} is not a mapping")
    node[last] = value
    return data


def _fill_variant_tags(data: dict[str, Any], loc: Loc, original: dict[str, Any]) -> dict[str, Any]:
    """Give a mapping that ``--set`` created inside a ``type``-selected section its default ``type``.

    ``--set engine.pressure.intake_pressure=0.4bar`` on a file without ``engine.pressure`` means the
    default variant (wiebe); without this the new mapping would lack its discriminator.
    """
    from drivenvh.scenario.model import Scenario

    model: Any = Scenario
    node: Any = data
    for depth, part in enumerate(loc[:-1]):
        prefix = loc[:depth + 1]
        if isinstance(part, int):
            node = node[part] if isinstance(node, list) and -len(node) <= part < len(node) else None
            model = None
        else:
            if not (isinstance(model, type) and issubclass(model, BaseModel)) or part not in model.model_fields:
                return data
            info = model.model_fields[part]
            node = node.get(part) if isinstance(node, dict) else None
            members = [m for m in _union_members(info.annotation) if _tag_of(m) is not None]
            default = info.get_default(call_default_factory=True)
            if isinstance(node, dict) and "type" not in node and len(members) > 1 and isinstance(default, BaseModel):
                if not _raw_value(original, prefix)[0]:       # only mappings --set itself created
                    node["type"] = getattr(default, "type")  # noqa: B009  (a variant model's tag field)
            tagged = {_tag_of(m): m for m in members}
            model = tagged.get(node.get("type")) if isinstance(node, dict) and tagged else _walk(model, (part,))[1]
        if node is None:
            return data
    return data


def apply_override(source: ScenarioSource, assignment: str) -> ScenarioSource:
    """Apply one ``PATH=VALUE`` (VALUE parsed as a YAML scalar or flow collection)."""
    if "=" not in assignment:
        raise ScenarioError(f"{SET_SOURCE} {assignment}: expected PATH=VALUE, e.g. "
                            "\"transmission.pairs[0].backlash=0.12 mm\"")
    path_text, value_text = assignment.split("=", 1)
    loc = parse_field_path(path_text)
    value, _ = parse_yaml_text(value_text, f"{SET_SOURCE} {path_text.strip()}") if value_text.strip() else ("", {})
    data = _fill_variant_tags(set_value(source.data, loc, value), loc, source.data)
    lines = {k: v for k, v in source.lines.items() if k[:len(loc)] != loc}
    lines[loc] = (f"{SET_SOURCE} {format_loc(loc)}", 0)
    return ScenarioSource(path=source.path, data=data, lines=lines, inputs=source.inputs)


def where(source: ScenarioSource, loc: Loc) -> str:
    """``file:line`` of the value at ``loc`` (or of its nearest given parent; ``--set PATH`` for an
    overridden one), for messages about that field."""
    return _where(source, loc)


def _where(source: ScenarioSource, loc: Loc) -> str:
    # a value given by --set at or below this location is what the error is about
    for key, (label, line) in source.lines.items():
        if line == 0 and label.startswith(SET_SOURCE) and (key[:len(loc)] == loc or loc[:len(key)] == key):
            return label
    for depth in range(len(loc), -1, -1):
        found = source.lines.get(loc[:depth])
        if found is not None:
            label, line = found
            return f"{label}:{line}" if line else label
    return source.label


_PHRASES = (
    ("Input should be ", "must be "),
    ("Value error, ", ""),
    ("Field required", "required field is missing"),
)


def _message(error: Any, source: ScenarioSource, model_cls: type[BaseModel]) -> str:
    data_loc, _ = _walk(model_cls, tuple(error["loc"]))
    kind = error["type"]
    msg = error["msg"]
    for old, new in _PHRASES:
        msg = msg.replace(old, new)
    if kind == "extra_forbidden":
        parent_loc, parent_model = _walk(model_cls, tuple(error["loc"][:-1]))
        key = data_loc[-1]
        msg = f"unknown key '{clip(key)}'"
        if parent_model is not None:
            close = difflib.get_close_matches(str(key), list(parent_model.model_fields), n=1, cutoff=0.6)
            if close:
                msg += f"; did you mean '{close[0]}'?"
            else:
                msg += f"; expected one of: {', '.join(parent_model.model_fields)}"
    elif kind == "union_tag_invalid":
        msg = msg.replace("Input tag", "type").replace("found using 'type' does not match any of the expected "
                                                       "tags:", "is not one of:")
    elif kind == "union_tag_not_found":
        msg = "missing `type:` key that selects the variant"
    present, raw = _raw_value(source.data, data_loc)
    if present and kind not in ("extra_forbidden", "missing") and not isinstance(raw, dict | list) \
            and clip(str(raw)) not in msg and str(raw) not in msg:
        msg += f" (got {clip(repr(raw))})" if not isinstance(raw, str) else f" (got {clip(raw)})"
    unit = _unit_at(model_cls, tuple(error["loc"]))
    if unit and unit != "-" and kind in _UPPER_BOUND_ERRORS and isinstance(raw, int | float) \
            and not isinstance(raw, bool):
        # the classic slip: "bore: 86" meant in mm
        msg += f"; a plain number is in {unit}: give a unit string, e.g. '{raw} <unit>'"
    path = clip(format_loc(data_loc)) or "(top level)"
    return f"{_where(source, data_loc)}: {path}: {clip(msg, 300)}"


_UPPER_BOUND_ERRORS = ("less_than", "less_than_equal")


def _check_version(source: ScenarioSource) -> None:
    from drivenvh.scenario.model import SCHEMA_VERSION

    version = source.data.get("schema_version")
    where = _where(source, ("schema_version",))
    if "schema_version" not in source.data:
        raise ScenarioError(f"{source.label}:1: schema_version: required field is missing; start the file "
                            f"with 'schema_version: {SCHEMA_VERSION}'")
    if version != SCHEMA_VERSION:
        raise ScenarioError(f"{where}: schema_version: this drivenvh reads version {SCHEMA_VERSION}, got "
                            f"{clip(repr(version))}; see docs/scenario-format.md#versions for how to migrate a file")


def validate_source(source: ScenarioSource, conversions: UnitConversions | None = None) -> Any:
    """Validate merged data into a Scenario, or raise ScenarioError with one line per problem.

    ``conversions`` is the memo of unit-string conversions to use; by default one read from (and,
    with new entries, written back to) the per-user file (:meth:`UnitConversions.on_disk`).
    """
    from drivenvh.scenario.model import Scenario

    _check_version(source)
    memo = conversions if conversions is not None else UnitConversions.on_disk()
    try:
        with converting_with(memo):
            spec = Scenario.model_validate(source.data)
    except ValidationError as exc:
        raise ScenarioError([_message(e, source, Scenario) for e in exc.errors()]) from None
    if spec.network is not None:
        from drivenvh.scenario.network import network_problems

        problems = network_problems(spec.network)
        if problems:
            raise ScenarioError([f"{_where(source, loc)}: {format_loc(loc)}: {msg}" for loc, msg in problems])
    if conversions is None:
        memo.save()
    return spec


def locate_messages(lines: typing.Iterable[str], source: ScenarioSource) -> list[str]:
    """Prefix ``file:line`` to each message that starts with a field path of ``source``.

    Run-time refusals of a network (a runner finding that a command cannot take part of a valid
    ``network`` section) say ``network.elements.rig: ...``; this gives them the line of that element
    in the file (or the ``--set`` that wrote it), like the loader's own messages.  Other messages
    (which carry their own location) pass unchanged.
    """
    out = []
    for text in lines:
        head, sep, rest = text.partition(": ")
        loc: Loc | None = None
        if sep and " " not in head and head.split(".")[0] == "network" and "network" in source.data:
            try:
                loc = parse_field_path(head)
            except ScenarioError:
                loc = None
        out.append(f"{_where(source, loc)}: {text}" if loc else text)
    return out


def load_source(path: str | os.PathLike[str], overrides: typing.Iterable[str] = ()) -> ScenarioSource:
    """Read a file (with ``extends``) and apply ``--set`` overrides; no validation yet."""
    source = load_yaml_document(path)
    for assignment in overrides:
        source = apply_override(source, assignment)
    return source


def load_scenario(path: str | os.PathLike[str], overrides: typing.Iterable[str] = ()) -> Any:
    """Load and validate a scenario file. Raises ScenarioError with file:line messages."""
    return validate_source(load_source(path, overrides))


def scenario_from_data(data: dict[str, Any], label: str = "<data>", base_dir: Path | None = None) -> Any:
    """Validate an in-memory mapping (e.g. the scenario embedded in a result file)."""
    path = (base_dir or Path.cwd()) / label if base_dir is not None else None
    source = ScenarioSource(path=path, data=copy.deepcopy(data), lines={})
    if path is None:
        source.lines[()] = (label, 0)
    return validate_source(source)
