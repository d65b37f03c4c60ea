"""A run's output files, written all or nothing.

A command stages every file of its run in a hidden directory next to the output directory
and moves them in place only once all of them are written (:class:`OutputSet`), so that an
error half way (a figure that fails, a full disk) leaves the output directory as it was: no
command leaves a partial output set. A run killed before it could clean up (SIGKILL, a power
cut) leaves its staging directory behind; its name holds the process's host and id, so the
next run into the same place removes it once that process is gone. :func:`check_output_dir`
finds an output directory that cannot be written before any work is done.
"""

from __future__ import annotations

import hashlib
import os
import re
import shutil
import socket
import tempfile
from collections.abc import Iterable
from pathlib import Path
from types import TracebackType

from ballbotnav.errors import InputError

__all__ = ["OutputSet", "check_output_dir", "sweep_stale_staging"]


def _nearest_existing(path: Path) -> Path:
    """``path`` itself or its closest ancestor that exists."""
    for candidate in (path, *path.parents):
        if candidate.exists():
            return candidate
    return Path(".")


def check_output_dir(directory: str | os.PathLike[str]) -> Path:
    """Check that ``directory`` can receive output files, without creating anything.

    The directory, or the closest ancestor that exists (the rest would be created), must be
    a directory in which a file can be created: tried for real, since permission bits do
    not tell (root, read-only mounts, ACLs).

    Raises
    ------
    InputError
        When the path is empty, lies under a file, or cannot be written.
    """
    text = os.fspath(directory)
    if not text:
        raise InputError.single("-o/--output", "", "empty path")
    path = Path(text)
    existing = _nearest_existing(path)
    if not existing.is_dir():
        where = "is" if existing == path else f"lies under {existing}, which is"
        raise InputError.single(text, "", f"cannot write there: it {where} not a directory")
    try:
        fd, probe = tempfile.mkstemp(dir=existing, prefix=".ballbotnav-probe-")
    except OSError as exc:
        reason = exc.strerror or str(exc)
        raise InputError.single(text, "", f"cannot write there: {reason}") from None
    os.close(fd)
    os.unlink(probe)
    return path


_HOST = hashlib.sha256(socket.gethostname().encode("utf-8")).hexdigest()[:8]
"""This machine, in staging directories' names (a shared disk may serve several)."""


def _stage_prefix(directory: Path, pid: int | None = None) -> str:
    """The name a staging directory for ``directory`` starts with: ``.NAME.staging-HOST-PID-``
    (this process's id by default)."""
    return f".{directory.name}.staging-{_HOST}-{os.getpid() if pid is None else pid}-"


def _gone(pid: int) -> bool:
    """Whether no process of id ``pid`` is running here (a zombie, killed but not yet
    reaped, counts as gone)."""
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return True
    except (PermissionError, OverflowError):
        return False  # another user's process (or an id no process can have: kept)
    try:
        with open(f"/proc/{pid}/stat", encoding="ascii") as fh:
            return fh.read().rpartition(")")[2].split()[0] == "Z"
    except (OSError, IndexError):
        return False


def sweep_stale_staging(directory: str | os.PathLike[str]) -> list[Path]:
    """Remove the staging directories of ``directory`` left by runs on this machine whose
    process is gone (killed before it could clean up); never one of a running process, of
    another machine or of another output directory. Returns those removed."""
    directory = Path(directory)
    parent = directory.absolute().parent
    pattern = re.compile(re.escape(f".{directory.name}.staging-{_HOST}-") + r"(\d+)-")
    removed = []
    try:
        entries = list(os.scandir(parent))
    except OSError:
        return []
    for entry in entries:
        match = pattern.match(entry.name)
        if match is None or not entry.is_dir(follow_symlinks=False):
            continue
        pid = int(match.group(1))
        if pid != os.getpid() and _gone(pid):
            shutil.rmtree(entry.path, ignore_errors=True)
            removed.append(Path(entry.path))
    return removed


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


