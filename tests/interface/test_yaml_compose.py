"""Scenario YAML read through libyaml's composer gives what PyYAML's gives: the same data, the same
line of every value, the same one-line error (drivenvh.scenario.loader._compose_c)."""

import random
from pathlib import Path

import pytest
import yaml

from drivenvh.errors import ScenarioError
from drivenvh.scenario import loader

ROOT = Path(__file__).resolve().parents[2]
TEXTS = {p.relative_to(ROOT).as_posix(): p.read_text(encoding="utf-8")
         for pattern in ("scenarios/**/*.yaml", "bench/*.yaml", "drivenvh/defaults/*.yaml", "tests/**/*.yaml")
         for p in sorted(ROOT.glob(pattern))}
# what the mutations insert: YAML's indicators, quotes, breaks, blanks, escapes, a tab, non-ASCII
PIECES = [":", ": ", "-", "- ", "[", "]", "{", "}", ",", "#", "'", '"', "\n", "  ", "?", "&a ", "*a", "!!str ",
          "|", ">", "\\", "\t", "%", "@", "`", "\u00b5", "---\n", "...", "x", "1e3", "0x1f", "~", "<<: "]


def _outcome(text, fast):
    """parse_yaml_text's result, or its error lines, with or without the libyaml composer."""
    original = loader._compose_c
    try:
        if not fast:
            loader._compose_c = lambda text: None
        return "ok", loader.parse_yaml_text(text, "f.yaml")
    except ScenarioError as exc:
        return "error", exc.lines
    finally:
        loader._compose_c = original


def _same(text):
    fast, slow = _outcome(text, True), _outcome(text, False)
    assert repr(fast) == repr(slow), text           # repr: NaN equals itself, types count
    return loader._compose_c(text) is not None


def test_the_files_of_the_repository_read_alike():
    assert len(TEXTS) > 30
    by_c = sum(_same(text) for text in TEXTS.values())
    if hasattr(yaml, "CSafeLoader"):
        assert by_c >= len(TEXTS) - 2       # libyaml composes (nearly) all of them


def test_mutated_files_read_alike():
    rng = random.Random(14)
    names = sorted(TEXTS)
    by_c = 0
    for _ in range(800):
        text = TEXTS[rng.choice(names)]
        for _ in range(rng.randint(1, 3)):
            at = rng.randrange(len(text) + 1)
            if rng.random() < 0.3:
                text = text[:at] + text[at + rng.randint(1, 8):]
            else:
                text = text[:at] + rng.choice(PIECES) + text[at:]
        by_c += _same(text)
    if hasattr(yaml, "CSafeLoader"):
        assert by_c > 200


@pytest.mark.parametrize("text", [
    "a: " + "[" * 70 + "]" * 70 + "\n",                      # too deep: PyYAML's composer words it
    "a: &x [[[[1]]]]\nb: " + "[" * 60 + "*x" + "]" * 60 + "\n",
    "a: &x " + "[" * 62 + "1" + "]" * 62 + "\nb: *x\n",
    "a: 1\n---\nb: 2\n", "a: 1\na: 2\n", "\ufeffa: 1\n", "a: \u2028b\n", "a:\tb\n", "a: b\r\nc: d\n",
    "a: " + "-" * 5000 + "\n", "", "# only a comment\n", "key: [1, 2\n", "a: !!float x\n", "a: *missing\n",
])
def test_edge_cases_read_alike(text):
    _same(text)


def test_the_ascii_check_of_unsafe_characters_is_the_whole_class():
    # the whole character class written out independently of loader.C_UNSAFE's pattern text
    safe = {0x0A, *range(0x20, 0x7F), *range(0xA0, 0x2028), *range(0x202A, 0xD800), *range(0xE000, 0xFEFF),
            *range(0xFF00, 0xFFFE)}
    for code in range(0x110000):
        assert loader.c_unsafe(chr(code)) is (code not in safe), hex(code)
    rng = random.Random(7)
    for _ in range(300):
        text = "".join(rng.choice(("a", " ", "\n", "\t", "\x7f", "\u00b5", "\ufeff", "\U0001f600", "z: 1\n"))
                       for _ in range(rng.randint(0, 12)))
        assert loader.c_unsafe(text) is any(ord(ch) not in safe for ch in text), repr(text)
