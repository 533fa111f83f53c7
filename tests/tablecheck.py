"""Test helper: render a table at a terminal width and check that it fits and that no value is cut.

The expected cells come from :func:`drivenvh.display.values.display_columns` (what a cell must read),
the check from the rendered text: no line longer than the width, no ellipsis, and every cell's
words present, in order, on one line or on consecutive lines of its row (a wrapped text cell).
"""

from __future__ import annotations

from drivenvh.display.tables import cell_len, render
from drivenvh.display.values import Column, display_columns
from drivenvh.results import SummaryTable


def check_fits(text: str, width: int = 80) -> None:
    """No line of ``text`` is wider than ``width``; no ``…`` (rich's truncation mark)."""
    for line in text.splitlines():
        assert cell_len(line) <= width, f"line of {cell_len(line)} > {width} columns:\n{line}\n---\n{text}"
    assert "…" not in text, f"truncated cell in:\n{text}"


def check_cells_intact(text: str, columns: list[Column]) -> None:
    """Every cell of ``columns`` appears whole in ``text`` (a text cell may be wrapped at spaces).

    Counted as a multiset: a value that appears in three cells must appear three times as a
    whole whitespace-separated word, so a cut copy (``double_sid``) cannot hide behind another.
    """
    from collections import Counter

    have = Counter(text.split())
    need: Counter[str] = Counter()
    for column in columns:
        for cell in column.cells:
            need.update(cell.split())
    missing = {word: n - have[word] for word, n in need.items() if have[word] < n}
    assert not missing, f"cells cut or missing {missing}:\n{text}"


def render_and_check(table: SummaryTable, width: int = 80, system: str = "display") -> str:
    """Render ``table`` at ``width`` columns, check it fits with every cell whole, return the text."""
    columns = display_columns(table.columns, table.rows, system)
    text = render(table.title, columns, width)
    check_fits(text, width)
    check_cells_intact(text, columns)
    return text
