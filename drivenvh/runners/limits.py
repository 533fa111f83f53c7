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


def estimate_run(command: str, spec: Scenario, options: dict[str, Any]) -> tuple[float, str, str]:
    """Estimated peak memory of one run [byte], what it is made of, and what to change.

    Parameters
    ----------
    command : str
        ``engine``, ``rattle``, ``threshold`` or ``tipin`` (others: 0).
    spec : Scenario
        Validated scenario.
    options : dict
        Runner options (``speeds``, ``compare``, ``robustness``).
    """
    sim = spec.simulation
    speeds = len(options.get("speeds") or ()) or 1
    if command in ("rattle", "threshold"):
        pairs = len(spec.transmission.pairs)
        dofs = 5 + pairs                                   # crank, flywheel(s), input shaft, load, wheels
        channels = 2 * dofs + pairs + 1                    # states, mesh forces, time
        samples = 0 if command == "threshold" else math.floor(max(sim.duration - sim.settle, 0.0)
                                                               / sim.output_step) + 1
        total = speeds * samples * channels * 8.0 * COPIES
        return (total, f"{speeds} speed(s) x {samples:.3g} samples x {channels} signals x 8 B x {COPIES}",
                "increase simulation.output_step or shorten simulation.duration")
    if command == "tipin":
        steps = math.floor(sim.duration / sim.step) + 1
        stored = math.floor(steps / max(1, round(sim.output_step / sim.step))) + 1
        runs = (7 if options.get("compare") else 2) * max(speeds, 1)
        channels = 16
        grid = 6                      # full-rate arrays of the time grid and one run's inputs
        total = 8.0 * (grid * steps + runs * stored * channels * COPIES)
        return (total, f"{grid} x {steps:.3g} steps + {runs} run(s) x {stored:.3g} samples x {channels} signals x "
                f"{COPIES}, 8 B each", "increase simulation.step or simulation.output_step, or shorten "
                "simulation.duration")
    if command == "engine":
        points = math.ceil(math.pi * spec.engine.strokes / sim.crank_resolution) + 1
        channels = spec.engine.cylinders + 8
        total = speeds * points * channels * 8.0 * COPIES
        return (total, f"{speeds} speed(s) x {points:.3g} crank angles x {channels} signals x 8 B x {COPIES}",
                "increase simulation.crank_resolution or give fewer --rpm values")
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
