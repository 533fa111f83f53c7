"""Memory limits checked before a run allocates: an estimate of what its series and tables need.

The estimate is deliberately simple (samples x channels x 8 bytes x copies) and errs high; it
exists to refuse a typo (``output_step: 1e-9 s``, ``--rpm 800:6000:100000``) with the number in the
message instead of a swap storm or the out-of-memory killer. The limit is ``--max-memory`` (stored
in ``$DRIVENVH_MAX_MEMORY`` so sweep workers inherit it), else half of the machine's memory.

Nothing here imports numpy.
"""

from __future__ import annotations

import math
import os
import re
from typing import TYPE_CHECKING, Any

from drivenvh.errors import ScenarioError

if TYPE_CHECKING:
    from drivenvh.scenario.model import Scenario

MEMORY_ENV = "DRIVENVH_MAX_MEMORY"
"""Environment variable holding the memory limit in bytes (set by ``--max-memory``)."""

DEFAULT_FRACTION = 0.5
"""Share of the machine's physical memory a run may plan to use when no limit is given. [-]"""

COPIES = 3
"""Live copies of a series during a run: solver output, result datasets, HDF5 write buffer. [-]"""

SWEEP_BYTES_PER_CASE = 4400
"""Memory the sweep parent keeps per finished case (its record: metrics and message), measured. [byte]"""

TABLE_VALUE_BYTES = 100
"""Memory of one value of a summary table: the float, its row list, its JSON in the result file. [byte]"""

DESIGN_EVALUATIONS = 1 + 11**2 + 60
"""Evaluations of one ``design`` search at most: start, 11 x 11 grid, 60 Nelder-Mead steps. [-]"""

LARGE_SWEEP = 100_000
"""Sweeps with more cases than this print their estimated cost before they start. [-]"""

_SIZE = re.compile(r"^\s*(\d+(?:\.\d*)?|\.\d+)\s*([kKmMgGtT]?)(i?)[bB]?\s*$")


def format_bytes(n: float) -> str:
    """``1.5e9`` -> ``"1.5 GB"`` (decimal units)."""
    for unit, size in (("TB", 1e12), ("GB", 1e9), ("MB", 1e6), ("kB", 1e3)):
        if n >= size:
            return f"{n / size:.3g} {unit}"
    return f"{n:.0f} B"


def parse_size(text: str) -> int:
    """``"8GB"``, ``"512 MiB"``, ``"2e9"`` -> bytes; ScenarioError otherwise."""
    match = _SIZE.match(text)
    if match is None:
        try:
            value = float(text)
        except ValueError:
            value = math.nan
        if not (math.isfinite(value) and value > 0):
            raise ScenarioError(f"--max-memory {text}: expected a size such as 8GB, 512MiB or 2e9 (bytes)") from None
        return int(value)
    number, prefix, binary = match.groups()
    base = 1024 if binary else 1000
    power = " kmgt".index(prefix.lower()) if prefix else 0
    size = int(float(number) * base**power)
    if size <= 0:
        raise ScenarioError(f"--max-memory {text}: must be greater than 0")
    return size


