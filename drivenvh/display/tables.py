"""Plain-text tables that fit a terminal width without cutting a value.

A value is never truncated. To fit ``width`` columns the layout tries, in this order:

1. the natural layout (every header on one line);
2. headers wrapped at spaces, ``_``, ``.``, ``/`` and ``-`` (the unit on its own line);
3. long headers replaced by a letter, spelt out in a legend under the table (``A: impacts/firing
   [1/cycle]``), as many as needed, those that save most first;
4. a table of at most three rows is transposed (one row per quantity);
5. the columns are split into several blocks, each repeating the key column(s) (the first one,
   and the second one when the first repeats values, e.g. ``rpm`` and ``pair``);
6. a text cell longer than the whole width is wrapped at spaces (never cut).

``width=None`` (the CLI's ``--wide``) prints the natural layout. :func:`terminal_width` gives the
default: ``COLUMNS`` when set (also for piped output), else the terminal's width, else 80.
"""

from __future__ import annotations

import os
import shutil
import sys
import unicodedata
from collections.abc import Sequence
from dataclasses import dataclass, replace
from typing import Any

from drivenvh.display.values import Column

GAP = 2                 # spaces between columns
DEFAULT_WIDTH = 80      # piped output without COLUMNS
TRANSPOSE_MAX_ROWS = 3  # tables this short are transposed before they are split
BREAK_AFTER = "_./-"    # a long header word may break after these characters (before a letter)
WRAP_TEXT_ABOVE = 24    # a text cell longer than this may wrap at spaces (descriptions, messages)
MIN_SAVING = 4          # a header is replaced by a legend letter only if that saves this many columns


def terminal_width(wide: bool = False) -> int | None:
    """Width to fit tables into: None for ``--wide``; ``COLUMNS``; the terminal; else 80."""
    if wide:
        return None
    env = os.environ.get("COLUMNS", "")
    if env.strip().isdigit() and int(env) > 0:
        return int(env)
    if sys.stdout.isatty():
        return shutil.get_terminal_size((DEFAULT_WIDTH, 24)).columns
    return DEFAULT_WIDTH


def cell_len(text: str) -> int:
    """Terminal columns taken by ``text`` (East Asian wide characters count 2, combining marks 0)."""
    n = 0
    for ch in text:
        if unicodedata.combining(ch):
            continue
        n += 2 if unicodedata.east_asian_width(ch) in ("W", "F") else 1
    return n


def _pieces(text: str) -> list[tuple[str, bool]]:
    """Unbreakable pieces of ``text`` and whether a space precedes each."""
    out: list[tuple[str, bool]] = []
    for w, word in enumerate(text.split()):
        start = 0
        for i, ch in enumerate(word):
            if ch in BREAK_AFTER and i < len(word) - 1 and word[i + 1].isalpha():   # never inside 0.9x
                out.append((word[start:i + 1], w > 0 and start == 0))
                start = i + 1
        out.append((word[start:], w > 0 and start == 0))
    return out


def min_wrap_width(text: str, breakable: bool = True) -> int:
    """The narrowest width ``text`` wraps into without cutting a piece."""
    if not breakable or not text.strip():
        return cell_len(text)
    return max(cell_len(p) for p, _ in _pieces(text))


def wrap(text: str, width: int) -> list[str]:
    """Wrap ``text`` into lines of at most ``width`` columns, breaking only between pieces."""
    if cell_len(text) <= width or not text.strip():
        return [text]
    lines: list[str] = []
    line = ""
    for piece, space in _pieces(text):
        candidate = f"{line} {piece}" if (line and space) else line + piece
        if line and cell_len(candidate) > width:
            lines.append(line)
            line = piece
        else:
            line = candidate
    lines.append(line)
    return lines


@dataclass(frozen=True)
class _Col:
    column: Column
    key: str = ""            # legend letter when the header is abbreviated

    @property
    def header(self) -> str:
        return self.key or self.column.name

    @property
    def unit_line(self) -> str:
        return f"[{self.column.unit}]" if self.column.unit and not self.key else ""

    def cells_width(self) -> int:
        """Narrowest width without cutting: a text cell longer than WRAP_TEXT_ABOVE may wrap at spaces."""
        widths = []
        for c in self.column.cells:
            n = cell_len(c)
            if not self.column.numeric and n > WRAP_TEXT_ABOVE:
                n = max(WRAP_TEXT_ABOVE, min_wrap_width(c))
            widths.append(n)
        return max(widths, default=0)

    def full_cells(self) -> int:
        return max((cell_len(c) for c in self.column.cells), default=0)

    def natural(self) -> int:
        return max(self.full_cells(), cell_len(self.header), cell_len(self.unit_line))

    def minimum(self) -> int:
        return max(self.cells_width(), min_wrap_width(self.header), cell_len(self.unit_line))


