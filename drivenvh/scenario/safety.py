"""Reading input files safely: regular files only, bounded size, paths kept inside allowed folders.

Every file a scenario makes drivenvh read (``extends:``, a sweep's ``base:``, ``engine.pressure.file``)
goes through :func:`resolve_reference` and :func:`read_bounded`:

* a relative path is resolved against the folder of the file that names it;
* the resolved path (symlinks followed) must lie inside an *allowed folder*: the folder of the file
  given on the command line, a project root (the nearest ancestor folder holding a ``.drivenvh-root``
  file, or ``$DRIVENVH_PROJECT_ROOT``), or a folder given with ``--allow-path DIR`` (stored in
  ``$DRIVENVH_ALLOW_PATH`` so that sweep workers inherit it);
* only regular files are read (no FIFOs, devices or directories), at most ``MAX_INPUT_BYTES``;
* an error message quotes at most ``MAX_ECHO_CHARS`` characters of a file's content (:func:`clip`).

Nothing here imports numpy: ``drivenvh validate`` stays light.
"""

from __future__ import annotations

import os
import stat
from pathlib import Path

from drivenvh.errors import ScenarioError

MAX_INPUT_BYTES = 4 * 1024 * 1024
"""Largest scenario, sweep or data file read. [byte]"""

MAX_ECHO_CHARS = 60
"""Most characters of a file's content an error message quotes. [-]"""

ALLOW_ENV = "DRIVENVH_ALLOW_PATH"
"""Environment variable: extra allowed folders, separated by ``os.pathsep``."""

ROOT_ENV = "DRIVENVH_PROJECT_ROOT"
"""Environment variable: a project root; every path below it is allowed."""

ROOT_MARKER = ".drivenvh-root"
"""A file of this name marks its folder as a project root."""


def clip(text: object, limit: int = MAX_ECHO_CHARS) -> str:
    """``text`` as one line of at most ``limit`` characters (control characters escaped, ``...`` if cut)."""
    flat = "".join(c if c.isprintable() else repr(c)[1:-1] for c in str(text)[:limit + 1])
    return flat if len(flat) <= limit else flat[:limit - 3] + "..."


def label(path: Path) -> str:
    """Path as the user would recognise it: relative to the working directory when inside it."""
    try:
        return os.path.relpath(path)
    except ValueError:
        return str(path)


def allow_paths(folders: list[Path]) -> None:
    """Add folders to the allowed ones for this process and its children (``--allow-path``)."""
    current = [p for p in os.environ.get(ALLOW_ENV, "").split(os.pathsep) if p]
    for folder in folders:
        text = str(Path(folder).expanduser().resolve())
        if text not in current:
            current.append(text)
    os.environ[ALLOW_ENV] = os.pathsep.join(current)


def project_root(start: Path) -> Path | None:
    """``$DRIVENVH_PROJECT_ROOT``, else the nearest folder at or above ``start`` holding ``.drivenvh-root``."""
    env = os.environ.get(ROOT_ENV)
    if env:
        return Path(env).expanduser().resolve()
    for folder in (start, *start.parents):
        if (folder / ROOT_MARKER).is_file():
            return folder
    return None


def allowed_folders(root: Path) -> list[Path]:
    """The folders below which files may be read when ``root`` is the folder of the command-line file."""
    root = root.resolve()
    folders = [root]
    project = project_root(root)
    if project is not None:
        folders.append(project)
    folders += [Path(p).resolve() for p in os.environ.get(ALLOW_ENV, "").split(os.pathsep) if p]
    return folders


def _inside(path: Path, folder: Path) -> bool:
    return path == folder or folder in path.parents


def resolve_reference(reference: str, relative_to: Path, root: Path, what: str) -> Path:
    """Resolve ``reference`` (named in a file in folder ``relative_to``) and check it may be read.

    Parameters
    ----------
    reference : str
        The path as written in the file.
    relative_to : Path
        Folder a relative ``reference`` is resolved against.
    root : Path
        Folder of the file given on the command line (its tree is always allowed).
    what : str
        Field name for the message, e.g. ``"extends"``.

    Raises
    ------
    ScenarioError
        ``"<what>: <reference>: ..."`` for an absolute path or one that leaves the allowed folders.
    """
    if "\x00" in reference:
        raise ScenarioError(f"{what}: {clip(reference)}: a path cannot contain a NUL character")
    given = Path(reference).expanduser()
    path = (relative_to / given) if not given.is_absolute() else given
    try:
        resolved = path.resolve()
    except (OSError, RuntimeError) as exc:          # symlink loop
        raise ScenarioError(f"{what}: {clip(reference)}: cannot resolve the path ({exc})") from None
    folders = allowed_folders(root)
    if not any(_inside(resolved, folder) for folder in folders):
        kind = "an absolute path" if given.is_absolute() else f"a path outside {label(folders[0])}"
        raise ScenarioError(f"{what}: {clip(reference)}: {kind} is refused; allow its folder with "
                            f"--allow-path DIR (or ${ALLOW_ENV}) or mark a project root with a {ROOT_MARKER} file")
    return path


def read_bounded(path: Path, kind: str, *, binary: bool = False, limit: int = MAX_INPUT_BYTES,
                 name: str | None = None) -> str | bytes:
    """Read a regular file of at most ``limit`` bytes (text as UTF-8, a BOM dropped).

    Raises
    ------
    ScenarioError
        ``"<file>: ..."`` when it is missing, not a regular file (directory, FIFO, device), too
        large, unreadable or not UTF-8 text.
    """
    name = label(path) if name is None else name
    try:
        info = os.stat(path)
    except FileNotFoundError:
        raise ScenarioError(f"{name}: cannot read {kind}: file not found") from None
    except (OSError, ValueError) as exc:
        raise ScenarioError(f"{name}: cannot read {kind} ({getattr(exc, 'strerror', None) or exc})") from None
    if stat.S_ISDIR(info.st_mode):
        raise ScenarioError(f"{name}: is a directory, expected a {kind}")
    if not stat.S_ISREG(info.st_mode):
        raise ScenarioError(f"{name}: not a regular file (a device, FIFO or socket), expected a {kind}")
    if info.st_size > limit:
        raise ScenarioError(f"{name}: {info.st_size} bytes, larger than the {limit} bytes a {kind} may have")
    try:
        # O_NONBLOCK: a path swapped for a FIFO after the stat must not block the open
        fd = os.open(path, os.O_RDONLY | getattr(os, "O_NONBLOCK", 0))
        with os.fdopen(fd, "rb") as handle:
            if not stat.S_ISREG(os.fstat(handle.fileno()).st_mode):
                raise ScenarioError(f"{name}: not a regular file, expected a {kind}")
            data = handle.read(limit + 1)
    except OSError as exc:
        raise ScenarioError(f"{name}: cannot read {kind} ({exc.strerror or exc})") from None
    if len(data) > limit:
        raise ScenarioError(f"{name}: larger than the {limit} bytes a {kind} may have")
    if binary:
        return data
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise ScenarioError(f"{name}: not UTF-8 text (byte {exc.start}), expected a {kind}") from None
    return text[1:] if text.startswith("\ufeff") else text
