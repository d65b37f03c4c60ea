"""An output set is written all or nothing (issue 12 §1)."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

from ballbotnav.errors import InputError
from ballbotnav.io.outputs import OutputSet, check_output_dir


def _listing(directory: Path) -> dict[str, bytes]:
    return {p.name: p.read_bytes() for p in sorted(directory.iterdir())}


def test_a_new_directory_appears_whole(tmp_path: Path) -> None:
    target = tmp_path / "sub" / "out"
    with OutputSet(target) as out:
        out.write("a.txt", "alpha")
        out.write("b.bin", b"\x00\x01")
        assert not target.exists()
    assert _listing(target) == {"a.txt": b"alpha", "b.bin": b"\x00\x01"}
    assert out.paths == [target / "a.txt", target / "b.bin"]
    assert sorted(p.name for p in target.parent.iterdir()) == ["out"]  # no staging left
    assert oct(target.stat().st_mode & 0o777) == oct(0o777 & ~_umask())


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def test_an_existing_directory_gets_the_new_files_and_keeps_the_others(tmp_path: Path) -> None:
    (tmp_path / "a.txt").write_text("old")
    (tmp_path / "keep.txt").write_text("mine")
    with OutputSet(tmp_path) as out:
        out.write("a.txt", "new")
        out.write("b.txt", "added")
    assert _listing(tmp_path) == {"a.txt": b"new", "b.txt": b"added", "keep.txt": b"mine"}


def test_an_error_in_the_block_writes_nothing(tmp_path: Path) -> None:
    (tmp_path / "a.txt").write_text("old")
    with pytest.raises(RuntimeError), OutputSet(tmp_path) as out:
        out.write("a.txt", "new")
        out.write("b.txt", "added")
        raise RuntimeError("a figure failed")
    assert _listing(tmp_path) == {"a.txt": b"old"}
    new = tmp_path / "new"
    with pytest.raises(RuntimeError), OutputSet(new) as out:
        out.write("a.txt", "x")
        raise RuntimeError("boom")
    assert not new.exists()


def test_a_failed_move_puts_everything_back(tmp_path: Path, monkeypatch) -> None:
    (tmp_path / "a.txt").write_text("old a")
    (tmp_path / "c.txt").write_text("old c")
    real = os.replace
    calls = []

    def flaky(src, dst):
        calls.append(dst)
        # a.txt's backup and its new version go through; c.txt's backup does, then its move fails.
        if len(calls) == 5:
            raise OSError(28, "No space left on device")
        real(src, dst)

    monkeypatch.setattr(os, "replace", flaky)
    with pytest.raises(OSError), OutputSet(tmp_path) as out:
        out.write("a.txt", "new a")
        out.write("b.txt", "new b")
        out.write("c.txt", "new c")
    monkeypatch.setattr(os, "replace", real)
    assert len(calls) > 5  # the rollback ran
    assert _listing(tmp_path) == {"a.txt": b"old a", "c.txt": b"old c"}


def test_files_of_the_set_an_earlier_run_left_go_and_others_stay(tmp_path: Path) -> None:
    for name in ("summary.json", "paths.png", "mine.txt"):
        (tmp_path / name).write_text(f"old {name}")
    with OutputSet(tmp_path, ("summary.json", "paths.png", "run.gif")) as out:
        out.write("summary.json", "new")
    assert _listing(tmp_path) == {"summary.json": b"new", "mine.txt": b"old mine.txt"}


def test_a_failed_commit_keeps_the_stale_files_too(tmp_path: Path, monkeypatch) -> None:
    """The second stale file cannot be moved aside: the first, already moved, comes back,
    and so does a dangling symlink among them."""
    (tmp_path / "a.txt").write_text("old a")
    (tmp_path / "b.png").write_text("old b")
    (tmp_path / "c.gif").symlink_to(tmp_path / "nowhere")
    (tmp_path / "d.mp4").write_text("old d")
    real = os.replace

    def failing_on_the_last_stale_file(src, dst):
        if Path(src).name == "d.mp4":
            raise OSError(13, "Permission denied")
        real(src, dst)

    monkeypatch.setattr(os, "replace", failing_on_the_last_stale_file)
    names = ("a.txt", "b.png", "c.gif", "d.mp4")
    with pytest.raises(OSError), OutputSet(tmp_path, names) as out:
        out.write("a.txt", "new a")
    monkeypatch.setattr(os, "replace", real)
    assert (tmp_path / "c.gif").is_symlink()
    files = {p.name: p.read_bytes() for p in tmp_path.iterdir() if not p.is_symlink()}
    assert files == {"a.txt": b"old a", "b.png": b"old b", "d.mp4": b"old d"}


@pytest.mark.parametrize(
    "name", ["", ".", "..", "../x.txt", "sub/../x.txt", "/x.txt", "sub//x.txt", "sub/", "./x"]
)
def test_output_names_are_plain(tmp_path: Path, name: str) -> None:
    with pytest.raises(ValueError, match="plain name"), OutputSet(tmp_path) as out:
        out.write(name, "x")


def test_a_sub_path_is_written_with_its_folders(tmp_path: Path) -> None:
    for target in (tmp_path / "new", tmp_path):  # a new directory, and into an existing one
        with OutputSet(target) as out:
            out.write("a.txt", "a")
            out.write("sub/deep/b.txt", "b")
        assert (target / "a.txt").read_text() == "a"
        assert (target / "sub" / "deep" / "b.txt").read_text() == "b"


def test_a_failed_commit_removes_the_folders_it_made(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    (tmp_path / "a.txt").write_text("old a")
    real = os.replace

    def failing(src, dst):
        if Path(dst).name == "c.txt":
            raise OSError("disk full")
        real(src, dst)

    monkeypatch.setattr(os, "replace", failing)
    with pytest.raises(OSError), OutputSet(tmp_path) as out:
        out.write("a.txt", "new a")
        out.write("sub/deep/b.txt", "b")
        out.write("c.txt", "c")
    monkeypatch.setattr(os, "replace", real)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a.txt"]
    assert (tmp_path / "a.txt").read_text() == "old a"


def test_writing_a_name_twice_is_a_bug(tmp_path: Path) -> None:
    with pytest.raises(ValueError, match="twice"), OutputSet(tmp_path) as out:
        out.write("a", "x")
        out.write("a", "y")
    assert list(tmp_path.iterdir()) == []


def test_check_output_dir_creates_nothing(tmp_path: Path) -> None:
    target = tmp_path / "a" / "b"
    assert check_output_dir(target) == target
    assert list(tmp_path.iterdir()) == []
    (tmp_path / "f").write_text("")
    for bad, message in [
        ("", "empty path"),
        (tmp_path / "f", "it is not a directory"),
        (tmp_path / "f" / "x", f"it lies under {tmp_path / 'f'}, which is not a directory"),
    ]:
        with pytest.raises(InputError, match=message):
            check_output_dir(bad)
