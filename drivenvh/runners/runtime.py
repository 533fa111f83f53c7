"""Run-time estimates checked before a run starts: the steps of its time integration x a per-step cost.

A typo in an inertia (``1e-9 kg*m^2``) shortens the contact step a thousandfold and turns a
second's run into hours; so does ``--rpm 800:6000:10000`` or a sweep of 10^6 cases.  Before it
starts, a run counts its integration steps from physics and arithmetic (duration over the RK4
contact step ``0.35 / omega_mesh`` of the stiffest mesh, never longer than the exact kernel's, or
over ``simulation.step``, 10 us where omitted, for a tip-in), multiplies them by the runs it will
make (``--rpm`` speeds, check runs, shapers, ``--robustness`` model errors, sweep cases) and by a
measured cost per step, and refuses above the limit with the estimate and how to raise it.  The
limit is ``--max-time`` (stored in ``$DRIVENVH_MAX_TIME`` so sweep workers inherit it), else
:data:`DEFAULT_MAX_TIME_S`.

The step count assumes every mesh in contact for the whole run, the most steps a run takes apart from
one extra step per located contact event; free flight uses steps up to 8x longer, so the
estimate errs high.  The per-step costs were measured on a 2-core x86-64 machine; a faster or
slower machine scales them, which is why the limit is generous.

``engine``, ``modes``, ``design`` and ``fit`` integrate nothing over time (closed forms,
eigenproblems, fits): they are not estimated.
"""

from __future__ import annotations

import math
import os
import re
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

from drivenvh.errors import ScenarioError

if TYPE_CHECKING:
    from drivenvh.scenario.model import Scenario
    from drivenvh.solvers.system import TorsionalSystem

TIME_ENV = "DRIVENVH_MAX_TIME"
"""Environment variable holding the run-time limit in seconds (set by ``--max-time``)."""

DEFAULT_MAX_TIME_S = 600.0
"""Longest estimated run time started without ``--max-time``: 10 min. [s]"""

NOTICE_S = 10.0
"""Runs estimated to take longer than this print their estimate on stderr before they start. [s]"""

RATTLE_STEP_S = (120e-9, 45e-9)
"""Cost of one step of the rattle kernel, ``a + b n_state``, located events and their redone steps
included: ``(a, b)``, fitted to the CPU time per step of the bundled scenarios (3 to 14 states: 200 to
750 ns) on a loaded 2-core x86-64 machine. [s]"""

FORCED_STEP_FACTOR = 2.0
"""Cost of a step with the crank-angle engine forcing (``runup``, ``coupling: crank_angle``) relative to a
harmonic-table step: the forcing tables are interpolated at every stage, and a run-up's order tracking
adds about as much again. [-]"""

TIPIN_STEP_S = 5e-6
"""Cost of one time step of one tip-in run, everything of the run included (request, shaper, plant,
metrics, modal fit): the bundled tip-in scenarios measured 0.1 to 4.6 us. [s]"""

RATTLE_RUNS = 2
"""Kernel runs of one ``rattle`` speed: the run, and its twin from a perturbed start when the response
is not periodic. [-]"""

_DURATION = re.compile(r"^\s*(\d+(?:\.\d*)?(?:[eE][+-]?\d+)?|\.\d+)\s*(s|sec|min|h|d)?\s*$")
_UNIT_S = {None: 1.0, "s": 1.0, "sec": 1.0, "min": 60.0, "h": 3600.0, "d": 86400.0}


@dataclass(frozen=True)
class TimeEstimate:
    """Estimated cost of one command's run.

    Attributes
    ----------
    seconds : float
        Estimated wall time on one core. [s]
    steps : float
        Integration steps of all its runs together. [-]
    detail : str
        What the estimate is made of (runs x steps x cost per step), for the messages.
    hint : str
        What to change in the scenario to shorten the run.
    """

    seconds: float
    steps: float
    detail: str
    hint: str


def format_duration(seconds: float) -> str:
    """``75.0`` -> ``"1.2 min"``; s, min, h or d, three significant digits."""
    for unit, size in (("d", 86400.0), ("h", 3600.0), ("min", 60.0)):
        if seconds >= size:
            return f"{seconds / size:.3g} {unit}"
    return f"{seconds:.3g} s"


def parse_duration(text: str) -> float:
    """``"10min"``, ``"2 h"``, ``"90s"``, ``"600"`` (seconds) -> seconds; ScenarioError otherwise.

    Parameters
    ----------
    text : str
        A positive number with an optional unit ``s``, ``sec``, ``min``, ``h`` or ``d``.

    Returns
    -------
    float
        The duration. [s]
    """
    match = _DURATION.match(text)
    value = float(match.group(1)) * _UNIT_S[match.group(2)] if match else math.nan
    if not (math.isfinite(value) and value > 0):
        raise ScenarioError(f"--max-time {text}: expected a duration such as 10min, 2h, 90s or 600 (seconds)")
    return value


