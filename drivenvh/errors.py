"""Exception hierarchy. Domain exceptions are caught only in :mod:`drivenvh.cli`."""


class DrivenvhError(Exception):
    """Base class of every error drivenvh raises on purpose."""


class ScenarioError(DrivenvhError, ValueError):
    """Bad input: a scenario, sweep or data file that does not describe a valid study.

    ``lines`` holds one human-readable message per problem, each already naming
    file, line, field and what was expected.
    """

    def __init__(self, lines: list[str] | str):
        self.lines = [lines] if isinstance(lines, str) else list(lines)
        super().__init__("\n".join(self.lines))


class SolverError(DrivenvhError, RuntimeError):
    """A simulation that could not be completed (diverged, non-finite state, ...)."""


class Terminated(KeyboardInterrupt):
    """SIGTERM (``timeout``, a batch scheduler's time limit): handled like Ctrl-C, exit code 143."""


def interrupt_exit_code(exc: BaseException) -> int:
    """128 + the signal number: 143 for SIGTERM (:class:`Terminated`), 130 for Ctrl-C."""
    return 143 if isinstance(exc, Terminated) else 130


def interrupt_in_chain(exc: BaseException | None) -> KeyboardInterrupt | None:
    """The Ctrl-C or SIGTERM behind ``exc``, if any: a signal that landed inside a library callback
    (numba's unpickler, a finaliser) comes back wrapped, e.g. ``SystemError ... with an exception set``."""
    seen: set[int] = set()
    while exc is not None and id(exc) not in seen:
        if isinstance(exc, KeyboardInterrupt):
            return exc
        seen.add(id(exc))
        exc = exc.__cause__ or exc.__context__
    return None


def raise_terminated(signum: int, frame: object) -> None:
    """SIGTERM handler: raise :class:`Terminated` where the main thread is."""
    raise Terminated