def _total(widths: Sequence[int]) -> int:
    return sum(widths) + GAP * max(len(widths) - 1, 0)


def _widths(cols: Sequence[_Col], width: int | None) -> list[int] | None:
    """Column widths fitting ``width`` (natural if possible, else widened minima), or None."""
    natural = [c.natural() for c in cols]
    if width is None or _total(natural) <= width:
        return natural
    widths = [c.minimum() for c in cols]
    if _total(widths) > width:
        return None
    spare = width - _total(widths)
    # widen the columns that need least to get their header onto one line first
    for k in sorted(range(len(cols)), key=lambda k: natural[k] - widths[k]):
        need = natural[k] - widths[k]
        if 0 < need <= spare:
            widths[k] += need
            spare -= need
    for k in range(len(cols)):                 # what is left widens wrapped text columns
        if spare and not cols[k].column.numeric and widths[k] < natural[k]:
            grow = min(spare, natural[k] - widths[k])
            widths[k] += grow
            spare -= grow
    return widths


_KEYS = [chr(c) for c in range(ord("A"), ord("Z") + 1)]


def _abbreviate(cols: list[_Col], width: int, n_key: int = 1) -> tuple[list[_Col], list[int]] | None:
    """Replace the headers that cost most width by legend letters (in column order) until the table fits.

    Key columns keep their names; a header is abbreviated only when that saves at least
    ``MIN_SAVING`` columns (else splitting the table reads better than a legend).
    """
    saving = {k: cols[k].minimum() - max(cols[k].cells_width(), 1) for k in range(n_key, len(cols))}
    order = [k for k in sorted(saving, key=lambda k: -saving[k]) if saving[k] >= MIN_SAVING][:len(_KEYS)]
    chosen: set[int] = set()
    for k in order:
        chosen.add(k)
        letters = iter(_KEYS)
        trial = [replace(c, key=next(letters)) if i in chosen else c for i, c in enumerate(cols)]
        widths = _widths(trial, width)
        if widths is not None:
            return trial, widths
    return None


def _legend(cols: Sequence[_Col], width: int | None) -> list[str]:
    lines = []
    for c in cols:
        if c.key:
            unit = f" [{c.column.unit}]" if c.column.unit else ""
            text = f"{c.key}: {c.column.name}{unit}"
            lines.extend(wrap(text, width) if width else [text])
    return lines


def _render_block(title: str, cols: Sequence[_Col], widths: Sequence[int], width: int | None,
                  rule_char: str) -> list[str]:
    lines = wrap(title, width) if (title and width) else ([title] if title else [])
    headers = [wrap(c.header, w) for c, w in zip(cols, widths, strict=True)]
    n_name = max((len(h) for h in headers), default=0)
    has_unit = any(c.unit_line for c in cols)
    for i in range(n_name + (1 if has_unit else 0)):
        parts = []
        for c, w, h in zip(cols, widths, headers, strict=True):
            if i < n_name:
                offset = n_name - len(h)                  # names sit on the unit line
                text = h[i - offset] if i >= offset else ""
            else:
                text = c.unit_line
            parts.append(_align(text, w, c.column.numeric))
        lines.append(_join(parts))
    lines.append(_join([rule_char * w for w in widths]))
    n_rows = max((len(c.column.cells) for c in cols), default=0)
    for r in range(n_rows):
        wrapped = [wrap(c.column.cells[r], w) if not c.column.numeric else [c.column.cells[r]]
                   for c, w in zip(cols, widths, strict=True)]
        for i in range(max(len(x) for x in wrapped)):
            lines.append(_join([_align(x[i] if i < len(x) else "", w, c.column.numeric)
                                for c, w, x in zip(cols, widths, wrapped, strict=True)]))
    lines.extend(_legend(cols, width))
    return lines


def _align(text: str, width: int, right: bool) -> str:
    pad = " " * max(width - cell_len(text), 0)
    return pad + text if right else text + pad


def _join(parts: Sequence[str]) -> str:
    return (" " * GAP).join(parts).rstrip()


def _transpose(columns: Sequence[Column]) -> list[Column]:
    """One row per original column: quantity (with unit), then one column per original row."""
    key = columns[0]
    names = [f"{c.name} [{c.unit}]" if c.unit else c.name for c in columns[1:]]
    out = [Column(f"{key.name} [{key.unit}]" if key.unit else key.name, "", names, False)]
    for r, label in enumerate(key.cells):
        cells = [c.cells[r] if r < len(c.cells) else "" for c in columns[1:]]
        out.append(Column(label, "", cells, True))     # right-aligned: mostly numbers
    return out