def time_limit() -> tuple[float, str]:
    """The limit [s] and where it comes from (for the message)."""
    text = os.environ.get(TIME_ENV)
    if text:
        return parse_duration(text), "--max-time"
    return DEFAULT_MAX_TIME_S, "the default"


def set_time_limit(text: str) -> None:
    """``--max-time``: check and store the limit for this process and its children."""
    os.environ[TIME_ENV] = repr(parse_duration(text))


def kernel_steps(system: TorsionalSystem, duration: float, step: float | None) -> tuple[float, float, float]:
    """Steps of one rattle-kernel run: the contact step and the step counts with every mesh in contact
    and with every mesh flying freely.

    Parameters
    ----------
    system : TorsionalSystem
        The model.
    duration : float
        Simulated time. [s]
    step : float or None
        ``simulation.step`` (None: omitted); the contact step counted is the RK4 one, the smaller
        of it (or ``RK4_MAX_STEP``) and :func:`drivenvh.solvers.contact_step`. The exact two-body
        kernel steps up to twice as long (:func:`drivenvh.solvers.method_step`), so its count errs
        high. [s]

    Returns
    -------
    tuple of float
        Contact step [s], ``duration / contact step`` [-], ``duration / free-flight step`` [-]. A run
        takes between the two counts, plus one step per located contact event and per cycle boundary.
    """
    from drivenvh.solvers import free_flight_step, method_step

    dt = method_step(system, step, "rk4_event")
    return dt, duration / dt, duration / free_flight_step(system, dt)


def rattle_step_cost(system: TorsionalSystem) -> float:
    """Estimated cost of one rattle-kernel step (:data:`RATTLE_STEP_S`). [s]

    Parameters
    ----------
    system : TorsionalSystem
        The model.
    """
    a, b = RATTLE_STEP_S
    return a + b * system.n_state


def _chain_system(spec: Scenario, base_dir: Path, speed: float) -> TorsionalSystem | None:
    """The rattle model at ``speed`` for the step count, or None where it cannot be built.

    The engine spectrum is replaced by unit harmonics up to the highest order and a large mean
    torque (the steps depend on the orders' frequencies, not on their amplitudes or the mean), so
    that no pressure model runs.  A scenario the assembly refuses, or one whose numbers break it,
    gives None: the runner then reports the problem itself.
    """
    import warnings

    import numpy as np

    from drivenvh.assembly.rattle import build_system

    top = float(getattr(spec.excitation, "max_order", 12.0))
    orders = np.arange(0.5, top + 0.25, 0.5)
    harmonics = (1e6, orders, np.ones(orders.size), np.zeros(orders.size))
    try:
        with warnings.catch_warnings(), np.errstate(all="ignore"):
            warnings.simplefilter("ignore")
            system, _ = build_system(spec, base_dir=base_dir, speed=speed, harmonics=harmonics)
    except (ScenarioError, ArithmeticError, ValueError, RuntimeError):
        return None
    return system


def _rattle_steps(spec: Scenario, base_dir: Path, speed: float) -> tuple[float, float, float] | None:
    """Contact step [s], contact-step count [-] and cost per step [s] of one run at ``speed`` (None: unknown)."""
    import warnings

    import numpy as np

    system = _chain_system(spec, base_dir, speed)
    if system is None:
        return None
    with warnings.catch_warnings(), np.errstate(all="ignore"):
        warnings.simplefilter("ignore")
        try:
            dt, steps, _ = kernel_steps(system, spec.simulation.duration, spec.simulation.step)
        except (ArithmeticError, ValueError):
            return None
    if not (math.isfinite(steps) and dt > 0):
        return None                      # the runner's own step guard names the problem
    return dt, steps, rattle_step_cost(system)