class OutputSet:
    """The output files of one run, staged and then moved into ``directory`` together.

    Use as a context manager: files added inside the block are written to a staging
    directory at once (so large outputs are not held in memory), and moved in place when
    the block ends without an exception; on an exception, or when a move fails, nothing in
    ``directory`` is new (files already moved are put back as they were).

    >>> with OutputSet("out") as out:                     # doctest: +SKIP
    ...     out.write("summary.json", text)
    ...     out.write("paths.png", png_bytes)
    ...     write_csv(out.staged("trajectory.csv"), header, rows)

    ``replaces`` names every file this kind of run writes: those of them that a previous
    run left in ``directory`` and this one does not write (figures before ``--no-plots``,
    say) are removed with the same all-or-nothing commit, so that the directory never mixes
    two runs.
    """

    def __init__(self, directory: str | os.PathLike[str], replaces: Iterable[str] = ()) -> None:
        self.directory = Path(directory)
        self.replaces = tuple(replaces)
        self.names: list[str] = []
        self._stage: Path | None = None

    def __enter__(self) -> OutputSet:
        return self

    def __exit__(
        self,
        kind: type[BaseException] | None,
        error: BaseException | None,
        traceback: TracebackType | None,
    ) -> None:
        if kind is None:
            self.commit()
        else:
            self.discard()

    @property
    def paths(self) -> list[Path]:
        """Where the files go, in the order they were added."""
        return [self.directory / name for name in self.names]

    def _staging(self) -> Path:
        if self._stage is None:
            parent = self.directory.absolute().parent
            parent.mkdir(parents=True, exist_ok=True)
            sweep_stale_staging(self.directory)
            self._stage = Path(tempfile.mkdtemp(dir=parent, prefix=_stage_prefix(self.directory)))
        return self._stage

    def staged(self, name: str) -> Path:
        """Where to write the file ``directory/name`` now, for a writer that takes a path: a
        path in the staging directory. ``name`` is a plain name or a relative path of plain
        names separated by ``/`` (``grids/office.pgm``), whose folders are created with it."""
        parts = name.split("/")
        if any(not part or Path(part).name != part or part in (".", "..") for part in parts):
            raise ValueError(f"an output file needs a plain name or sub-path, got {name!r}")
        if name in self.names:
            raise ValueError(f"output file {name!r} written twice")
        self.names.append(name)
        path = self._staging() / name
        path.parent.mkdir(parents=True, exist_ok=True)
        return path

    def write(self, name: str, data: bytes | str) -> Path:
        """Stage the file ``directory/name`` (a plain name or sub-path) with ``data``."""
        payload = data.encode("utf-8") if isinstance(data, str) else data
        with open(self.staged(name), "wb") as fh:
            fh.write(payload)
        return self.directory / name

    def _remove_stage(self) -> None:
        if self._stage is not None:
            shutil.rmtree(self._stage, ignore_errors=True)
            self._stage = None

    def discard(self) -> None:
        """Forget the staged files: nothing is written."""
        self._remove_stage()
        self.names = []

    def commit(self) -> None:
        """Move every staged file in place: all of them, or (on an error) none.

        A new directory is the staging directory renamed, in one step. Into an existing
        one, each file replaces its namesake and the stale files of ``replaces`` go, the old
        versions kept aside until every move has succeeded and put back if one fails.

        Raises
        ------
        OSError
            When the files cannot be moved; ``directory`` is then as it was.
        """
        if not self.names:
            return
        stage = self._staging()
        try:
            if not self.directory.exists():
                os.chmod(stage, 0o777 & ~_umask())
                os.rename(stage, self.directory)
                self._stage = None
                return
            self._replace_each(stage)
        except BaseException:
            self.discard()
            raise
        self._remove_stage()

    def _replace_each(self, stage: Path) -> None:
        backups = stage / ".previous"
        backups.mkdir()
        moved: list[str] = []
        created: list[Path] = []
        stale = [n for n in dict.fromkeys(self.replaces) if n not in self.names]
        try:
            for name in self.names:
                target = self.directory / name
                created.extend(_make_parents(target.parent, self.directory))
                if target.exists() or target.is_symlink():
                    (backups / name).parent.mkdir(parents=True, exist_ok=True)
                    os.replace(target, backups / name)
                moved.append(name)
                os.replace(stage / name, target)
            for name in stale:
                target = self.directory / name
                if target.is_file() or target.is_symlink():
                    os.replace(target, backups / name)
                    moved.append(name)
        except BaseException:
            for name in reversed(moved):
                target = self.directory / name
                if os.path.lexists(backups / name):  # a dangling symlink too
                    os.replace(backups / name, target)
                else:
                    target.unlink(missing_ok=True)
            for folder in reversed(created):
                folder.rmdir()
            raise


def _make_parents(folder: Path, top: Path) -> list[Path]:
    """Create ``folder`` and its missing parents up to ``top`` (which exists); returns those
    created, outermost first."""
    missing = []
    while folder != top and not folder.exists():
        missing.append(folder)
        folder = folder.parent
    for path in reversed(missing):
        path.mkdir()
    return missing[::-1]
