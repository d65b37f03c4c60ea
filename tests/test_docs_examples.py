"""The README's and the documentation's examples work as written, and the package-layout page
lists the tree.

Read from the Markdown itself (no Sphinx needed). The fences say what a block is:

- ```` ```python ````: runs, in a fresh interpreter in an empty directory (the README's are run
  by ``tests/cli/test_readme.py``, with checks of their own);
- ```` ```console ````: ``$ ballbotnav ...`` commands on the bundled maps, run in order in a
  directory holding a copy of ``maps/``; each must exit 0 and write what its ``-o`` names;
- ```` ```bash ```` and the rest: shown, not run (placeholders, installs, clusters); their
  ``ballbotnav`` commands must still name a command and options that exist;
- ```` ```yaml ````: a file example, valid against one of the input schemas.
"""

from __future__ import annotations

import os
import re
import shlex
import shutil
import subprocess
import sys
from pathlib import Path

import click
import pytest
import yaml
from click.testing import CliRunner

from ballbotnav.cli import cli
from ballbotnav.io.files import validate

ROOT = Path(__file__).resolve().parents[1]
DOCS = ROOT / "docs"
PAGES = [ROOT / "README.md", *sorted(DOCS.glob("*.md"))]
FENCE = re.compile(r"^( *)```([^\n`]*)\n(.*?)^\1```", re.M | re.S)
INPUT_SCHEMAS = ("map", "map_server", "policies", "robot")
EXPENSIVE = ("simulate", "place")
"""Commands that run a simulation (or verify by simulating): their blocks are ``slow``."""


def _blocks(language: str, pages: list[Path] = PAGES) -> list[tuple[str, str]]:
    """(page name, dedented block text) of every fenced block in that language."""
    found = []
    for page in pages:
        for indent, lang, body in FENCE.findall(page.read_text(encoding="utf-8")):
            if lang == language:
                text = "\n".join(line[len(indent) :] for line in body.splitlines())
                found.append((page.name, text))
    return found


def _commands(block: str) -> list[list[str]]:
    """The ``ballbotnav`` command lines of a block (``$`` prompts and ``\\`` continuations
    taken off), each split into its arguments after ``ballbotnav``."""
    joined = block.replace("\\\n", " ")
    lines = [line.strip().removeprefix("$ ") for line in joined.splitlines()]
    return [shlex.split(line)[1:] for line in lines if line.startswith("ballbotnav ")]


def _console_blocks() -> list:
    """The console blocks, each once (a page may repeat the README's), slow when expensive."""
    unique: dict[str, str] = {}
    for page, text in _blocks("console"):
        unique.setdefault(text, page)
    params = []
    for text, page in unique.items():
        names = [args[0] for args in _commands(text)]
        marks = [pytest.mark.slow] if set(names) & set(EXPENSIVE) else []
        params.append(pytest.param(text, id=f"{page}:{'+'.join(names)}", marks=marks))
    return params


def test_there_are_examples_of_each_kind() -> None:
    assert len(_blocks("console")) >= 6
    assert _blocks("python", sorted(DOCS.glob("*.md")))
    assert len(_blocks("yaml")) >= 5


def test_console_blocks_hold_only_ballbotnav_commands() -> None:
    """Nothing in a console block is silently left unrun: every line is a command."""
    for page, text in _blocks("console"):
        lines = text.replace("\\\n", " ").splitlines()
        assert all(line.startswith("$ ballbotnav ") for line in lines), (page, text)


def test_the_readme_python_blocks_are_the_ones_test_readme_runs() -> None:
    readme = (ROOT / "README.md").read_text(encoding="utf-8")
    library = readme[readme.index("## As a library\n") :]
    library = library[: library.index("\n## ")]
    assert len(_blocks("python", [ROOT / "README.md"])) == library.count("```python\n") == 2


@pytest.mark.parametrize("text", _console_blocks())
def test_console_example_runs(text: str, tmp_path: Path, monkeypatch) -> None:
    shutil.copytree(ROOT / "maps", tmp_path / "maps")
    monkeypatch.chdir(tmp_path)
    for args in _commands(text):
        done = CliRunner().invoke(cli, args)
        assert done.exit_code == 0, (args, done.output)
        if "-o" in args:
            assert (tmp_path / args[args.index("-o") + 1]).exists(), args
    assert sorted(p.name for p in (tmp_path / "maps").rglob("*")) == sorted(
        p.name for p in (ROOT / "maps").rglob("*")
    ), "an example wrote into maps/"


def _option_names(command: click.Command) -> set[str]:
    return {o for p in command.params for o in (*p.opts, *p.secondary_opts)}


def test_every_shown_command_names_real_options() -> None:
    """Blocks not run (placeholders such as GRID.yaml or X,Y) still use the real command and
    option names, so a renamed option breaks this test and not the reader."""
    context = click.Context(cli)
    shown = [
        (page, args)
        for language in ("bash", "sh", "text", "")
        for page, text in _blocks(language)
        for args in _commands(text)
    ]
    assert len(shown) >= 8
    for page, args in shown:
        while args[0].startswith("-"):
            assert args[0] in _option_names(cli), (page, args)
            args = args[1:]
        command = cli.get_command(context, args[0])
        assert command is not None, (page, args)
        names = _option_names(command)
        for word in args[1:]:
            if re.fullmatch(r"--[\w-]+(=.*)?|-[a-z]", word):
                assert word.split("=")[0] in names, (page, word, args)


@pytest.mark.parametrize(
    "text", [pytest.param(t, id=p) for p, t in _blocks("python", sorted(DOCS.glob("*.md")))]
)
def test_docs_python_example_runs(text: str, tmp_path: Path) -> None:
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    done = subprocess.run(
        [sys.executable, "-c", text], cwd=tmp_path, env=env, capture_output=True, text=True
    )
    assert done.returncode == 0, done.stderr
    assert list(tmp_path.iterdir()) == []  # it wrote nothing where it ran


@pytest.mark.parametrize("text", [pytest.param(t, id=p) for p, t in _blocks("yaml")])
def test_yaml_example_is_a_valid_input_file(text: str) -> None:
    document = yaml.safe_load(text)
    problems = {name: validate(document, name, "example") for name in INPUT_SCHEMAS}
    assert [] in problems.values(), problems


def _modules_section() -> str:
    page = (DOCS / "package-layout.md").read_text(encoding="utf-8")
    start = page.index("## Modules\n")
    return page[start : page.index("\n## ", start + 1)]


def test_the_package_layout_page_lists_every_module() -> None:
    """Every module of the tree is listed under "Modules", and nothing listed is missing;
    every subpackage has its heading there and its row in the layers table."""
    package = ROOT / "ballbotnav"
    modules = {
        p.relative_to(ROOT).as_posix()
        for p in package.rglob("*.py")
        if p.name != "__init__.py" or p.parent == package
    }
    subpackages = {
        p.parent.relative_to(ROOT).as_posix() + "/" for p in package.glob("*/__init__.py")
    }
    listing = _modules_section()
    assert set(re.findall(r"^- `(ballbotnav/[\w/]+\.py)`", listing, re.M)) == modules
    assert set(re.findall(r"^### `(ballbotnav/\w+/)`", listing, re.M)) == subpackages
    page = (DOCS / "package-layout.md").read_text(encoding="utf-8")
    layers = page[: page.index("\n## ")]
    in_table = set(re.findall(r"^\| `(ballbotnav/\w+/)`", layers, re.M))
    assert in_table == subpackages
