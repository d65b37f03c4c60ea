"""The result cache's bound (``--cache-limit``): a deployed robot asks queries all day, and
every program change makes the old entries unreachable, so the directory keeps the entries
used most recently within its bound and deletes the rest; what it deletes is recomputed, never
read wrong."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

from ballbotnav.io.cache import PRUNED_SHARE, ResultCache
from ballbotnav.io.files import data_path

ROOT = Path(__file__).parents[2]


def _entries(directory: Path) -> dict[str, int]:
    return {p.stem: p.stat().st_size for p in directory.glob("??/*.json")}


def _age(cache: ResultCache, key: str, seconds_ago: float) -> None:
    """Mark an entry last used ``seconds_ago`` (mtime is the cache's record of use)."""
    path = cache._path(key)
    then = path.stat().st_mtime - seconds_ago
    os.utime(path, (then, then))


def _fill(cache: ResultCache, count: int, size: int) -> list[str]:
    """``count`` entries of about ``size`` bytes each, the first the least recently used."""
    keys = [cache.key("test", {"n": n}) for n in range(count)]
    for n, key in enumerate(keys):
        cache.put(key, {"n": n, "pad": "x" * size})
    for n, key in enumerate(keys):
        _age(cache, key, 1000.0 * (count - n))
    return keys


def test_a_write_past_the_bound_deletes_the_least_recently_used(tmp_path: Path) -> None:
    unbounded = ResultCache(tmp_path, max_bytes=None)
    keys = _fill(unbounded, 10, 1000)
    sizes = _entries(tmp_path)
    assert len(sizes) == 10  # unbounded: nothing deleted
    bound = sum(sizes.values())  # full to the byte
    cache = ResultCache(tmp_path, max_bytes=bound)
    assert cache.get(keys[0]) == {"n": 0, "pad": "x" * 1000}  # used now: the most recent
    new = cache.key("test", {"n": "new"})
    cache.put(new, {"n": "new", "pad": "x" * 1000})
    left = _entries(tmp_path)
    assert sum(left.values()) <= PRUNED_SHARE * bound
    assert keys[0] in left and new in left
    deleted = [k for k in keys if k not in left]
    assert deleted and cache.pruned == len(deleted)
    # The oldest go first: whatever is deleted was used before whatever is kept.
    kept_unread = [k for k in keys[1:] if k in left]
    assert all(keys.index(d) < keys.index(k) for d in deleted for k in kept_unread)
    for key in deleted:
        assert cache.get(key) is None  # recomputed, not read wrong
    for key in left:
        assert cache.get(key) is not None


def test_within_the_bound_nothing_is_deleted(tmp_path: Path) -> None:
    cache = ResultCache(tmp_path, max_bytes=10**6)
    keys = _fill(cache, 10, 1000)
    cache.put(cache.key("test", {"n": "new"}), {"pad": "x"})
    assert len(_entries(tmp_path)) == 11 and cache.pruned == 0
    assert all(cache.get(k) is not None for k in keys)


def test_a_command_keeps_its_cache_within_cache_limit(tmp_path: Path) -> None:
    """A plan writes its screening into a cache holding 2 MB of stale entries (an older
    program's): with --cache-limit 1 the stale ones are deleted and the plan's entry kept."""
    stale = ResultCache(tmp_path, max_bytes=None)
    old = _fill(stale, 4, 500_000)
    out = tmp_path / "out"
    done = subprocess.run(
        [sys.executable, "-m", "ballbotnav", "plan", str(data_path("maps", "paper.yaml")),
         str(data_path("maps", "paper-policies.yaml")), "-o", str(out), "--no-plots", "-q",
         "--cache", str(tmp_path), "--cache-limit", "1"],
        cwd=ROOT, capture_output=True, text=True, check=False,
    )  # fmt: skip
    assert done.returncode == 0, done.stderr
    left = _entries(tmp_path)
    assert sum(left.values()) <= PRUNED_SHARE * 1_000_000
    assert len([k for k in left if k not in old]) == 1  # the plan's own entry
    assert len([k for k in old if k in left]) <= 1
