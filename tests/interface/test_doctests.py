"""The numpydoc ``Examples`` of every module run as doctests (an example that rots fails here)."""

import doctest
import importlib
import pkgutil

import numpy as np
import pytest

import drivenvh

MODULES = sorted(m.name for m in pkgutil.walk_packages(drivenvh.__path__, "drivenvh.")
                 if not m.name.startswith(("drivenvh.cli", "drivenvh.__main__")) and "._rattle_aot" not in m.name)


@pytest.mark.parametrize("name", MODULES)
def test_examples_run(name):
    module = importlib.import_module(name)
    finder = doctest.DocTestFinder(exclude_empty=True)
    runner = doctest.DocTestRunner(optionflags=doctest.ELLIPSIS | doctest.NORMALIZE_WHITESPACE)
    tests = [t for t in finder.find(module, name, globs={**vars(module), "np": np}) if t.examples]
    with np.printoptions(legacy="1.25"):
        for test in tests:
            runner.run(test)
    result = runner.summarize(verbose=False)
    assert result.failed == 0, f"{name}: {result.failed} of {result.attempted} doctest examples failed"
