"""A directory of cached check results, keyed by a hash of everything that decides them.

A result is stored under the SHA-256 of the canonical JSON of its inputs (for the Monte Carlo
check: the policy's resolved fields, the robot parameters, the executor options, the seed and
block of the samples, the sampled lean) together with the package version and a digest of the
package's source, so that a changed program never reads a stale result. Each entry is one
file, written atomically, holding its key, the result and a checksum of both: an entry that
does not parse, holds another key or fails its checksum (a corrupt or partly written file)
is reported as missing and recomputed, never trusted.

The directory can be bounded (``max_bytes``; the command line's ``--cache-limit`` bounds
it): reading an entry marks it used (its modification time), and a write that takes the
entries past the bound deletes the least recently used ones until they hold at most
:data:`PRUNED_SHARE` of it. Entries of an older program, which
no key reaches any more, go first. A deleted entry is only recomputed when asked again: the
bound costs time, never a different result.
"""

from __future__ import annotations

import contextlib
import dataclasses
import functools
import hashlib
import json
import logging
import math
import os
from pathlib import Path
from typing import Any

import numpy as np

from ballbotnav.io.files import atomic_write
from ballbotnav.version import __version__

__all__ = ["PRUNED_SHARE", "ResultCache", "cache_key", "default_cache_dir"]

log = logging.getLogger(__name__)

_FORMAT = 1

PRUNED_SHARE = 0.8
"""Share of the bound the entries are pruned down to, so that pruning is not redone at every
write once the directory is full."""


def default_cache_dir() -> Path:
    """``$XDG_CACHE_HOME/ballbotnav`` (``~/.cache/ballbotnav`` without it)."""
    base = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
    return Path(base) / "ballbotnav"


def _canonical(value: Any) -> Any:
    """A JSON-able form of ``value``: dataclasses as dicts, arrays as lists, floats exact."""
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        return {f.name: _canonical(getattr(value, f.name)) for f in dataclasses.fields(value)}
    if isinstance(value, dict):
        return {str(k): _canonical(v) for k, v in sorted(value.items())}
    if isinstance(value, list | tuple):
        return [_canonical(v) for v in value]
    if isinstance(value, np.ndarray):
        return _canonical(value.tolist())
    if isinstance(value, bool | int | str) or value is None:
        return value
    if isinstance(value, float | np.floating):
        number = float(value)
        # float.hex is exact; JSON has no inf/nan.
        return number.hex() if not math.isfinite(number) else number
    raise TypeError(f"cannot key on a {type(value).__name__}")


@functools.cache
def _source_digest() -> str:
    """SHA-256 over the package's Python sources, in path order."""
    root = Path(__file__).resolve().parents[1]
    digest = hashlib.sha256()
    for path in sorted(root.rglob("*.py")):
        digest.update(path.relative_to(root).as_posix().encode())
        digest.update(path.read_bytes())
    return digest.hexdigest()


def cache_key(kind: str, fields: Any) -> str:
    """The key of a result of ``kind`` computed from ``fields``: a hex SHA-256."""
    document = {
        "format": _FORMAT,
        "kind": kind,
        "version": __version__,
        "source": _source_digest(),
        "fields": _canonical(fields),
    }
    text = json.dumps(document, sort_keys=True, separators=(",", ":"), allow_nan=False)
    return hashlib.sha256(text.encode("utf-8")).hexdigest()


def _checksum(key: str, result: Any) -> str:
    text = json.dumps([key, result], sort_keys=True, separators=(",", ":"), allow_nan=False)
    return hashlib.sha256(text.encode("utf-8")).hexdigest()


class ResultCache:
    """Cached results in ``directory`` (created on the first write), its entries holding at
    most ``max_bytes`` (None: unbounded)."""

    def __init__(self, directory: str | os.PathLike[str], max_bytes: int | None = None) -> None:
        self.directory = Path(directory)
        self.max_bytes = max_bytes
        self.hits = 0
        self.misses = 0
        self.pruned = 0
        self._held: int | None = None  # bytes the entries hold, once scanned

    @staticmethod
    def key(kind: str, fields: Any) -> str:
        """The key of a result of ``kind`` computed from ``fields`` (:func:`cache_key`)."""
        return cache_key(kind, fields)

    def _path(self, key: str) -> Path:
        return self.directory / key[:2] / f"{key}.json"

    def get(self, key: str) -> Any | None:
        """The result stored under ``key``, or None when absent, unreadable or corrupt."""
        path = self._path(key)
        try:
            entry = json.loads(path.read_text(encoding="utf-8"))
            valid = (
                isinstance(entry, dict)
                and entry.get("key") == key
                and entry.get("checksum") == _checksum(key, entry.get("result"))
            )
        except FileNotFoundError:
            valid = False
            entry = None
        except (OSError, UnicodeDecodeError, ValueError, TypeError, RecursionError):
            # RecursionError: nesting deeper than the JSON parser follows (a hostile entry).
            log.warning("cache: unreadable entry %s, recomputing", path)
            valid = False
        else:
            if not valid:
                log.warning("cache: corrupt entry %s, recomputing", path)
        if not valid:
            self.misses += 1
            return None
        self.hits += 1
        with contextlib.suppress(OSError):  # a read-only cache is read all the same
            os.utime(path)
        return entry["result"]

    def put(self, key: str, result: Any) -> None:
        """Store ``result`` (JSON-able) under ``key``, then keep the directory within its
        bound; a failed write only logs a warning."""
        entry = {"key": key, "result": result, "checksum": _checksum(key, result)}
        text = json.dumps(entry, allow_nan=False)
        try:
            atomic_write(self._path(key), text)
        except OSError as exc:
            log.warning("cache: cannot write %s: %s", self._path(key), exc)
            return
        if self.max_bytes is None:
            return
        if self._held is None:
            self._held = sum(size for _, size, _ in self._entries())
        else:
            self._held += len(text.encode("utf-8"))
        if self._held > self.max_bytes:
            self._prune(int(PRUNED_SHARE * self.max_bytes))

    def _entries(self) -> list[tuple[float, int, str]]:
        """Every entry's ``(last use, bytes, path)``: os.scandir, twice as fast as a glob
        over a full directory (10^5 entries and more)."""
        found = []
        with contextlib.suppress(OSError), os.scandir(self.directory) as folders:
            for folder in folders:
                if len(folder.name) != 2 or not folder.is_dir(follow_symlinks=False):
                    continue
                with contextlib.suppress(OSError), os.scandir(folder.path) as files:
                    for file in files:
                        if not file.name.endswith(".json"):
                            continue  # a write in progress, or not an entry
                        with contextlib.suppress(OSError):  # deleted meanwhile by another process
                            stat = file.stat(follow_symlinks=False)
                            found.append((stat.st_mtime, stat.st_size, file.path))
        return found

    def _prune(self, target: int) -> None:
        """Delete the least recently used entries until the rest hold at most ``target``
        bytes."""
        entries = sorted(self._entries())
        held = sum(size for _, size, _ in entries)
        for _, size, path in entries:
            if held <= target:
                break
            with contextlib.suppress(OSError):
                os.unlink(path)
                self.pruned += 1
            held -= size
        self._held = held
        log.info("cache: pruned to %d bytes (%d entries deleted)", held, self.pruned)
