"""Shared fixtures. The tiers: closed_form/, reference/, golden/, interface/ (docs/architecture.md)."""

import os
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(Path(__file__).resolve().parent))   # test helpers in tests/ (tablecheck)


@pytest.fixture
def write(tmp_path):
    """Write a text file into tmp_path and return its path."""

    def _write(name: str, text: str) -> Path:
        path = tmp_path / name
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(text)
        return path

    return _write


@pytest.fixture(autouse=True)
def _environment_restored():
    """Give every test the environment the session started with.

    A command run in this process stores some options in the environment for its workers
    (``--max-memory``, ``--max-time``, ``--allow-path``); without this, a later test's subprocess in
    the same process (or pytest-xdist worker) would inherit, say, a 100 MB memory limit.
    """
    saved = dict(os.environ)
    yield
    for name in [name for name in os.environ if name not in saved]:
        del os.environ[name]
    for name, value in saved.items():
        if os.environ.get(name) != value:
            os.environ[name] = value
