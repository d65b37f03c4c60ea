"""The package's layers, read from its imports: data flows one way, so no module imports one
of a higher layer (issue 19 §3).

The order, bottom to top, is :data:`LAYERS`. The modules at the package's root
(``errors``, ``version``) sit below every layer; the root ``__init__`` (the public API) and
``testing`` (support for the test suite) sit above them all and are not checked. Imports
inside functions and under ``TYPE_CHECKING`` count: an annotation that names a higher layer
is an arrow back up as much as an import that runs.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

PACKAGE = Path(__file__).parents[1] / "ballbotnav"

LAYERS = (
    "dynamics",
    "geometry",
    "control",
    "planning",
    "execution",
    "placement",
    "io",
    "viz",
    "cli",
)
BASE = {"errors", "version"}
"""Root modules every layer may import."""


def _rank(module: str) -> int | None:
    """The layer of a ``ballbotnav.x.y`` module name (-1 for a base module, None when the
    module is not in a layer: the package root, ``testing``, ``__main__``)."""
    parts = module.split(".")
    if parts[0] != "ballbotnav" or len(parts) == 1:
        return None
    if parts[1] in BASE:
        return -1
    return LAYERS.index(parts[1]) if parts[1] in LAYERS else None


def _imports(path: Path) -> list[tuple[int, str]]:
    """(line, module) of every ``ballbotnav`` import in a file, ``from ballbotnav import x``
    counted as importing the package root."""
    found = []
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            names = [node.module]
        elif isinstance(node, ast.Import):
            names = [a.name for a in node.names]
        else:
            continue
        found += [(node.lineno, n) for n in names if n.split(".")[0] == "ballbotnav"]
    return sorted(found)


def _modules() -> list[Path]:
    return sorted(
        p
        for p in PACKAGE.rglob("*.py")
        if (p.parent == PACKAGE and p.stem in BASE) or p.relative_to(PACKAGE).parts[0] in LAYERS
    )


def test_every_subpackage_is_a_layer() -> None:
    """A new subpackage must be given its place in the order (or be declared test support)."""
    packages = {p.name for p in PACKAGE.iterdir() if (p / "__init__.py").is_file()}
    assert packages - {"testing"} == set(LAYERS)


@pytest.mark.parametrize("path", _modules(), ids=lambda p: str(p.relative_to(PACKAGE)))
def test_no_import_runs_up_the_layers(path: Path) -> None:
    relative = path.relative_to(PACKAGE)
    own = -1 if len(relative.parts) == 1 else LAYERS.index(relative.parts[0])
    upward = []
    for line, module in _imports(path):
        rank = _rank(module)
        if rank is None or rank > own:
            upward.append(f"{relative}:{line} imports {module}")
    assert not upward, "\n".join(upward)


def test_the_check_sees_an_upward_import(tmp_path: Path) -> None:
    """The reader finds imports in functions and under TYPE_CHECKING, and a root import."""
    source = tmp_path / "module.py"
    source.write_text(
        "from typing import TYPE_CHECKING\n"
        "if TYPE_CHECKING:\n    from ballbotnav.viz.canvas import COLORS\n"
        "def f():\n    import ballbotnav.cli\n"
        "from ballbotnav import __version__\n"
    )
    found = _imports(source)
    assert [m for _, m in found] == ["ballbotnav.viz.canvas", "ballbotnav.cli", "ballbotnav"]
    assert [_rank(m) for _, m in found] == [LAYERS.index("viz"), LAYERS.index("cli"), None]
