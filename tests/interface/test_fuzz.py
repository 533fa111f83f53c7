"""Fuzzed scenarios (bundled ones mutated by a hypothesis strategy) validate cleanly or fail cleanly.

Every case must exit 0, or 2 with only ``error: ...`` lines, never a traceback, within the time
and memory caps of :mod:`fuzzing` (a cap, not a timing assertion). ``make fuzz`` runs the long
profile (2000 cases, runners included) and prints the counts.
"""

from fuzzing import Tally, mutated_scenario, run_case
from hypothesis import HealthCheck, given, settings

SUITE_EXAMPLES = 50


@settings(max_examples=SUITE_EXAMPLES, deadline=None, database=None, derandomize=True,
          suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture])
@given(case=mutated_scenario())
def test_mutated_scenarios_fail_cleanly(case, tmp_path):
    name, text, _ = case
    tally = Tally()
    run_case(name, text, [], tmp_path, tally, run=False)
    assert not tally.problems, tally.problems[0]
    assert tally.tracebacks == 0 and tally.hangs == 0