def _key_columns(columns: Sequence[Column]) -> int:
    """1, or 2 when the first column repeats values (``rpm`` of a map, with ``pair`` next)."""
    if len(columns) > 2 and len(set(columns[0].cells)) < len(columns[0].cells):
        return 2
    return 1


def _fit(title: str, columns: Sequence[Column], width: int | None, rule_char: str,
         allow_transpose: bool = True) -> list[str] | None:
    cols = [_Col(c) for c in columns]
    widths = _widths(cols, width)
    if widths is not None:
        return _render_block(title, cols, widths, width, rule_char)
    assert width is not None
    fitted = _abbreviate(cols, width, _key_columns(columns))
    if fitted is not None:
        return _render_block(title, fitted[0], fitted[1], width, rule_char)
    n_rows = max((len(c.cells) for c in columns), default=0)
    if allow_transpose and 0 < n_rows <= TRANSPOSE_MAX_ROWS and len(columns) > 2:
        return _fit(title, _transpose(columns), width, rule_char, allow_transpose=False)
    return None


def _split(title: str, columns: Sequence[Column], width: int, rule_char: str) -> list[str]:
    """Blocks of columns, each repeating the key columns; wrap text cells as the last resort."""
    n_key = _key_columns(columns)
    keys, rest = list(columns[:n_key]), list(columns[n_key:])
    blocks: list[list[Column]] = []
    current: list[Column] = []
    for column in rest:
        if current and _fit("", keys + current + [column], width, rule_char, allow_transpose=False) is None:
            blocks.append(current)
            current = []
        current.append(column)
    if current:
        blocks.append(current)
    # as many blocks as the greedy packing needs, but with their columns shared out evenly
    n = len(blocks)
    if n > 1:
        size = -(-len(rest) // n)
        even = [rest[i:i + size] for i in range(0, len(rest), size)]
        if len(even) == n and all(_fit("", keys + b, width, rule_char, allow_transpose=False) is not None
                                  for b in even):
            blocks = even
    lines: list[str] = []
    for b, block in enumerate(blocks):
        part = f"{title} ({b + 1}/{len(blocks)})" if len(blocks) > 1 else title
        if b:
            lines.append("")
        fitted = _fit(part, keys + block, width, rule_char, allow_transpose=False)
        if fitted is None:       # one column wider than the screen: wrap its text, never cut
            cols = [_Col(c) for c in keys + block]
            widths = [min(c.natural(), max(c.minimum() if c.column.numeric else min_wrap_width(
                " ".join(c.column.cells)), width - _total([x.natural() for x in cols[:n_key]]) - GAP))
                for c in cols]
            widths[:n_key] = [c.natural() for c in cols[:n_key]]
            fitted = _render_block(part, cols, widths, width, rule_char)
        lines.extend(fitted)
    return lines


def render(title: str, columns: Sequence[Column], width: int | None = DEFAULT_WIDTH, unicode: bool = True) -> str:
    """The table as text, at most ``width`` columns wide (``None``: natural width). No value is cut."""
    rule_char = "─" if unicode else "-"
    if not columns:
        return title
    lines = _fit(title, columns, width, rule_char)
    if lines is None:
        assert width is not None
        lines = _split(title, columns, width, rule_char)
    return "\n".join(lines)


def format_tables(tables: Sequence[Any], width: int | None = DEFAULT_WIDTH, system: str = "display",
                  unicode: bool = True) -> str:
    """Summary tables (``title``, ``columns`` of (name, SI unit), ``rows``) as text, in display units."""
    from drivenvh.display.values import display_columns, pretty_units

    blocks = []
    for table in tables:
        columns = display_columns(table.columns, table.rows, system, pretty=unicode)
        # a column without a single value (checks that were not run, no failure message) says nothing
        columns = [c for c in columns if any(cell.strip() for cell in c.cells)] or columns
        blocks.append(render(pretty_units(table.title) if unicode else table.title, columns, width, unicode))
    return "\n\n".join(blocks)


def print_tables(tables: Sequence[Any], *, wide: bool = False, system: str = "display", file: Any = None) -> None:
    """Print summary tables on ``file`` (stdout): fitted to :func:`terminal_width`, display units.

    The pretty unit labels (µm, °C, N·m) and the box rule are used when the stream can encode
    them, ASCII (um, degC, N*m, ``-``) otherwise.
    """
    stream = file if file is not None else sys.stdout
    encoding = getattr(stream, "encoding", None) or "ascii"
    try:
        "µ°·²─".encode(encoding)
        unicode = True
    except (UnicodeEncodeError, LookupError):
        unicode = False
    text = format_tables(tables, terminal_width(wide), system, unicode)
    if text:
        print(text, file=stream)
