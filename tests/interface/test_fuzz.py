"""Fuzzed inputs (bundled scenarios, sweep files and the pressure trace mutated by a hypothesis
strategy) validate cleanly or fail cleanly, and every one that validates also runs cleanly.

Every case must exit 0 (1 for a failed simulation, with an ``error: ...`` line), or 2 with only
``error: ...`` lines, never a traceback, each validation and run in a forked child under the time
and memory caps of :mod:`fuzzing` (caps, not timing assertions). ``make fuzz`` runs the long
profile (2000 cases) and prints the counts.
"""

import pytest
from fuzzing import Case, Outcome, Tally, invoke, mutated_scenario, run_case
from hypothesis import HealthCheck, given, settings

SUITE_EXAMPLES = 20


@pytest.fixture(scope="module")
def tree(tmp_path_factory):
    return tmp_path_factory.mktemp("fuzz")          # run_case warms each bundled file once, before the forks


@settings(max_examples=SUITE_EXAMPLES, deadline=None, database=None, derandomize=True,
          suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture])
@given(case=mutated_scenario())
def test_mutated_inputs_validate_and_run_cleanly(case: Case, tree):
    tally = Tally()
    run_case(case, tree, tally)
    assert not tally.problems, tally.problems[0]
    assert tally.tracebacks == tally.unclean == tally.hangs == tally.memory == 0
    assert tally.runs == tally.ok           # every valid case was run


def test_the_caps_are_enforced(monkeypatch):
    # the harness itself: a case past the time cap is a hang, one past the memory cap a memory failure
    import time

    import fuzzing

    def slow(args):
        time.sleep(30)

    def greedy(args):
        block = bytearray(400 * 2**20)
        block[::4096] = b"x" * len(block[::4096])       # touch every page
        return Outcome("ok", 0, "")

    monkeypatch.setattr(fuzzing, "_invoke_here", slow)
    assert invoke(["validate"], timeout=0.5).status == "hang"
    monkeypatch.setattr(fuzzing, "_invoke_here", greedy)
    assert invoke(["validate"], memory_cap=100 * 2**20).status == "memory"
