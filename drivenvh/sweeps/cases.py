"""One sweep case: the base scenario with the parameter values assigned, validated, run, reduced to a record.

Runs in worker processes; the runner is named by ``"package.module:function"`` and imported once.
"""

from __future__ import annotations

import fnmatch
import functools
import inspect
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

from drivenvh.cache import BoundedCache
from drivenvh.errors import ScenarioError, SolverError
from drivenvh.runners import load_runner
from drivenvh.scenario.loader import ScenarioSource, _message
from drivenvh.scenario.paths import Loc, format_loc
from drivenvh.sweeps.plan import SweepPlan

MAX_ERROR_LINES = 20        # distinct validation errors listed before "... and N more"

Runner = Callable[..., Any]

CACHE_OPTION = "cache"     # runner keyword: a BoundedCache the caller owns (one per batch of cases)


# --------------------------------------------------------------------------------------------
# cases
# --------------------------------------------------------------------------------------------
def _assign(data: dict[str, Any], loc: Loc, value: Any) -> dict[str, Any]:
    """Copy-on-write: a new root with ``loc`` set, sharing every untouched branch with ``data``."""
    root = dict(data)
    node: Any = root
    for part in loc[:-1]:
        child = node[part]
        child = list(child) if isinstance(child, list) else dict(child or {})
        node[part] = child
        node = child
    node[loc[-1]] = value
    return root


def case_data(base: dict[str, Any], locs: tuple[Loc, ...], values: tuple[Any, ...]) -> dict[str, Any]:
    """Scenario data (SI) of one case: the base with each swept field set."""
    data = base
    for loc, value in zip(locs, values, strict=True):
        data = _assign(data, loc, value)
    return data


def validated_base(base: dict[str, Any]) -> Any:
    """The base scenario validated once, for :func:`with_base_models`; None if it does not validate
    (then every case is validated whole, as its own errors need)."""
    from drivenvh.scenario.model import Scenario

    try:
        return Scenario.model_validate(base)
    except Exception:  # noqa: BLE001 - any problem of the base shows in each case's own validation
        return None


def with_base_models(data: Any, base: Any, model: Any) -> Any:
    """``data`` (a case's scenario data) with every branch that is ``base``'s own object (a branch no
    parameter touches: :func:`case_data` copies only the paths it sets) replaced by the sub-model
    ``model`` (the validated ``base``) holds there.

    Pydantic takes a model instance in a model field as it is (``revalidate_instances`` is left at
    ``"never"``), and the scenario models are frozen and validate a branch from that branch alone
    (after-validators only; the only before-validator is that of the unit-carrying leaves, which
    are never replaced): so the case validates to the same scenario, with the same errors, while
    only its changed paths are validated again.
    """
    from pydantic import BaseModel

    if data is base:
        return model if isinstance(model, BaseModel) or _models_only(model) else data
    if isinstance(data, dict) and isinstance(base, dict) and isinstance(model, BaseModel):
        fields = type(model).model_fields
        return {k: with_base_models(v, base.get(k), getattr(model, k)) if k in fields and k in base else v
                for k, v in data.items()}
    if (isinstance(data, list) and isinstance(base, list) and isinstance(model, list | tuple)
            and len(data) == len(base) == len(model)):
        return [with_base_models(v, b, m) for v, b, m in zip(data, base, model, strict=True)]
    return data


def _models_only(value: Any) -> bool:
    """A non-empty list or tuple of model instances (the validated value of a list-of-models field)."""
    from pydantic import BaseModel

    return isinstance(value, list | tuple) and bool(value) and all(isinstance(v, BaseModel) for v in value)


VALIDATION_PROGRESS_EVERY = 1000
"""Cases between two calls of the validation progress callback. [-]"""


