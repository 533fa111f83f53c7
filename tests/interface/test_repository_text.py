"""The repository speaks of the code: no issue numbers in sources, tests and docs, no paths outside it."""

import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
FOLDERS = ("drivenvh", "tests", "docs", "bench", "scenarios", "tools")
SUFFIXES = {".py", ".md", ".yaml", ".yml", ".toml", ".txt"}
# written in two parts so that this file does not match itself
ISSUE = re.compile(r"\bissue" r"\s*#?\d+", re.IGNORECASE)
OUTSIDE = re.compile(r"\.\./" r"shared\b")


def _texts():
    paths = [ROOT / "README.md"] + [p for f in FOLDERS for p in (ROOT / f).rglob("*") if p.suffix in SUFFIXES]
    for path in paths:
        if path.is_file() and ".venv" not in path.parts and "golden" not in path.parts:
            yield path, path.read_text(errors="replace")


def test_no_issue_numbers_and_no_paths_outside_the_repository():
    found = [f"{path.relative_to(ROOT)}:{text[:m.start()].count(chr(10)) + 1}: {m.group(0)}"
             for path, text in _texts() for pattern in (ISSUE, OUTSIDE) for m in pattern.finditer(text)]
    assert found == []
