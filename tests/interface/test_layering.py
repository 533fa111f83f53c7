"""Imports point one way (docs/architecture.md): each room imports only the rooms below it, no cycles.

Every import counts, also the ones inside functions (they are cycles at run time all the same).
"""

import ast
from pathlib import Path

import pytest

PACKAGE = Path(__file__).resolve().parents[2] / "drivenvh"
MODULES = sorted(PACKAGE.rglob("*.py"))

# room -> imports it must not make (a prefix matches the module and its submodules)
FORBIDDEN = {
    "physics": ("numba", "pydantic", "yaml", "h5py", "typer", "rich", "pint", "drivenvh.scenario", "drivenvh.assembly",
                "drivenvh.solvers", "drivenvh.metrics", "drivenvh.analysis", "drivenvh.runners", "drivenvh.sweeps",
                "drivenvh.io", "drivenvh.plots", "drivenvh.cli", "drivenvh.results"),
    "scenario": ("numba", "h5py", "typer", "drivenvh.assembly", "drivenvh.solvers", "drivenvh.metrics",
                 "drivenvh.analysis", "drivenvh.runners.", "drivenvh.sweeps", "drivenvh.io", "drivenvh.plots",
                 "drivenvh.cli"),
    "solvers": ("pydantic", "yaml", "h5py", "typer", "drivenvh.scenario", "drivenvh.assembly", "drivenvh.metrics",
                "drivenvh.analysis", "drivenvh.runners", "drivenvh.sweeps", "drivenvh.io", "drivenvh.plots",
                "drivenvh.cli"),
    "assembly": ("typer", "h5py", "drivenvh.metrics", "drivenvh.analysis", "drivenvh.runners", "drivenvh.sweeps",
                 "drivenvh.plots", "drivenvh.cli"),
    "metrics": ("typer", "h5py", "drivenvh.analysis", "drivenvh.runners", "drivenvh.sweeps", "drivenvh.io",
                "drivenvh.plots", "drivenvh.cli"),
    "analysis": ("typer", "h5py", "drivenvh.metrics", "drivenvh.runners", "drivenvh.sweeps", "drivenvh.io",
                 "drivenvh.plots", "drivenvh.cli"),
    "runners": ("typer", "rich", "drivenvh.sweeps", "drivenvh.plots", "drivenvh.cli"),
    "sweeps": ("typer", "rich", "drivenvh.plots", "drivenvh.cli"),
    "io": ("typer", "rich", "drivenvh.runners", "drivenvh.plots", "drivenvh.cli"),
    "plots": ("typer", "rich", "drivenvh.runners", "drivenvh.sweeps", "drivenvh.cli"),
    "display": ("numpy", "scipy", "numba", "pydantic", "yaml", "h5py", "typer", "rich", "pint"),
}
# rooms that import nothing of drivenvh but these
ALLOWED_INSIDE = {
    "physics": ("drivenvh.physics", "drivenvh.units", "drivenvh.errors"),
    "display": ("drivenvh.display", "drivenvh.units", "drivenvh.errors"),
}


def module_name(path: Path) -> str:
    parts = list(path.relative_to(PACKAGE.parent).with_suffix("").parts)
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def imports_of(path: Path) -> set[str]:
    """Absolute module names a file imports (``from a import b`` counts ``a`` and, if a module, ``a.b``)."""
    names: set[str] = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            names.update(a.name for a in node.names)
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            names.add(node.module)
            names.update(f"{node.module}.{a.name}" for a in node.names)
    return names


def _matches(name: str, prefix: str) -> bool:
    return name == prefix.rstrip(".") or name.startswith(prefix if prefix.endswith(".") else prefix + ".")