def validate_cases(plan: SweepPlan, progress: Callable[[int, int, int], None] | None = None) -> None:
    """Validate every case before anything runs; raise ScenarioError with one line per distinct problem.

    Problems that recur (same field, same kind) are listed once, with the first case and a count.
    Cases are built and checked one at a time (memory flat in the case count); ``progress(done,
    total, failed)`` is called every VALIDATION_PROGRESS_EVERY cases.
    """
    from pydantic import ValidationError

    from drivenvh.scenario.model import Scenario

    locs = tuple(p.loc for p in plan.parameters)
    lines: dict[Loc, tuple[str, int]] = {(): (plan.label, 0)}
    for p in plan.parameters:
        label, _, line = p.where.rpartition(":")
        lines[p.loc] = (label, int(line)) if line.isdigit() else (p.where, 0)
    found: dict[tuple[Any, ...], list[Any]] = {}
    base_model = validated_base(plan.base_data)
    for index in range(plan.n_cases):
        if progress is not None and index % VALIDATION_PROGRESS_EVERY == 0:
            progress(index, plan.n_cases, len(found))
        values = plan.case_values(index)
        data = case_data(plan.base_data, locs, values)
        try:
            Scenario.model_validate(data if base_model is None else with_base_models(data, plan.base_data, base_model))
        except ValidationError as exc:
            source = ScenarioSource(path=None, data=data, lines=lines)
            for error in exc.errors():
                key = (tuple(error["loc"]), error["type"])
                if key in found:
                    found[key][2] += 1
                else:
                    found[key] = [_message(error, source, Scenario), index, 1]
    if not found:
        return
    out = []
    for message, index, count in list(found.values())[:MAX_ERROR_LINES]:
        case = describe_case(plan, index)
        more = f" and {count - 1} more case{'s' if count > 2 else ''}" if count > 1 else ""
        out.append(f"{message} [case {index}{more}; {case}]")
    if len(found) > MAX_ERROR_LINES:
        out.append(f"... and {len(found) - MAX_ERROR_LINES} more distinct errors")
    raise ScenarioError(out)


# --------------------------------------------------------------------------------------------
# running cases (this part runs in worker processes)
# --------------------------------------------------------------------------------------------
def resolve_runner(ref: str | Runner) -> Runner:
    """``"package.module:function"`` -> the function (imported once per process); callables pass through."""
    if callable(ref):
        return ref
    return load_runner(ref)


def _plain(value: Any) -> Any:
    """numpy scalars -> Python scalars (JSON-safe)."""
    item = getattr(value, "item", None)
    return item() if callable(item) and not isinstance(value, str | bytes) else value


@functools.lru_cache(maxsize=4096)
def _keep(name: str, patterns: tuple[str, ...] | None) -> bool:
    """Whether ``name`` matches a pattern (None: keep all); kept per process, as the cases of a
    sweep ask the same names."""
    return patterns is None or any(fnmatch.fnmatchcase(name, p) for p in patterns)


def run_case(runner: Runner, base: dict[str, Any], locs: tuple[Loc, ...], values: tuple[Any, ...],
             base_dir: Path, options: dict[str, Any], patterns: tuple[str, ...] | None,
             store_full: bool, cpu_clock: Callable[[], float] = time.process_time,
             base_model: Any = None) -> dict[str, Any]:
    """Run one case; every failure becomes a record with ``success=False`` and the message.
    ``cpu_clock`` measures the case's CPU time [s] (a thread's own clock when cases run in threads);
    ``base_model`` is :func:`validated_base` of ``base`` (None: the case is validated whole)."""
    from drivenvh.scenario.model import Scenario

    start, start_cpu = time.perf_counter(), cpu_clock()
    record: dict[str, Any] = {"success": False, "message": "", "metrics": {}, "warnings": []}
    try:
        data = case_data(base, locs, values)
        spec = Scenario.model_validate(data if base_model is None else with_base_models(data, base, base_model))
        result = runner(spec, base_dir=base_dir, **options)
        record["success"] = bool(result.success)
        record["message"] = str(result.message)
        record["warnings"] = [str(w) for w in result.warnings]
        keep = None if patterns is None else tuple(patterns)
        record["metrics"] = {name: [_plain(m.value), m.unit] for name, m in result.metrics.items()
                             if _keep(name, keep)}
        if store_full:
            record["datasets"] = dict(result.datasets)
    except ScenarioError as exc:
        record["message"] = "; ".join(exc.lines)
    except SolverError as exc:
        record["message"] = f"solver: {exc}"
    except Exception as exc:  # noqa: BLE001 - any case failure is recorded and the sweep goes on
        record["message"] = f"{type(exc).__name__}: {exc}"
    if not record["success"] and not record["message"]:
        record["message"] = "runner reported failure without a message"
    record["elapsed"] = time.perf_counter() - start
    record["cpu"] = cpu_clock() - start_cpu
    return record


