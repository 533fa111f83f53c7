"""Runner and assembly signatures name what they take: the scenario and the system are typed, never Any.

mypy (`make typecheck`) checks the bodies against these annotations; this test makes sure the
annotations are there at all (an unannotated or ``Any`` parameter would switch the checking off).
"""

import ast
from pathlib import Path

import pytest

PACKAGE = Path(__file__).resolve().parents[2] / "drivenvh"
ROOMS = ("runners", "assembly")
# parameter name -> the annotation it must have
TYPED = {"spec": "Scenario", "system": "TorsionalSystem", "info": "ChainInfo"}
FILES = sorted(p for room in ROOMS for p in (PACKAGE / room).glob("*.py"))


@pytest.mark.parametrize("path", FILES, ids=lambda p: f"{p.parent.name}/{p.name}")
def test_scenario_and_system_parameters_are_typed(path):
    bad = []
    for node in ast.walk(ast.parse(path.read_text())):
        if not isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef):
            continue
        args = node.args.posonlyargs + node.args.args + node.args.kwonlyargs
        for arg in args:
            if arg.arg in TYPED:
                shown = ast.unparse(arg.annotation) if arg.annotation is not None else "(none)"
                if shown.strip("'\"") != TYPED[arg.arg]:
                    bad.append(f"{node.name}({arg.arg}: {shown}) at line {node.lineno}")
    assert not bad, f"{path.name}: expected {TYPED}: {bad}"