@pytest.mark.parametrize("path", MODULES, ids=lambda p: module_name(p))
def test_room_imports_only_rooms_below(path):
    name = module_name(path)
    room = name.split(".")[1] if name.count(".") else ""
    found = imports_of(path)
    bad = sorted(i for i in found for f in FORBIDDEN.get(room, ()) if _matches(i, f))
    if room in ALLOWED_INSIDE:
        bad += sorted(i for i in found
                      if _matches(i, "drivenvh") and i != "drivenvh"     # `from drivenvh import x` counts x
                      and not any(_matches(i, a) for a in ALLOWED_INSIDE[room]))
    if room not in ("cli", "__main__"):     # the CLI is the last layer: nothing imports it
        bad += sorted(i for i in found if _matches(i, "drivenvh.cli"))
    assert not bad, f"{name} ({room}/) imports {sorted(set(bad))}"


def test_physics_prints_nothing():
    for path in (PACKAGE / "physics").rglob("*.py"):
        for node in ast.walk(ast.parse(path.read_text())):
            assert not (isinstance(node, ast.Call) and getattr(node.func, "id", None) == "print"), \
                f"{module_name(path)} prints"


def test_no_import_cycles():
    """Tarjan's strongly connected components of the module import graph: every one is a single module."""
    known = {module_name(p): p for p in MODULES}
    graph = {m: {i for i in imports_of(p) if i in known and i != m} for m, p in known.items()}
    # `from pkg import sub` also runs pkg/__init__; a package importing its own submodules is its re-export
    for m in graph:
        graph[m] = {i for i in graph[m] if not (m.startswith(i + ".") and known[i].name == "__init__.py")}
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    cycles: list[list[str]] = []

    def visit(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        on_stack.add(v)
        for w in sorted(graph[v]):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on_stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            component = []
            while True:
                w = stack.pop()
                on_stack.discard(w)
                component.append(w)
                if w == v:
                    break
            if len(component) > 1:
                cycles.append(sorted(component))

    for v in sorted(graph):
        if v not in index:
            visit(v)
    assert cycles == [], f"import cycles: {cycles}"


def test_modules_at_most_800_lines():
    """Generated code (a 'GENERATED' header) is exempt."""
    long = {module_name(p): n for p in MODULES
            if (n := len(p.read_text().splitlines())) > 800 and "GENERATED" not in p.read_text()[:400]}
    assert long == {}


def test_no_top_level_modules_but_the_base():
    """Every module sits in a room; only the base layer and the API stay at the top."""
    top = sorted(p.stem for p in PACKAGE.glob("*.py"))
    assert top == ["__init__", "__main__", "api", "cache", "errors", "results", "units"]


def test_cli_import_is_light():
    """`drivenvh --help` must not pull in the numerical stack."""
    import subprocess
    import sys

    code = ("import sys, drivenvh.cli; "
            "print(','.join(m for m in ('numpy','scipy','numba','h5py','pint') if m in sys.modules))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout.strip()
    assert out == "", f"heavy modules imported by drivenvh.cli: {out}"


def test_architecture_doc_names_every_module():
    """docs/architecture.md's room table names each module in its room's row (`name` in backticks)."""
    import re

    doc = (PACKAGE.parent / "docs" / "architecture.md").read_text()
    rows = [line.split("|") for line in doc.splitlines() if line.startswith("| `")]

    def names(cell: str) -> set[str]:
        return {w for span in re.findall(r"`([^`\n]+)`", cell) for w in re.findall(r"[A-Za-z_]\w*", span)}

    missing = []
    for path in MODULES:
        rel = path.relative_to(PACKAGE)
        if path.stem == "__init__":
            continue
        if len(rel.parts) == 1:     # base layer and API: the file name in the first cell
            found = any(f"`{path.name}`" in row[1] for row in rows)
        else:
            room = [row for row in rows if f"`{rel.parts[0]}/`" in row[1]]
            found = bool(room) and path.stem in names(room[0][2])
        if not found:
            missing.append(str(rel))
    assert missing == [], f"modules not in the room table of docs/architecture.md: {missing}"