@functools.lru_cache(maxsize=64)
def _accepts(runner: Runner, keyword: str) -> bool:
    """Whether ``runner`` takes a parameter ``keyword`` (kept per process, asked once per batch)."""
    try:
        return keyword in inspect.signature(runner).parameters
    except (TypeError, ValueError):
        return False


def run_batch(payload: dict[str, Any]) -> list[dict[str, Any]]:
    """Run a batch of cases (the task sent to a worker). Returns one record per case."""
    runner = resolve_runner(payload["runner"])
    options = dict(payload["options"])
    if CACHE_OPTION not in options and _accepts(runner, CACHE_OPTION):
        options[CACHE_OPTION] = BoundedCache()     # the batch's memo of plant-level arrays, dropped with it
    base_model = validated_base(payload["base"]) if len(payload["cases"]) > 1 else None
    if payload["runner"] in LANE_RUNNERS and len(payload["cases"]) > 1:
        return _run_batch_lanes(runner, payload, options, base_model)
    out = []
    for index, values in payload["cases"]:
        record = run_case(runner, payload["base"], payload["locs"], tuple(values), Path(payload["base_dir"]),
                          options, payload["metrics"], payload["store_full"], base_model=base_model)
        record["case"] = index
        out.append(record)
    return out


LANE_RUNNERS = frozenset({"drivenvh.runners.rattle:run_rattle"})
"""Runners (by reference) whose kernel runs may share the lanes of one call
(:mod:`drivenvh.solvers.lanes`): thread-safe, their simulations through ``simulate_run``.  The cases
of a batch then run in one thread each, and their runs of one network shape meet in the lanes."""

LANE_MAX_BATCH = 64
"""Cases per task at most for a :data:`LANE_RUNNERS` runner: enough runs to fill the lanes again for
the twin runs that only some cases need. [-]"""


LANE_MIN_BATCH = 16
"""Cases per task at least (while that many remain) for a :data:`LANE_RUNNERS` runner: the guided
schedule's last, small batches would otherwise leave the lanes mostly empty. [-]"""


def _run_batch_lanes(runner: Runner, payload: dict[str, Any], options: dict[str, Any],
                     base_model: Any = None) -> list[dict[str, Any]]:
    """:func:`run_batch` with every case in its own thread of one LaneBatch (records in case order)."""
    import threading

    from drivenvh.solvers.lanes import LaneBatch

    cases = payload["cases"]
    batch = LaneBatch(len(cases))
    out: list[dict[str, Any]] = [{} for _ in cases]

    def one(k: int, index: int, values: Any) -> None:
        record = run_case(runner, payload["base"], payload["locs"], tuple(values), Path(payload["base_dir"]),
                          options, payload["metrics"], payload["store_full"], cpu_clock=time.thread_time,
                          base_model=base_model)
        record["case"] = index
        out[k] = record

    threads = [threading.Thread(target=batch.run, args=(one, k, index, values), name=f"drivenvh-case-{index}",
                                daemon=True) for k, (index, values) in enumerate(cases)]
    for thread in threads:
        thread.start()
    for thread in threads:
        thread.join()
    return out


def describe_case(plan: SweepPlan, index: int) -> str:
    """``path=value, ...`` of one case, for messages."""
    def short(value: Any) -> str:
        return f"{value:.6g}" if isinstance(value, float) else repr(value)

    return ", ".join(f"{format_loc(p.loc)}={short(v)}" for p, v in zip(plan.parameters, plan.case_values(index),
                                                                       strict=True))
