"""The embedded scenario's YAML text is PyYAML's ``safe_dump`` output byte for byte, whichever emitter
writes it (drivenvh.io.yaml_text)."""

import random
from pathlib import Path

import pytest
import yaml

from drivenvh.errors import ScenarioError
from drivenvh.io import yaml_text
from drivenvh.io.yaml_text import safe_dump_text
from drivenvh.scenario.loader import load_source, validate_source

ROOT = Path(__file__).resolve().parents[2]
HAS_LIBYAML = hasattr(yaml, "CSafeDumper")

# text the two emitters treat differently, or that YAML must quote
SPECIALS = ["true", "no", "null", "~", "1e5", "-", "- a", ": ", "#", "a #b", "'", '"', "&a", "*a", "|", ">",
            "---", "...", "1:20", "On", "08", "", " x", "x ", "a\nb", "a\n", "\n", "\t", "\u00b5m", "a\u2028b",
            yaml_text.SPLICE_MARK + "0"]
WORDS = "a b cd the of mesh torque N*m rpm 1.5 (see docs/x.md) x-y 12% R1: = 0.05 ' \" # - ? , [a] {b} ~ @ ! & * " \
        "| > % -- : a:b \u00b5 \u2014".split(" ")
ALPHABET = [chr(c) for c in range(0x20, 0x7F)] + list("\n\t\u00b5\u2014\u00e9\x85\u2028")


def _text(rng, longest):
    pick = rng.random()
    if pick < 0.25:
        return rng.choice(SPECIALS)
    if pick < 0.6:
        return " ".join(rng.choice(WORDS) for _ in range(rng.randint(1, longest // 3 + 1))) + \
            rng.choice(["", "\n", " ", "."])
    return "".join(rng.choice(ALPHABET) for _ in range(rng.randint(0, longest)))


def _value(rng, depth, longest):
    pick = rng.random()
    if depth > 3 or pick < 0.4:
        return rng.choice([lambda: _text(rng, longest), lambda: rng.random() * 10.0 ** rng.randint(-12, 12),
                           lambda: rng.randint(-10**6, 10**6), lambda: None, lambda: rng.random() < 0.5])()
    if pick < 0.7:
        return {_text(rng, 12): _value(rng, depth + 1, longest) for _ in range(rng.randint(0, 4))}
    return [_value(rng, depth + 1, longest) for _ in range(rng.randint(0, 4))]


def _document(rng):
    keys = ["name", "description", "engine", "a", "On", "x y", _text(rng, 10)]
    return {rng.choice(keys): _text(rng, 300) if rng.random() < 0.4 else _value(rng, 0, rng.choice([12, 40]))
            for _ in range(rng.randint(1, 8))}


def test_random_documents_give_pyyaml_bytes():
    rng = random.Random(14)
    by_c = 0
    for _ in range(1500):
        document = _document(rng)
        assert safe_dump_text(document) == yaml.safe_dump(document, sort_keys=False), repr(document)
        by_c += yaml_text._c_text(document) is not None
    if HAS_LIBYAML:
        assert by_c > 300           # the C emitter did write a good share of them


def _scenarios():
    files = sorted([*ROOT.glob("scenarios/**/*.yaml"), *ROOT.glob("bench/*.yaml"), *ROOT.glob("drivenvh/defaults/*.yaml")])
    specs = {}
    for path in files:
        try:
            specs[path.relative_to(ROOT).as_posix()] = validate_source(load_source(path, []))
        except ScenarioError:
            continue                # a sweep file or a variant that needs options
    return specs


def test_every_shipped_scenario_gives_pyyaml_bytes_by_the_c_emitter():
    specs = _scenarios()
    assert {"bench/r1.yaml", "bench/t1.yaml", "scenarios/engine-i4-gasoline.yaml"} <= set(specs)
    for name, spec in specs.items():
        data = spec.model_dump(mode="json")
        assert safe_dump_text(data) == yaml.safe_dump(data, sort_keys=False), name
        if HAS_LIBYAML:
            assert yaml_text._c_text(data) is not None, name


@pytest.mark.parametrize("data", [{"description": "x" * 200}, {"a": {"b": "x " * 60}}, {"": 1}, {"a": [1, "\u00b5"]},
                                  {"a": yaml_text.SPLICE_MARK + "0"}, {"a": b"bytes"}, {1: "int key"}])
def test_what_the_c_emitter_must_not_write_alone(data):
    assert safe_dump_text(data) == yaml.safe_dump(data, sort_keys=False)