def machine_memory() -> int | None:
    """Physical memory of the machine [byte], or None where unknown."""
    try:
        return int(os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES"))
    except (ValueError, OSError, AttributeError):
        return None


def memory_limit() -> tuple[int | None, str]:
    """The limit [byte] and where it comes from (for the message)."""
    text = os.environ.get(MEMORY_ENV)
    if text:
        return parse_size(text), "--max-memory"
    total = machine_memory()
    if total is None:
        return None, "unknown machine memory"
    return int(DEFAULT_FRACTION * total), f"{DEFAULT_FRACTION:.0%} of the machine's {format_bytes(total)}"


def set_memory_limit(text: str) -> None:
    """``--max-memory``: check and store the limit for this process and its children."""
    os.environ[MEMORY_ENV] = str(parse_size(text))


def _chain(spec: Scenario) -> tuple[int, int]:
    """(degrees of freedom, gear meshes) of a scenario's torsional model, counted high."""
    pairs = len(spec.transmission.pairs) if getattr(spec, "transmission", None) is not None else 0
    network = getattr(spec, "network", None)
    if network is not None:
        return len(network.bodies) + len(network.elements), max(pairs, len(network.elements))
    return 5 + pairs, pairs                  # crank, flywheel(s), input shaft, load, wheels


def _count(options: dict[str, Any], name: str) -> int:
    return len(options.get(name) or ())


def estimate_run(command: str, spec: Scenario, options: dict[str, Any]) -> tuple[float, str, str]:
    """Estimated peak memory of one run [byte], what it is made of, and what to change.

    Every multiplier of a run is counted: the samples of its series (duration, output step,
    crank resolution), the ``--rpm`` speeds, the ``--robustness`` model errors of ``tipin``, the
    model errors of a ``design`` band, the Campbell speeds of ``modes``; a table value costs
    :data:`TABLE_VALUE_BYTES`.

    Parameters
    ----------
    command : str
        ``engine``, ``rattle``, ``threshold``, ``tipin``, ``modes``, ``runup`` or ``design`` (others: 0).
    spec : Scenario
        Validated scenario.
    options : dict
        Runner options (``speeds``, ``compare``, ``robustness``, ``errors``, ``kinds``).
    """
    sim = spec.simulation
    n_speeds = _count(options, "speeds")
    speeds = n_speeds or 1
    if command in ("rattle", "threshold"):
        dofs, pairs = _chain(spec)
        channels = 2 * dofs + pairs + 1                    # states, mesh forces, time
        samples = math.floor(max(sim.duration - sim.settle, 0.0) / sim.output_step) + 1
        if command == "threshold":                         # one simulation in flight; a table row per speed and pair
            total = samples * channels * 8.0 * COPIES + speeds * max(pairs, 1) * 8 * TABLE_VALUE_BYTES
            return (total, f"{samples:.3g} samples x {channels} signals x 8 B x {COPIES} + {speeds} speed(s) x "
                    f"{max(pairs, 1)} pair(s) x 8 table values", "increase simulation.output_step, shorten "
                    "simulation.duration or give fewer --rpm values")
        total = speeds * samples * channels * 8.0 * COPIES
        return (total, f"{speeds} speed(s) x {samples:.3g} samples x {channels} signals x 8 B x {COPIES}",
                "increase simulation.output_step or shorten simulation.duration")
    if command == "tipin":
        steps = math.floor(sim.duration / sim.fixed_step) + 1
        stored = math.floor(steps / max(1, round(sim.output_step / sim.fixed_step))) + 1
        shapers = 7 if options.get("compare") else 1
        runs = (shapers if options.get("compare") else 2) * speeds
        channels = 16
        grid = 6                      # full-rate arrays of the time grid and one run's inputs
        errors = _count(options, "robustness")
        # robustness: per model error a table row (error, a ratio per shaper, up to 5 closed forms) and datasets
        values = errors * (1 + 2 * shapers + 5) + n_speeds * shapers * 6
        total = 8.0 * (grid * steps + runs * stored * channels * COPIES) + values * TABLE_VALUE_BYTES
        detail = (f"{grid} x {steps:.3g} steps + {runs} run(s) x {stored:.3g} samples x {channels} signals x "
                  f"{COPIES}, 8 B each")
        if values:
            detail += (f" + {values:.3g} table values ({errors} --robustness model error(s), {n_speeds} --rpm "
                       f"speed(s)) x {TABLE_VALUE_BYTES} B")
        return (total, detail, "increase simulation.step or simulation.output_step, shorten simulation.duration, "
                "or give fewer --robustness/--rpm points")
    if command == "engine":
        points = math.ceil(math.pi * spec.engine.strokes / sim.crank_resolution) + 1
        channels = spec.engine.cylinders + 8
        total = speeds * points * channels * 8.0 * COPIES
        return (total, f"{speeds} speed(s) x {points:.3g} crank angles x {channels} signals x 8 B x {COPIES}",
                "increase simulation.crank_resolution or give fewer --rpm values")
    if command == "modes":
        dofs, _ = _chain(spec)
        # Campbell table and order lines (speeds x modes), mode shapes (dofs^2), transmissibility (301 points)
        values = n_speeds * dofs * 2 + dofs * dofs + 301 * 2
        total = values * TABLE_VALUE_BYTES
        return (total, f"{n_speeds} --rpm speed(s) x {dofs} modes x 2 + {dofs * dofs + 602} values, "
                f"{TABLE_VALUE_BYTES} B each", "give fewer --rpm values")
    if command == "runup":
        dofs, pairs = _chain(spec)
        channels = 2 * dofs + pairs + 4                    # states, mesh forces, crank angle, time, tracked signal
        samples = math.floor(max(sim.duration, 0.0) / sim.output_step) + 1     # recorded at >= output_step
        total = samples * channels * 8.0 * COPIES
        return (total, f"{samples:.3g} samples x {channels} signals x 8 B x {COPIES}",
                "increase simulation.output_step or shorten simulation.duration")
    if command == "design":
        kinds = max(_count(options, "kinds"), 1)
        errors = _count(options, "errors") or 13
        # every evaluation of the search keeps its residual per model error
        evaluations = kinds * DESIGN_EVALUATIONS
        total = evaluations * errors * 8.0 * COPIES
        return (total, f"{kinds} shaper kind(s) x {DESIGN_EVALUATIONS} evaluations x {errors} model errors x 8 B x "
                f"{COPIES}", "give fewer --error points")
    return 0.0, "", ""


def check_memory(what: str, needed: float, detail: str, hint: str) -> None:
    """Refuse a run whose estimate exceeds the limit (ScenarioError naming both)."""
    limit, source = memory_limit()
    if limit is not None and needed > limit:
        raise ScenarioError(f"{what}: needs about {format_bytes(needed)} of memory ({detail}), more than the limit "
                            f"of {format_bytes(limit)} ({source}); {hint}, or raise the limit with --max-memory SIZE")


def check_run(command: str, spec: Scenario, options: dict[str, Any]) -> None:
    """:func:`estimate_run` against the limit, for the CLI before the runner starts."""
    needed, detail, hint = estimate_run(command, spec, options)
    check_memory(command, needed, detail, hint)


def estimate_sweep(n_cases: int, per_case: float, store_full: bool, workers: int) -> tuple[float, str]:
    """Peak memory of a sweep: the parent's records (and with ``store: full`` one case's series at
    a time when the file is written), plus every worker running one case."""
    parent = n_cases * SWEEP_BYTES_PER_CASE + (per_case if store_full else 0.0)
    total = parent + workers * per_case
    return total, (f"{n_cases} cases x {SWEEP_BYTES_PER_CASE} B in the parent + {workers} worker(s) x "
                   f"{format_bytes(per_case)}")
