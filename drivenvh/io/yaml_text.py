"""YAML text of plain data (the scenario embedded in result files): PyYAML's ``safe_dump`` output,
written mostly by libyaml's C emitter, byte for byte the same.

PyYAML's pure-Python emitter takes ~4 ms for a resolved scenario (~300 fields), libyaml's ~1 ms.
Both choose the same scalar styles and layout for printable ASCII text without leading or
trailing blanks, and neither folds a line before it has passed 80 columns; they fold long lines
at different places and differ in corner cases of other text (empty keys, non-ASCII, line
breaks). A result file's embedded scenario and its SHA-256 must not depend on whether libyaml is
installed, so the C emitter writes the document only when every string in it is such text
(non-empty keys) and none of its lines reaches :data:`C_SAFE_WIDTH` columns. A top-level value
that is a string outside those bounds (a scenario's multi-line ``description``) is written by the
Python emitter on its own, as the one-key document ``{key: value}``, and spliced in: at the top
level a mapping value's text depends only on its key and value. Anything else, or a missing
libyaml, makes the Python emitter write the whole document.
"""

from __future__ import annotations

from typing import Any

C_SAFE_WIDTH = 72
"""Every line the C emitter writes must be shorter than this, below the 80 columns from which both
emitters fold. [characters]"""

SPLICE_MARK = "drivenvh-yaml-splice-"
"""Prefix of the plain placeholder a spliced top-level value takes in the C emitter's document."""

_PRINTABLE = frozenset(chr(c) for c in range(0x20, 0x7F))


def _plain_text(value: str) -> bool:
    return value == value.strip(" ") and _PRINTABLE.issuperset(value) and SPLICE_MARK not in value


def _c_safe(data: Any) -> bool:
    """Whether every string in ``data`` (nested dicts, lists, scalars) is :func:`_plain_text`,
    every key a non-empty one, and every other leaf None, a boolean or a number."""
    stack = [data]
    while stack:
        item = stack.pop()
        if isinstance(item, str):
            if not _plain_text(item):
                return False
        elif isinstance(item, dict):
            for key, value in item.items():
                if not isinstance(key, str) or not key or not _plain_text(key):
                    return False
                stack.append(value)
        elif isinstance(item, list | tuple):
            stack.extend(item)
        elif not (item is None or isinstance(item, bool | int | float)):
            return False
    return True


def _c_text(data: dict[str, Any]) -> str | None:
    """The document by the C emitter, with long or unusual top-level strings spliced in from the
    Python emitter, or None where the C emitter cannot be trusted to give PyYAML's bytes."""
    import yaml

    dumper = getattr(yaml, "CSafeDumper", None)
    if dumper is None:
        return None
    shown: dict[str, Any] = {}
    spliced: dict[str, str] = {}
    for key, value in data.items():
        if not isinstance(key, str) or not key or not _plain_text(key):
            return None
        if isinstance(value, str) and (not _plain_text(value) or len(key) + len(value) + 2 >= C_SAFE_WIDTH):
            spliced[f"{SPLICE_MARK}{len(spliced)}"] = key
            shown[key] = f"{SPLICE_MARK}{len(spliced) - 1}"
        elif _c_safe(value):
            shown[key] = value
        else:
            return None
    lines = yaml.dump(shown, Dumper=dumper, sort_keys=False).splitlines(keepends=True)
    if any(len(line) >= C_SAFE_WIDTH for line in lines):
        return None
    for i, line in enumerate(lines):
        mark = line.rstrip("\n").rpartition(": ")[2]
        if line[:1] not in " -" and mark in spliced:
            key = spliced.pop(mark)
            lines[i] = yaml.safe_dump({key: data[key]}, sort_keys=False)
    return None if spliced else "".join(lines)


def safe_dump_text(data: Any) -> str:
    """``yaml.safe_dump(data, sort_keys=False)``, byte for byte, mostly by libyaml's emitter.

    Parameters
    ----------
    data : Any
        Plain data: dicts with string keys, lists, strings, numbers, booleans and None (a
        ``model_dump(mode="json")``). [-]

    Returns
    -------
    str
        The YAML document. [-]
    """
    import yaml

    text = _c_text(data) if isinstance(data, dict) and data else None
    return yaml.safe_dump(data, sort_keys=False) if text is None else text
