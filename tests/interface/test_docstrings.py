"""Every public physics function documents each argument, with a unit in brackets (STYLE §4)."""

import importlib
import inspect
import pkgutil
import re

import pytest

import drivenvh.physics

MODULES = [importlib.import_module(m.name)
           for m in pkgutil.walk_packages(drivenvh.physics.__path__, "drivenvh.physics.")]


def public_functions():
    for module in MODULES:
        for name, obj in vars(module).items():
            if name.startswith("_") or not inspect.isfunction(obj) or obj.__module__ != module.__name__:
                continue
            yield pytest.param(obj, id=f"{module.__name__.rsplit('.', 1)[1]}.{name}")


def documented_parameters(doc: str) -> dict[str, str]:
    """Names in the numpydoc Parameters section -> their description block."""
    section = re.search(r"Parameters\n\s*-+\n(.*?)(?:\n\s*\n\s*(?:Returns|Yields|Raises|Notes|References|Examples"
                        r"|See Also)\n\s*-+|\Z)", doc, re.S)
    if not section:
        return {}
    found: dict[str, str] = {}
    current: list[str] = []
    for line in section.group(1).splitlines():
        header = re.match(r"^\s{0,8}([A-Za-z_][\w, *]*?)\s*:", line)
        if header and not line.startswith(" " * 9):
            current = [n.strip().lstrip("*") for n in header.group(1).split(",")]
            for n in current:
                found[n] = line
        else:
            for n in current:
                found[n] += "\n" + line
    return found


@pytest.mark.parametrize("func", list(public_functions()))
def test_every_argument_documented_with_unit(func):
    doc = inspect.getdoc(func) or ""
    params = [p for p in inspect.signature(func).parameters.values() if p.name not in ("self", "cls")]
    if not params:
        return
    documented = documented_parameters(doc)
    for p in params:
        assert p.name in documented, f"{func.__name__}: argument '{p.name}' is not in the docstring's Parameters"
        text = documented[p.name]
        kind = text.split(":", 1)[1].splitlines()[0] if ":" in text else ""
        if re.search(r"array|float|int|ndarray|number|scalar", kind):
            assert re.search(r"\[[^\]]*\]", text), f"{func.__name__}: numeric argument '{p.name}' has no [unit]"
        stated = re.search(r"Default(?: is)?:?\s+(-?[\w.+-]+)", text)
        if stated and p.default is not inspect.Parameter.empty and isinstance(p.default, int | float):
            assert float(stated.group(1).rstrip(".")) == float(p.default), \
                f"{func.__name__}: '{p.name}' documents default {stated.group(1)}, code has {p.default!r}"