def estimate_time(command: str, spec: Scenario, options: dict[str, Any], base_dir: Path) -> TimeEstimate | None:
    """Estimated run time of a command on one core, or None for a command that integrates nothing over time.

    Parameters
    ----------
    command : str
        ``rattle``, ``threshold``, ``runup`` or ``tipin`` (others: None).
    spec : Scenario
        Validated scenario.
    options : dict
        Runner options (``speeds``, ``check``, ``compare``, ``robustness``).
    base_dir : Path
        Folder of the scenario file.

    Returns
    -------
    TimeEstimate or None
        The estimate (its ``steps`` counted with every mesh in contact); None also where the
        model cannot be built (the runner reports why).
    """
    sim = spec.simulation
    speeds = [float(s) for s in options.get("speeds") or ()]
    if command in ("rattle", "threshold", "runup"):
        count = len(speeds) or 1
        # the step shrinks with the excitation frequency: the fastest speed, for every speed
        top = max(speeds) if speeds and command != "runup" else float(spec.operating_point.speed)
        found = _rattle_steps(spec, base_dir, top)
        if found is None:
            return None
        dt, steps, cost = found
        if command == "runup" or spec.engine.coupling == "crank_angle" and command == "rattle":
            cost *= FORCED_STEP_FACTOR
        if command == "runup":
            runs, what = 1, "1 run"
        elif command == "rattle":
            runs, what = count * RATTLE_RUNS, f"{count} speed(s) x {RATTLE_RUNS} runs"
        else:
            per = 2 if options.get("check", True) else 0
            runs, what = count * per, f"{count} speed(s) x {per} check runs"
        total = runs * steps
        hint = ("check the body inertias and mesh stiffnesses (the contact step is 0.35/omega_mesh of the "
                "stiffest mesh), shorten simulation.duration" + ("" if command == "runup" else " or give fewer --rpm "
                                                                 "values"))
        return TimeEstimate(total * cost, total, f"{what} x {steps:.3g} steps at the contact step {dt:.3g} s x "
                            f"{cost * 1e9:.0f} ns per step", hint)
    if command == "tipin":
        steps = math.floor(sim.duration / sim.fixed_step) + 1
        shapers = 7 if options.get("compare") else 2
        errors = len(options.get("robustness") or ())
        # the event's runs, then one run per shaper for each --robustness model error and each --rpm speed
        runs = shapers + (errors + len(speeds)) * shapers
        total = runs * steps
        return TimeEstimate(total * TIPIN_STEP_S, total, f"{runs} run(s) x {steps:.3g} steps x "
                            f"{TIPIN_STEP_S * 1e6:.0f} us per step", "increase simulation.step, shorten "
                            "simulation.duration or give fewer --robustness/--rpm points")
    return None


def sweep_estimate(n_cases: int, per_case: TimeEstimate | None, workers: int) -> TimeEstimate | None:
    """Estimated wall time of a sweep: its cases x the base scenario's case estimate, over the workers.

    Parameters
    ----------
    n_cases : int
        Cases still to run. [-]
    per_case : TimeEstimate or None
        :func:`estimate_time` of the base scenario (None: not estimated).
    workers : int
        Cases running at once. [-]
    """
    if per_case is None:
        return None
    workers = max(1, min(workers, n_cases))
    return TimeEstimate(n_cases * per_case.seconds / workers, n_cases * per_case.steps,
                        f"{n_cases} case(s) x {format_duration(per_case.seconds)} ({per_case.detail}) / "
                        f"{workers} worker(s)", "split the sweep, use more workers (-j) or shorten each case")


def check_time(what: str, estimate: TimeEstimate | None) -> None:
    """Refuse a run whose estimate exceeds the limit (ScenarioError with the estimate and the limit).

    Parameters
    ----------
    what : str
        The command (or ``sweep NAME``) for the message.
    estimate : TimeEstimate or None
        From :func:`estimate_time` (None: nothing to check).
    """
    if estimate is None:
        return
    limit, source = time_limit()
    if estimate.seconds > limit:
        raise ScenarioError(f"{what}: would take about {format_duration(estimate.seconds)} ({estimate.detail}), "
                            f"more than the limit of {format_duration(limit)} ({source}); {estimate.hint}, "
                            "or raise the limit with --max-time DURATION (e.g. 2h)")


def notice(what: str, estimate: TimeEstimate | None) -> str | None:
    """The line a long but allowed run prints before it starts (None below :data:`NOTICE_S`).

    Parameters
    ----------
    what : str
        The command (or ``sweep NAME``) for the message.
    estimate : TimeEstimate or None
        From :func:`estimate_time`.
    """
    if estimate is None or estimate.seconds < NOTICE_S:
        return None
    limit, _ = time_limit()
    return (f"{what}: estimated {format_duration(estimate.seconds)} ({estimate.detail}); "
            f"the limit is {format_duration(limit)} (--max-time)")


def start_deadline(what: str, estimate: TimeEstimate | None) -> None:
    """Enforce the limit while the run lasts: a kernel call still running when it is reached is given up
    (:func:`drivenvh.solvers.interruptible.set_deadline`) with a ScenarioError naming the limit and the
    estimate. The estimate counts no contact events; a body much lighter than its neighbours can make
    several per step and the run many times longer than estimated.

    Parameters
    ----------
    what : str
        The command, for the message.
    estimate : TimeEstimate or None
        From :func:`estimate_time` (None: no deadline).
    """
    import time

    from drivenvh.solvers.interruptible import set_deadline

    if estimate is None:
        set_deadline(None)
        return
    limit, source = time_limit()

    def error() -> ScenarioError:
        return ScenarioError(f"{what}: stopped after {format_duration(limit)}, the limit ({source}), though "
                             f"estimated at {format_duration(estimate.seconds)} ({estimate.detail}; the estimate counts "
                             "no contact events, and a body much lighter than its neighbours chatters between its "
                             f"meshes); {estimate.hint}, or raise the limit with --max-time DURATION (e.g. 2h)")

    set_deadline(time.monotonic() + limit, error)


def stop_deadline() -> None:
    """End the deadline :func:`start_deadline` set."""
    from drivenvh.solvers.interruptible import set_deadline

    set_deadline(None)
